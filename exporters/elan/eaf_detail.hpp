// Helpers shared by the EAF writer, reader and merge (defined in eaf_writer.cpp). Private to
// the library: not installed, hidden symbols.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <pugixml.hpp>

#include "slface/io/eaf.hpp"

namespace slface {
inline namespace v1 {
namespace eaf_detail {
struct FileUrls {
    std::string absolute;  // file:///...
    std::string relative;  // ./x.mp4, ../media/x.mp4; empty when there is no relative path
};
FileUrls file_urls(const std::string& file_path, const std::string& eaf_path);
std::string percent_decode(const std::string& s);
/// A whole decimal integer, or nullopt (empty, trailing text, out of range).
std::optional<long long> parse_integer(const char* s);
std::string local_path(const std::string& url, const std::string& relative_url, const std::string& eaf_path);
/// The file ELAN itself would open for these URLs (no %XX decoding), or "" when it finds none.
std::string elan_local_path(const std::string& url, const std::string& relative_url, const std::string& eaf_path);
struct DigestItem {
    long long start = 0, end = 0;
    std::string value;
};
std::string tier_digest(const std::vector<DigestItem>& annotations);
std::string tier_digest_property(const std::string& tier_id);
std::string eaf_document_xml(const EafDocument& doc, const std::string& eaf_path);
/// eaf_document_xml's text in pieces of about 64 KiB, to `sink`, as it is made.
void write_eaf_document(const EafDocument& doc, const std::string& eaf_path, const std::function<void(const std::string&)>& sink);

/// A pugixml writer that passes the text on to `sink` in pieces, with ELAN's "<X/>" for
/// pugixml's "<X />" outside comments (elan_empty_tags, as it streams). finish() after save().
class EmptyTagWriter : public pugi::xml_writer {
public:
    explicit EmptyTagWriter(std::function<void(const std::string&)> sink);
    void write(const void* data, std::size_t size) override;
    void finish();

private:
    void process(bool final);
    std::function<void(const std::string&)> sink_;
    std::string pending_, out_;
    bool in_comment_ = false;
};
std::string linked_mime_for(const std::string& path);
std::string elan_empty_tags(const std::string& xml);

// ---- the one XML loader of every EAF parse (read_eaf, merge_eaf, check_merge, check_eaf):
// eaf_xml.cpp.

/// The largest .eaf file read, merged or checked. ELAN files of a long corpus session are a few
/// MB to tens of MB; pugixml's tree takes a few times the file's size in memory.
constexpr std::uintmax_t eaf_max_bytes = std::uintmax_t{512} << 20;  // 512 MiB
/// The deepest element nesting taken. EAF nests 5 deep (ANNOTATION_DOCUMENT / TIER /
/// ANNOTATION / ALIGNABLE_ANNOTATION / ANNOTATION_VALUE); the margin is for foreign elements.
constexpr std::size_t eaf_max_depth = 256;

/// A parsed .eaf: the file's bytes, its tree, and line numbers for messages.
struct EafXml {
    std::string path;
    std::string text;                  // the bytes as read
    pugi::xml_document doc;
    std::vector<std::size_t> newlines;  // byte offsets of '\n' in text

    /// 1-based line of a byte offset of text (0 for a negative offset).
    std::size_t line_of(std::ptrdiff_t offset) const;
    /// The line where `node` starts (0 when unknown).
    std::size_t line_of(const pugi::xml_node& node) const;
    /// Error(decode) "<path>:<line>: <what>" (no line when `where` is empty or unknown).
    Error error(const pugi::xml_node& where, const std::string& what) const;
};

/// Reads `path` (at most eaf_max_bytes, checked before reading and while reading) and parses it
/// with pugixml `parse_flags` and `encoding`; then checks, without recursion, that no element is
/// nested deeper than eaf_max_depth. (read_eaf_bytes, then parse_eaf_xml.)
/// Throws Error(io) "<path>: cannot read: <reason>" (missing, unreadable, a directory),
/// Error(decode) "<path>: <size> bytes, larger than the 512 MiB an EAF file may have",
/// "<path>:<line>: not well-formed XML: <reason>", "<path>:<line>: elements nested deeper than 256".
std::unique_ptr<EafXml> load_eaf_xml(const std::string& path, unsigned parse_flags,
                                     pugi::xml_encoding encoding = pugi::encoding_auto);
/// The first half of load_eaf_xml: path, text and newlines, not parsed yet (for checks of the
/// bytes before parsing).
std::unique_ptr<EafXml> read_eaf_bytes(const std::string& path);
/// The second half: parses x.text into x.doc and checks the depth.
void parse_eaf_xml(EafXml& x, unsigned parse_flags, pugi::xml_encoding encoding);
/// check_eaf's form of an Error of the loader for `path`: "line <line>: <problem>", or
/// "<problem>" when it has no line (the path, which check-eaf prints itself, left out).
std::string problem_line(const Error& e, const std::string& path);
}  // namespace eaf_detail
}  // namespace v1
}  // namespace slface
