// Helpers shared by the EAF writer, reader and merge (defined in eaf_writer.cpp). Private to
// the library: not installed, hidden symbols.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "slface/elan.hpp"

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
std::string linked_mime_for(const std::string& path);
std::string elan_empty_tags(const std::string& xml);
}  // namespace eaf_detail
}  // namespace v1
}  // namespace slface
