#include "batch.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "../src/core/atomic_file.hpp"
#include "../src/core/csv_text.hpp"
#include "args.hpp"
#include "slface/core/types.hpp"

namespace slface::cli {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
    for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// The .eaf each entry writes, once: two entries writing the same file are refused.
void check_unique_outputs(const std::vector<BatchEntry>& entries) {
    std::map<std::string, std::string> seen;
    for (const auto& e : entries) {
        std::error_code ec;
        const std::string canonical = fs::weakly_canonical(fs::absolute(e.output), ec).string();
        const auto [it, fresh] = seen.emplace(ec ? e.output : canonical, e.video);
        if (!fresh)
            throw UsageError(e.output + ": written for both " + it->second + " and " + e.video +
                             " (give them different outputs in a manifest)");
    }
}

std::uintmax_t size_of(const std::string& path) {
    std::error_code ec;
    const auto n = fs::file_size(path, ec);
    return ec ? 0 : n;
}

// One CSV record (RFC 4180) from `in`; false at the end. Quoted fields may hold commas,
// doubled quotes and line ends.
bool read_csv_record(std::istream& in, std::vector<std::string>& fields, int& line) {
    fields.clear();
    std::string field;
    bool quoted = false, any = false;
    for (int c; (c = in.get()) != EOF;) {
        any = true;
        if (quoted) {
            if (c == '"' && in.peek() == '"') field += char(in.get());
            else if (c == '"') quoted = false;
            else field += char(c);
            if (c == '\n') ++line;
        } else if (c == '"') {
            quoted = true;
        } else if (c == ',') {
            fields.push_back(field);
            field.clear();
        } else if (c == '\n') {
            ++line;
            if (!field.empty() && field.back() == '\r') field.pop_back();
            fields.push_back(field);
            return true;
        } else {
            field += char(c);
        }
    }
    if (quoted) throw UsageError("line " + std::to_string(line) + ": a quoted field is not closed");
    if (!any) return false;
    if (!field.empty() && field.back() == '\r') field.pop_back();
    fields.push_back(field);
    ++line;
    return true;
}

// The options column split on white space, "..." and '...' quoting a word.
std::vector<std::string> split_words(const std::string& text, int line) {
    std::vector<std::string> words;
    std::string word;
    bool in_word = false;
    char quote = 0;
    for (char c : text) {
        if (quote) {
            if (c == quote) quote = 0;
            else word += c;
        } else if (c == '"' || c == '\'') {
            quote = c;
            in_word = true;
        } else if (std::isspace(static_cast<unsigned char>(c))) {
            if (in_word) words.push_back(word);
            word.clear();
            in_word = false;
        } else {
            word += c;
            in_word = true;
        }
    }
    if (quote) throw UsageError("line " + std::to_string(line) + ": a quote in the options is not closed");
    if (in_word) words.push_back(word);
    return words;
}

std::string hex64(std::uint64_t v) {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", (unsigned long long)v);
    return buf;
}

// A record value with its tabs, line ends and backslashes escaped (and back).
std::string escape(const std::string& s) {
    std::string out;
    for (char c : s) {
        if (c == '\\') out += "\\\\";
        else if (c == '\t') out += "\\t";
        else if (c == '\n') out += "\\n";
        else if (c == '\r') out += "\\r";
        else out += c;
    }
    return out;
}
std::string unescape(const std::string& s) {
    std::string out;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i] != '\\' || i + 1 == s.size()) {
            out += s[i];
            continue;
        }
        const char c = s[++i];
        out += c == 't' ? '\t' : c == 'n' ? '\n' : c == 'r' ? '\r' : c;
    }
    return out;
}

std::vector<std::string> split_tabs(const std::string& line) {
    std::vector<std::string> parts;
    std::size_t start = 0;
    for (std::size_t at; (at = line.find('\t', start)) != std::string::npos; start = at + 1)
        parts.push_back(unescape(line.substr(start, at - start)));
    parts.push_back(unescape(line.substr(start)));
    return parts;
}

std::string key_fields(const FileKey& k) {
    return std::to_string(k.size) + "\t" + std::to_string(k.mtime_ns) + "\t" + k.hash;
}
FileKey parse_key(const std::vector<std::string>& parts, std::size_t from) {
    if (parts.size() < from + 3) throw std::invalid_argument("short key");
    return FileKey{std::stoull(parts[from]), std::stoll(parts[from + 1]), parts[from + 2]};
}

}  // namespace

const std::vector<std::string>& default_video_extensions() {
    static const std::vector<std::string> ext = {".mp4", ".mov", ".avi", ".mkv", ".mpg", ".mpeg", ".m4v",
                                                 ".webm", ".mts", ".m2ts", ".mxf", ".wmv", ".flv", ".ogv"};
    return ext;
}

std::vector<BatchEntry> plan_folder(const std::string& folder, const std::string& out_dir,
                                    const std::vector<std::string>& extensions) {
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) throw Error(ErrorCode::io, folder + ": not a folder");
    std::vector<BatchEntry> entries;
    fs::recursive_directory_iterator it(folder, fs::directory_options::skip_permission_denied, ec), end;
    if (ec) throw Error(ErrorCode::io, folder + ": cannot list: " + ec.message());
    for (; it != end; it.increment(ec)) {
        if (ec) throw Error(ErrorCode::io, folder + ": cannot list: " + ec.message());
        std::error_code fec;
        if (!it->is_regular_file(fec)) continue;
        const std::string ext = lower(it->path().extension().string());
        if (std::find(extensions.begin(), extensions.end(), ext) == extensions.end()) continue;
        BatchEntry e;
        e.video = it->path().string();
        const fs::path rel = it->path().lexically_relative(folder);
        e.key = rel.generic_string();
        e.output = (fs::path(out_dir) / rel).replace_extension(".eaf").string();
        e.size = size_of(e.video);
        entries.push_back(std::move(e));
    }
    std::sort(entries.begin(), entries.end(), [](const BatchEntry& a, const BatchEntry& b) { return a.key < b.key; });
    check_unique_outputs(entries);
    return entries;
}

namespace {
// The manifest's header: where each column is (-1: absent).
struct ManifestColumns {
    int video = -1, output = -1, merge = -1, options = -1;
};
ManifestColumns manifest_columns(const std::vector<std::string>& header, const std::string& path) {
    ManifestColumns c;
    for (std::size_t i = 0; i < header.size(); ++i) {
        std::string name = lower(header[i]);
        if (i == 0 && name.rfind("\xef\xbb\xbf", 0) == 0) name = name.substr(3);  // a UTF-8 byte-order mark
        int* slot = name == "video" ? &c.video : name == "output" ? &c.output : name == "merge" ? &c.merge
                  : name == "options" ? &c.options : nullptr;
        if (!slot) throw UsageError(path + ": line 1: unknown column '" + header[i] + "' (video, output, merge, options)");
        if (*slot >= 0) throw UsageError(path + ": line 1: column '" + header[i] + "' twice");
        *slot = int(i);
    }
    if (c.video < 0) throw UsageError(path + ": line 1: no 'video' column (the header names the columns: video,output,merge,options)");
    return c;
}
}  // namespace

std::vector<BatchEntry> plan_manifest(const std::string& path, const std::string& out_dir) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(ErrorCode::io, path + ": cannot read the manifest: " + std::strerror(errno));
    const fs::path base = fs::path(path).parent_path();
    auto resolve = [&](const std::string& p) { return fs::path(p).is_absolute() ? p : (base / p).lexically_normal().string(); };
    std::vector<std::string> fields;
    int line = 1;
    if (!read_csv_record(in, fields, line)) throw UsageError(path + ": empty manifest (a header line comes first)");
    const ManifestColumns c = manifest_columns(fields, path);
    std::vector<BatchEntry> entries;
    for (int at = line; read_csv_record(in, fields, line); at = line) {
        if (fields.size() == 1 && fields[0].empty()) continue;  // a blank line
        auto field = [&](int col) { return col >= 0 && col < int(fields.size()) ? fields[std::size_t(col)] : std::string(); };
        if (fields.size() > std::max({c.video, c.output, c.merge, c.options}) + 1u)
            throw UsageError(path + ": line " + std::to_string(at) + ": more fields than the header has columns");
        BatchEntry e;
        if (field(c.video).empty()) throw UsageError(path + ": line " + std::to_string(at) + ": no video");
        e.video = resolve(field(c.video));
        e.key = field(c.video);
        const std::string out = field(c.output);
        const std::string name = fs::path(e.video).filename().replace_extension(".eaf").string();
        e.output = !out.empty() ? resolve(out)
                 : out_dir.empty() ? (fs::path(e.video).parent_path() / name).string() : (fs::path(out_dir) / name).string();
        if (!field(c.merge).empty()) e.merge = resolve(field(c.merge));
        e.options = split_words(field(c.options), at);
        e.size = size_of(e.video);
        entries.push_back(std::move(e));
    }
    try {
        check_unique_outputs(entries);
    } catch (const UsageError& e) {
        throw UsageError(path + ": " + e.what());
    }
    return entries;
}

std::pair<int, int> parse_shard(const std::string& text) {
    const auto slash = text.find('/');
    try {
        if (slash != std::string::npos) {
            std::size_t used_k = 0, used_n = 0;
            const int k = std::stoi(text.substr(0, slash), &used_k), n = std::stoi(text.substr(slash + 1), &used_n);
            if (used_k == slash && used_n == text.size() - slash - 1 && n >= 1 && k >= 1 && k <= n) return {k, n};
        }
    } catch (const std::exception&) {
    }
    throw UsageError("--shard wants K/N with 1 <= K <= N (e.g. 2/8), not '" + text + "'");
}

std::vector<BatchEntry> shard_entries(const std::vector<BatchEntry>& entries, int k, int n) {
    std::vector<std::size_t> order(entries.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        if (entries[a].size != entries[b].size) return entries[a].size > entries[b].size;
        return entries[a].key < entries[b].key;
    });
    std::vector<std::uintmax_t> load(std::size_t(n), 0);
    std::vector<bool> mine(entries.size(), false);
    for (std::size_t i : order) {
        const auto least = std::size_t(std::min_element(load.begin(), load.end()) - load.begin());
        load[least] += std::max<std::uintmax_t>(entries[i].size, 1);
        mine[i] = int(least) == k - 1;
    }
    std::vector<BatchEntry> out;
    for (std::size_t i = 0; i < entries.size(); ++i)
        if (mine[i]) out.push_back(entries[i]);
    return out;
}

std::optional<FileKey> stat_key(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return std::nullopt;
    FileKey k;
    k.size = std::uintmax_t(st.st_size);
    k.mtime_ns = std::int64_t(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec;
    return k;
}

FileKey file_key(const std::string& path) {
    const auto k = stat_key(path);
    std::ifstream in(path, std::ios::binary);
    if (!k || !in) throw Error(ErrorCode::io, path + ": cannot read: " + std::strerror(errno));
    // FNV-1a over 8-byte words (and the tail bytes), mixed at the end: about a gigabyte a second.
    std::uint64_t h = 0xcbf29ce484222325ULL;
    std::vector<char> buf(1 << 20);
    while (in) {
        in.read(buf.data(), std::streamsize(buf.size()));
        const std::size_t got = std::size_t(in.gcount()), words = got / 8;
        for (std::size_t i = 0; i < words; ++i) {
            std::uint64_t w;
            std::memcpy(&w, buf.data() + 8 * i, 8);
            h = (h ^ w) * 0x100000001b3ULL;
        }
        for (std::size_t i = 8 * words; i < got; ++i) h = (h ^ std::uint8_t(buf[i])) * 0x100000001b3ULL;
    }
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdULL;
    h ^= h >> 33;
    FileKey out = *k;
    out.hash = hex64(h ^ k->size);
    return out;
}

std::string record_path(const std::string& output) { return output + ".slface-record"; }

void write_record(const BatchRecord& r, const std::string& path) {
    std::ostringstream s;
    s << "slface-batch-record 1\n";
    s << "status\t" << r.status << "\n";
    s << "video\t" << escape(r.video) << "\n";
    s << "input\t" << key_fields(r.input) << "\n";
    if (r.merge) s << "merge\t" << key_fields(*r.merge) << "\n";
    s << "options\t" << escape(r.options) << "\n";
    for (const auto& [p, k] : r.outputs) s << "output\t" << escape(p) << "\t" << key_fields(k) << "\n";
    s << "frames\t" << r.frames << "\nfaces\t" << r.faces << "\n";
    detail::write_file_atomically(path, s.str(), true);
}

std::optional<BatchRecord> read_record(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::string line;
    if (!in || !std::getline(in, line) || line != "slface-batch-record 1") return std::nullopt;
    BatchRecord r;
    try {
        while (std::getline(in, line)) {
            const auto parts = split_tabs(line);
            const std::string& what = parts[0];
            if (parts.size() < 2) return std::nullopt;
            if (what == "status") r.status = parts[1];
            else if (what == "video") r.video = parts[1];
            else if (what == "input") r.input = parse_key(parts, 1);
            else if (what == "merge") r.merge = parse_key(parts, 1);
            else if (what == "options") r.options = parts[1];
            else if (what == "output") r.outputs.emplace_back(parts[1], parse_key(parts, 2));
            else if (what == "frames") r.frames = std::stoll(parts[1]);
            else if (what == "faces") r.faces = std::stoll(parts[1]);
        }
    } catch (const std::exception&) {
        return std::nullopt;  // damaged: as if there were none (the video is done again)
    }
    return r;
}

std::string json_string(const std::string& text) {
    std::string out = "\"";
    for (unsigned char c : text) {
        if (c == '"' || c == '\\') {
            out += '\\';
            out += char(c);
        } else if (c < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out += buf;
        } else {
            out += char(c);
        }
    }
    return out + "\"";
}

void write_summary(const std::vector<SummaryRow>& rows, const std::string& prefix) {
    std::ostringstream csv, jsonl;
    csv << "video,output,status,frames,faces,seconds,error\n";
    char secs[32];
    for (const auto& r : rows) {
        std::snprintf(secs, sizeof secs, "%.2f", r.seconds);
        csv << detail::csv_field(r.video) << ',' << detail::csv_field(r.output) << ',' << r.status << ',' << r.frames
            << ',' << r.faces << ',' << secs << ',' << detail::csv_field(r.error) << '\n';
        jsonl << "{\"video\":" << json_string(r.video) << ",\"output\":" << json_string(r.output)
              << ",\"status\":" << json_string(r.status) << ",\"frames\":" << r.frames << ",\"faces\":" << r.faces
              << ",\"seconds\":" << secs << ",\"error\":" << json_string(r.error) << "}\n";
    }
    detail::write_file_atomically(prefix + ".csv", csv.str(), true);
    detail::write_file_atomically(prefix + ".jsonl", jsonl.str(), true);
}

std::vector<SummaryRow> read_summary_csv(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(ErrorCode::io, path + ": cannot read: " + std::strerror(errno));
    std::vector<std::string> f;
    int line = 1;
    if (!read_csv_record(in, f, line) || f != std::vector<std::string>{"video", "output", "status", "frames", "faces", "seconds", "error"})
        throw Error(ErrorCode::decode, path + ": not a slface batch summary (its header differs)");
    std::vector<SummaryRow> rows;
    for (int at = line; read_csv_record(in, f, line); at = line) {
        if (f.size() == 1 && f[0].empty()) continue;
        if (f.size() != 7) throw Error(ErrorCode::decode, path + ": line " + std::to_string(at) + ": expected 7 fields");
        try {
            rows.push_back(SummaryRow{f[0], f[1], f[2], std::stoll(f[3]), std::stoll(f[4]), std::stod(f[5]), f[6]});
        } catch (const std::exception&) {
            throw Error(ErrorCode::decode, path + ": line " + std::to_string(at) + ": not a number where one belongs");
        }
    }
    return rows;
}

}  // namespace slface::cli
