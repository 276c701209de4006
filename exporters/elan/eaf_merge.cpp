// Merging our tiers into a linguist's .eaf. The existing file is edited as a DOM (pugixml), never
// rebuilt: every node it had is kept, in its order, with its attributes in their order, and with
// the white space between elements as it was (parsed with parse_ws_pcdata, saved raw), so the
// output is the input plus what we add. Only new nodes are inserted (where the schema's sequence
// puts them, indented like their neighbours) and the text of lastUsedAnnotationId is raised.
// What we add comes from the same writer as write_eaf (so it is checked the same way), parsed,
// renamed so that no ID clashes, and copied in.
//
// Ownership of a tier (for TierClash::replace_ours): ANNOTATOR="libslface" says we wrote it; the
// header PROPERTY "slface:tier-digest:<id>" (FNV-1a of its annotations' times and values, written
// with it) says whether anyone edited it since. A tier that fails either test, or that another
// tier depends on (PARENT_REF), is never replaced.
//
// Work is linear (or n log n, through maps) in the size of the existing file and of what is
// added: no walk recurses, no search repeats over the whole document.
#include <algorithm>
#include <cctype>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <pugixml.hpp>

#include "core/atomic_file.hpp"
#include "elan/eaf_detail.hpp"
#include "slface/io/eaf.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {
// eaf_detail helpers: elan/eaf_detail.hpp

namespace {

namespace fs = std::filesystem;

// The existing file: every node, white space included, so that a raw save gives it back.
constexpr unsigned kExistingParse = pugi::parse_default | pugi::parse_declaration | pugi::parse_comments |
                                    pugi::parse_pi | pugi::parse_doctype | pugi::parse_ws_pcdata;
// Our writer's output: its indentation is dropped (new nodes are indented like the existing
// file's); white space that is an element's only content (an annotation value of one space) is kept.
constexpr unsigned kOursParse = pugi::parse_default | pugi::parse_declaration | pugi::parse_ws_pcdata_single;

// ELAN reads lastUsedAnnotationId and the number N of each annotation ID "aN" with Java's
// Integer.parseInt and ignores what does not parse (ACMTranscriptionStore), so its next ID is
// one past the highest int among them: our new IDs stay within an int too.
constexpr long long kMaxAnnotationNumber = 2147483647;
constexpr long long kMaxSlotNumber = LLONG_MAX;

bool is(const pugi::xml_node& n, const char* name) { return n.type() == pugi::node_element && std::strcmp(n.name(), name) == 0; }

int root_rank(const char* name) {
    static const char* const order[] = {"LICENSE",  "HEADER",     "TIME_ORDER",          "TIER",       "LINGUISTIC_TYPE", "LOCALE",
                                        "LANGUAGE", "CONSTRAINT", "CONTROLLED_VOCABULARY", "LEXICON_REF", "REF_LINK_SET",   "EXTERNAL_REF"};
    for (int i = 0; i < 12; ++i)
        if (std::strcmp(order[i], name) == 0) return i;
    return 100;
}

int header_rank(const char* name) {
    if (std::strcmp(name, "MEDIA_DESCRIPTOR") == 0) return 0;
    if (std::strcmp(name, "LINKED_FILE_DESCRIPTOR") == 0) return 1;
    if (std::strcmp(name, "PROPERTY") == 0) return 2;
    return 100;
}

// ---- layout of new nodes: the white space of their neighbours

bool blank(const pugi::xml_node& n) {
    if (n.type() != pugi::node_pcdata) return false;
    for (const char* c = n.value(); *c; ++c)
        if (*c != ' ' && *c != '\t' && *c != '\n' && *c != '\r') return false;
    return true;
}

// The white space that puts `n` on its own line ("\n" and the indentation), or "" when `n` does
// not start a line (a file written on one line).
std::string lead_of(const pugi::xml_node& n) {
    const pugi::xml_node p = n.previous_sibling();
    if (!blank(p)) return {};
    const std::string s = p.value();
    const auto k = s.rfind('\n');
    return k == std::string::npos ? std::string() : s.substr(k);
}

pugi::xml_node last_element(const pugi::xml_node& parent) {
    for (auto c = parent.last_child(); c; c = c.previous_sibling())
        if (c.type() == pugi::node_element) return c;
    return {};
}

pugi::xml_node first_element(const pugi::xml_node& parent) {
    for (auto c = parent.first_child(); c; c = c.next_sibling())
        if (c.type() == pugi::node_element) return c;
    return {};
}

struct Layout {
    std::string unit = "    ";  // one level of indentation, as the existing file has it

    // Indents the inside of a new subtree (copied without white space) whose first line starts
    // with `lead`: each element with only element children gets them on lines of their own.
    void indent_inside(pugi::xml_node top, const std::string& lead) const {
        if (lead.empty()) return;
        std::vector<std::pair<pugi::xml_node, std::size_t>> stack{{top, 0}};
        std::vector<pugi::xml_node> kids;
        while (!stack.empty()) {
            auto [n, depth] = stack.back();
            stack.pop_back();
            kids.clear();
            bool only_elements = true;
            for (auto c = n.first_child(); c; c = c.next_sibling()) {
                if (c.type() == pugi::node_element) kids.push_back(c);
                else only_elements = false;
            }
            if (kids.empty() || !only_elements) continue;
            std::string inner = lead;
            for (std::size_t d = 0; d <= depth; ++d) inner += unit;
            for (const auto& c : kids) {
                n.insert_child_before(pugi::node_pcdata, c).set_value(inner.c_str());
                stack.push_back({c, depth + 1});
            }
            std::string closing = lead;
            for (std::size_t d = 0; d < depth; ++d) closing += unit;
            n.append_child(pugi::node_pcdata).set_value(closing.c_str());
        }
    }

    pugi::xml_node insert_after(pugi::xml_node parent, const pugi::xml_node& src, const pugi::xml_node& sibling) const {
        const std::string lead = lead_of(sibling);
        const pugi::xml_node n = parent.insert_copy_after(src, sibling);
        if (!lead.empty()) parent.insert_child_before(pugi::node_pcdata, n).set_value(lead.c_str());
        indent_inside(n, lead);
        return n;
    }

    pugi::xml_node insert_before(pugi::xml_node parent, const pugi::xml_node& src, const pugi::xml_node& sibling) const {
        const std::string lead = lead_of(sibling);
        const pugi::xml_node n = parent.insert_copy_before(src, sibling);
        if (!lead.empty()) parent.insert_child_after(pugi::node_pcdata, n).set_value(lead.c_str());
        indent_inside(n, lead);
        return n;
    }

    // As the first element of `parent`.
    pugi::xml_node insert_first(pugi::xml_node parent, const pugi::xml_node& src) const {
        if (const auto first = first_element(parent)) return insert_before(parent, src, first);
        const std::string outer = lead_of(parent);
        if (outer.empty()) {
            const pugi::xml_node n = parent.append_copy(src);
            return n;
        }
        const std::string lead = outer + unit;
        pugi::xml_node n;
        const pugi::xml_node tail = parent.last_child();
        if (blank(tail)) {  // <X>\n    </X>: before the closing line
            n = parent.insert_copy_before(src, tail);
        } else {
            n = parent.append_copy(src);
            parent.append_child(pugi::node_pcdata).set_value(outer.c_str());
        }
        parent.insert_child_before(pugi::node_pcdata, n).set_value(lead.c_str());
        indent_inside(n, lead);
        return n;
    }

    // After the last element child of `parent` that the schema's sequence puts at or before
    // `src` (so that a new TIER goes after the last TIER), or first. The place of the last node
    // inserted at each rank is kept: the next of that rank goes right after it, without a walk
    // over the siblings (many tiers added to a file with many vocabularies stay linear). That is
    // the same place as long as nothing of a lower rank is inserted after it in between, which
    // merge_eaf never does (it inserts by rising rank, and LANGUAGE only after all vocabularies).
    pugi::xml_node insert_in_order(pugi::xml_node parent, const pugi::xml_node& src, int (*rank)(const char*)) {
        const int r = rank(src.name());
        const auto key = std::make_pair(static_cast<const void*>(parent.internal_object()), r);
        pugi::xml_node after;
        if (const auto it = last_inserted.find(key); it != last_inserted.end()) after = it->second;
        for (auto c = parent.last_child(); c && !after; c = c.previous_sibling())
            if (c.type() == pugi::node_element && rank(c.name()) <= r) after = c;
        const pugi::xml_node n = after ? insert_after(parent, src, after) : insert_first(parent, src);
        last_inserted[key] = n;
        return n;
    }
    std::map<std::pair<const void*, int>, pugi::xml_node> last_inserted;

    // Removes `n` and the white space that put it on its line.
    static void remove(pugi::xml_node n) {
        pugi::xml_node parent = n.parent();
        const pugi::xml_node p = n.previous_sibling();
        if (blank(p) && std::strchr(p.value(), '\n')) parent.remove_child(p);
        parent.remove_child(n);
    }
};

// Element trees equal in name, attributes (as a set), text and element children, ignoring the
// attribute `skip` at the top. Iterative: the trees are walked side by side.
bool same_tree(const pugi::xml_node& a0, const pugi::xml_node& b0, const char* skip) {
    auto next_element = [](pugi::xml_node n) {
        while (n && n.type() != pugi::node_element) n = n.next_sibling();
        return n;
    };
    // The text, but not the layout around element children (the existing file keeps its white space).
    auto content = [](const pugi::xml_node& n) {
        std::string t = n.text().get();
        if (first_element(n) && t.find_first_not_of(" \t\r\n") == std::string::npos) t.clear();
        return t;
    };
    std::vector<std::pair<pugi::xml_node, pugi::xml_node>> stack{{a0, b0}};
    bool top = true;
    while (!stack.empty()) {
        const auto [a, b] = stack.back();
        stack.pop_back();
        const char* ignore = top ? skip : "";
        top = false;
        if (std::strcmp(a.name(), b.name()) != 0) return false;
        std::map<std::string, std::string> aa, ba;
        for (const auto& x : a.attributes())
            if (std::strcmp(x.name(), ignore) != 0) aa[x.name()] = x.value();
        for (const auto& x : b.attributes())
            if (std::strcmp(x.name(), ignore) != 0) ba[x.name()] = x.value();
        if (aa != ba) return false;
        if (content(a) != content(b)) return false;
        auto ca = next_element(a.first_child()), cb = next_element(b.first_child());
        for (; ca && cb; ca = next_element(ca.next_sibling()), cb = next_element(cb.next_sibling())) stack.push_back({ca, cb});
        if (ca || cb) return false;
    }
    return true;
}

// N of "<prefix>N" when N is a whole number in [0, limit].
std::optional<long long> numbered(const char* id, const char* prefix, long long limit) {
    const std::size_t n = std::strlen(prefix);
    if (std::strncmp(id, prefix, n) != 0 || !id[n]) return std::nullopt;
    for (const char* c = id + n; *c; ++c)
        if (*c < '0' || *c > '9') return std::nullopt;
    const auto v = eaf_detail::parse_integer(id + n);
    if (!v || *v > limit) return std::nullopt;
    return v;
}

std::string path_key(const std::string& p) {
    if (p.empty()) return {};
    std::error_code ec;
    const fs::path c = fs::weakly_canonical(fs::absolute(p), ec);
    return ec ? fs::absolute(p).lexically_normal().string() : c.string();
}

bool same_file(const std::string& a, const std::string& b) {
    if (a.empty() || b.empty()) return false;
    std::error_code ec;
    if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
    return path_key(a) == path_key(b);
}

// Offset of the first byte that does not belong to a well-formed UTF-8 sequence, or npos.
std::size_t invalid_utf8(const std::string& s) {
    const auto* p = reinterpret_cast<const unsigned char*>(s.data());
    const std::size_t n = s.size();
    for (std::size_t i = 0; i < n;) {
        const unsigned c = p[i];
        std::size_t len;
        unsigned lo = 0x80, hi = 0xBF;  // the allowed range of the second byte
        if (c < 0x80) len = 1;
        else if (c >= 0xC2 && c <= 0xDF) len = 2;
        else if (c >= 0xE0 && c <= 0xEF) {
            len = 3;
            if (c == 0xE0) lo = 0xA0;
            if (c == 0xED) hi = 0x9F;  // no surrogates
        } else if (c >= 0xF0 && c <= 0xF4) {
            len = 4;
            if (c == 0xF0) lo = 0x90;
            if (c == 0xF4) hi = 0x8F;
        } else return i;
        if (i + len > n) return i;
        for (std::size_t k = 1; k < len; ++k) {
            const unsigned b = p[i + k];
            if (b < (k == 1 ? lo : 0x80u) || b > (k == 1 ? hi : 0xBFu)) return i;
        }
        i += len;
    }
    return std::string::npos;
}

// ---- the existing file, checked as merge_eaf needs it (shared by merge_eaf and check_merge)

struct Existing {
    std::unique_ptr<eaf_detail::EafXml> xml;
    pugi::xml_node root, header, time_order;
    std::map<std::string, pugi::xml_node> tiers;
    std::map<std::string, std::string> a_child_of;  // TIER_ID -> a tier whose PARENT_REF it is
    std::map<std::string, std::optional<long long>> slot_time;
    std::map<std::string, pugi::xml_node> properties;  // NAME -> the first PROPERTY of that name
    std::set<std::string> taken;  // every xsd:ID-like value of the document
    long long max_slot = 0, max_annotation = 0;
    pugi::xml_node last_used;                 // PROPERTY lastUsedAnnotationId, if any
    std::optional<long long> last_used_value;  // its value as ELAN reads it (an int >= 0)
    // The tiers that replace_ours replaces, in the order of the tier IDs given.
    std::vector<pugi::xml_node> replaced;
    std::map<std::string, pugi::xml_node> replaced_by_id;

    pugi::xml_node property(const std::string& name) const {
        const auto it = properties.find(name);
        return it == properties.end() ? pugi::xml_node() : it->second;
    }
};

Error no_id_left(const std::string& path, const char* what, long long limit, const char* prefix) {
    return Error(ErrorCode::decode, path + ": no " + what + " ID is left: \"" + prefix + std::to_string(limit) +
                                        "\" is the highest one " +
                                        (limit == kMaxAnnotationNumber ? "ELAN can number (lastUsedAnnotationId is an int in ELAN)"
                                                                       : "there can be"));
}

// Reads and checks `path` as merge_eaf needs it: readable, within the size and depth limits,
// UTF-8, an ANNOTATION_DOCUMENT with HEADER and TIME_ORDER, IDs left for new annotations.
std::unique_ptr<Existing> open_existing(const std::string& path) {
    auto ex = std::make_unique<Existing>();
    ex->xml = eaf_detail::read_eaf_bytes(path);
    eaf_detail::EafXml& x = *ex->xml;
    const std::string& bytes = x.text;
    const bool utf16_bom = bytes.size() >= 2 && ((bytes[0] == '\xff' && bytes[1] == '\xfe') || (bytes[0] == '\xfe' && bytes[1] == '\xff'));
    if (utf16_bom || bytes.find('\0') < 4)
        throw Error(ErrorCode::decode, path + ": a UTF-16 or UTF-32 file; only UTF-8 EAF files (as ELAN writes them) can be merged into");
    if (const std::size_t bad = invalid_utf8(bytes); bad != std::string::npos)
        throw Error(ErrorCode::decode, path + ":" + std::to_string(x.line_of(static_cast<std::ptrdiff_t>(bad))) +
                                           ": not UTF-8 (byte " + std::to_string(static_cast<unsigned char>(bytes[bad])) +
                                           "); only UTF-8 EAF files (as ELAN writes them) can be merged into");
    eaf_detail::parse_eaf_xml(x, kExistingParse, pugi::encoding_utf8);
    for (auto n = x.doc.first_child(); n; n = n.next_sibling()) {
        if (n.type() != pugi::node_declaration) continue;
        std::string enc = n.attribute("encoding").value();
        std::transform(enc.begin(), enc.end(), enc.begin(), [](unsigned char c) { return std::tolower(c); });
        if (!enc.empty() && enc != "utf-8" && enc != "utf8")
            throw x.error(n, "encoding \"" + std::string(n.attribute("encoding").value()) +
                                 "\"; only UTF-8 EAF files (as ELAN writes them) can be merged into");
    }
    ex->root = x.doc.document_element();
    if (!is(ex->root, "ANNOTATION_DOCUMENT"))
        throw x.error(ex->root, std::string("not an EAF file: the root element is \"") + ex->root.name() + "\", not ANNOTATION_DOCUMENT");
    ex->header = ex->root.child("HEADER");
    ex->time_order = ex->root.child("TIME_ORDER");
    if (!ex->header) throw x.error(ex->root, "not an EAF file: no HEADER");
    if (!ex->time_order) throw x.error(ex->root, "not an EAF file: no TIME_ORDER");

    for (auto t : ex->root.children("TIER")) {
        ex->tiers.emplace(t.attribute("TIER_ID").value(), t);
        if (const auto parent = t.attribute("PARENT_REF")) ex->a_child_of.emplace(parent.value(), t.attribute("TIER_ID").value());
    }
    for (auto ts : ex->time_order.children("TIME_SLOT")) {
        std::optional<long long> v;
        if (auto a = ts.attribute("TIME_VALUE")) v = eaf_detail::parse_integer(a.value());
        ex->slot_time[ts.attribute("TIME_SLOT_ID").value()] = v;
    }
    for (auto p : ex->header.children("PROPERTY")) ex->properties.emplace(p.attribute("NAME").value(), p);

    // IDs: every xsd:ID of the document shares one space; keep clear of all of them.
    {
        std::vector<pugi::xml_node> stack{ex->root};
        while (!stack.empty()) {
            const auto n = stack.back();
            stack.pop_back();
            for (const auto& a : n.attributes()) {
                const char* name = a.name();
                const std::size_t len = std::strlen(name);
                if ((len > 3 && std::strcmp(name + len - 3, "_ID") == 0) || std::strcmp(name, "LANGUAGE_CODE") == 0 ||
                    std::strcmp(name, "STEREOTYPE") == 0)
                    ex->taken.insert(a.value());
                if (std::strcmp(name, "TIME_SLOT_ID") == 0)
                    if (const auto k = numbered(a.value(), "ts", kMaxSlotNumber)) ex->max_slot = std::max(ex->max_slot, *k);
                if (std::strcmp(name, "ANNOTATION_ID") == 0)
                    if (const auto k = numbered(a.value(), "a", kMaxAnnotationNumber))
                        ex->max_annotation = std::max(ex->max_annotation, *k);
            }
            for (auto c = n.first_child(); c; c = c.next_sibling())
                if (c.type() == pugi::node_element) stack.push_back(c);
        }
    }
    ex->last_used = ex->property("lastUsedAnnotationId");
    if (ex->last_used) {
        // What ELAN reads; anything else (text, a number beyond an int) it ignores, and so do we.
        const auto v = eaf_detail::parse_integer(ex->last_used.text().get());
        if (v && *v >= 0 && *v <= kMaxAnnotationNumber) {
            ex->last_used_value = v;
            ex->max_annotation = std::max(ex->max_annotation, *v);
        }
    }
    if (ex->max_annotation >= kMaxAnnotationNumber) throw no_id_left(path, "annotation", kMaxAnnotationNumber, "a");
    if (ex->max_slot >= kMaxSlotNumber) throw no_id_left(path, "time slot", kMaxSlotNumber, "ts");
    // The merge keeps all of the file: one the reader cannot resolve (a dangling time slot, a
    // tier without a type, ...) would give an output nobody can read, so it is refused as
    // read_eaf refuses it (found by fuzz_eaf_merge; fuzz/regressions/fuzz_eaf_merge/).
    (void)read_eaf(path);
    return ex;
}

// Clashes of `tier_ids` with the existing tiers: refuse, or check that each clashing tier is ours
// and untouched (and record it in ex.replaced).
void judge_clashes(Existing& ex, const std::vector<std::string>& tier_ids, const MergeOptions& options) {
    const std::string& path = ex.xml->path;
    for (const auto& id : tier_ids) {
        const auto it = ex.tiers.find(id);
        if (it == ex.tiers.end() || ex.replaced_by_id.count(id)) continue;
        const std::string where = path + ": tier \"" + id + "\" already exists";
        if (options.on_clash == TierClash::refuse)
            throw Error(ErrorCode::exists, where + " (merge with replace_ours to replace a tier libslface wrote)");
        const pugi::xml_node old = it->second;
        if (std::string(old.attribute("ANNOTATOR").value()) != eaf_slface_annotator)
            throw Error(ErrorCode::exists, where + " and was not written by libslface (its ANNOTATOR is \"" +
                                               old.attribute("ANNOTATOR").value() + "\"); it is left alone");
        if (const auto child = ex.a_child_of.find(id); child != ex.a_child_of.end())
            throw Error(ErrorCode::exists, where + " and tier \"" + child->second + "\" depends on it; it is left alone");
        if (const auto digest = ex.property(eaf_detail::tier_digest_property(id))) {
            std::vector<eaf_detail::DigestItem> items;
            bool comparable = true;
            for (auto ann : old.children("ANNOTATION")) {
                for (auto a : ann.children()) {
                    if (a.type() != pugi::node_element) continue;
                    if (!is(a, "ALIGNABLE_ANNOTATION")) {
                        comparable = false;
                        continue;
                    }
                    const auto t1 = ex.slot_time.find(a.attribute("TIME_SLOT_REF1").value());
                    const auto t2 = ex.slot_time.find(a.attribute("TIME_SLOT_REF2").value());
                    if (t1 == ex.slot_time.end() || t2 == ex.slot_time.end() || !t1->second || !t2->second) {
                        comparable = false;
                        continue;
                    }
                    items.push_back({*t1->second, *t2->second, a.child("ANNOTATION_VALUE").text().get()});
                }
            }
            if (!comparable || eaf_detail::tier_digest(items) != digest.text().get())
                throw Error(ErrorCode::exists, where + " and was edited since libslface wrote it; it is left alone");
        }
        ex.replaced.push_back(old);
        ex.replaced_by_id[id] = old;
    }
}

// The document as text: the nodes at document level (declaration, comments, the root) one to a
// line, each saved raw (its white space is in the tree), a final newline when the file had one.
std::string save_raw(const pugi::xml_document& xml, const std::string& original) {
    std::ostringstream out;
    if (original.compare(0, 3, "\xEF\xBB\xBF") == 0) out << "\xEF\xBB\xBF";
    bool first = true;
    for (auto n = xml.first_child(); n; n = n.next_sibling()) {
        if (!first) out << '\n';
        n.print(out, "", pugi::format_raw, pugi::encoding_utf8);
        first = false;
    }
    if (!original.empty() && original.back() == '\n') out << '\n';
    return out.str();
}

// ELAN writes an empty annotation value as <ANNOTATION_VALUE></ANNOTATION_VALUE> (its DOM
// holds an empty text node there) and other empty elements as <X/>; an empty text child
// makes pugixml write the same.
void keep_empty_values_open(pugi::xml_node root) {
    std::vector<pugi::xml_node> stack{root};
    while (!stack.empty()) {
        pugi::xml_node n = stack.back();
        stack.pop_back();
        if (is(n, "ANNOTATION_VALUE") && !n.first_child()) n.append_child(pugi::node_pcdata);
        for (auto c = n.first_child(); c; c = c.next_sibling())
            if (c.type() == pugi::node_element) stack.push_back(c);
    }
}

// Writes the merged text: in place with a backup (its path in result.backup_path), else as a new file.
void write_merged(const std::string& existing_path, const std::string& out_path, const std::string& original,
                  const std::string& merged, const MergeOptions& options, MergeResult& result) {
    std::error_code ec;
    const bool in_place = fs::exists(out_path, ec) && fs::equivalent(existing_path, out_path, ec);
    if (!in_place) {
        slface::detail::write_file_atomically(out_path, merged, options.overwrite);
        return;
    }
    for (int k = 0;; ++k) {
        const std::string backup = existing_path + ".bak" + (k == 0 ? std::string() : "." + std::to_string(k));
        if (fs::exists(backup, ec) || fs::is_symlink(backup, ec)) continue;
        try {
            slface::detail::write_file_atomically(backup, original, /*overwrite=*/false);
        } catch (const Error& e) {
            if (e.code() == ErrorCode::exists && k < 1000) continue;  // appeared meanwhile
            throw;
        }
        result.backup_path = backup;
        break;
    }
    slface::detail::write_file_atomically(out_path, merged, /*overwrite=*/true);
}

// One merge: the existing document, ours (from the writer), and what the steps decide on the
// way. The steps run in the order merge_eaf calls them: everything that can refuse comes before
// the first change to the existing document (place_tiers).
struct Merge {
    const std::string& existing_path;
    const EafDocument& added;
    std::unique_ptr<Existing> ex;
    pugi::xml_node root, header, time_order;
    pugi::xml_document ours;
    pugi::xml_node oroot;
    MergeResult result;
    Layout layout;
    std::map<std::string, pugi::xml_node> types, vocabularies;  // the existing file's, by ID
    std::set<std::string> orphan_types, orphan_vocabularies;   // only replaced tiers used them
    std::set<std::string> cv_reused, lt_reused;                // ours that are the file's own
    std::set<std::string> our_types_used;
    long long max_slot = 0, max_annotation = 0;

    Merge(const std::string& existing, const EafDocument& doc, const std::string& out_path, const MergeOptions& options);
    std::string fresh(const char* prefix, long long& counter, long long limit, const char* what);
    void find_orphans();
    void rename_vocabularies();
    void rename_types();
    void renumber();
    void place_tiers();
    void remove_freed_slots(const std::set<std::string>& freed_slots);
    void insert_time_slots();
    void insert_types();
    void insert_languages();
    void insert_vocabularies();
    void merge_files();
    void merge_properties();
    void raise_last_used();
};

Merge::Merge(const std::string& existing, const EafDocument& doc, const std::string& out_path, const MergeOptions& options)
    : existing_path(existing), added(doc), ex(open_existing(existing)) {
    root = ex->root;
    header = ex->header;
    time_order = ex->time_order;
    // ---- what we add, from the writer (which refuses what would not pass check_eaf)
    const std::string ours_text = eaf_detail::eaf_document_xml(added, out_path);
    if (!ours.load_buffer(ours_text.data(), ours_text.size(), kOursParse, pugi::encoding_utf8))
        throw Error(ErrorCode::internal, "merge_eaf: the writer's output does not parse");
    oroot = ours.document_element();

    // ---- clashes: the same judgement as check_merge, on the tier IDs as written
    std::vector<std::string> ids;
    for (auto t : oroot.children("TIER")) ids.push_back(t.attribute("TIER_ID").value());
    judge_clashes(*ex, ids, options);

    // The indentation unit of the existing file: its first child element's lead.
    if (const auto first = first_element(root)) {
        const std::string lead = lead_of(first);
        if (lead.size() > 1) layout.unit = lead.substr(1);
    }
    max_slot = ex->max_slot;
    max_annotation = ex->max_annotation;
}

std::string Merge::fresh(const char* prefix, long long& counter, long long limit, const char* what) {
    std::string id;
    do {
        if (counter >= limit) throw no_id_left(existing_path, what, limit, prefix);
        id = prefix + std::to_string(++counter);
    } while (ex->taken.count(id));
    ex->taken.insert(id);
    return id;
}

// ---- linguistic types and vocabularies that only the replaced tiers used may go
void Merge::find_orphans() {
    for (auto lt : root.children("LINGUISTIC_TYPE")) types.emplace(lt.attribute("LINGUISTIC_TYPE_ID").value(), lt);
    for (auto cv : root.children("CONTROLLED_VOCABULARY")) vocabularies.emplace(cv.attribute("CV_ID").value(), cv);
    std::set<std::string> used_by_kept, used_by_replaced;
    for (const auto& [id, t] : ex->tiers)
        (ex->replaced_by_id.count(id) ? used_by_replaced : used_by_kept).insert(t.attribute("LINGUISTIC_TYPE_REF").value());
    for (const auto& lt : used_by_replaced)
        if (!used_by_kept.count(lt) && types.count(lt)) orphan_types.insert(lt);
    std::set<std::string> cv_kept, cv_orphaned;
    for (const auto& [id, lt] : types)
        (orphan_types.count(id) ? cv_orphaned : cv_kept).insert(lt.attribute("CONTROLLED_VOCABULARY_REF").value());
    for (const auto& cv : cv_orphaned)
        if (!cv.empty() && !cv_kept.count(cv) && vocabularies.count(cv)) orphan_vocabularies.insert(cv);
}

// The ID one of our vocabularies or types goes in under: the first of "<id>", "<id>-2", "<id>-3",
// ... that is free, or the file's own identical one (reused), or one that only replaced tiers
// used (taken over), and that no other of ours has. So a tier of ours renamed once (the file
// had a different "<id>" of its own) finds its "<id>-2" again when a later run replaces it.
template <class Reuse>
std::string merged_id(const std::string& id, const std::set<std::string>& ours, const std::set<std::string>& assigned,
                      const std::map<std::string, pugi::xml_node>& existing, const std::set<std::string>& orphans,
                      Reuse&& identical, std::set<std::string>& reused) {
    for (long long k = 1;; ++k) {
        const std::string name = k == 1 ? id : id + "-" + std::to_string(k);
        if ((k > 1 && ours.count(name)) || assigned.count(name)) continue;
        const auto it = existing.find(name);
        if (it == existing.end() || orphans.count(name)) return name;
        if (identical(it->second)) {
            reused.insert(name);
            return name;
        }
    }
}

// Vocabularies: reuse an identical one, take over an orphaned one's ID, else rename.
void Merge::rename_vocabularies() {
    std::map<std::string, std::string> cv_rename;
    std::set<std::string> our_cv_ids, assigned;
    for (auto cv : oroot.children("CONTROLLED_VOCABULARY")) our_cv_ids.insert(cv.attribute("CV_ID").value());
    for (auto cv : oroot.children("CONTROLLED_VOCABULARY")) {
        const std::string id = cv.attribute("CV_ID").value();
        const std::string name = merged_id(id, our_cv_ids, assigned, vocabularies, orphan_vocabularies,
                                           [&](pugi::xml_node e) { return same_tree(e, cv, "CV_ID"); }, cv_reused);
        if (cv_reused.count(name)) orphan_vocabularies.erase(name);
        assigned.insert(name);
        cv_rename[id] = name;
    }
    for (auto cv : oroot.children("CONTROLLED_VOCABULARY")) cv.attribute("CV_ID") = cv_rename[cv.attribute("CV_ID").value()].c_str();
    for (auto lt : oroot.children("LINGUISTIC_TYPE"))
        if (auto ref = lt.attribute("CONTROLLED_VOCABULARY_REF")) ref = cv_rename[ref.value()].c_str();
}

// Linguistic types: the same rule.
void Merge::rename_types() {
    std::map<std::string, std::string> lt_rename;
    std::set<std::string> our_lt_ids, assigned;
    for (auto lt : oroot.children("LINGUISTIC_TYPE")) our_lt_ids.insert(lt.attribute("LINGUISTIC_TYPE_ID").value());
    for (auto lt : oroot.children("LINGUISTIC_TYPE")) {
        const std::string id = lt.attribute("LINGUISTIC_TYPE_ID").value();
        auto same = [&](pugi::xml_node e) {
            return e.attribute("TIME_ALIGNABLE").as_bool(true) && !e.attribute("CONSTRAINTS") && !e.attribute("EXT_REF") &&
                   !e.attribute("LEXICON_REF") &&
                   std::string(e.attribute("CONTROLLED_VOCABULARY_REF").value()) == lt.attribute("CONTROLLED_VOCABULARY_REF").value();
        };
        const std::string name = merged_id(id, our_lt_ids, assigned, types, orphan_types, same, lt_reused);
        if (lt_reused.count(name)) orphan_types.erase(name);
        assigned.insert(name);
        lt_rename[id] = name;
    }
    // A reused type keeps its vocabulary alive.
    for (const auto& id : lt_reused) orphan_vocabularies.erase(types[id].attribute("CONTROLLED_VOCABULARY_REF").value());
    for (auto lt : oroot.children("LINGUISTIC_TYPE"))
        lt.attribute("LINGUISTIC_TYPE_ID") = lt_rename[lt.attribute("LINGUISTIC_TYPE_ID").value()].c_str();
    for (auto t : oroot.children("TIER"))
        t.attribute("LINGUISTIC_TYPE_REF") = lt_rename[t.attribute("LINGUISTIC_TYPE_REF").value()].c_str();
}

// Time slots and annotations: continue the numbering (this is the last step that can refuse).
void Merge::renumber() {
    std::map<std::string, std::string> slot_rename;
    for (auto ts : oroot.child("TIME_ORDER").children("TIME_SLOT")) {
        const std::string id = fresh("ts", max_slot, kMaxSlotNumber, "time slot");
        slot_rename[ts.attribute("TIME_SLOT_ID").value()] = id;
        ts.attribute("TIME_SLOT_ID") = id.c_str();
    }
    for (auto t : oroot.children("TIER")) {
        our_types_used.insert(t.attribute("LINGUISTIC_TYPE_REF").value());
        for (auto ann : t.children("ANNOTATION")) {
            for (auto a : ann.children("ALIGNABLE_ANNOTATION")) {
                a.attribute("ANNOTATION_ID") = fresh("a", max_annotation, kMaxAnnotationNumber, "annotation").c_str();
                a.attribute("TIME_SLOT_REF1") = slot_rename[a.attribute("TIME_SLOT_REF1").value()].c_str();
                a.attribute("TIME_SLOT_REF2") = slot_rename[a.attribute("TIME_SLOT_REF2").value()].c_str();
                ++result.annotations_added;
            }
        }
    }
}

// ---- from here on the existing document changes
// Tiers: a replacement takes the old tier's place; new tiers go after the last tier. Then the
// slots, types and vocabularies that only the replaced tiers used go.
void Merge::place_tiers() {
    std::set<std::string> freed_slots;
    for (auto t : oroot.children("TIER")) {
        const std::string id = t.attribute("TIER_ID").value();
        const auto old = ex->replaced_by_id.find(id);
        if (old != ex->replaced_by_id.end()) {
            const pugi::xml_node n = root.insert_copy_before(t, old->second);  // takes the old one's line
            layout.indent_inside(n, lead_of(n));
            for (auto ann : old->second.children("ANNOTATION"))
                for (auto a : ann.children("ALIGNABLE_ANNOTATION")) {
                    freed_slots.insert(a.attribute("TIME_SLOT_REF1").value());
                    freed_slots.insert(a.attribute("TIME_SLOT_REF2").value());
                }
            root.remove_child(old->second);
            if (auto digest = ex->property(eaf_detail::tier_digest_property(id))) Layout::remove(digest);
            result.replaced_tiers.push_back(id);
        } else {
            layout.insert_in_order(root, t, root_rank);
            result.added_tiers.push_back(id);
        }
    }
    if (!freed_slots.empty()) remove_freed_slots(freed_slots);
    for (const auto& id : orphan_types) Layout::remove(types[id]);
    for (const auto& id : orphan_vocabularies) Layout::remove(vocabularies[id]);
}

void Merge::remove_freed_slots(const std::set<std::string>& freed_slots) {
    std::set<std::string> still_used;
    for (auto t : root.children("TIER"))
        for (auto ann : t.children("ANNOTATION"))
            for (auto a : ann.children("ALIGNABLE_ANNOTATION")) {
                still_used.insert(a.attribute("TIME_SLOT_REF1").value());
                still_used.insert(a.attribute("TIME_SLOT_REF2").value());
            }
    for (auto ts = time_order.child("TIME_SLOT"); ts;) {
        const auto next = ts.next_sibling("TIME_SLOT");
        const std::string id = ts.attribute("TIME_SLOT_ID").value();
        if (freed_slots.count(id) && !still_used.count(id)) Layout::remove(ts);
        ts = next;
    }
}

// Time slots in time order: each before the first existing slot with a later time.
void Merge::insert_time_slots() {
    std::vector<pugi::xml_node> existing;
    for (auto ts : time_order.children("TIME_SLOT")) existing.push_back(ts);
    std::size_t p = 0;
    pugi::xml_node last = last_element(time_order);
    for (auto ts : oroot.child("TIME_ORDER").children("TIME_SLOT")) {
        const long long t = ts.attribute("TIME_VALUE").as_llong();
        while (p < existing.size()) {
            const auto v = eaf_detail::parse_integer(existing[p].attribute("TIME_VALUE").value());
            if (v && *v > t) break;
            ++p;
        }
        if (p < existing.size()) layout.insert_before(time_order, ts, existing[p]);
        else last = last ? layout.insert_after(time_order, ts, last) : layout.insert_first(time_order, ts);
    }
}

void Merge::insert_types() {
    for (auto lt : oroot.children("LINGUISTIC_TYPE")) {
        const std::string id = lt.attribute("LINGUISTIC_TYPE_ID").value();
        if (lt_reused.count(id)) continue;
        // Only the types our tiers use (the writer always lays out the free-text type).
        if (our_types_used.count(id)) layout.insert_in_order(root, lt, root_rank);
    }
}

// Our vocabularies' languages: an existing LANGUAGE with the same ID is used; otherwise ours
// is added, under another ID ("eng-2", ...) when something else of the file has that ID (a
// tier named "eng"), and our LANG_REFs follow it (found by fuzz_eaf_merge).
void Merge::insert_languages() {
    bool adds_vocabulary = false;
    for (auto cv : oroot.children("CONTROLLED_VOCABULARY"))
        adds_vocabulary = adds_vocabulary || !cv_reused.count(cv.attribute("CV_ID").value());
    if (!adds_vocabulary) return;
    std::set<std::string> languages;
    for (auto l : root.children("LANGUAGE")) languages.insert(l.attribute("LANG_ID").value());
    std::map<std::string, std::string> lang_rename;
    for (auto lang : oroot.children("LANGUAGE")) {
        const std::string id = lang.attribute("LANG_ID").value();
        if (languages.count(id)) continue;
        std::string name = id;
        for (long long k = 2; ex->taken.count(name); ++k) name = id + "-" + std::to_string(k);
        ex->taken.insert(name);
        if (name != id) {
            lang_rename[id] = name;
            lang.attribute("LANG_ID") = name.c_str();
        }
        layout.insert_in_order(root, lang, root_rank);
    }
    if (lang_rename.empty()) return;
    for (auto cv : oroot.children("CONTROLLED_VOCABULARY")) {
        std::vector<pugi::xml_node> stack{cv};
        while (!stack.empty()) {
            const auto n = stack.back();
            stack.pop_back();
            if (auto ref = n.attribute("LANG_REF")) {
                const auto it = lang_rename.find(ref.value());
                if (it != lang_rename.end()) ref = it->second.c_str();
            }
            for (auto c = n.first_child(); c; c = c.next_sibling())
                if (c.type() == pugi::node_element) stack.push_back(c);
        }
    }
}

void Merge::insert_vocabularies() {
    for (auto cv : oroot.children("CONTROLLED_VOCABULARY")) {
        if (cv_reused.count(cv.attribute("CV_ID").value())) continue;
        layout.insert_in_order(root, cv, root_rank);
    }
}

// Header: media and links only when new.
void Merge::merge_files() {
    if (auto md = oroot.child("HEADER").child("MEDIA_DESCRIPTOR")) {
        const std::string ours_path = fs::absolute(added.media_path).lexically_normal().string();
        bool known = false;
        for (auto e : header.children("MEDIA_DESCRIPTOR"))
            known = known || same_file(eaf_detail::local_path(e.attribute("MEDIA_URL").value(),
                                                              e.attribute("RELATIVE_MEDIA_URL").value(), existing_path),
                                       ours_path);
        if (!known) {
            layout.insert_in_order(header, md, header_rank);
            result.media_added = true;
        }
    }
    std::vector<std::string> known_links;
    for (auto e : header.children("LINKED_FILE_DESCRIPTOR"))
        known_links.push_back(eaf_detail::local_path(e.attribute("LINK_URL").value(), e.attribute("RELATIVE_LINK_URL").value(),
                                                     existing_path));
    std::size_t k = 0;
    for (auto lf : oroot.child("HEADER").children("LINKED_FILE_DESCRIPTOR")) {
        const std::string ours_path = fs::absolute(added.linked_files.at(k++).path).lexically_normal().string();
        const bool known = std::any_of(known_links.begin(), known_links.end(),
                                       [&](const std::string& p) { return same_file(p, ours_path); });
        if (!known) layout.insert_in_order(header, lf, header_rank);
    }
}

// Our PROPERTYs: the digests of our tiers; the document's own properties where the file has
// no PROPERTY of that name. A "slface:" property the file has takes our value when tiers of
// ours are replaced (it described the run that wrote them); any other stays as it is.
void Merge::merge_properties() {
    for (auto p : oroot.child("HEADER").children("PROPERTY")) {
        const std::string name = p.attribute("NAME").value();
        if (name == "URN" || name == "lastUsedAnnotationId") continue;
        if (name.rfind("slface:tier-digest:", 0) == 0) {
            layout.insert_in_order(header, p, header_rank);
            continue;
        }
        const pugi::xml_node theirs = ex->property(name);
        if (!theirs) layout.insert_in_order(header, p, header_rank);
        else if (!ex->replaced_by_id.empty() && name.rfind("slface:", 0) == 0 && std::strcmp(theirs.text().get(), p.text().get()) != 0)
            theirs.text().set(p.text().get());
    }
}

void Merge::raise_last_used() {
    pugi::xml_node last_used = ex->last_used;
    if (result.annotations_added == 0 && last_used) return;
    const std::string value = std::to_string(max_annotation);
    if (last_used) {
        if (ex->last_used_value != max_annotation) last_used.text().set(value.c_str());
    } else {
        pugi::xml_document tmp;
        auto p = tmp.append_child("PROPERTY");
        p.append_attribute("NAME") = "lastUsedAnnotationId";
        p.text().set(value.c_str());
        layout.insert_in_order(header, p, header_rank);
    }
}

}  // namespace

void check_merge(const std::string& existing_path, const std::vector<std::string>& tier_ids, const MergeOptions& options) {
    const auto ex = open_existing(existing_path);
    judge_clashes(*ex, tier_ids, options);
}

MergeResult merge_eaf(const std::string& existing_path, const EafDocument& added, const std::string& out_path,
                      const MergeOptions& options) {
    Merge m(existing_path, added, out_path, options);
    m.find_orphans();
    m.rename_vocabularies();
    m.rename_types();
    m.renumber();
    m.place_tiers();
    m.insert_time_slots();
    m.insert_types();
    m.insert_languages();
    m.insert_vocabularies();
    m.merge_files();
    m.merge_properties();
    m.raise_last_used();
    keep_empty_values_open(m.root);
    const std::string& original = m.ex->xml->text;
    const std::string merged = save_raw(m.ex->xml->doc, original);
    write_merged(existing_path, out_path, original, merged, options, m.result);
    return m.result;
}

}  // namespace v1
}  // namespace slface
