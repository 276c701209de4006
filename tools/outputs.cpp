#include "outputs.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdio>  // renameat2, RENAME_NOREPLACE, RENAME_EXCHANGE (glibc >= 2.28, _GNU_SOURCE)
#include <cstring>
#include <filesystem>
#include <mutex>

#include "slface/core/types.hpp"

namespace slface::cli {
namespace {

namespace fs = std::filesystem;

// ---- What the signal handler removes: fixed storage shared by every OutputSet of the process
// (slface batch runs several at once, one per video thread). A slot is claimed (0 -> 1), its
// path written, then made live (2); the handler (async-signal-safe: atomics, unlink, signal,
// sigprocmask, raise, _exit only) unlinks the live ones and never sees a half-written path.
constexpr int kSlots = 1024;
struct Slot {
    char path[PATH_MAX];
    std::atomic<int> state;  // 0 free, 1 being filled, 2 live
};
Slot g_slots[kSlots];
// Low 16 bits: how many writers or commits hold the signals now (from any thread: a count, not
// a signal mask); above: a signal that arrived while they were held, acted on at the last release.
std::atomic<int> g_state{0};
constexpr int kHeldMask = 0xffff;
constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};
struct sigaction g_previous[3];
std::mutex g_install_mutex;  // guards g_prepared_sets and the handlers' installation
int g_prepared_sets = 0;

void remove_all_temporaries() noexcept {
    for (auto& slot : g_slots)
        if (slot.state.load() == 2) ::unlink(slot.path);
}

// Removes the temporaries and ends the process as the signal would have (the parent sees it).
[[noreturn]] void die_of(int sig) noexcept {
    remove_all_temporaries();
    ::signal(sig, SIG_DFL);
    sigset_t set;
    ::sigemptyset(&set);
    ::sigaddset(&set, sig);
    ::sigprocmask(SIG_UNBLOCK, &set, nullptr);
    ::raise(sig);
    ::_exit(128 + sig);
}

void on_signal(int sig) {
    int state = g_state.load();
    while ((state & kHeldMask) > 0) {  // held: acted on at the last release
        if (state >> 16) return;       // one is pending already
        if (g_state.compare_exchange_weak(state, state | (sig << 16))) return;
    }
    die_of(sig);
}

// Holds SIGINT/SIGTERM/SIGHUP while a writer or commit() runs (in any thread); a signal that came
// meanwhile is acted on when the last holder lets go.
struct HeldSignals {
    HeldSignals() { g_state.fetch_add(1); }
    ~HeldSignals() {
        int state = g_state.load();
        while (!g_state.compare_exchange_weak(state, ((state & kHeldMask) == 1 ? 0 : state - 1))) {
        }
        if ((state & kHeldMask) == 1 && (state >> 16)) die_of(state >> 16);
    }
    HeldSignals(const HeldSignals&) = delete;
    HeldSignals& operator=(const HeldSignals&) = delete;
};

int add_slot(const std::string& path) {
    if (path.size() >= PATH_MAX) throw Error(ErrorCode::io, path + ": the path is too long");
    for (int i = 0; i < kSlots; ++i) {
        int expected = 0;
        if (!g_slots[i].state.compare_exchange_strong(expected, 1)) continue;
        std::memcpy(g_slots[i].path, path.c_str(), path.size() + 1);
        g_slots[i].state.store(2);
        return i;
    }
    throw Error(ErrorCode::internal, "too many output files at once in one process");
}

void drop_slot(int i) {
    if (i >= 0) g_slots[i].state.store(0);
}

// Unlinks a slot's file if it is still ours, and frees the slot.
void remove_slot(int i) noexcept {
    if (i < 0) return;
    int live = 2;
    if (g_slots[i].state.compare_exchange_strong(live, 1)) {
        ::unlink(g_slots[i].path);
        g_slots[i].state.store(0);
    }
}

std::string folder_of(const std::string& path) {
    const std::string dir = fs::path(path).parent_path().string();
    return dir.empty() ? "." : dir;
}

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
    if (from.empty()) return text;
    for (std::size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
        text.replace(at, from.size(), to);
    return text;
}

// rename() that never replaces an existing name: renameat2(RENAME_NOREPLACE), or link() + unlink()
// where the file system lacks it. Returns 0 or an errno.
int rename_noreplace(const std::string& from, const std::string& to) {
#ifdef RENAME_NOREPLACE
    if (::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) return 0;
    if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP) return errno;
#endif
    if (::link(from.c_str(), to.c_str()) != 0) return errno;
    ::unlink(from.c_str());
    return 0;
}

// Swaps two existing names (so that a replaced file can be put back). Returns 0, an errno, or
// -1 where the file system cannot swap.
int rename_exchange(const std::string& a, const std::string& b) {
#ifdef RENAME_EXCHANGE
    if (::renameat2(AT_FDCWD, a.c_str(), AT_FDCWD, b.c_str(), RENAME_EXCHANGE) == 0) return 0;
    if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP) return errno;
#endif
    return -1;
}

// The original of an in-place output kept as "<file>.bak", ".bak.1", ...: a hard link (the bytes
// as they are, at once), or a copy where the file system has no hard links. Never replaces a name.
std::string keep_backup(const std::string& file) {
    for (int k = 0; k < 10000; ++k) {
        const std::string backup = file + ".bak" + (k == 0 ? std::string() : "." + std::to_string(k));
        if (::link(file.c_str(), backup.c_str()) == 0) return backup;
        if (errno == EEXIST) continue;
        if (errno != EPERM && errno != ENOTSUP && errno != EMLINK && errno != EXDEV)
            throw Error(ErrorCode::io, backup + ": cannot keep the original of " + file + ": " + std::strerror(errno));
        struct stat st {};
        if (::stat(file.c_str(), &st) != 0)
            throw Error(ErrorCode::io, file + ": cannot read: " + std::strerror(errno));
        const int out = ::open(backup.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, st.st_mode & 07777);
        if (out < 0) {
            if (errno == EEXIST) continue;
            throw Error(ErrorCode::io, backup + ": cannot keep the original of " + file + ": " + std::strerror(errno));
        }
        const int in = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
        bool ok = in >= 0;
        char buf[1 << 16];
        while (ok) {
            const ssize_t n = ::read(in, buf, sizeof buf);
            if (n == 0) break;
            if (n < 0) {
                ok = errno == EINTR;
                continue;
            }
            for (ssize_t done = 0; ok && done < n;) {
                const ssize_t w = ::write(out, buf + done, std::size_t(n - done));
                if (w < 0) ok = errno == EINTR;
                else done += w;
            }
        }
        const int err = errno;
        if (in >= 0) ::close(in);
        ok = ok && ::fsync(out) == 0;
        ok = (::close(out) == 0) && ok;
        if (!ok) {
            ::unlink(backup.c_str());
            throw Error(ErrorCode::io, backup + ": cannot keep the original of " + file + ": " + std::strerror(err));
        }
        return backup;
    }
    throw Error(ErrorCode::io, file + ": no free backup name (.bak, .bak.1, ... .bak.9999 all exist)");
}

void sync_folder(const std::string& dir) {
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return;
    (void)::fsync(fd);
    ::close(fd);
}

}  // namespace

OutputSet::OutputSet(bool force) : force_(force) {}

OutputSet::~OutputSet() {
    for (const auto& o : outputs_) {
        remove_slot(o.slot);
        remove_slot(o.scratch_slot);
    }
    if (!prepared_) return;
    const std::lock_guard<std::mutex> lock(g_install_mutex);
    if (--g_prepared_sets == 0)
        for (int i = 0; i < 3; ++i) ::sigaction(kSignals[i], &g_previous[i], nullptr);
}

OutputSet::Entry OutputSet::make_entry(const std::string& path, const std::string& role) const {
    Entry e;
    e.path = path;
    e.role = role;
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0) {
        e.exists = true;
        e.dev = (unsigned long long)st.st_dev;
        e.ino = (unsigned long long)st.st_ino;
    }
    std::error_code ec;
    const fs::path abs = fs::absolute(path, ec);
    const fs::path canonical = fs::weakly_canonical(abs, ec);
    e.canonical = ec ? abs.lexically_normal().string() : canonical.string();
    return e;
}

// An output against every input (but `skip_input`, the one an in-place output replaces) and every
// other output; an input against every output.
void OutputSet::check_against_all(const Entry& e, bool is_output, std::size_t skip_input) const {
    auto conflict = [&](const Entry& other, const char* why) {
        throw Error(ErrorCode::invalid_argument,
                    e.path + " (" + e.role + ") is the same file as " + other.path + " (" + other.role + "): " + why);
    };
    // One file: the same device and inode (through symbolic and hard links), or the same
    // canonical path (for a file that does not exist yet).
    auto is_same = [&](const Entry& other) {
        return (e.exists && other.exists && e.dev == other.dev && e.ino == other.ino) || e.canonical == other.canonical;
    };
    if (is_output) {
        for (std::size_t i = 0; i < inputs_.size(); ++i)
            if (i != skip_input && is_same(inputs_[i]))
                conflict(inputs_[i], "an output never replaces an input, not even with --force");
        for (const auto& o : outputs_)
            if (&o.entry != &e && is_same(o.entry)) conflict(o.entry, "each output needs a file of its own");
    } else {
        for (const auto& o : outputs_)
            if (is_same(o.entry)) {
                const Entry& out = o.entry;
                throw Error(ErrorCode::invalid_argument,
                            out.path + " (" + out.role + ") is the same file as " + e.path + " (" + e.role +
                                "): an output never replaces an input, not even with --force");
            }
    }
}

void OutputSet::add_input(const std::string& path, const std::string& role) {
    if (path.empty()) return;
    if (prepared_) throw Error(ErrorCode::internal, "OutputSet: an input registered after prepare()");
    Entry e = make_entry(path, role);
    check_against_all(e, false, std::size_t(-1));
    inputs_.push_back(std::move(e));
}

void OutputSet::add_input_folder(const std::string& folder, const std::string& role) {
    std::error_code ec;
    if (folder.empty() || !fs::is_directory(folder, ec)) return;
    for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec))
        if (it->is_regular_file(ec)) add_input(it->path().string(), role);
}

std::size_t OutputSet::add_output(const std::string& path, const std::string& role) {
    if (prepared_) throw Error(ErrorCode::internal, "OutputSet: an output registered after prepare()");
    if (path.empty()) throw Error(ErrorCode::io, role + ": the output file name is empty");
    const std::string name = fs::path(path).filename().string();
    if (name.empty() || name == "." || name == "..") throw Error(ErrorCode::io, path + " (" + role + "): not a file name");
    Output o;
    o.entry = make_entry(path, role);
    o.target = path;
    check_against_all(o.entry, true, std::size_t(-1));
    outputs_.push_back(std::move(o));
    return outputs_.size() - 1;
}

std::size_t OutputSet::add_in_place_output(const std::string& path, const std::string& role, const std::string& input) {
    if (prepared_) throw Error(ErrorCode::internal, "OutputSet: an output registered after prepare()");
    const Entry in = make_entry(input, role);
    std::size_t which = inputs_.size();
    for (std::size_t i = 0; i < inputs_.size() && which == inputs_.size(); ++i)
        if (inputs_[i].canonical == in.canonical) which = i;
    if (which == inputs_.size()) throw Error(ErrorCode::internal, "OutputSet: the in-place output's input is not registered");
    Output o;
    o.entry = make_entry(path, role);
    if (o.entry.canonical != in.canonical)
        throw Error(ErrorCode::internal, "OutputSet: " + path + " does not replace " + input + " in place");
    // Through a symbolic link the real file is replaced (the link keeps pointing at it).
    struct stat lst {};
    o.target = (::lstat(path.c_str(), &lst) == 0 && S_ISLNK(lst.st_mode)) ? o.entry.canonical : path;
    o.in_place = true;
    o.input = which;
    check_against_all(o.entry, true, which);
    outputs_.push_back(std::move(o));
    return outputs_.size() - 1;
}

void OutputSet::prepare() {
    if (prepared_) throw Error(ErrorCode::internal, "OutputSet: prepare() twice");
    // Every check first, then the temporary files.
    for (const auto& o : outputs_) {
        const std::string& p = o.entry.path;
        struct stat lst {};
        const bool there = ::lstat(o.target.c_str(), &lst) == 0;
        struct stat st {};
        if (there && ::stat(o.target.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
            throw Error(ErrorCode::io, p + ": " + (S_ISDIR(st.st_mode) ? "a folder" : "not a regular file") +
                                           " is there; the output must be a file");
        if (there && !o.in_place && !force_)
            throw Error(ErrorCode::exists, p + ": file exists (use --force to replace an earlier output)");
        const std::string dir = folder_of(o.target);
        struct stat ds {};
        if (::stat(dir.c_str(), &ds) != 0) {
            if (errno == ENOENT) throw Error(ErrorCode::io, p + ": cannot write: folder " + dir + " does not exist");
            throw Error(ErrorCode::io, p + ": cannot write into folder " + dir + ": " + std::strerror(errno));
        }
        if (!S_ISDIR(ds.st_mode)) throw Error(ErrorCode::io, p + ": cannot write: " + dir + " is not a folder");
    }

    {
        const std::lock_guard<std::mutex> lock(g_install_mutex);
        if (g_prepared_sets++ == 0) {
            struct sigaction sa {};
            sa.sa_handler = on_signal;
            ::sigemptyset(&sa.sa_mask);
            for (int s : kSignals) ::sigaddset(&sa.sa_mask, s);
            for (int i = 0; i < 3; ++i) ::sigaction(kSignals[i], &sa, &g_previous[i]);
        }
    }
    prepared_ = true;

    static std::atomic<unsigned> counter{0};
    HeldSignals held;  // a name is in the list exactly while the file is ours
    for (auto& o : outputs_) {
        const fs::path target(o.target);
        const std::string dir = folder_of(o.target);
        for (int attempt = 0; o.temporary.empty(); ++attempt) {
            const std::string name =
                ".slface-tmp-" + std::to_string(long(::getpid())) + "-" + std::to_string(counter++) + "-" + target.filename().string();
            const std::string temp = (target.parent_path() / name).string();
            const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
            if (fd < 0) {
                if (errno == EEXIST && attempt < 100) continue;
                throw Error(ErrorCode::io, o.entry.path + ": cannot write into folder " + dir + ": " + std::strerror(errno));
            }
            ::close(fd);
            o.slot = add_slot(temp);
            o.temporary = temp;
        }
    }
}

const std::string& OutputSet::temporary_path(std::size_t output) const {
    if (!prepared_) throw Error(ErrorCode::internal, "OutputSet: temporary_path() before prepare()");
    return outputs_.at(output).temporary;
}

const std::string& OutputSet::path(std::size_t output) const { return outputs_.at(output).entry.path; }

const std::string& OutputSet::backup_path(std::size_t output) const { return outputs_.at(output).backup; }

namespace {
void run_writer(const std::string& temporary, const std::string& path, const OutputSet::Writer& writer) {
    try {
        writer(temporary);
    } catch (const Error& e) {
        throw Error(e.code(), replace_all(e.what(), temporary, path));
    }
}
}  // namespace

void OutputSet::write(std::size_t output, const Writer& writer) {
    const Output& o = outputs_.at(output);
    if (!prepared_ || committed_) throw Error(ErrorCode::internal, "OutputSet: write() outside prepare() .. commit()");
    HeldSignals held;
    run_writer(o.temporary, o.entry.path, writer);
}

void OutputSet::write_interruptible(std::size_t output, const std::string& writer_scratch, const Writer& writer) {
    Output& o = outputs_.at(output);
    if (!prepared_ || committed_) throw Error(ErrorCode::internal, "OutputSet: write() outside prepare() .. commit()");
    if (o.scratch_slot < 0) {
        HeldSignals held;
        o.scratch_slot = add_slot(writer_scratch);
        o.scratch = writer_scratch;
    }
    run_writer(o.temporary, o.entry.path, writer);
    drop_slot(o.scratch_slot);  // the writer has removed or renamed it
    o.scratch_slot = -1;        // the slot may now hold another set's file
}

void OutputSet::check_outputs_again() {
    // The same checks as at registration and prepare(), on the files as they are now.
    std::vector<Entry> saved_inputs = inputs_;
    std::vector<Entry> saved_outputs;
    for (auto& in : inputs_) in = make_entry(in.path, in.role);
    for (auto& o : outputs_) {
        saved_outputs.push_back(o.entry);
        o.entry = make_entry(o.entry.path, o.entry.role);
    }
    try {
        for (const auto& o : outputs_) {
            check_against_all(o.entry, true, o.in_place ? o.input : std::size_t(-1));
            struct stat lst {};
            if (!o.in_place && !force_ && ::lstat(o.target.c_str(), &lst) == 0)
                throw Error(ErrorCode::exists, o.entry.path + ": file exists (it appeared during the run; use --force to replace it)");
        }
    } catch (...) {
        inputs_ = saved_inputs;
        for (std::size_t i = 0; i < outputs_.size(); ++i) outputs_[i].entry = saved_outputs[i];
        throw;
    }
}

void OutputSet::commit() {
    if (!prepared_ || committed_) throw Error(ErrorCode::internal, "OutputSet: commit() without prepare(), or twice");
    HeldSignals held;
    check_outputs_again();

    enum Done { none, created, swapped, replaced };
    std::vector<Done> done(outputs_.size(), none);
    try {
        for (auto& o : outputs_)
            if (o.in_place) o.backup = keep_backup(o.target);
        for (std::size_t i = 0; i < outputs_.size(); ++i) {
            Output& o = outputs_[i];
            struct stat lst {}, st {};
            const bool there = ::lstat(o.target.c_str(), &lst) == 0;
            // A replaced file keeps its permissions (a group-writable .eaf stays group-writable).
            if (there && ::stat(o.target.c_str(), &st) == 0 && S_ISREG(st.st_mode))
                (void)::chmod(o.temporary.c_str(), st.st_mode & 07777);
            int err = 0;
            if (!there) {
                err = rename_noreplace(o.temporary, o.target);
                if (err == 0) done[i] = created;
            } else {
                err = rename_exchange(o.temporary, o.target);
                if (err == 0) {
                    done[i] = swapped;  // the temporary name now holds the old file
                } else if (err == -1) {
                    err = ::rename(o.temporary.c_str(), o.target.c_str()) == 0 ? 0 : errno;
                    if (err == 0) done[i] = replaced;
                }
            }
            if (err == EEXIST)
                throw Error(ErrorCode::exists, o.entry.path + ": file exists (it appeared during the run; use --force to replace it)");
            if (err != 0) throw Error(ErrorCode::io, o.entry.path + ": cannot move the new file into place: " + std::strerror(err));
        }
    } catch (...) {
        for (std::size_t i = outputs_.size(); i-- > 0;) {
            const Output& o = outputs_[i];
            if (done[i] == created) ::unlink(o.target.c_str());
            if (done[i] == swapped) (void)rename_exchange(o.temporary, o.target);
        }
        // A backup goes again unless the original it keeps is nowhere else (replaced without a swap).
        for (std::size_t i = 0; i < outputs_.size(); ++i) {
            Output& o = outputs_[i];
            if (!o.backup.empty() && done[i] != replaced) {
                ::unlink(o.backup.c_str());
                o.backup.clear();
            }
        }
        throw;  // the destructor removes the temporaries
    }
    for (std::size_t i = 0; i < outputs_.size(); ++i) {
        Output& o = outputs_[i];
        drop_slot(o.slot);
        o.slot = -1;
        if (done[i] == swapped) ::unlink(o.temporary.c_str());  // the old file (an in-place original is in its backup)
        sync_folder(folder_of(o.target));
    }
    committed_ = true;
}

}  // namespace slface::cli
