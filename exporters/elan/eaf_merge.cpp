// Merging our tiers into a linguist's .eaf. The existing file is edited as a DOM (pugixml), never
// rebuilt: every node it had is kept, in its order, with its attributes in their order; only
// new nodes are inserted (where the schema's sequence puts them) and the text of
// lastUsedAnnotationId is raised. What we add comes from the same writer as write_eaf (so it
// is checked the same way), parsed, renamed so that no ID clashes, and copied in.
//
// Ownership of a tier (for TierClash::replace_ours): ANNOTATOR="libslface" says we wrote it; the
// header PROPERTY "slface:tier-digest:<id>" (FNV-1a of its annotations' times and values, written
// with it) says whether anyone edited it since. A tier that fails either test, or that another
// tier depends on (PARENT_REF), is never replaced.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <pugixml.hpp>

#include "common/atomic_file.hpp"
#include "elan/eaf_detail.hpp"
#include "slface/elan.hpp"
#include "slface/types.hpp"

namespace slface {
inline namespace v1 {
// eaf_detail helpers: elan/eaf_detail.hpp

namespace {

namespace fs = std::filesystem;

// Whitespace-only text is kept where it is an element's only content (an annotation value of
// one space); indentation between elements is dropped and rewritten in ELAN's four spaces.
constexpr unsigned kParse = pugi::parse_default | pugi::parse_declaration | pugi::parse_comments | pugi::parse_pi |
                            pugi::parse_doctype | pugi::parse_ws_pcdata_single;

std::size_t line_of(const std::string& text, std::ptrdiff_t offset) {
    if (offset < 0) return 0;
    return static_cast<std::size_t>(std::count(text.begin(), text.begin() + std::min<std::ptrdiff_t>(offset, static_cast<std::ptrdiff_t>(text.size())), '\n')) + 1;
}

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

// Inserts a copy of `node` after the last element child of `parent` that the schema's sequence
// puts at or before it (so that a new TIER goes after the last TIER), or first.
pugi::xml_node insert_in_order(pugi::xml_node parent, const pugi::xml_node& node, int (*rank)(const char*)) {
    const int r = rank(node.name());
    pugi::xml_node after;
    for (auto c = parent.first_child(); c; c = c.next_sibling())
        if (c.type() == pugi::node_element && rank(c.name()) <= r) after = c;
    return after ? parent.insert_copy_after(node, after) : parent.prepend_copy(node);
}

// Element trees equal in name, attributes (as a set), text and element children, ignoring the
// attribute `skip` at the top.
bool same_tree(const pugi::xml_node& a, const pugi::xml_node& b, const char* skip = "") {
    if (std::strcmp(a.name(), b.name()) != 0) return false;
    std::map<std::string, std::string> aa, ba;
    for (const auto& x : a.attributes())
        if (std::strcmp(x.name(), skip) != 0) aa[x.name()] = x.value();
    for (const auto& x : b.attributes())
        if (std::strcmp(x.name(), skip) != 0) ba[x.name()] = x.value();
    if (aa != ba) return false;
    if (std::strcmp(a.text().get(), b.text().get()) != 0) return false;
    auto ca = a.first_child(), cb = b.first_child();
    auto next_element = [](pugi::xml_node n) {
        while (n && n.type() != pugi::node_element) n = n.next_sibling();
        return n;
    };
    for (ca = next_element(ca), cb = next_element(cb); ca && cb; ca = next_element(ca.next_sibling()), cb = next_element(cb.next_sibling()))
        if (!same_tree(ca, cb)) return false;
    return !ca && !cb;
}

std::optional<long long> numbered(const std::string& id, const char* prefix) {
    const std::size_t n = std::strlen(prefix);
    if (id.size() <= n || id.compare(0, n, prefix) != 0 || id.find_first_not_of("0123456789", n) != std::string::npos) return std::nullopt;
    if (id.size() - n > 17) return std::nullopt;
    return std::stoll(id.substr(n));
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

std::string read_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(ErrorCode::io, path + ": cannot read: " + std::strerror(errno));
    std::ostringstream s;
    s << in.rdbuf();
    if (in.bad()) throw Error(ErrorCode::io, path + ": cannot read: " + std::strerror(errno));
    return s.str();
}

}  // namespace

MergeResult merge_eaf(const std::string& existing_path, const EafDocument& added, const std::string& out_path,
                      const MergeOptions& options) {
    const std::string original = read_bytes(existing_path);
    auto fail = [&](const pugi::xml_node& where, const std::string& what) -> Error {
        const std::size_t line = where ? line_of(original, where.offset_debug()) : 0;
        return Error(ErrorCode::decode, existing_path + (line ? ":" + std::to_string(line) : std::string()) + ": " + what);
    };
    if (original.size() >= 2 && ((original[0] == '\xff' && original[1] == '\xfe') || (original[0] == '\xfe' && original[1] == '\xff')))
        throw Error(ErrorCode::decode, existing_path + ": a UTF-16 file; only UTF-8 EAF files (as ELAN writes them) can be merged into");

    pugi::xml_document xml;
    const auto parsed = xml.load_buffer(original.data(), original.size(), kParse, pugi::encoding_utf8);
    if (!parsed)
        throw Error(ErrorCode::decode, existing_path + ":" + std::to_string(line_of(original, parsed.offset)) +
                                           ": not well-formed XML: " + parsed.description());
    bool has_declaration = false;
    for (auto n = xml.first_child(); n; n = n.next_sibling()) {
        if (n.type() != pugi::node_declaration) continue;
        has_declaration = true;
        std::string enc = n.attribute("encoding").value();
        std::transform(enc.begin(), enc.end(), enc.begin(), [](unsigned char c) { return std::tolower(c); });
        if (!enc.empty() && enc != "utf-8" && enc != "utf8")
            throw fail(n, "encoding \"" + std::string(n.attribute("encoding").value()) +
                              "\"; only UTF-8 EAF files (as ELAN writes them) can be merged into");
    }
    pugi::xml_node root = xml.document_element();
    if (!is(root, "ANNOTATION_DOCUMENT"))
        throw fail(root, std::string("not an EAF file: the root element is \"") + root.name() + "\", not ANNOTATION_DOCUMENT");
    pugi::xml_node header = root.child("HEADER");
    pugi::xml_node time_order = root.child("TIME_ORDER");
    if (!header) throw fail(root, "not an EAF file: no HEADER");
    if (!time_order) throw fail(root, "not an EAF file: no TIME_ORDER");

    // ---- what we add, from the writer (which refuses what would not pass check_eaf)
    const std::string ours_text = eaf_detail::eaf_document_xml(added, out_path);
    pugi::xml_document ours;
    if (!ours.load_buffer(ours_text.data(), ours_text.size(), kParse, pugi::encoding_utf8))
        throw Error(ErrorCode::internal, "merge_eaf: the writer's output does not parse");
    pugi::xml_node oroot = ours.document_element();

    // ---- the existing document's tiers, slot times and properties
    std::map<std::string, pugi::xml_node> tiers;
    for (auto t : root.children("TIER")) tiers[t.attribute("TIER_ID").value()] = t;
    std::map<std::string, std::optional<long long>> slot_time;
    for (auto ts : time_order.children("TIME_SLOT")) {
        std::optional<long long> v;
        if (auto a = ts.attribute("TIME_VALUE")) v = a.as_llong();
        slot_time[ts.attribute("TIME_SLOT_ID").value()] = v;
    }
    auto property = [&](const std::string& name) {
        for (auto p : header.children("PROPERTY"))
            if (name == p.attribute("NAME").value()) return p;
        return pugi::xml_node();
    };

    // ---- clashes: refuse, or check that the tier is ours and untouched
    MergeResult result;
    std::vector<pugi::xml_node> replaced;  // existing TIERs to replace, in our order
    std::map<std::string, pugi::xml_node> replaced_by_id;
    for (auto t : oroot.children("TIER")) {
        const std::string id = t.attribute("TIER_ID").value();
        const auto it = tiers.find(id);
        if (it == tiers.end()) continue;
        const std::string where = existing_path + ": tier \"" + id + "\" already exists";
        if (options.on_clash == TierClash::refuse)
            throw Error(ErrorCode::exists, where + " (merge with replace_ours to replace a tier libslface wrote)");
        const pugi::xml_node old = it->second;
        if (std::string(old.attribute("ANNOTATOR").value()) != eaf_slface_annotator)
            throw Error(ErrorCode::exists, where + " and was not written by libslface (its ANNOTATOR is \"" +
                                               old.attribute("ANNOTATOR").value() + "\"); it is left alone");
        for (const auto& [other_id, other] : tiers)
            if (id == other.attribute("PARENT_REF").value())
                throw Error(ErrorCode::exists, where + " and tier \"" + other_id + "\" depends on it; it is left alone");
        if (const auto digest = property(eaf_detail::tier_digest_property(id))) {
            std::vector<eaf_detail::DigestItem> items;
            bool comparable = true;
            for (auto ann : old.children("ANNOTATION")) {
                for (auto a : ann.children()) {
                    if (a.type() != pugi::node_element) continue;
                    if (!is(a, "ALIGNABLE_ANNOTATION")) {
                        comparable = false;
                        continue;
                    }
                    const auto t1 = slot_time.find(a.attribute("TIME_SLOT_REF1").value());
                    const auto t2 = slot_time.find(a.attribute("TIME_SLOT_REF2").value());
                    if (t1 == slot_time.end() || t2 == slot_time.end() || !t1->second || !t2->second) {
                        comparable = false;
                        continue;
                    }
                    items.push_back({*t1->second, *t2->second, a.child("ANNOTATION_VALUE").text().get()});
                }
            }
            if (!comparable || eaf_detail::tier_digest(items) != digest.text().get())
                throw Error(ErrorCode::exists, where + " and was edited since libslface wrote it; it is left alone");
        }
        replaced.push_back(old);
        replaced_by_id[id] = old;
    }

    // ---- linguistic types and vocabularies that only the replaced tiers used may go
    std::map<std::string, pugi::xml_node> types, vocabularies;
    for (auto lt : root.children("LINGUISTIC_TYPE")) types[lt.attribute("LINGUISTIC_TYPE_ID").value()] = lt;
    for (auto cv : root.children("CONTROLLED_VOCABULARY")) vocabularies[cv.attribute("CV_ID").value()] = cv;
    std::set<std::string> orphan_types, orphan_vocabularies;
    {
        std::set<std::string> used_by_kept, used_by_replaced;
        for (const auto& [id, t] : tiers)
            (replaced_by_id.count(id) ? used_by_replaced : used_by_kept).insert(t.attribute("LINGUISTIC_TYPE_REF").value());
        for (const auto& lt : used_by_replaced)
            if (!used_by_kept.count(lt) && types.count(lt)) orphan_types.insert(lt);
        std::set<std::string> cv_kept, cv_orphaned;
        for (const auto& [id, lt] : types)
            (orphan_types.count(id) ? cv_orphaned : cv_kept).insert(lt.attribute("CONTROLLED_VOCABULARY_REF").value());
        for (const auto& cv : cv_orphaned)
            if (!cv.empty() && !cv_kept.count(cv) && vocabularies.count(cv)) orphan_vocabularies.insert(cv);
    }

    // ---- IDs: every xsd:ID of the document shares one space; keep clear of all of them
    std::set<std::string> taken;
    long long max_slot = 0, max_annotation = 0;
    {
        std::vector<pugi::xml_node> stack{root};
        while (!stack.empty()) {
            const auto n = stack.back();
            stack.pop_back();
            for (const auto& a : n.attributes()) {
                const std::string name = a.name();
                if ((name.size() > 3 && name.compare(name.size() - 3, 3, "_ID") == 0) || name == "LANGUAGE_CODE" || name == "STEREOTYPE")
                    taken.insert(a.value());
                if (name == "TIME_SLOT_ID")
                    if (const auto k = numbered(a.value(), "ts")) max_slot = std::max(max_slot, *k);
                if (name == "ANNOTATION_ID")
                    if (const auto k = numbered(a.value(), "a")) max_annotation = std::max(max_annotation, *k);
            }
            for (auto c = n.first_child(); c; c = c.next_sibling())
                if (c.type() == pugi::node_element) stack.push_back(c);
        }
    }
    pugi::xml_node last_used = property("lastUsedAnnotationId");
    if (last_used) {
        const long long v = std::atoll(last_used.text().get());
        if (v > max_annotation) max_annotation = v;
    }
    auto fresh = [&](const char* prefix, long long& counter) {
        std::string id;
        do id = prefix + std::to_string(++counter);
        while (taken.count(id));
        taken.insert(id);
        return id;
    };

    // Vocabularies: reuse an identical one, take over an orphaned one's ID, else rename.
    std::map<std::string, std::string> cv_rename;
    std::set<std::string> cv_reused;
    std::set<std::string> our_cv_ids;
    for (auto cv : oroot.children("CONTROLLED_VOCABULARY")) our_cv_ids.insert(cv.attribute("CV_ID").value());
    for (auto cv : oroot.children("CONTROLLED_VOCABULARY")) {
        const std::string id = cv.attribute("CV_ID").value();
        const auto existing = vocabularies.find(id);
        std::string name = id;
        if (existing != vocabularies.end()) {
            if (same_tree(existing->second, cv, "CV_ID")) {
                cv_reused.insert(id);
                orphan_vocabularies.erase(id);
            } else if (!orphan_vocabularies.count(id)) {
                for (int k = 2; vocabularies.count(name) || our_cv_ids.count(name); ++k) name = id + "-" + std::to_string(k);
            }
        }
        cv_rename[id] = name;
    }
    for (auto cv : oroot.children("CONTROLLED_VOCABULARY")) cv.attribute("CV_ID") = cv_rename[cv.attribute("CV_ID").value()].c_str();
    for (auto lt : oroot.children("LINGUISTIC_TYPE"))
        if (auto ref = lt.attribute("CONTROLLED_VOCABULARY_REF")) ref = cv_rename[ref.value()].c_str();

    // Linguistic types: the same rule.
    std::map<std::string, std::string> lt_rename;
    std::set<std::string> lt_reused;
    std::set<std::string> our_lt_ids;
    for (auto lt : oroot.children("LINGUISTIC_TYPE")) our_lt_ids.insert(lt.attribute("LINGUISTIC_TYPE_ID").value());
    for (auto lt : oroot.children("LINGUISTIC_TYPE")) {
        const std::string id = lt.attribute("LINGUISTIC_TYPE_ID").value();
        const auto existing = types.find(id);
        std::string name = id;
        if (existing != types.end()) {
            const auto& e = existing->second;
            const bool same = e.attribute("TIME_ALIGNABLE").as_bool(true) && !e.attribute("CONSTRAINTS") && !e.attribute("EXT_REF") &&
                              !e.attribute("LEXICON_REF") &&
                              std::string(e.attribute("CONTROLLED_VOCABULARY_REF").value()) ==
                                  lt.attribute("CONTROLLED_VOCABULARY_REF").value();
            if (same) {
                lt_reused.insert(id);
                orphan_types.erase(id);
            } else if (!orphan_types.count(id)) {
                for (int k = 2; types.count(name) || our_lt_ids.count(name); ++k) name = id + "-" + std::to_string(k);
            }
        }
        lt_rename[id] = name;
    }
    // A reused type keeps its vocabulary alive.
    for (const auto& id : lt_reused) orphan_vocabularies.erase(types[id].attribute("CONTROLLED_VOCABULARY_REF").value());
    for (auto lt : oroot.children("LINGUISTIC_TYPE"))
        lt.attribute("LINGUISTIC_TYPE_ID") = lt_rename[lt.attribute("LINGUISTIC_TYPE_ID").value()].c_str();

    // Time slots and annotations: continue the numbering.
    std::map<std::string, std::string> slot_rename;
    for (auto ts : oroot.child("TIME_ORDER").children("TIME_SLOT")) {
        const std::string id = fresh("ts", max_slot);
        slot_rename[ts.attribute("TIME_SLOT_ID").value()] = id;
        ts.attribute("TIME_SLOT_ID") = id.c_str();
    }
    for (auto t : oroot.children("TIER")) {
        t.attribute("LINGUISTIC_TYPE_REF") = lt_rename[t.attribute("LINGUISTIC_TYPE_REF").value()].c_str();
        for (auto ann : t.children("ANNOTATION")) {
            for (auto a : ann.children("ALIGNABLE_ANNOTATION")) {
                a.attribute("ANNOTATION_ID") = fresh("a", max_annotation).c_str();
                a.attribute("TIME_SLOT_REF1") = slot_rename[a.attribute("TIME_SLOT_REF1").value()].c_str();
                a.attribute("TIME_SLOT_REF2") = slot_rename[a.attribute("TIME_SLOT_REF2").value()].c_str();
                ++result.annotations_added;
            }
        }
    }

    // ---- from here on the existing document changes
    // Tiers: a replacement takes the old tier's place; new tiers go after the last tier.
    std::set<std::string> freed_slots;
    for (auto t : oroot.children("TIER")) {
        const std::string id = t.attribute("TIER_ID").value();
        const auto old = replaced_by_id.find(id);
        if (old != replaced_by_id.end()) {
            root.insert_copy_before(t, old->second);
            for (auto ann : old->second.children("ANNOTATION"))
                for (auto a : ann.children("ALIGNABLE_ANNOTATION")) {
                    freed_slots.insert(a.attribute("TIME_SLOT_REF1").value());
                    freed_slots.insert(a.attribute("TIME_SLOT_REF2").value());
                }
            root.remove_child(old->second);
            if (auto digest = property(eaf_detail::tier_digest_property(id))) header.remove_child(digest);
            result.replaced_tiers.push_back(id);
        } else {
            insert_in_order(root, t, root_rank);
            result.added_tiers.push_back(id);
        }
    }
    if (!freed_slots.empty()) {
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
            if (freed_slots.count(id) && !still_used.count(id)) time_order.remove_child(ts);
            ts = next;
        }
    }
    for (const auto& id : orphan_types) root.remove_child(types[id]);
    for (const auto& id : orphan_vocabularies) root.remove_child(vocabularies[id]);

    // Time slots in time order: each before the first existing slot with a later time.
    {
        std::vector<pugi::xml_node> existing;
        for (auto ts : time_order.children("TIME_SLOT")) existing.push_back(ts);
        std::size_t p = 0;
        for (auto ts : oroot.child("TIME_ORDER").children("TIME_SLOT")) {
            const long long t = ts.attribute("TIME_VALUE").as_llong();
            while (p < existing.size() && !(existing[p].attribute("TIME_VALUE") && existing[p].attribute("TIME_VALUE").as_llong() > t)) ++p;
            if (p < existing.size()) time_order.insert_copy_before(ts, existing[p]);
            else if (!existing.empty()) time_order.insert_copy_after(ts, time_order.last_child());
            else time_order.append_copy(ts);
        }
    }

    for (auto lt : oroot.children("LINGUISTIC_TYPE")) {
        const std::string id = lt.attribute("LINGUISTIC_TYPE_ID").value();
        if (lt_reused.count(id)) continue;
        // Only the types our tiers use (the writer always lays out the free-text type).
        bool used = false;
        for (auto t : oroot.children("TIER")) used = used || id == t.attribute("LINGUISTIC_TYPE_REF").value();
        if (used) insert_in_order(root, lt, root_rank);
    }
    bool adds_vocabulary = false;
    for (auto cv : oroot.children("CONTROLLED_VOCABULARY")) {
        if (cv_reused.count(cv.attribute("CV_ID").value())) continue;
        insert_in_order(root, cv, root_rank);
        adds_vocabulary = true;
    }
    if (adds_vocabulary) {
        for (auto lang : oroot.children("LANGUAGE")) {
            bool present = false;
            for (auto l : root.children("LANGUAGE")) present = present || std::strcmp(l.attribute("LANG_ID").value(), lang.attribute("LANG_ID").value()) == 0;
            if (!present && !taken.count(lang.attribute("LANG_ID").value())) insert_in_order(root, lang, root_rank);
        }
    }

    // Header: media and links only when new; our digests; lastUsedAnnotationId.
    if (auto md = oroot.child("HEADER").child("MEDIA_DESCRIPTOR")) {
        const std::string ours_path = fs::absolute(added.media_path).lexically_normal().string();
        bool known = false;
        for (auto e : header.children("MEDIA_DESCRIPTOR"))
            known = known || same_file(eaf_detail::local_path(e.attribute("MEDIA_URL").value(),
                                                              e.attribute("RELATIVE_MEDIA_URL").value(), existing_path),
                                       ours_path);
        if (!known) {
            insert_in_order(header, md, header_rank);
            result.media_added = true;
        }
    }
    {
        std::size_t k = 0;
        for (auto lf : oroot.child("HEADER").children("LINKED_FILE_DESCRIPTOR")) {
            const std::string ours_path = fs::absolute(added.linked_files.at(k++).path).lexically_normal().string();
            bool known = false;
            for (auto e : header.children("LINKED_FILE_DESCRIPTOR"))
                known = known || same_file(eaf_detail::local_path(e.attribute("LINK_URL").value(),
                                                                  e.attribute("RELATIVE_LINK_URL").value(), existing_path),
                                           ours_path);
            if (!known) insert_in_order(header, lf, header_rank);
        }
    }
    for (auto p : oroot.child("HEADER").children("PROPERTY")) {
        const std::string name = p.attribute("NAME").value();
        if (name.rfind("slface:tier-digest:", 0) == 0) insert_in_order(header, p, header_rank);
    }
    if (result.annotations_added > 0 || !last_used) {
        const std::string value = std::to_string(max_annotation);
        if (last_used) {
            if (std::atoll(last_used.text().get()) != max_annotation) last_used.text().set(value.c_str());
        } else {
            pugi::xml_document tmp;
            auto p = tmp.append_child("PROPERTY");
            p.append_attribute("NAME") = "lastUsedAnnotationId";
            p.text().set(value.c_str());
            insert_in_order(header, p, header_rank);
        }
    }

    // ELAN writes an empty annotation value as <ANNOTATION_VALUE></ANNOTATION_VALUE> (its DOM
    // holds an empty text node there) and other empty elements as <X/>; an empty text child
    // makes pugixml write the same.
    {
        std::vector<pugi::xml_node> stack{root};
        while (!stack.empty()) {
            pugi::xml_node n = stack.back();
            stack.pop_back();
            if (is(n, "ANNOTATION_VALUE") && !n.first_child()) n.append_child(pugi::node_pcdata);
            for (auto c = n.first_child(); c; c = c.next_sibling())
                if (c.type() == pugi::node_element) stack.push_back(c);
        }
    }
    std::ostringstream out;
    xml.save(out, "    ", pugi::format_indent | (has_declaration ? 0u : pugi::format_no_declaration), pugi::encoding_utf8);
    const std::string merged = eaf_detail::elan_empty_tags(out.str());

    // ---- write: in place with a backup, else as a new file
    std::error_code ec;
    const bool in_place = fs::exists(out_path, ec) && fs::equivalent(existing_path, out_path, ec);
    if (in_place) {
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
    } else {
        slface::detail::write_file_atomically(out_path, merged, options.overwrite);
    }
    return result;
}

}  // namespace v1
}  // namespace slface
