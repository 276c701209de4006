// The project's own checks of any .eaf file (ours, ELAN's, pympi-ling's, ...), judged as ELAN
// judges them. They complement the XML schema, which cannot express most of what ELAN relies
// on (time order, the parent/child structure of dependent tiers, vocabulary membership), and
// which ELAN itself does not enforce: its EAF parsers (EAF28Parser, EAF30Parser) validate,
// print what fails and read on.
//
// Two levels, from ELAN's own code (ACM28TranscriptionStore.loadTranscription, the parsers,
// TimeOrderImpl, TierImpl, AbstractAnnotation.compareTo, ElanFrame2.checkMedia):
//  - errors: what ELAN refuses to open, or opens and misreads (an annotation lost, moved to
//    another tier or parent, put in the wrong order, a loop it never leaves);
//  - warnings: what ELAN opens as meant and tolerates: time slots out of time order (ELAN sorts
//    them as it reads), no or a low lastUsedAnnotationId (ELAN takes the highest "a<N>" ID),
//    a value outside its vocabulary, overlapping annotations on a tier, unknown language
//    references, schema-only violations such as an annotation ID equal to a time slot ID.
// Each check below says which, and why.
//
// What ELAN allows, and so passes silently: TIME_SLOTs without TIME_VALUE (unaligned slots
// inside subdivisions), empty annotation values on tiers with a vocabulary, external
// vocabularies (EXT_REF, no entries: their values cannot be checked offline), annotations in
// any document order (ELAN orders them by their begin slot).
//
// Linear in the file's size: every lookup is a map, the parent chains of the tiers and the
// PREVIOUS_ANNOTATION chains are walked once each.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <pugixml.hpp>

#include "slface/io/eaf.hpp"
#include "slface/pipeline/analyzer.hpp"
#include "elan/eaf_detail.hpp"

namespace slface {
inline namespace v1 {
namespace {

namespace fs = std::filesystem;

struct Problems {
    EafCheckReport report;
    std::vector<std::size_t> newline_offsets;  // to turn pugixml's byte offsets into line numbers

    std::size_t line_of_offset(std::size_t off) const {
        return static_cast<std::size_t>(std::upper_bound(newline_offsets.begin(), newline_offsets.end(), off) -
                                        newline_offsets.begin()) + 1;
    }
    std::size_t line_of(const pugi::xml_node& node) const {
        const std::ptrdiff_t off = node.offset_debug();
        return off < 0 ? 0 : line_of_offset(static_cast<std::size_t>(off));
    }
    std::string where(const pugi::xml_node& node, const std::string& what) const {
        const std::size_t line = node ? line_of(node) : 0;
        return line ? "line " + std::to_string(line) + ": " + what : what;
    }
    void error(const pugi::xml_node& node, const std::string& what) { report.errors.push_back(where(node, what)); }
    void warning(const pugi::xml_node& node, const std::string& what) { report.warnings.push_back(where(node, what)); }
};

std::string in_quotes(const std::string& s) { return "\"" + s + "\""; }

bool is_file(const std::string& p) {
    std::error_code ec;
    return !p.empty() && fs::is_regular_file(p, ec);
}

// The media's duration in ms, with a margin for containers whose frame count is an estimate;
// nullopt when unknown (no media here, or not a video OpenCV can open, e.g. audio).
std::optional<double> media_limit_ms(const pugi::xml_node& header, const std::string& eaf_path) {
    const auto md = header.child("MEDIA_DESCRIPTOR");
    if (!md) return std::nullopt;
    const std::string media = eaf_detail::local_path(md.attribute("MEDIA_URL").value(),
                                                     md.attribute("RELATIVE_MEDIA_URL").value(), eaf_path);
    if (!is_file(media)) return std::nullopt;
    try {
        const VideoInfo info = probe_video(media);
        if (info.fps > 0.0 && info.frame_count > 0)
            return (static_cast<double>(info.frame_count) + 2.0) * 1000.0 / info.fps + 1.0;
    } catch (const std::exception&) {
    }
    return std::nullopt;
}

// ELAN's constraint stereotypes, as its ACM store compares them ('_' read as ' ').
bool known_stereotype(const std::string& s) {
    return s == "Time_Subdivision" || s == "Symbolic_Subdivision" || s == "Symbolic_Association" || s == "Included_In" ||
           s == "Time Subdivision" || s == "Symbolic Subdivision" || s == "Symbolic Association" || s == "Included In";
}
std::string stereotype_of(std::string s) {
    std::replace(s.begin(), s.end(), ' ', '_');
    return s;
}

struct AnnotationInfo {
    pugi::xml_node node;
    std::string tier;
    bool alignable = false;
};

struct TypeInfo {
    pugi::xml_node node;
    bool time_alignable = true;
    std::string constraint;  // with '_', e.g. "Symbolic_Subdivision"; "" for an independent type
    std::string vocabulary;
};

struct Vocabulary {
    bool external = false;
    std::set<std::string> values;
    std::map<std::string, std::set<std::string>> entries;
};

// ---- the document's media and linked files, as ELAN looks for them
void check_files(const pugi::xml_node& header, const std::string& eaf_path, Problems& problems) {
    std::set<std::string> link_urls;
    for (const auto& lf : header.children("LINKED_FILE_DESCRIPTOR")) link_urls.insert(lf.attribute("LINK_URL").value());
    auto check = [&](const pugi::xml_node& node, const char* url_attr, const char* rel_attr) {
        const std::string url = node.attribute(url_attr).value(), rel = node.attribute(rel_attr).value();
        const std::string here = eaf_detail::local_path(url, rel, eaf_path);
        // Warning: ELAN turns a URL into a file by cutting off "file:" and never decodes %XX;
        // it asks the user to locate such a file, so the document opens, without it.
        if (is_file(here) && eaf_detail::elan_local_path(url, rel, eaf_path).empty())
            problems.warning(node, std::string(url_attr) + " " + in_quotes(url) + " is percent-encoded: ELAN does not decode it and will not find " +
                                       here + " (write the file again with this slface)");
        return here;
    };
    for (const auto& md : header.children("MEDIA_DESCRIPTOR")) check(md, "MEDIA_URL", "RELATIVE_MEDIA_URL");
    for (const auto& lf : header.children("LINKED_FILE_DESCRIPTOR")) {
        const std::string here = check(lf, "LINK_URL", "RELATIVE_LINK_URL");
        const std::string name = fs::path(here).filename().string();
        if (!is_file(here) || name.size() < 11 || name.compare(name.size() - 11, 11, "_tsconf.xml") != 0) continue;
        // Warning: ELAN's LinkedFileDescriptorUtil shows a time-series source only when its
        // source-url is one of the document's LINK_URLs, character for character.
        // (A second XML load, of a small file: a _tsconf.xml larger than 16 MB is no tsconf.)
        std::error_code ec;
        const auto size = fs::file_size(here, ec);
        if (ec || size > (std::uintmax_t{16} << 20)) continue;
        pugi::xml_document conf;
        if (!conf.load_file(here.c_str())) continue;
        for (const auto& source : conf.child("timeseries").children("tracksource")) {
            const std::string src = source.attribute("source-url").value();
            if (!link_urls.count(src))
                problems.warning(lf, here + ": source-url " + in_quotes(src) +
                                         " is not a LINK_URL of this document: ELAN will not show its tracks");
        }
    }
}

enum class Chain { unknown, walking, fine, loops };

// What the checks of one document share: the problems found, the document's parts, and what
// the earlier steps collected for the later ones (IDs, slot times, vocabularies, types, tiers).
struct Checker {
    Problems problems;
    const std::string& eaf_path;
    pugi::xml_node root, header, time_order;
    std::unordered_map<std::string, pugi::xml_node> ids;
    std::unordered_map<std::string, std::optional<long long>> slot_time;
    std::set<std::string> languages, locales, constraints, lexicons;
    std::map<std::string, Vocabulary> vocabularies;
    std::unordered_map<std::string, TypeInfo> types;
    std::unordered_map<std::string, pugi::xml_node> tiers;
    std::unordered_map<std::string, AnnotationInfo> annotations;
    long long highest_numeric_id = 0;
    std::size_t annotation_count = 0;
    std::unordered_map<std::string, Chain> chain;

    explicit Checker(const std::string& path) : eaf_path(path) {}

    void claim_id(const pugi::xml_node& node, const char* attribute, bool same_kind_is_error);
    void check_time_slots();
    void check_time_value(const pugi::xml_node& ts, const std::string& id, const std::optional<long long>& value,
                          const pugi::xml_attribute& attr, double limit);
    void collect_references();
    void check_vocabulary(const pugi::xml_node& cv);
    void check_type(const pugi::xml_node& lt);
    void collect_tiers();
    void walk_parent_chains();
    void check_tier(const pugi::xml_node& tier);
    void check_last_used();
};

// ---- IDs. ELAN's parser keeps one map per kind (slots, annotations, tiers, ...): within a
// kind a second ID replaces the first for every reference (error); across kinds only the
// schema's single xsd:ID space is violated (warning).
void Checker::claim_id(const pugi::xml_node& node, const char* attribute, bool same_kind_is_error) {
    const std::string id = node.attribute(attribute).value();
    if (id.empty()) {
        // Error for slots and annotations (nothing can refer to them), warning otherwise.
        if (same_kind_is_error) problems.error(node, std::string(node.name()) + " without " + attribute);
        else problems.warning(node, std::string(node.name()) + " without " + attribute);
        return;
    }
    const auto [it, fresh] = ids.emplace(id, node);
    if (fresh) return;
    auto kind = [](const pugi::xml_node& n) {
        const std::string name = n.name();
        return name == "REF_ANNOTATION" ? std::string("ALIGNABLE_ANNOTATION") : name;
    };
    const bool same_kind = kind(it->second) == kind(node);
    const std::string what = "duplicate ID " + in_quotes(id) + " (" + node.name() + "; first used by " + it->second.name() +
                             " on line " + std::to_string(problems.line_of(it->second)) + ")";
    if (same_kind && same_kind_is_error) problems.error(node, what + ": ELAN keeps only one of them");
    else problems.warning(node, what + ": invalid for the schema, ELAN keeps the two apart");
}

// ---- time slots
void Checker::check_time_slots() {
    std::optional<long long> previous;
    std::string previous_id;
    bool unsorted_reported = false;
    // Infinity when the media's length is unknown: every time then lies in it.
    const double limit = header ? media_limit_ms(header, eaf_path).value_or(HUGE_VAL) : HUGE_VAL;
    for (const auto& ts : time_order.children("TIME_SLOT")) {
        claim_id(ts, "TIME_SLOT_ID", true);
        const std::string id = ts.attribute("TIME_SLOT_ID").value();
        std::optional<long long> value;
        if (const auto attr = ts.attribute("TIME_VALUE")) {
            value = eaf_detail::parse_integer(attr.value());
            check_time_value(ts, id, value, attr, limit);
        }
        // Warning: ELAN sorts the slots by time as it reads them (TimeSlotComparator, then
        // TimeOrderImpl.insertOrderedSlots); pympi-ling writes them in creation order.
        // Reported once, at the first slot out of order.
        if (value && previous && *value < *previous && !unsorted_reported) {
            problems.warning(ts, "time slot " + id + " (" + std::to_string(*value) + " ms) comes after " + previous_id + " (" +
                                     std::to_string(*previous) + " ms): the time slots are not in time order (ELAN sorts them)");
            unsorted_reported = true;
        }
        if (value) {
            previous = value;
            previous_id = id;
        }
        slot_time.emplace(id, value);
    }
}

void Checker::check_time_value(const pugi::xml_node& ts, const std::string& id, const std::optional<long long>& value,
                               const pugi::xml_attribute& attr, double limit) {
    if (!value) {
        // Error: ELAN's store calls Long.parseLong on it; the file does not open.
        problems.error(ts, "time slot " + id + ": TIME_VALUE " + in_quotes(attr.value()) + " is not an integer");
    } else if (*value < 0) {
        // Error: -1 is ELAN's mark for an unaligned slot, any other negative time
        // puts annotations before the media's start.
        problems.error(ts, "time slot " + id + ": negative time " + std::to_string(*value));
    } else if (static_cast<double>(*value) > limit) {
        // Warning: ELAN shows such annotations past the end of the media.
        problems.warning(ts, "time slot " + id + ": " + std::to_string(*value) + " ms is past the end of the media (" +
                                 std::to_string(static_cast<long long>(limit)) + " ms)");
    }
}

// ---- the other IDs, and what tiers and types refer to
void Checker::collect_references() {
    for (const auto& n : root.children("LOCALE")) claim_id(n, "LANGUAGE_CODE", false);
    for (const auto& n : root.children("LANGUAGE")) claim_id(n, "LANG_ID", false);
    for (const auto& n : root.children("CONSTRAINT")) claim_id(n, "STEREOTYPE", false);
    for (const auto& n : root.children("EXTERNAL_REF")) claim_id(n, "EXT_REF_ID", false);
    for (const auto& n : root.children("LEXICON_REF")) claim_id(n, "LEX_REF_ID", false);
    for (const auto& n : root.children("LANGUAGE")) languages.insert(n.attribute("LANG_ID").value());
    for (const auto& n : root.children("LOCALE")) locales.insert(n.attribute("LANGUAGE_CODE").value());
    for (const auto& n : root.children("CONSTRAINT")) constraints.insert(stereotype_of(n.attribute("STEREOTYPE").value()));
    for (const auto& n : root.children("LEXICON_REF")) lexicons.insert(n.attribute("LEX_REF_ID").value());
}

// Vocabularies: the values of every language (a multilingual CV accepts any of them), and
// the values of each entry for CVE_REF.
void Checker::check_vocabulary(const pugi::xml_node& cv) {
    const std::string id = cv.attribute("CV_ID").value();
    if (vocabularies.count(id)) {
        // Error: ELAN's parser keeps the vocabularies in a map; the second replaces the first.
        problems.error(cv, "duplicate controlled vocabulary " + in_quotes(id) + ": ELAN keeps only the last");
        return;
    }
    Vocabulary& v = vocabularies[id];
    v.external = cv.attribute("EXT_REF") && !cv.child("CV_ENTRY_ML") && !cv.child("CV_ENTRY");
    std::set<std::string> described;
    for (const auto& d : cv.children("DESCRIPTION")) {
        described.insert(d.attribute("LANG_REF").value());
        // Warning: ELAN then has no label for the language.
        if (d.attribute("LANG_REF") && !languages.count(d.attribute("LANG_REF").value()))
            problems.warning(d, "vocabulary " + in_quotes(id) + ": unknown language " + in_quotes(d.attribute("LANG_REF").value()));
    }
    for (const auto& e : cv.children("CV_ENTRY_ML")) {
        const std::string eid = e.attribute("CVE_ID").value();
        // Warning: both entries are kept; a CVE_REF finds one of them.
        if (v.entries.count(eid)) problems.warning(e, "vocabulary " + in_quotes(id) + ": duplicate entry ID " + in_quotes(eid));
        auto& entry_values = v.entries[eid];
        for (const auto& value : e.children("CVE_VALUE")) {
            const std::string lang = value.attribute("LANG_REF").value();
            v.values.insert(value.text().get());
            entry_values.insert(value.text().get());
            if (!languages.count(lang))
                problems.warning(value, "vocabulary " + in_quotes(id) + ": unknown language " + in_quotes(lang));
            // Warning: ELAN's store takes a CVE_VALUE only in a language the vocabulary
            // has a DESCRIPTION for, and logs "The element was ignored" for the others.
            else if (!described.empty() && !described.count(lang))
                problems.warning(value, "vocabulary " + in_quotes(id) + ": value " + in_quotes(value.text().get()) +
                                            " is in " + in_quotes(lang) + ", a language without DESCRIPTION: ELAN ignores it");
        }
    }
    for (const auto& e : cv.children("CV_ENTRY")) v.values.insert(e.text().get());  // EAF 2.7 and older
}

void Checker::check_type(const pugi::xml_node& lt) {
    const std::string id = lt.attribute("LINGUISTIC_TYPE_ID").value();
    if (types.count(id)) {
        // Error: ELAN gives every tier of this type the first of the two.
        problems.error(lt, "duplicate linguistic type " + in_quotes(id) + ": ELAN uses only the first");
        return;
    }
    TypeInfo t;
    t.node = lt;
    const std::string stereotype = lt.attribute("CONSTRAINTS").value();
    if (!stereotype.empty()) {
        if (!known_stereotype(stereotype)) {
            // Error: ELAN knows four stereotypes; with another it drops the constraint and
            // the type's tiers lose their relation to their parents.
            problems.error(lt, "linguistic type " + in_quotes(id) + ": unknown constraint " + in_quotes(stereotype));
        } else {
            t.constraint = stereotype_of(stereotype);
            // Warning: only the schema's key reference; ELAN knows the stereotypes itself.
            if (!constraints.count(t.constraint))
                problems.warning(lt, "linguistic type " + in_quotes(id) + ": no CONSTRAINT element for " + in_quotes(t.constraint));
        }
    }
    // As EAF28Parser: a symbolic type is never time-alignable, whatever TIME_ALIGNABLE says.
    t.time_alignable = std::strcmp(lt.attribute("TIME_ALIGNABLE").value(), "false") != 0 &&
                       t.constraint.rfind("Symbolic", 0) != 0;
    t.vocabulary = lt.attribute("CONTROLLED_VOCABULARY_REF").value();
    // Warning: ELAN treats the tiers as free text.
    if (!t.vocabulary.empty() && !vocabularies.count(t.vocabulary))
        problems.warning(lt, "linguistic type " + in_quotes(id) + ": unknown controlled vocabulary " + in_quotes(t.vocabulary));
    // Warning: ELAN offers no lexicon lookup for the type.
    if (lt.attribute("LEXICON_REF") && !lexicons.count(lt.attribute("LEXICON_REF").value()))
        problems.warning(lt, "linguistic type " + in_quotes(id) + ": unknown lexicon " + in_quotes(lt.attribute("LEXICON_REF").value()));
    types.emplace(id, t);
}

// ---- tiers and annotations: IDs first, so that references can point forward
void Checker::collect_tiers() {
    for (const auto& tier : root.children("TIER")) {
        const std::string id = tier.attribute("TIER_ID").value();
        // Errors: a tier ELAN cannot name, or whose annotations it puts on the first tier of
        // that name (EAF28Parser keeps the first tier's attributes).
        if (id.empty()) problems.error(tier, "TIER without TIER_ID");
        else if (!tiers.emplace(id, tier).second) problems.error(tier, "duplicate tier " + in_quotes(id) + ": ELAN merges it into the first");
        for (const auto& ann : tier.children("ANNOTATION")) {
            for (const auto& a : ann.children()) {
                const bool alignable = std::strcmp(a.name(), "ALIGNABLE_ANNOTATION") == 0;
                if (!alignable && std::strcmp(a.name(), "REF_ANNOTATION") != 0) continue;
                ++annotation_count;
                claim_id(a, "ANNOTATION_ID", true);
                const std::string aid = a.attribute("ANNOTATION_ID").value();
                annotations.emplace(aid, AnnotationInfo{a, id, alignable});
                if (aid.size() > 1 && aid[0] == 'a' && aid.find_first_not_of("0123456789", 1) == std::string::npos)
                    if (const auto n = eaf_detail::parse_integer(aid.c_str() + 1)) highest_numeric_id = std::max(highest_numeric_id, *n);
            }
        }
    }
}

// The parent chains, walked once: every tier is visited a bounded number of times, so
// 20,000 chained tiers take as long as 20,000 independent ones.
void Checker::walk_parent_chains() {
    auto parent_of = [&](const std::string& t) -> std::string {
        const auto it = tiers.find(t);
        return it == tiers.end() ? std::string() : std::string(it->second.attribute("PARENT_REF").value());
    };
    for (const auto& [start, node] : tiers) {
        (void)node;
        if (chain[start] != Chain::unknown) continue;
        std::vector<std::string> path;
        std::string t = start;
        Chain outcome = Chain::fine;
        while (true) {
            Chain& state = chain[t];
            if (state == Chain::walking) {  // back on this walk's own path
                outcome = Chain::loops;
                break;
            }
            if (state != Chain::unknown) {
                outcome = state;
                break;
            }
            state = Chain::walking;
            path.push_back(t);
            const std::string p = parent_of(t);
            if (p.empty() || !tiers.count(p)) break;
            t = p;
        }
        for (const auto& q : path) chain[q] = outcome;
    }
}

struct Interval {
    long long start, end;
    std::string id;
    pugi::xml_node node;
};

// The checks of one tier and its annotations, and what they collect on the way.
struct TierCheck {
    Checker& c;
    Problems& problems;
    std::string tid, where, type_id, parent;
    const TypeInfo* type = nullptr;
    const Vocabulary* vocabulary = nullptr;
    std::vector<Interval> intervals;                                   // alignable annotations with known times
    std::unordered_map<std::string, std::string> child_of_parent;     // Symbolic_Association: parent -> child
    std::unordered_map<std::string, std::string> successor_of;        // PREVIOUS_ANNOTATION -> annotation
    std::unordered_map<std::string, std::string> chain_head;          // Symbolic_Subdivision: parent -> first child
    std::vector<std::pair<std::string, pugi::xml_node>> with_previous;  // for the loop check

    TierCheck(Checker& checker, const pugi::xml_node& tier);
    void check_tier_attributes(const pugi::xml_node& tier);
    void check_alignable(const pugi::xml_node& a, const std::string& aid, const std::string& what);
    void check_reference(const pugi::xml_node& a, const std::string& aid, const std::string& what);
    void check_previous(const pugi::xml_node& a, const std::string& aid, const std::string& what, const std::string& ref);
    void check_value(const pugi::xml_node& a, const std::string& what);
    void check_previous_loops();
    void check_overlaps();
};

TierCheck::TierCheck(Checker& checker, const pugi::xml_node& tier)
    : c(checker), problems(checker.problems), tid(tier.attribute("TIER_ID").value()), where("tier " + in_quotes(tid)),
      type_id(tier.attribute("LINGUISTIC_TYPE_REF").value()) {}

void TierCheck::check_tier_attributes(const pugi::xml_node& tier) {
    const auto type_it = c.types.find(type_id);
    // Error: ELAN's store dereferences the tier's type while loading; the file does not open.
    if (type_it == c.types.end()) problems.error(tier, where + ": unknown linguistic type " + in_quotes(type_id));
    type = type_it == c.types.end() ? nullptr : &type_it->second;

    parent = tier.attribute("PARENT_REF").value();
    if (!parent.empty()) {
        // Errors: ELAN makes a tier with an unknown parent a top-level tier (its annotations
        // lose their parents), and never leaves a parent chain that loops.
        if (!c.tiers.count(parent)) problems.error(tier, where + ": unknown parent tier " + in_quotes(parent));
        else if (c.chain[tid] == Chain::loops) problems.error(tier, where + ": its parent tiers form a cycle");
        // Warning: ELAN itself never makes one; it treats the tier as independent.
        if (type && type->constraint.empty())
            problems.warning(tier, where + ": has a parent but its type " + in_quotes(type_id) + " has no constraint");
    }
    // Error: a dependent type on a top-level tier: ELAN has nothing for it to depend on.
    if (type && !type->constraint.empty() && parent.empty())
        problems.error(tier, where + ": type " + in_quotes(type_id) + " (" + type->constraint + ") needs a parent tier");
    // Warnings: ELAN then knows no language or locale for the tier.
    if (tier.attribute("LANG_REF") && !c.languages.count(tier.attribute("LANG_REF").value()))
        problems.warning(tier, where + ": unknown language " + in_quotes(tier.attribute("LANG_REF").value()));
    if (tier.attribute("DEFAULT_LOCALE") && !c.locales.count(tier.attribute("DEFAULT_LOCALE").value()))
        problems.warning(tier, where + ": unknown locale " + in_quotes(tier.attribute("DEFAULT_LOCALE").value()));

    if (type && !type->vocabulary.empty()) {
        const auto v = c.vocabularies.find(type->vocabulary);
        if (v != c.vocabularies.end() && !v->second.external) vocabulary = &v->second;
    }
}

void TierCheck::check_alignable(const pugi::xml_node& a, const std::string& aid, const std::string& what) {
    // Error: ELAN builds a time-aligned annotation that its symbolic tier
    // cannot place.
    if (type && !type->time_alignable)
        problems.error(a, what + ": time-aligned on a tier whose type is not time-alignable");
    std::optional<long long> times[2];
    const char* refs[2] = {"TIME_SLOT_REF1", "TIME_SLOT_REF2"};
    bool resolved = true;
    for (int k = 0; k < 2; ++k) {
        const std::string ref = a.attribute(refs[k]).value();
        const auto it = c.slot_time.find(ref);
        if (it == c.slot_time.end()) {
            // Error: ELAN creates the annotation without that slot and fails.
            problems.error(a, what + ": " + refs[k] + " " + in_quotes(ref) + " is not a time slot");
            resolved = false;
        } else {
            times[k] = it->second;
        }
    }
    if (resolved && times[0] && times[1] && *times[1] < *times[0]) {
        // Error: ELAN orders annotations by their begin slot and assumes the end
        // comes after it; this one is drawn and edited backwards.
        problems.error(a, what + ": ends at " + std::to_string(*times[1]) + " ms, before its start at " +
                              std::to_string(*times[0]) + " ms");
    } else if (resolved && ((times[0] && times[1] && *times[1] == *times[0]) ||
                            std::string(a.attribute("TIME_SLOT_REF1").value()) == a.attribute("TIME_SLOT_REF2").value())) {
        // Warning: ELAN loads it; it has no extent to show, and ELAN deletes it
        // at the first edit of its parent.
        problems.warning(a, what + ": lasts 0 ms");
    }
    if (resolved && times[0] && times[1] && *times[1] > *times[0]) intervals.push_back({*times[0], *times[1], aid, a});
}

void TierCheck::check_reference(const pugi::xml_node& a, const std::string& aid, const std::string& what) {
    // Error: a reference annotation on a time-alignable tier has no place there.
    if (type && type->time_alignable)
        problems.error(a, what + ": a reference annotation on a time-alignable tier");
    const std::string ref = a.attribute("ANNOTATION_REF").value();
    const auto target = c.annotations.find(ref);
    if (parent.empty()) {
        problems.error(a, what + ": refers to an annotation but the tier has no parent");
    } else if (target == c.annotations.end()) {
        // Error: ELAN's store fails on the missing parent while loading.
        problems.error(a, what + ": ANNOTATION_REF " + in_quotes(ref) + " is not an annotation");
    } else if (target->second.tier != parent) {
        // Error: ELAN shows it under an annotation of another tier.
        problems.error(a, what + ": its parent annotation " + ref + " is on tier " +
                              in_quotes(target->second.tier) + ", not on the parent tier " + in_quotes(parent));
    }
    if (type && type->constraint == "Symbolic_Association") {
        // Error: one of the two is drawn over the other; ELAN's own editing
        // never makes a second.
        const auto [it, fresh] = child_of_parent.emplace(ref, aid);
        if (!fresh)
            problems.error(a, what + ": " + ref + " already has an associated annotation (" + it->second +
                                  ") on this Symbolic_Association tier");
    }
    check_previous(a, aid, what, ref);
}

void TierCheck::check_previous(const pugi::xml_node& a, const std::string& aid, const std::string& what,
                               const std::string& ref) {
    const auto prev = a.attribute("PREVIOUS_ANNOTATION");
    if (prev && *prev.value()) {
        const std::string p = prev.value();
        const auto pit = c.annotations.find(p);
        // Errors: ELAN orders the children of one parent by following these
        // links (compareUsingRefChain); a link that leads nowhere, elsewhere,
        // or is claimed twice (ELAN keeps the last) puts them in a wrong order.
        if (pit == c.annotations.end()) {
            problems.error(a, what + ": PREVIOUS_ANNOTATION " + in_quotes(p) + " is not an annotation");
        } else if (pit->second.tier != tid ||
                   std::string(pit->second.node.attribute("ANNOTATION_REF").value()) != ref) {
            problems.error(a, what + ": PREVIOUS_ANNOTATION " + p +
                                  " is not on the same tier under the same parent annotation");
        } else {
            const auto [it, fresh] = successor_of.emplace(p, aid);
            if (!fresh) problems.error(a, what + ": " + it->second + " already follows " + p);
            else with_previous.emplace_back(aid, a);
        }
    } else if (type && type->constraint == "Symbolic_Subdivision" && !ref.empty()) {
        // Error: two children of one parent that both start the order: ELAN's
        // comparison of the two has no answer and their order is arbitrary.
        const auto [it, fresh] = chain_head.emplace(ref, aid);
        if (!fresh)
            problems.error(a, what + ": " + it->second + " and " + aid + " both come first under " + ref +
                                  " (no PREVIOUS_ANNOTATION)");
    }
}

void TierCheck::check_value(const pugi::xml_node& a, const std::string& what) {
    // Vocabulary: an empty value is what ELAN creates before one is chosen.
    // Warnings: ELAN shows any value; it is then not one of the entries.
    const std::string value = a.child("ANNOTATION_VALUE").text().get();
    if (vocabulary && !value.empty() && !vocabulary->values.count(value))
        problems.warning(a, what + ": value " + in_quotes(value) + " is not in vocabulary " + in_quotes(type->vocabulary));
    if (vocabulary && a.attribute("CVE_REF")) {
        const std::string cve = a.attribute("CVE_REF").value();
        const auto e = vocabulary->entries.find(cve);
        if (e == vocabulary->entries.end())
            problems.warning(a, what + ": CVE_REF " + in_quotes(cve) + " is not an entry of " + in_quotes(type->vocabulary));
        else if (!value.empty() && !e->second.count(value))
            problems.warning(a, what + ": value " + in_quotes(value) + " is not the value of its entry " + cve);
    }
    if (a.attribute("LANG_REF") && !c.languages.count(a.attribute("LANG_REF").value()))
        problems.warning(a, what + ": unknown language " + in_quotes(a.attribute("LANG_REF").value()));
}

// Error: a PREVIOUS_ANNOTATION loop: ELAN's comparison follows it forever. Each link is
// followed once (successor_of is one-to-one here).
void TierCheck::check_previous_loops() {
    std::unordered_map<std::string, int> state;  // 1: on the current walk, 2: done
    for (const auto& [start, node] : with_previous) {
        if (state[start]) continue;
        std::vector<std::string> walk;
        std::string at = start;
        bool loops = false;
        while (true) {
            int& s = state[at];
            if (s == 1) {
                loops = true;
                break;
            }
            if (s == 2) break;
            s = 1;
            walk.push_back(at);
            const auto it = successor_of.find(at);
            if (it == successor_of.end()) break;
            at = it->second;
        }
        for (const auto& w : walk) state[w] = 2;
        if (loops) problems.error(node, where + ": annotation " + start + ": its PREVIOUS_ANNOTATION links form a loop");
    }
}

// Warning: ELAN loads overlapping annotations of one tier and shows them over each
// other (it orders them by begin slot, AbstractAnnotation.compareTo); pympi-ling writes
// them without complaint.
void TierCheck::check_overlaps() {
    std::sort(intervals.begin(), intervals.end(), [](const Interval& x, const Interval& y) {
        return x.start != y.start ? x.start < y.start : x.end < y.end;
    });
    std::size_t reach = 0;  // the interval that ends last so far
    for (std::size_t k = 1; k < intervals.size(); ++k) {
        if (intervals[k].start < intervals[reach].end)
            problems.warning(intervals[k].node, where + ": annotation " + intervals[k].id + " (from " +
                                                    std::to_string(intervals[k].start) + " ms) overlaps " + intervals[reach].id +
                                                    " (up to " + std::to_string(intervals[reach].end) + " ms)");
        if (intervals[k].end > intervals[reach].end) reach = k;
    }
}

void Checker::check_tier(const pugi::xml_node& tier) {
    TierCheck t(*this, tier);
    t.check_tier_attributes(tier);
    for (const auto& ann : tier.children("ANNOTATION")) {
        for (const auto& a : ann.children()) {
            const bool alignable = std::strcmp(a.name(), "ALIGNABLE_ANNOTATION") == 0;
            if (!alignable && std::strcmp(a.name(), "REF_ANNOTATION") != 0) continue;
            const std::string aid = a.attribute("ANNOTATION_ID").value();
            const std::string what = t.where + ": annotation " + aid;
            if (alignable) t.check_alignable(a, aid, what);
            else t.check_reference(a, aid, what);
            t.check_value(a, what);
        }
    }
    t.check_previous_loops();
    t.check_overlaps();
}

// ---- lastUsedAnnotationId. ELAN's store reads it and then raises it to the highest "a<N>"
// annotation ID in the file, so a missing, unreadable or low value is tolerated (warnings).
void Checker::check_last_used() {
    pugi::xml_node last_used;
    for (const auto& p : header.children("PROPERTY"))
        if (std::strcmp(p.attribute("NAME").value(), "lastUsedAnnotationId") == 0) last_used = p;
    if (!last_used) {
        if (annotation_count > 0)
            problems.warning(header, "no PROPERTY lastUsedAnnotationId (ELAN takes the highest annotation ID instead)");
    } else {
        const auto n = eaf_detail::parse_integer(last_used.text().get());
        if (!n || *n < 0)
            problems.warning(last_used, "lastUsedAnnotationId " + in_quotes(last_used.text().get()) +
                                            " is not a number (ELAN takes the highest annotation ID instead)");
        else if (*n < highest_numeric_id)
            problems.warning(last_used, "lastUsedAnnotationId is " + std::to_string(*n) + " but annotation a" +
                                            std::to_string(highest_numeric_id) + " exists (ELAN raises it)");
    }
}

}  // namespace

EafCheckReport check_eaf_report(const std::string& eaf_path) {
    Checker c(eaf_path);
    Problems& problems = c.problems;

    // Error: ELAN's SAX parser stops at the first fatal error; what follows is lost. The
    // loader (and its limits on size and depth) is the one of every EAF parse.
    std::unique_ptr<eaf_detail::EafXml> loaded;
    try {
        loaded = eaf_detail::load_eaf_xml(eaf_path, pugi::parse_default, pugi::encoding_auto);
    } catch (const Error& e) {
        problems.report.errors.push_back(eaf_detail::problem_line(e, eaf_path));
        return problems.report;
    }
    problems.newline_offsets = loaded->newlines;
    const pugi::xml_document& xml = loaded->doc;

    // Error: not an annotation document at all.
    c.root = xml.document_element();
    if (std::strcmp(c.root.name(), "ANNOTATION_DOCUMENT") != 0) {
        problems.error(c.root, "the root element is " + in_quotes(c.root.name()) + ", not ANNOTATION_DOCUMENT");
        return problems.report;
    }
    // Warnings: the schema requires both; ELAN reads a document without them (no media, no
    // slots; annotations that need slots are errors below).
    c.header = c.root.child("HEADER");
    if (!c.header) problems.warning(c.root, "no HEADER");
    c.time_order = c.root.child("TIME_ORDER");
    if (!c.time_order) problems.warning(c.root, "no TIME_ORDER");

    c.check_time_slots();
    c.collect_references();
    for (const auto& cv : c.root.children("CONTROLLED_VOCABULARY")) c.check_vocabulary(cv);
    for (const auto& lt : c.root.children("LINGUISTIC_TYPE")) c.check_type(lt);
    c.collect_tiers();
    c.walk_parent_chains();
    for (const auto& tier : c.root.children("TIER")) c.check_tier(tier);
    c.check_last_used();

    if (c.header) check_files(c.header, eaf_path, problems);
    return problems.report;
}

std::vector<std::string> check_eaf(const std::string& eaf_path) { return check_eaf_report(eaf_path).errors; }

}  // namespace v1
}  // namespace slface
