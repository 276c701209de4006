// TrackFrames: a Track's frame records, in memory or, past a limit, in an unlinked temporary
// file mapped shared, whose pages the container gives back to the kernel as it goes (so peak
// memory does not grow with the video's length; docs/RESULTS.md, issue 12).
#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <type_traits>

#include "slface/pipeline/track.hpp"

#if defined(__linux__)
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>
#define SLFACE_CAN_SPILL 1
#else
#define SLFACE_CAN_SPILL 0
#endif

namespace slface {
inline namespace v1 {

static_assert(std::is_trivially_copyable<TrackFrame>::value, "TrackFrames copies records as bytes");

namespace {

constexpr std::size_t record = sizeof(TrackFrame);

[[noreturn]] void spill_error(const std::string& dir, const std::string& what, int err) {
    throw Error(ErrorCode::io, dir + ": cannot keep the frames of a long video in a temporary file there (" + what + ": " +
                                   std::strerror(err) + "); choose another folder (--spill-dir, or TMPDIR)");
}

}  // namespace

TrackFrames::TrackFrames(std::vector<TrackFrame> frames) : vec_(std::move(frames)) {}

TrackFrames::TrackFrames(const TrackFrames& other) : limit_(other.limit_), dir_(other.dir_) {
    if (!other.spilled()) {
        vec_ = other.vec_;
        return;
    }
    spill(std::max<std::size_t>(other.size_, 1));
    // In slices, giving back both sides' pages as it goes.
    for (std::size_t i = 0; i < other.size_; i += release_every) {
        const std::size_t n = std::min<std::size_t>(release_every, other.size_ - i);
        std::memcpy(static_cast<void*>(map_ + i), other.map_ + i, n * record);
        size_ = i + n;
        release();
        other.release();
    }
}

TrackFrames::TrackFrames(TrackFrames&& other) noexcept
    : vec_(std::move(other.vec_)),
      limit_(other.limit_),
      dir_(std::move(other.dir_)),
      fd_(other.fd_),
      map_(other.map_),
      size_(other.size_),
      capacity_(other.capacity_) {
    other.vec_.clear();
    other.fd_ = -1;
    other.map_ = nullptr;
    other.size_ = other.capacity_ = 0;
}

TrackFrames& TrackFrames::operator=(const TrackFrames& other) {
    if (this != &other) {
        TrackFrames copy(other);
        *this = std::move(copy);
    }
    return *this;
}

TrackFrames& TrackFrames::operator=(TrackFrames&& other) noexcept {
    if (this == &other) return *this;
    unmap();
    vec_ = std::move(other.vec_);
    limit_ = other.limit_;
    dir_ = std::move(other.dir_);
    fd_ = other.fd_;
    map_ = other.map_;
    size_ = other.size_;
    capacity_ = other.capacity_;
    other.vec_.clear();
    other.fd_ = -1;
    other.map_ = nullptr;
    other.size_ = other.capacity_ = 0;
    return *this;
}

TrackFrames::~TrackFrames() { unmap(); }

void TrackFrames::unmap() noexcept {
#if SLFACE_CAN_SPILL
    if (map_) ::munmap(static_cast<void*>(map_), capacity_ * record);
    if (fd_ >= 0) ::close(fd_);
#endif
    map_ = nullptr;
    fd_ = -1;
    size_ = capacity_ = 0;
}

void TrackFrames::spill_after(std::size_t frames, std::string dir) {
    limit_ = SLFACE_CAN_SPILL ? frames : 0;
    dir_ = std::move(dir);
}

std::string TrackFrames::spill_dir() const {
    if (!dir_.empty()) return dir_;
    const char* tmp = std::getenv("TMPDIR");
    return tmp && *tmp ? std::string(tmp) : std::string("/tmp");
}

void TrackFrames::spill(std::size_t capacity) {
#if SLFACE_CAN_SPILL
    const std::string dir = spill_dir();
    std::string name = dir + "/slface-frames-XXXXXX";
    const int fd = ::mkostemp(name.data(), O_CLOEXEC);
    if (fd < 0) spill_error(dir, "making the file", errno);
    ::unlink(name.c_str());  // nothing stays behind, whatever happens to the process
    capacity = std::max(capacity, vec_.size());
    if (const int err = ::posix_fallocate(fd, 0, off_t(capacity * record))) {
        ::close(fd);
        spill_error(dir, "taking " + std::to_string(capacity * record / (1024 * 1024)) + " MiB", err);
    }
    void* p = ::mmap(nullptr, capacity * record, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    if (p == MAP_FAILED) {
        const int err = errno;
        ::close(fd);
        spill_error(dir, "mapping the file", err);
    }
    fd_ = fd;
    map_ = static_cast<TrackFrame*>(p);
    capacity_ = capacity;
    size_ = vec_.size();
    for (std::size_t i = 0; i < size_; i += release_every) {
        std::memcpy(static_cast<void*>(map_ + i), vec_.data() + i, std::min<std::size_t>(release_every, size_ - i) * record);
        release();
    }
    std::vector<TrackFrame>().swap(vec_);
#else
    (void)capacity;
#endif
}

void TrackFrames::grow_file(std::size_t capacity) {
#if SLFACE_CAN_SPILL
    if (capacity <= capacity_) return;
    if (const int err = ::posix_fallocate(fd_, 0, off_t(capacity * record)))
        spill_error(spill_dir(), "taking " + std::to_string(capacity * record / (1024 * 1024)) + " MiB", err);
    void* p = ::mremap(static_cast<void*>(map_), capacity_ * record, capacity * record, MREMAP_MAYMOVE);
    if (p == MAP_FAILED) spill_error(spill_dir(), "mapping the file", errno);
    map_ = static_cast<TrackFrame*>(p);
    capacity_ = capacity;
#else
    (void)capacity;
#endif
}

void TrackFrames::release() const {
#if SLFACE_CAN_SPILL
    // A shared file mapping keeps its contents in the page cache: the next touch reads them back.
    if (map_) ::madvise(static_cast<void*>(map_), capacity_ * record, MADV_DONTNEED);
#endif
}

void TrackFrames::reserve(std::size_t n) {
    if (spilled()) {
        grow_file(n);
    } else if (limit_ > 0 && n > limit_) {
        spill(n);
    } else {
        vec_.reserve(n);
    }
}

void TrackFrames::push_back(const TrackFrame& frame) {
    if (!spilled()) {
        if (limit_ == 0 || vec_.size() < limit_) {
            vec_.push_back(frame);
            return;
        }
        const TrackFrame copy = frame;  // `frame` may be one of ours
        spill(std::max(2 * limit_, vec_.capacity()));
        push_back(copy);
        return;
    }
    if (size_ == capacity_) {
        const TrackFrame copy = frame;
        grow_file(capacity_ + std::max<std::size_t>(capacity_ / 2, 65536));
        push_back(copy);
        return;
    }
    touch();
    std::memcpy(static_cast<void*>(map_ + size_), &frame, record);
    ++size_;
}

void TrackFrames::clear() {
    if (spilled()) unmap();
    vec_.clear();
}

std::vector<TrackFrame> TrackFrames::to_vector() const { return std::vector<TrackFrame>(begin(), end()); }

TrackFrame& TrackFrames::at(std::size_t i) {
    if (i >= size())
        throw Error(ErrorCode::invalid_argument,
                    "frame " + std::to_string(i) + " is past the track's " + std::to_string(size()) + " frames");
    return (*this)[i];
}

const TrackFrame& TrackFrames::at(std::size_t i) const { return const_cast<TrackFrames&>(*this).at(i); }

}  // namespace v1
}  // namespace slface
