// The project's own structural checks of any .eaf file (ours or ELAN's). They complement the
// XML schema, which cannot express most of what ELAN relies on: time order, overlap, the
// parent/child structure of dependent tiers, vocabulary membership.
//
// What ELAN allows, and so what passes here:
//  - TIME_SLOTs without TIME_VALUE (unaligned slots inside time subdivisions); a tier's known
//    times must still never go backwards;
//  - empty annotation values on tiers with a vocabulary (ELAN creates them);
//  - external vocabularies (EXT_REF, no entries): their values cannot be checked offline;
//  - lastUsedAnnotationId above the highest ID (annotations were deleted); below it, ELAN
//    would hand out an ID that is already taken.
// Reference (symbolic) tiers carry no times, so instead of overlap their references are
// checked: the parent annotation exists and lies on the parent tier, a Symbolic_Association
// has at most one child per parent annotation, PREVIOUS_ANNOTATION stays within the same
// parent and tier, and no two annotations claim the same predecessor.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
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

#include "slface/elan.hpp"
#include "slface/video.hpp"
#include "elan/eaf_detail.hpp"

namespace slface {
inline namespace v1 {
namespace {

namespace fs = std::filesystem;

struct Problems {
    std::vector<std::string> lines;
    std::vector<std::size_t> newline_offsets;  // to turn pugixml's byte offsets into line numbers

    std::size_t line_of(const pugi::xml_node& node) const {
        const std::ptrdiff_t off = node.offset_debug();
        if (off < 0) return 0;
        return static_cast<std::size_t>(std::upper_bound(newline_offsets.begin(), newline_offsets.end(),
                                                         static_cast<std::size_t>(off)) -
                                        newline_offsets.begin()) + 1;
    }
    void add(const pugi::xml_node& where, const std::string& what) {
        const std::size_t line = where ? line_of(where) : 0;
        lines.push_back(line ? "line " + std::to_string(line) + ": " + what : what);
    }
};


std::string in_quotes(const std::string& s) { return "\"" + s + "\""; }


// The media file on this machine, if it can be found: the relative URL first (it survives
// moving a corpus folder), then the absolute one.
std::optional<std::string> local_media(const pugi::xml_node& header, const std::string& eaf_path) {
    const auto md = header.child("MEDIA_DESCRIPTOR");
    if (!md) return std::nullopt;
    const std::string p = eaf_detail::local_path(md.attribute("MEDIA_URL").value(),
                                                 md.attribute("RELATIVE_MEDIA_URL").value(), eaf_path);
    std::error_code ec;
    if (!p.empty() && fs::is_regular_file(p, ec)) return p;
    return std::nullopt;
}

// The media's duration in ms, with a margin for containers whose frame count is an estimate;
// nullopt when unknown (no media here, or not a video OpenCV can open, e.g. audio).
std::optional<double> media_limit_ms(const pugi::xml_node& header, const std::string& eaf_path) {
    const auto media = local_media(header, eaf_path);
    if (!media) return std::nullopt;
    try {
        const VideoInfo info = probe_video(*media);
        if (info.fps > 0.0 && info.frame_count > 0)
            return (static_cast<double>(info.frame_count) + 2.0) * 1000.0 / info.fps + 1.0;
    } catch (const std::exception&) {
    }
    return std::nullopt;
}

struct AnnotationInfo {
    pugi::xml_node node;
    std::string tier;
    bool alignable = false;
};

struct TypeInfo {
    pugi::xml_node node;
    bool time_alignable = true;
    std::string constraint;
    std::string vocabulary;
};

}  // namespace

std::vector<std::string> check_eaf(const std::string& eaf_path) {
    Problems problems;

    std::unique_ptr<eaf_detail::EafXml> loaded;  // the loader (and limits) of every EAF parse
    try {
        loaded = eaf_detail::load_eaf_xml(eaf_path, pugi::parse_default, pugi::encoding_auto);
    } catch (const Error& e) {
        problems.lines.push_back(eaf_detail::problem_line(e, eaf_path));
        return problems.lines;
    }
    problems.newline_offsets = loaded->newlines;
    const pugi::xml_document& xml = loaded->doc;

    const auto root = xml.document_element();
    if (std::strcmp(root.name(), "ANNOTATION_DOCUMENT") != 0) {
        problems.add(root, "the root element is " + in_quotes(root.name()) + ", not ANNOTATION_DOCUMENT");
        return problems.lines;
    }
    const auto header = root.child("HEADER");
    if (!header) problems.add(root, "no HEADER");
    const auto time_order = root.child("TIME_ORDER");
    if (!time_order) problems.add(root, "no TIME_ORDER");

    // ---- every xsd:ID shares one space in the schema: an annotation "ts1" clashes with a slot.
    std::map<std::string, pugi::xml_node> ids;
    auto claim_id = [&](const pugi::xml_node& node, const char* attribute) {
        const std::string id = node.attribute(attribute).value();
        if (id.empty()) {
            problems.add(node, std::string(node.name()) + " without " + attribute);
            return;
        }
        const auto [it, fresh] = ids.emplace(id, node);
        if (!fresh)
            problems.add(node, "duplicate ID " + in_quotes(id) + " (" + node.name() + "; first used by " +
                                   it->second.name() + " on line " + std::to_string(problems.line_of(it->second)) + ")");
    };

    // ---- time slots: resolve, non-negative integers, ascending, within the media
    std::map<std::string, std::optional<long long>> slot_time;
    {
        std::optional<long long> previous;
        std::string previous_id;
        // Infinity when the media's length is unknown: every time then lies in it.
        const double limit = header ? media_limit_ms(header, eaf_path).value_or(HUGE_VAL) : HUGE_VAL;
        for (const auto& ts : time_order.children("TIME_SLOT")) {
            claim_id(ts, "TIME_SLOT_ID");
            const std::string id = ts.attribute("TIME_SLOT_ID").value();
            std::optional<long long> value;
            if (const auto attr = ts.attribute("TIME_VALUE")) {
                value = eaf_detail::parse_integer(attr.value());
                if (!value) problems.add(ts, "time slot " + id + ": TIME_VALUE " + in_quotes(attr.value()) + " is not an integer");
                else if (*value < 0) problems.add(ts, "time slot " + id + ": negative time " + std::to_string(*value));
                else if (static_cast<double>(*value) > limit)
                    problems.add(ts, "time slot " + id + ": " + std::to_string(*value) + " ms is past the end of the media (" +
                                         std::to_string(static_cast<long long>(limit)) + " ms)");
            }
            if (value && previous && *value < *previous)
                problems.add(ts, "time slot " + id + " (" + std::to_string(*value) + " ms) comes after " + previous_id +
                                     " (" + std::to_string(*previous) + " ms): time values must ascend");
            if (value) {
                previous = value;
                previous_id = id;
            }
            slot_time.emplace(id, value);
        }
    }

    // ---- the other xsd:IDs, and what tiers and types refer to
    for (const auto& n : root.children("LOCALE")) claim_id(n, "LANGUAGE_CODE");
    for (const auto& n : root.children("LANGUAGE")) claim_id(n, "LANG_ID");
    for (const auto& n : root.children("CONSTRAINT")) claim_id(n, "STEREOTYPE");
    for (const auto& n : root.children("EXTERNAL_REF")) claim_id(n, "EXT_REF_ID");
    for (const auto& n : root.children("LEXICON_REF")) claim_id(n, "LEX_REF_ID");
    std::set<std::string> languages, locales, constraints;
    for (const auto& n : root.children("LANGUAGE")) languages.insert(n.attribute("LANG_ID").value());
    for (const auto& n : root.children("LOCALE")) locales.insert(n.attribute("LANGUAGE_CODE").value());
    for (const auto& n : root.children("CONSTRAINT")) constraints.insert(n.attribute("STEREOTYPE").value());

    // Vocabularies: the values of every language (a multilingual CV accepts any of them), and
    // the values of each entry for CVE_REF.
    struct Vocabulary {
        bool external = false;
        std::set<std::string> values;
        std::map<std::string, std::set<std::string>> entries;
    };
    std::map<std::string, Vocabulary> vocabularies;
    for (const auto& cv : root.children("CONTROLLED_VOCABULARY")) {
        const std::string id = cv.attribute("CV_ID").value();
        if (vocabularies.count(id)) {
            problems.add(cv, "duplicate controlled vocabulary " + in_quotes(id));
            continue;
        }
        Vocabulary& v = vocabularies[id];
        v.external = cv.attribute("EXT_REF") && !cv.child("CV_ENTRY_ML") && !cv.child("CV_ENTRY");
        for (const auto& d : cv.children("DESCRIPTION"))
            if (d.attribute("LANG_REF") && !languages.count(d.attribute("LANG_REF").value()))
                problems.add(d, "vocabulary " + in_quotes(id) + ": unknown language " + in_quotes(d.attribute("LANG_REF").value()));
        for (const auto& e : cv.children("CV_ENTRY_ML")) {
            const std::string eid = e.attribute("CVE_ID").value();
            if (v.entries.count(eid)) problems.add(e, "vocabulary " + in_quotes(id) + ": duplicate entry ID " + in_quotes(eid));
            auto& entry_values = v.entries[eid];
            for (const auto& value : e.children("CVE_VALUE")) {
                v.values.insert(value.text().get());
                entry_values.insert(value.text().get());
                if (!languages.count(value.attribute("LANG_REF").value()))
                    problems.add(value, "vocabulary " + in_quotes(id) + ": unknown language " +
                                            in_quotes(value.attribute("LANG_REF").value()));
            }
        }
        for (const auto& e : cv.children("CV_ENTRY")) v.values.insert(e.text().get());  // EAF 2.7 and older
    }

    std::map<std::string, TypeInfo> types;
    for (const auto& lt : root.children("LINGUISTIC_TYPE")) {
        const std::string id = lt.attribute("LINGUISTIC_TYPE_ID").value();
        if (types.count(id)) {
            problems.add(lt, "duplicate linguistic type " + in_quotes(id));
            continue;
        }
        TypeInfo t;
        t.node = lt;
        t.time_alignable = lt.attribute("TIME_ALIGNABLE").as_bool(true);
        t.constraint = lt.attribute("CONSTRAINTS").value();
        t.vocabulary = lt.attribute("CONTROLLED_VOCABULARY_REF").value();
        if (!t.constraint.empty() && !constraints.count(t.constraint))
            problems.add(lt, "linguistic type " + in_quotes(id) + ": unknown constraint " + in_quotes(t.constraint));
        if (!t.vocabulary.empty() && !vocabularies.count(t.vocabulary))
            problems.add(lt, "linguistic type " + in_quotes(id) + ": unknown controlled vocabulary " + in_quotes(t.vocabulary));
        types.emplace(id, t);
    }

    // ---- tiers and annotations: IDs first, so that references can point forward
    std::map<std::string, pugi::xml_node> tiers;
    std::map<std::string, AnnotationInfo> annotations;
    long long highest_numeric_id = 0;
    std::size_t annotation_count = 0;
    for (const auto& tier : root.children("TIER")) {
        const std::string id = tier.attribute("TIER_ID").value();
        if (id.empty()) problems.add(tier, "TIER without TIER_ID");
        else if (!tiers.emplace(id, tier).second) problems.add(tier, "duplicate tier " + in_quotes(id));
        for (const auto& ann : tier.children("ANNOTATION")) {
            for (const auto& a : ann.children()) {
                const bool alignable = std::strcmp(a.name(), "ALIGNABLE_ANNOTATION") == 0;
                if (!alignable && std::strcmp(a.name(), "REF_ANNOTATION") != 0) continue;
                ++annotation_count;
                claim_id(a, "ANNOTATION_ID");
                const std::string aid = a.attribute("ANNOTATION_ID").value();
                annotations.emplace(aid, AnnotationInfo{a, id, alignable});
                if (aid.size() > 1 && aid[0] == 'a' && aid.find_first_not_of("0123456789", 1) == std::string::npos)
                    if (const auto n = eaf_detail::parse_integer(aid.c_str() + 1)) highest_numeric_id = std::max(highest_numeric_id, *n);
            }
        }
    }

    for (const auto& tier : root.children("TIER")) {
        const std::string tid = tier.attribute("TIER_ID").value();
        const std::string where = "tier " + in_quotes(tid);
        const std::string type_id = tier.attribute("LINGUISTIC_TYPE_REF").value();
        const auto type_it = types.find(type_id);
        if (type_it == types.end()) problems.add(tier, where + ": unknown linguistic type " + in_quotes(type_id));
        const TypeInfo* type = type_it == types.end() ? nullptr : &type_it->second;

        const std::string parent = tier.attribute("PARENT_REF").value();
        if (!parent.empty()) {
            if (!tiers.count(parent)) {
                problems.add(tier, where + ": unknown parent tier " + in_quotes(parent));
            } else {
                // A parent chain that comes back to itself would make ELAN loop.
                std::set<std::string> seen{tid};
                for (std::string p = parent; !p.empty() && tiers.count(p); p = tiers[p].attribute("PARENT_REF").value()) {
                    if (!seen.insert(p).second) {
                        problems.add(tier, where + ": its parent tiers form a cycle");
                        break;
                    }
                }
            }
        }
        if (type && !type->constraint.empty() && parent.empty())
            problems.add(tier, where + ": type " + in_quotes(type_id) + " (" + type->constraint + ") needs a parent tier");
        if (tier.attribute("LANG_REF") && !languages.count(tier.attribute("LANG_REF").value()))
            problems.add(tier, where + ": unknown language " + in_quotes(tier.attribute("LANG_REF").value()));
        if (tier.attribute("DEFAULT_LOCALE") && !locales.count(tier.attribute("DEFAULT_LOCALE").value()))
            problems.add(tier, where + ": unknown locale " + in_quotes(tier.attribute("DEFAULT_LOCALE").value()));

        const Vocabulary* vocabulary = nullptr;
        if (type && !type->vocabulary.empty()) {
            const auto v = vocabularies.find(type->vocabulary);
            if (v != vocabularies.end() && !v->second.external) vocabulary = &v->second;
        }

        // Known times of the tier's alignable annotations, in document order, never backwards.
        std::optional<long long> last_time;
        std::string last_annotation;
        std::map<std::string, std::string> child_of_parent;  // Symbolic_Association: parent -> child
        std::map<std::string, std::string> successor_of;     // PREVIOUS_ANNOTATION -> annotation

        for (const auto& ann : tier.children("ANNOTATION")) {
            for (const auto& a : ann.children()) {
                const bool alignable = std::strcmp(a.name(), "ALIGNABLE_ANNOTATION") == 0;
                if (!alignable && std::strcmp(a.name(), "REF_ANNOTATION") != 0) continue;
                const std::string aid = a.attribute("ANNOTATION_ID").value();
                const std::string what = where + ": annotation " + aid;

                if (alignable) {
                    if (type && !type->time_alignable)
                        problems.add(a, what + ": time-aligned on a tier whose type is not time-alignable");
                    std::optional<long long> times[2];
                    const char* refs[2] = {"TIME_SLOT_REF1", "TIME_SLOT_REF2"};
                    bool resolved = true;
                    for (int k = 0; k < 2; ++k) {
                        const std::string ref = a.attribute(refs[k]).value();
                        const auto it = slot_time.find(ref);
                        if (it == slot_time.end()) {
                            problems.add(a, what + ": " + refs[k] + " " + in_quotes(ref) + " is not a time slot");
                            resolved = false;
                        } else {
                            times[k] = it->second;
                        }
                    }
                    if (resolved && times[0] && times[1] && *times[1] <= *times[0])
                        problems.add(a, what + ": ends at " + std::to_string(*times[1]) + " ms, not after its start at " +
                                            std::to_string(*times[0]) + " ms");
                    const auto first_known = times[0] ? times[0] : times[1];
                    const auto last_known = times[1] ? times[1] : times[0];
                    if (first_known && last_time && *first_known < *last_time)
                        problems.add(a, what + " (from " + std::to_string(*first_known) + " ms) overlaps or comes before " +
                                            last_annotation + " (up to " + std::to_string(*last_time) + " ms)");
                    if (last_known && (!last_time || *last_known > *last_time)) {
                        last_time = last_known;
                        last_annotation = aid;
                    }
                } else {
                    if (type && type->time_alignable)
                        problems.add(a, what + ": a reference annotation on a time-alignable tier");
                    const std::string ref = a.attribute("ANNOTATION_REF").value();
                    const auto target = annotations.find(ref);
                    if (parent.empty()) {
                        problems.add(a, what + ": refers to an annotation but the tier has no parent");
                    } else if (target == annotations.end()) {
                        problems.add(a, what + ": ANNOTATION_REF " + in_quotes(ref) + " is not an annotation");
                    } else if (target->second.tier != parent) {
                        problems.add(a, what + ": its parent annotation " + ref + " is on tier " +
                                            in_quotes(target->second.tier) + ", not on the parent tier " + in_quotes(parent));
                    }
                    if (type && type->constraint == "Symbolic_Association") {
                        const auto [it, fresh] = child_of_parent.emplace(ref, aid);
                        if (!fresh)
                            problems.add(a, what + ": " + ref + " already has an associated annotation (" + it->second +
                                                ") on this Symbolic_Association tier");
                    }
                    if (const auto prev = a.attribute("PREVIOUS_ANNOTATION")) {
                        const std::string p = prev.value();
                        const auto pit = annotations.find(p);
                        if (pit == annotations.end()) {
                            problems.add(a, what + ": PREVIOUS_ANNOTATION " + in_quotes(p) + " is not an annotation");
                        } else if (pit->second.tier != tid ||
                                   std::string(pit->second.node.attribute("ANNOTATION_REF").value()) != ref) {
                            problems.add(a, what + ": PREVIOUS_ANNOTATION " + p +
                                                " is not on the same tier under the same parent annotation");
                        } else {
                            const auto [it, fresh] = successor_of.emplace(p, aid);
                            if (!fresh) problems.add(a, what + ": " + it->second + " already follows " + p);
                        }
                    }
                }

                // Vocabulary: an empty value is what ELAN creates before one is chosen.
                const std::string value = a.child("ANNOTATION_VALUE").text().get();
                if (vocabulary && !value.empty() && !vocabulary->values.count(value))
                    problems.add(a, what + ": value " + in_quotes(value) + " is not in vocabulary " + in_quotes(type->vocabulary));
                if (vocabulary && a.attribute("CVE_REF")) {
                    const std::string cve = a.attribute("CVE_REF").value();
                    const auto e = vocabulary->entries.find(cve);
                    if (e == vocabulary->entries.end())
                        problems.add(a, what + ": CVE_REF " + in_quotes(cve) + " is not an entry of " + in_quotes(type->vocabulary));
                    else if (!value.empty() && !e->second.count(value))
                        problems.add(a, what + ": value " + in_quotes(value) + " is not the value of its entry " + cve);
                }
                if (a.attribute("LANG_REF") && !languages.count(a.attribute("LANG_REF").value()))
                    problems.add(a, what + ": unknown language " + in_quotes(a.attribute("LANG_REF").value()));
            }
        }
    }

    // ---- lastUsedAnnotationId: ELAN numbers new annotations after it.
    pugi::xml_node last_used;
    for (const auto& p : header.children("PROPERTY"))
        if (std::strcmp(p.attribute("NAME").value(), "lastUsedAnnotationId") == 0) last_used = p;
    if (!last_used) {
        if (annotation_count > 0) problems.add(header, "no PROPERTY lastUsedAnnotationId");
    } else {
        const auto n = eaf_detail::parse_integer(last_used.text().get());
        if (!n || *n < 0)
            problems.add(last_used, "lastUsedAnnotationId " + in_quotes(last_used.text().get()) + " is not a number");
        else if (*n < highest_numeric_id)
            problems.add(last_used, "lastUsedAnnotationId is " + std::to_string(*n) + " but annotation a" +
                                        std::to_string(highest_numeric_id) + " exists");
    }

    return problems.lines;
}

}  // namespace v1
}  // namespace slface
