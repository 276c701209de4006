// The one XML loader behind every EAF parse (read_eaf, merge_eaf, check_merge, check_eaf), so that
// the limits on any input file are the same everywhere:
//  - size: at most eaf_max_bytes, checked on the file's size before reading and again while
//    reading (a FIFO or a device has no size to stat);
//  - nesting: at most eaf_max_depth elements deep, checked by walking the tree without
//    recursion. pugixml's parser, tree copy, save and destruction are themselves iterative
//    (pugixml 1.13: node_copy_tree and node_output are loops over the tree, the parser keeps
//    its cursor in the tree), so a deep file costs time linear in its size up to this check;
//    the limit is for our own code and for what other tools do with what we write.
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>

#include <pugixml.hpp>

#include "elan/eaf_detail.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {
namespace eaf_detail {

namespace {

namespace fs = std::filesystem;

std::string mib(std::uintmax_t bytes) { return std::to_string(bytes >> 20) + " MiB"; }

[[noreturn]] void too_large(const std::string& path, const std::string& size) {
    throw Error(ErrorCode::decode, path + ": " + size + ", larger than the " + mib(eaf_max_bytes) +
                                       " an EAF file may have");
}

std::string read_bounded(const std::string& path) {
    std::error_code ec;
    const auto status = fs::status(path, ec);
    if (ec || !fs::exists(status))
        throw Error(ErrorCode::io, path + ": cannot read: " + (ec ? ec.message() : std::string(std::strerror(ENOENT))));
    if (fs::is_directory(status)) throw Error(ErrorCode::io, path + ": cannot read: " + std::strerror(EISDIR));
    if (fs::is_regular_file(status)) {
        const auto size = fs::file_size(path, ec);
        if (!ec && size > eaf_max_bytes) too_large(path, std::to_string(size) + " bytes");
    }
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw Error(ErrorCode::io, path + ": cannot read: " + std::strerror(errno));
    std::string text;
    char buffer[1 << 16];
    for (;;) {
        const std::size_t n = std::fread(buffer, 1, sizeof buffer, f);
        text.append(buffer, n);
        if (text.size() > eaf_max_bytes) {
            std::fclose(f);
            too_large(path, "more than " + std::to_string(eaf_max_bytes) + " bytes");
        }
        if (n < sizeof buffer) break;
    }
    const bool failed = std::ferror(f) != 0;
    const int error = errno;
    std::fclose(f);
    if (failed) throw Error(ErrorCode::io, path + ": cannot read: " + std::strerror(error));
    return text;
}

}  // namespace

std::size_t EafXml::line_of(std::ptrdiff_t offset) const {
    if (offset < 0) return 0;
    return static_cast<std::size_t>(std::upper_bound(newlines.begin(), newlines.end(), static_cast<std::size_t>(offset)) -
                                    newlines.begin()) + 1;
}

std::size_t EafXml::line_of(const pugi::xml_node& node) const { return node ? line_of(node.offset_debug()) : 0; }

Error EafXml::error(const pugi::xml_node& where, const std::string& what) const {
    const std::size_t line = line_of(where);
    return Error(ErrorCode::decode, path + (line ? ":" + std::to_string(line) : std::string()) + ": " + what);
}

std::string problem_line(const Error& e, const std::string& path) {
    std::string m = e.what();
    if (m.compare(0, path.size(), path) != 0 || m.size() < path.size() + 2 || m[path.size()] != ':') return m;
    m.erase(0, path.size() + 1);
    if (m[0] == ' ') return m.substr(1);  // "<path>: <problem>"
    const auto colon = m.find(':');       // "<path>:<line>: <problem>"
    if (colon == std::string::npos || colon == 0 || m.find_first_not_of("0123456789") != colon) return m;
    return "line " + m;
}

std::unique_ptr<EafXml> read_eaf_bytes(const std::string& path) {
    auto out = std::make_unique<EafXml>();
    out->path = path;
    out->text = read_bounded(path);
    for (std::size_t i = 0; i < out->text.size(); ++i)
        if (out->text[i] == '\n') out->newlines.push_back(i);
    return out;
}

std::unique_ptr<EafXml> load_eaf_xml(const std::string& path, unsigned parse_flags, pugi::xml_encoding encoding) {
    auto out = read_eaf_bytes(path);
    parse_eaf_xml(*out, parse_flags, encoding);
    return out;
}

void parse_eaf_xml(EafXml& x, unsigned parse_flags, pugi::xml_encoding encoding) {
    EafXml* const out = &x;
    const std::string& path = x.path;
    const auto parsed = out->doc.load_buffer(out->text.data(), out->text.size(), parse_flags, encoding);
    if (!parsed)
        throw Error(ErrorCode::decode, path + ":" + std::to_string(out->line_of(parsed.offset)) +
                                           ": not well-formed XML: " + parsed.description());

    // Depth, by walking the tree with parent links (no recursion, no stack).
    std::size_t depth = 0;  // elements above and including `n`
    pugi::xml_node n = out->doc.first_child();
    const pugi::xml_node top = out->doc;
    if (n) depth = n.type() == pugi::node_element ? 1 : 0;
    while (n) {
        if (depth > eaf_max_depth) throw out->error(n, "elements nested deeper than " + std::to_string(eaf_max_depth));
        if (const auto child = n.first_child()) {
            n = child;
            if (n.type() == pugi::node_element) ++depth;
            continue;
        }
        // Up until a node with a next sibling.
        while (n != top && !n.next_sibling()) {
            if (n.type() == pugi::node_element) --depth;
            n = n.parent();
        }
        if (n == top) break;
        if (n.type() == pugi::node_element) --depth;
        n = n.next_sibling();
        if (n.type() == pugi::node_element) ++depth;
    }
}

}  // namespace eaf_detail
}  // namespace v1
}  // namespace slface
