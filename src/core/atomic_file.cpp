#include "core/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>  // renameat2 and RENAME_NOREPLACE (glibc >= 2.28, _GNU_SOURCE)
#include <cstring>
#include <filesystem>
#include <random>

#include "slface/core/types.hpp"

namespace slface {
namespace detail {
namespace {

namespace fs = std::filesystem;

// Flushing in large blocks keeps the number of write() calls small for streamed CSVs without
// holding a whole long video's rows in memory.
constexpr std::size_t kFlushSize = 1 << 20;

std::string reason(int err) { return std::strerror(err); }

[[noreturn]] void fail_io(const std::string& path, const std::string& why) {
    throw Error(ErrorCode::io, path + ": " + why);
}

[[noreturn]] void fail_exists(const std::string& path) {
    throw Error(ErrorCode::exists, path + ": file exists (use --force to overwrite)");
}

// A name nobody else is using right now: pid + a process-wide counter + randomness, so that
// two writers (threads or processes) aiming at the same target never share a temporary file.
std::string temporary_name(const std::string& file_name) {
    static std::atomic<unsigned> counter{0};
    static thread_local std::mt19937_64 rng{std::random_device{}()};
    char suffix[64];
    std::snprintf(suffix, sizeof suffix, ".tmp-%ld-%u-%08llx", static_cast<long>(::getpid()),
                  counter.fetch_add(1), static_cast<unsigned long long>(rng() & 0xffffffffULL));
    // Hidden (leading dot) so that file browsers and globs like *.eaf do not pick it up.
    return "." + file_name + suffix;
}

bool name_exists(const std::string& path) {
    struct stat st {};
    return ::lstat(path.c_str(), &st) == 0;  // lstat: a dangling symlink is an existing name too
}

// Durability of the rename itself; failures here cannot lose the data already written, so
// they are not reported.
void sync_folder(const std::string& dir) {
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return;
    (void)::fsync(fd);
    ::close(fd);
}

}  // namespace

AtomicFileWriter::AtomicFileWriter(const std::string& path, bool overwrite)
    : path_(path), overwrite_(overwrite) {
    if (path.empty()) throw Error(ErrorCode::io, "output file name is empty");
    const fs::path target(path);
    const std::string file_name = target.filename().string();
    if (file_name.empty() || file_name == "." || file_name == "..")
        fail_io(path, "not a file name");
    std::string dir = target.parent_path().string();
    if (dir.empty()) dir = ".";

    // Fail before any work is done; commit() checks again without a race.
    if (!overwrite_ && name_exists(path)) fail_exists(path);

    struct stat dir_stat {};
    if (::stat(dir.c_str(), &dir_stat) != 0) {
        const int err = errno;
        if (err == ENOENT) fail_io(path, "cannot write: folder " + dir + " does not exist");
        fail_io(path, "cannot write into folder " + dir + ": " + reason(err));
    }
    if (!S_ISDIR(dir_stat.st_mode)) fail_io(path, "cannot write: " + dir + " is not a folder");

    for (int attempt = 0; attempt < 32 && fd_ < 0; ++attempt) {
        std::string candidate = (fs::path(dir) / temporary_name(file_name)).string();
        // 0666 and the umask: the finished file gets the permissions any new file would get.
        fd_ = ::open(candidate.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (fd_ >= 0) {
            temp_path_ = std::move(candidate);
        } else if (errno != EEXIST) {
            const int err = errno;
            fail_io(path, "cannot create a temporary file in " + dir + ": " + reason(err));
        }
    }
    if (fd_ < 0) fail_io(path, "cannot create a unique temporary file in " + dir);

    // Replacing a file keeps its permissions (a group-writable .eaf stays group-writable).
    struct stat old_stat {};
    if (overwrite_ && ::stat(path.c_str(), &old_stat) == 0 && S_ISREG(old_stat.st_mode))
        (void)::fchmod(fd_, old_stat.st_mode & 07777);
}

AtomicFileWriter::~AtomicFileWriter() { discard(); }

void AtomicFileWriter::discard() noexcept {
    if (fd_ >= 0) {
        ::close(fd_);
        fd_ = -1;
    }
    if (!temp_path_.empty()) {
        ::unlink(temp_path_.c_str());
        temp_path_.clear();
    }
    buffer_.clear();
}

void AtomicFileWriter::write(const char* data, std::size_t size) {
    if (fd_ < 0) fail_io(path_, "internal error: write after commit or failure");
    buffer_.append(data, size);
    if (buffer_.size() >= kFlushSize) flush_buffer();
}

void AtomicFileWriter::flush_buffer() {
    const char* p = buffer_.data();
    std::size_t left = buffer_.size();
    while (left > 0) {
        const ssize_t n = ::write(fd_, p, left);
        if (n < 0) {
            if (errno == EINTR) continue;
            const int err = errno;
            discard();
            fail_io(path_, "cannot write: " + reason(err));
        }
        p += n;
        left -= static_cast<std::size_t>(n);
    }
    buffer_.clear();
}

void AtomicFileWriter::commit() {
    if (fd_ < 0) fail_io(path_, "internal error: commit after commit or failure");
    flush_buffer();
    if (::fsync(fd_) != 0) {
        const int err = errno;
        discard();
        fail_io(path_, "cannot write (fsync): " + reason(err));
    }
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) {
        const int err = errno;
        discard();
        fail_io(path_, "cannot write (close): " + reason(err));
    }

    if (overwrite_) {
        if (::rename(temp_path_.c_str(), path_.c_str()) != 0) {
            const int err = errno;
            discard();
            fail_io(path_, "cannot move the new file into place: " + reason(err));
        }
    } else {
        bool done = false;
#ifdef RENAME_NOREPLACE
        if (::renameat2(AT_FDCWD, temp_path_.c_str(), AT_FDCWD, path_.c_str(), RENAME_NOREPLACE) == 0) {
            done = true;
        } else if (errno == EEXIST) {
            discard();
            fail_exists(path_);
        } else if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP) {
            const int err = errno;
            discard();
            fail_io(path_, "cannot move the new file into place: " + reason(err));
        }
#endif
        if (!done) {
            // link() never replaces an existing name either; the temporary name goes afterwards.
            if (::link(temp_path_.c_str(), path_.c_str()) != 0) {
                const int err = errno;
                discard();
                if (err == EEXIST) fail_exists(path_);
                fail_io(path_, "cannot create the file without risking to replace one: " + reason(err));
            }
            ::unlink(temp_path_.c_str());
        }
    }
    temp_path_.clear();

    std::string dir = fs::path(path_).parent_path().string();
    sync_folder(dir.empty() ? "." : dir);
}

void write_file_atomically(const std::string& path, const std::string& content, bool overwrite) {
    AtomicFileWriter writer(path, overwrite);
    writer.write(content);
    writer.commit();
}

}  // namespace detail
}  // namespace slface
