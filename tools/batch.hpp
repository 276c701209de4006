// The parts of `slface batch` that are not the running: what the batch holds (a folder or a
// manifest), the stable share of one shard, the record beside each video's outputs that makes a
// rerun skip it, and the summary files.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace slface::cli {

/// One video of a batch.
struct BatchEntry {
    std::string video;                 ///< as listed (a folder's file, or the manifest's path)
    std::string output;                ///< the .eaf to write
    std::optional<std::string> merge;  ///< an existing .eaf to merge into (manifest only)
    std::vector<std::string> options;  ///< per-video annotate options (manifest only), split
    std::string key;                   ///< what the shards are assigned by (the video relative to the batch)
    std::uintmax_t size = 0;           ///< the video's size in bytes (0 when it cannot be read)
};

/// The video file name extensions a folder batch takes by default (lower case, with the dot).
const std::vector<std::string>& default_video_extensions();

/// Every video under `folder` (recursively; extensions compared case-insensitively), sorted by
/// path, each written to `out_dir` / its path relative to `folder` with the extension ".eaf".
/// Throws Error(io) when `folder` is not a folder, UsageError when two videos would write the
/// same .eaf (a.mp4 and a.mov side by side).
std::vector<BatchEntry> plan_folder(const std::string& folder, const std::string& out_dir,
                                    const std::vector<std::string>& extensions);

/// The manifest CSV at `path`: a header naming the columns video (required), output, merge and
/// options (in any order; RFC 4180 quoting). Relative paths are relative to the manifest's
/// folder; an empty output is `out_dir` / the video's file name with ".eaf" (`out_dir` empty:
/// beside the video). options is split on white space (with "..." or '...' quoting). Throws
/// UsageError naming the line for a malformed manifest or two rows writing the same .eaf.
std::vector<BatchEntry> plan_manifest(const std::string& path, const std::string& out_dir);

/// "K/N" (1 <= K <= N) as {K, N}; UsageError otherwise.
std::pair<int, int> parse_shard(const std::string& text);

/// The entries of shard `k` of `n`, in their order. The partition depends only on the set of
/// entries (their keys and sizes), not on the order they are listed in: the entries are taken
/// largest first (ties by key) and each goes to the shard with the fewest bytes so far (ties:
/// the lowest shard), so every node computes the same shares and the shares are balanced.
std::vector<BatchEntry> shard_entries(const std::vector<BatchEntry>& entries, int k, int n);

/// A file's identity as the record keeps it: size, modification time (ns) and a 64-bit hash
/// of its whole content (hex).
struct FileKey {
    std::uintmax_t size = 0;
    std::int64_t mtime_ns = 0;
    std::string hash;
    bool operator==(const FileKey& o) const { return size == o.size && mtime_ns == o.mtime_ns && hash == o.hash; }
};
/// The size and modification time of `path` (hash empty); nullopt when it cannot be read.
std::optional<FileKey> stat_key(const std::string& path);
/// stat_key with the hash of the content. Throws Error(io) when it cannot be read.
FileKey file_key(const std::string& path);

/// The record beside a video's outputs (`<output>.slface-record`: a text file of tab-separated
/// lines, "slface-batch-record 1" first).
struct BatchRecord {
    std::string status;  ///< "running" (written before the analysis) or "done"
    std::string video;
    FileKey input;
    std::optional<FileKey> merge;  ///< the --merge file as it was, when merging into another output
    std::string options;           ///< the effective options and the models' keys, as one string
    std::vector<std::pair<std::string, FileKey>> outputs;  ///< each output as written (hash empty)
    std::int64_t frames = 0, faces = 0;
};
std::string record_path(const std::string& output);
std::optional<BatchRecord> read_record(const std::string& path);  ///< nullopt: missing or unreadable
void write_record(const BatchRecord& record, const std::string& path);  ///< atomically (temporary + rename)

/// One line of a batch summary.
struct SummaryRow {
    std::string video, output, status;  ///< status: done, skipped or failed
    std::int64_t frames = 0, faces = 0;
    double seconds = 0;
    std::string error;
};
/// The summary files: `prefix` + ".csv" (video,output,status,frames,faces,seconds,error) and
/// `prefix` + ".jsonl" (one JSON object per video), each written atomically.
void write_summary(const std::vector<SummaryRow>& rows, const std::string& prefix);
/// The rows of a summary CSV written by write_summary. Throws Error(decode) for another file.
std::vector<SummaryRow> read_summary_csv(const std::string& path);

/// `text` as a JSON string literal (quotes included).
std::string json_string(const std::string& text);

}  // namespace slface::cli
