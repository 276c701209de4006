// Writing output files so that nothing is ever half-written or clobbered by accident: the bytes
// go to a uniquely named temporary file in the target's own folder (a rename never crosses file
// systems), are fsync'ed, and the file is then moved into place in one step. Internal to the
// library; not installed. Exported (SLFACE_API) only because the io and views libraries use it.
#pragma once

#include <cstddef>
#include <string>

#include "slface/core/export.hpp"

namespace slface {
namespace detail {

/// Streams the content of one output file. The target appears only on commit(), complete, or
/// not at all: destroying the writer without commit() (an exception on the way) removes the
/// temporary file and leaves any existing target untouched.
///
/// With !overwrite an existing target is refused both up front (so no work is wasted) and at
/// commit() without a race: the final step is renameat2(RENAME_NOREPLACE), or link()+unlink()
/// where the file system lacks it, so an existing file is never replaced.
///
/// Errors are slface::Error: ErrorCode::exists ("<path>: file exists (use --force to
/// overwrite)") or ErrorCode::io ("<path>: <reason>"). Not thread-safe; one writer per file.
class SLFACE_API AtomicFileWriter {
public:
    AtomicFileWriter(const std::string& path, bool overwrite);
    ~AtomicFileWriter();
    AtomicFileWriter(const AtomicFileWriter&) = delete;
    AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

    void write(const char* data, std::size_t size);
    void write(const std::string& text) { write(text.data(), text.size()); }

    /// Flushes, fsyncs and moves the file into place. Call once; writing after it is an error.
    void commit();

    const std::string& path() const { return path_; }
    /// The temporary file's path (for tests and messages); empty after commit().
    const std::string& temporary_path() const { return temp_path_; }

private:
    void flush_buffer();
    void discard() noexcept;

    std::string path_;
    std::string temp_path_;
    bool overwrite_ = false;
    int fd_ = -1;
    std::string buffer_;
};

/// The whole of `content` written to `path` through an AtomicFileWriter.
SLFACE_API void write_file_atomically(const std::string& path, const std::string& content, bool overwrite);

}  // namespace detail
}  // namespace slface
