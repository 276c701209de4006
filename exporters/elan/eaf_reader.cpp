// Reading .eaf files (ELAN's or ours) and turning a tier into per-frame labels.
//
// Times: an ALIGNABLE_ANNOTATION takes its two slots' TIME_VALUEs. ELAN leaves the inner slots of
// a time subdivision unaligned (no TIME_VALUE) and shows them spread evenly between the aligned
// slots around them; the annotations sharing slots (REF2 of one = REF1 of the next) form such a
// chain, so an unaligned slot gets the time interpolated by its position in the chain. A
// REF_ANNOTATION has its parent's interval; on a Symbolic_Subdivision tier the parent's
// interval is split evenly among its children in PREVIOUS_ANNOTATION order (what ELAN shows).
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <pugixml.hpp>

#include "elan/eaf_detail.hpp"
#include "slface/io/eaf.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {
// eaf_detail helpers: elan/eaf_detail.hpp

namespace {

std::string trimmed(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return {};
    const auto e = s.find_last_not_of(" \t\r\n");
    return s.substr(b, e - b + 1);
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

struct RawAnnotation {
    pugi::xml_node node;
    std::size_t tier = 0;
    bool alignable = false;
    std::string id;
    std::string ref1, ref2;             // alignable
    std::string parent, previous;       // reference
    std::optional<double> start, end;   // resolved
    bool interpolated = false;
    bool resolving = false;
    std::size_t sibling_index = 0, sibling_count = 1;  // place among a subdivided parent's children
};

struct Type {
    bool time_alignable = true;
    std::string constraint, vocabulary;
};

// What the steps of read_eaf share: the parsed file, what is read so far, and the raw
// annotations whose times are resolved step by step.
struct Reading {
    const eaf_detail::EafXml& r;
    const std::string& eaf_path;
    pugi::xml_node root;
    EafContents out;
    std::map<std::string, Type> types;
    std::map<std::string, std::optional<long long>> slots;
    std::vector<RawAnnotation> raw;
    std::map<std::string, std::size_t> by_id;
    std::vector<std::vector<std::size_t>> tier_annotations;
    std::map<std::string, std::size_t> tier_index;

    Reading(const eaf_detail::EafXml& xml, const std::string& path, pugi::xml_node document)
        : r(xml), eaf_path(path), root(document) {}
    void read_header();
    void read_vocabularies();
    void read_types_and_slots();
    void read_tiers();
    void read_annotations(const pugi::xml_node& tier, EafReadTier& t);
    void check_parent_tiers();
    void resolve_alignable_times();
    void resolve_chain(const std::vector<std::size_t>& alignable, std::size_t i, std::size_t j);
    void order_subdivisions();
    void resolve_references();
    void store_times();
};

EafFileRef file_ref(const pugi::xml_node& d, const char* url, const char* relative_url, const std::string& eaf_path) {
    EafFileRef f;
    f.url = d.attribute(url).value();
    f.relative_url = d.attribute(relative_url).value();
    f.mime_type = d.attribute("MIME_TYPE").value();
    f.time_origin_ms = d.attribute("TIME_ORIGIN").as_llong(0);
    f.path = eaf_detail::local_path(f.url, f.relative_url, eaf_path);
    return f;
}

void Reading::read_header() {
    const auto header = root.child("HEADER");
    for (const auto& md : header.children("MEDIA_DESCRIPTOR"))
        out.media.push_back(file_ref(md, "MEDIA_URL", "RELATIVE_MEDIA_URL", eaf_path));
    for (const auto& lf : header.children("LINKED_FILE_DESCRIPTOR"))
        out.linked_files.push_back(file_ref(lf, "LINK_URL", "RELATIVE_LINK_URL", eaf_path));
    for (const auto& p : header.children("PROPERTY")) out.properties[p.attribute("NAME").value()] = p.text().get();
}

void Reading::read_vocabularies() {
    for (const auto& cv : root.children("CONTROLLED_VOCABULARY")) {
        ControlledVocabulary v;
        v.id = cv.attribute("CV_ID").value();
        v.external_ref = cv.attribute("EXT_REF").value();
        if (const auto d = cv.child("DESCRIPTION")) v.description = d.text().get();
        else v.description = cv.attribute("DESCRIPTION").value();  // EAF 2.7
        for (const auto& e : cv.children("CV_ENTRY_ML")) {
            const auto value = e.child("CVE_VALUE");
            v.entries.push_back({value.text().get(), value.attribute("DESCRIPTION").value(), e.attribute("CVE_ID").value()});
        }
        for (const auto& e : cv.children("CV_ENTRY"))
            v.entries.push_back({e.text().get(), e.attribute("DESCRIPTION").value(), e.attribute("CVE_ID").value()});
        out.vocabularies.push_back(v);
    }
}

void Reading::read_types_and_slots() {
    for (const auto& lt : root.children("LINGUISTIC_TYPE"))
        types[lt.attribute("LINGUISTIC_TYPE_ID").value()] = {lt.attribute("TIME_ALIGNABLE").as_bool(true),
                                                             lt.attribute("CONSTRAINTS").value(),
                                                             lt.attribute("CONTROLLED_VOCABULARY_REF").value()};
    for (const auto& ts : root.child("TIME_ORDER").children("TIME_SLOT")) {
        std::optional<long long> v;
        if (const auto a = ts.attribute("TIME_VALUE")) {
            v = eaf_detail::parse_integer(a.value());
            if (!v || *v < 0)
                throw r.error(ts, std::string("time slot ") + ts.attribute("TIME_SLOT_ID").value() + ": TIME_VALUE \"" + a.value() +
                               "\" is not a time in ms");
        }
        slots[ts.attribute("TIME_SLOT_ID").value()] = v;
    }
}

void Reading::read_tiers() {
    for (const auto& tier : root.children("TIER")) {
        EafReadTier t;
        t.id = tier.attribute("TIER_ID").value();
        t.parent_id = tier.attribute("PARENT_REF").value();
        t.linguistic_type = tier.attribute("LINGUISTIC_TYPE_REF").value();
        t.annotator = tier.attribute("ANNOTATOR").value();
        t.participant = tier.attribute("PARTICIPANT").value();
        const auto type = types.find(t.linguistic_type);
        if (type == types.end()) throw r.error(tier, "tier \"" + t.id + "\": unknown linguistic type \"" + t.linguistic_type + "\"");
        t.time_alignable = type->second.time_alignable;
        t.constraint = type->second.constraint;
        t.vocabulary_id = type->second.vocabulary;
        if (!tier_index.emplace(t.id, out.tiers.size()).second) throw r.error(tier, "duplicate tier \"" + t.id + "\"");
        tier_annotations.emplace_back();
        read_annotations(tier, t);
        out.tiers.push_back(std::move(t));
    }
}

void Reading::read_annotations(const pugi::xml_node& tier, EafReadTier& t) {
    for (const auto& ann : tier.children("ANNOTATION")) {
        for (const auto& a : ann.children()) {
            const bool alignable = std::strcmp(a.name(), "ALIGNABLE_ANNOTATION") == 0;
            if (!alignable && std::strcmp(a.name(), "REF_ANNOTATION") != 0) continue;
            RawAnnotation ra;
            ra.node = a;
            ra.tier = out.tiers.size();
            ra.alignable = alignable;
            ra.id = a.attribute("ANNOTATION_ID").value();
            ra.ref1 = a.attribute("TIME_SLOT_REF1").value();
            ra.ref2 = a.attribute("TIME_SLOT_REF2").value();
            ra.parent = a.attribute("ANNOTATION_REF").value();
            ra.previous = a.attribute("PREVIOUS_ANNOTATION").value();
            EafAnnotation e;
            e.id = a.attribute("ANNOTATION_ID").value();
            e.value = a.child("ANNOTATION_VALUE").text().get();
            e.parent_id = ra.parent;
            e.cve_ref = a.attribute("CVE_REF").value();
            if (!by_id.emplace(e.id, raw.size()).second) throw r.error(a, "duplicate annotation ID \"" + e.id + "\"");
            tier_annotations.back().push_back(raw.size());
            raw.push_back(ra);
            t.annotations.push_back(e);
        }
    }
}

// Parent tiers: every one exists, no chain loops. Each tier is settled once (memoised), so
// a chain of n tiers costs n steps in all, not n^2.
void Reading::check_parent_tiers() {
    enum : char { unvisited, on_path, settled };
    std::vector<char> state(out.tiers.size(), unvisited);
    std::vector<std::size_t> path;
    for (std::size_t start = 0; start < out.tiers.size(); ++start) {
        path.clear();
        std::size_t t = start;
        while (state[t] == unvisited) {
            state[t] = on_path;
            path.push_back(t);
            const std::string& p = out.tiers[t].parent_id;
            if (p.empty()) break;
            const auto it = tier_index.find(p);
            if (it == tier_index.end())
                throw Error(ErrorCode::decode, eaf_path + ": tier \"" + out.tiers[t].id + "\": unknown parent tier \"" + p + "\"");
            t = it->second;
            if (state[t] == on_path)
                throw Error(ErrorCode::decode, eaf_path + ": tier \"" + out.tiers[t].id + "\": its parent tiers form a cycle");
        }
        for (std::size_t k : path) state[k] = settled;
    }
}

// ---- alignable times, chain by chain
void Reading::resolve_alignable_times() {
    for (std::size_t t = 0; t < out.tiers.size(); ++t) {
        std::vector<std::size_t> alignable;
        for (std::size_t k : tier_annotations[t])
            if (raw[k].alignable) alignable.push_back(k);
        for (std::size_t i = 0; i < alignable.size();) {
            std::size_t j = i + 1;  // the chain is alignable[i, j)
            while (j < alignable.size() && raw[alignable[j]].ref1 == raw[alignable[j - 1]].ref2) ++j;
            resolve_chain(alignable, i, j);
            i = j;
        }
    }
}

// The annotations alignable[i, j) share slots (REF2 of one = REF1 of the next).
void Reading::resolve_chain(const std::vector<std::size_t>& alignable, std::size_t i, std::size_t j) {
    std::vector<std::string> chain{raw[alignable[i]].ref1};
    for (std::size_t k = i; k < j; ++k) chain.push_back(raw[alignable[k]].ref2);
    std::vector<std::optional<double>> times(chain.size());
    for (std::size_t k = 0; k < chain.size(); ++k) {
        const auto s = slots.find(chain[k]);
        const std::size_t owner = alignable[i + (k == 0 ? 0 : k - 1)];
        if (s == slots.end())
            throw r.error(raw[owner].node, std::string("annotation ") + raw[owner].node.attribute("ANNOTATION_ID").value() +
                                        ": unresolved time slot \"" + chain[k] + "\"");
        if (s->second) times[k] = static_cast<double>(*s->second);
    }
    // Unaligned slots between the nearest aligned ones, found in two passes (linear in
    // the chain, however long its unaligned runs).
    std::vector<bool> guessed(chain.size(), false);
    const std::size_t none = chain.size();
    std::vector<std::size_t> before(chain.size(), none), after(chain.size(), none);
    for (std::size_t k = 0, last = none; k < chain.size(); ++k) {
        if (times[k]) last = k;
        before[k] = last;
    }
    for (std::size_t k = chain.size(), next = none; k-- > 0;) {
        if (times[k]) next = k;
        after[k] = next;
    }
    for (std::size_t k = 0; k < chain.size(); ++k) {
        if (times[k]) continue;
        const std::size_t a = before[k], b = after[k];
        if (a == none || b == none) {
            const std::size_t owner = alignable[i + (k == 0 ? 0 : k - 1)];
            throw r.error(raw[owner].node, std::string("annotation ") + raw[owner].node.attribute("ANNOTATION_ID").value() +
                                        ": time slot \"" + chain[k] + "\" has no time and no aligned slot on both sides");
        }
        times[k] = *times[a] + (*times[b] - *times[a]) * static_cast<double>(k - a) / static_cast<double>(b - a);
        guessed[k] = true;
    }
    for (std::size_t k = i; k < j; ++k) {
        raw[alignable[k]].start = times[k - i];
        raw[alignable[k]].end = times[k - i + 1];
        raw[alignable[k]].interpolated = guessed[k - i] || guessed[k - i + 1];
    }
}

// ---- reference annotations: the parent's interval, subdivided where the type says so
void Reading::order_subdivisions() {
    std::vector<bool> placed(raw.size(), false);  // each annotation has one parent: no reset needed
    for (std::size_t t = 0; t < out.tiers.size(); ++t) {
        if (out.tiers[t].constraint != "Symbolic_Subdivision") continue;
        std::map<std::string, std::vector<std::size_t>> by_parent;
        for (std::size_t k : tier_annotations[t])
            if (!raw[k].alignable) by_parent[raw[k].parent].push_back(k);
        for (auto& [parent, list] : by_parent) {
            // Order by the PREVIOUS_ANNOTATION chain; what the chain does not reach keeps document order.
            std::map<std::string, std::size_t> next_of;
            for (std::size_t k : list) next_of[raw[k].previous] = k;
            std::vector<std::size_t> ordered;
            for (auto it = next_of.find(""); it != next_of.end() && !placed[it->second]; it = next_of.find(raw[it->second].id)) {
                placed[it->second] = true;
                ordered.push_back(it->second);
            }
            for (std::size_t k : list)
                if (!placed[k]) ordered.push_back(k);
            for (std::size_t pos = 0; pos < ordered.size(); ++pos) {
                raw[ordered[pos]].sibling_index = pos;
                raw[ordered[pos]].sibling_count = ordered.size();
            }
        }
    }
}

// Each reference annotation takes its parent's interval: walk up the parents (iteratively)
// to the first resolved one, then resolve the walked chain top-down. Every annotation is
// resolved once, so the work is linear however deep the chains of references go.
void Reading::resolve_references() {
    std::vector<std::size_t> chain;
    for (std::size_t k0 = 0; k0 < raw.size(); ++k0) {
        chain.clear();
        for (std::size_t k = k0; !raw[k].start;) {
            RawAnnotation& a = raw[k];
            if (a.resolving) throw r.error(a.node, "annotation references form a cycle");
            a.resolving = true;
            chain.push_back(k);
            const auto p = by_id.find(a.parent);
            if (p == by_id.end())
                throw r.error(a.node, std::string("annotation ") + a.node.attribute("ANNOTATION_ID").value() + ": parent annotation \"" +
                                          a.parent + "\" does not exist");
            k = p->second;
        }
        for (std::size_t c = chain.size(); c-- > 0;) {
            RawAnnotation& a = raw[chain[c]];
            const RawAnnotation& parent = raw[by_id.find(a.parent)->second];
            double start = *parent.start, end = *parent.end;
            bool interpolated = parent.interpolated;
            if (a.sibling_count > 1) {
                const auto pos = static_cast<double>(a.sibling_index);
                const double step = (end - start) / static_cast<double>(a.sibling_count);
                end = start + step * (pos + 1);
                start = start + step * pos;
                interpolated = true;
            }
            a.start = start;
            a.end = end;
            a.interpolated = interpolated;
            a.resolving = false;
        }
    }
}

void Reading::store_times() {
    for (std::size_t t = 0; t < out.tiers.size(); ++t) {
        for (std::size_t i = 0; i < tier_annotations[t].size(); ++i) {
            const RawAnnotation& a = raw[tier_annotations[t][i]];
            auto& e = out.tiers[t].annotations[i];
            e.start_ms = *a.start;
            e.end_ms = *a.end;
            e.interpolated = a.interpolated;
        }
    }
}

}  // namespace

std::vector<Segment> EafReadTier::segments() const {
    std::vector<Segment> out;
    out.reserve(annotations.size());
    for (const auto& a : annotations) out.push_back({a.start_ms, a.end_ms, a.value});
    return out;
}

const EafReadTier* EafContents::tier(const std::string& id) const {
    for (const auto& t : tiers)
        if (t.id == id) return &t;
    return nullptr;
}

const ControlledVocabulary* EafContents::vocabulary(const std::string& id) const {
    for (const auto& v : vocabularies)
        if (v.id == id) return &v;
    return nullptr;
}


EafContents read_eaf(const std::string& eaf_path) {
    const auto loaded = eaf_detail::load_eaf_xml(eaf_path, pugi::parse_default | pugi::parse_ws_pcdata_single);
    const eaf_detail::EafXml& r = *loaded;
    const pugi::xml_document& xml = r.doc;
    const auto root = xml.document_element();
    if (std::strcmp(root.name(), "ANNOTATION_DOCUMENT") != 0)
        throw r.error(root, std::string("not an EAF file: the root element is \"") + root.name() + "\", not ANNOTATION_DOCUMENT");

    Reading reading(r, eaf_path, root);
    reading.out.path = eaf_path;
    reading.read_header();
    reading.read_vocabularies();
    reading.read_types_and_slots();
    reading.read_tiers();
    reading.check_parent_tiers();
    reading.resolve_alignable_times();
    reading.order_subdivisions();
    reading.resolve_references();
    reading.store_times();
    return std::move(reading.out);
}

// ---- frame labels

std::vector<std::optional<std::string>> frame_values(const EafReadTier& tier, const std::vector<double>& frame_times_ms,
                                                     std::optional<double> last_frame_end_ms) {
    const std::size_t n = frame_times_ms.size();
    std::vector<std::optional<std::string>> out(n);
    if (n == 0) return out;
    for (std::size_t k = 0; k < n; ++k) {
        if (!std::isfinite(frame_times_ms[k]))
            throw Error(ErrorCode::invalid_argument, "frame_values: frame " + std::to_string(k) + " has a non-finite time");
        if (k > 0 && frame_times_ms[k] < frame_times_ms[k - 1])
            throw Error(ErrorCode::invalid_argument, "frame_values: frame times do not ascend at frame " + std::to_string(k));
    }
    // Annotations by start; of those that cover a midpoint the one that starts last wins (a
    // proper tier has no overlaps, so there is at most one).
    std::vector<const EafAnnotation*> sorted;
    for (const auto& a : tier.annotations)
        if (a.end_ms > a.start_ms) sorted.push_back(&a);
    std::stable_sort(sorted.begin(), sorted.end(),
                     [](const EafAnnotation* a, const EafAnnotation* b) { return a->start_ms < b->start_ms; });
    bool tier_has_overlaps = false;
    for (std::size_t i = 1; i < sorted.size(); ++i)
        if (sorted[i]->start_ms < sorted[i - 1]->end_ms) tier_has_overlaps = true;
    for (std::size_t k = 0; k < n; ++k) {
        double end;
        if (k + 1 < n) end = frame_times_ms[k + 1];
        else if (last_frame_end_ms) end = std::max(*last_frame_end_ms, frame_times_ms[k]);
        else end = n > 1 ? frame_times_ms[k] + (frame_times_ms[k] - frame_times_ms[k - 1]) : frame_times_ms[k];
        const double mid = 0.5 * (frame_times_ms[k] + end);
        // The annotations starting at or before mid; walk back to the one that covers it.
        auto it = std::upper_bound(sorted.begin(), sorted.end(), mid,
                                   [](double t, const EafAnnotation* a) { return t < a->start_ms; });
        const EafAnnotation* hit = nullptr;
        while (it != sorted.begin()) {
            --it;
            if (mid < (*it)->end_ms) {
                hit = *it;
                break;
            }
            if (!tier_has_overlaps) break;
        }
        if (hit && !trimmed(hit->value).empty()) out[k] = hit->value;
    }
    return out;
}

std::vector<std::optional<int>> frame_labels(const EafReadTier& tier, const std::vector<double>& frame_times_ms,
                                             const FrameLabelOptions& options) {
    std::map<std::string, int> map;
    for (const auto& [value, label] : options.value_map) {
        const std::string key = options.ignore_case ? lower(trimmed(value)) : trimmed(value);
        map[key] = label;
    }
    const auto values = frame_values(tier, frame_times_ms, options.last_frame_end_ms);
    std::vector<std::optional<int>> out(values.size());
    for (std::size_t k = 0; k < values.size(); ++k) {
        if (!values[k]) continue;
        const std::string key = options.ignore_case ? lower(trimmed(*values[k])) : trimmed(*values[k]);
        const auto it = map.find(key);
        if (it != map.end()) {
            out[k] = it->second;
        } else if (options.unknown_is_error) {
            std::string annotation;
            for (const auto& a : tier.annotations)
                if (a.value == *values[k]) {
                    annotation = a.id;
                    break;
                }
            std::string known;
            for (const auto& [v, l] : options.value_map) known += (known.empty() ? "" : ", ") + v;
            throw Error(ErrorCode::invalid_argument, "tier \"" + tier.id + "\", annotation " + annotation + ": value \"" +
                                                         *values[k] + "\" is not one of the labels (" + known + ")");
        }
    }
    return out;
}

std::map<std::string, int> table4_labels(FacialElement element) {
    switch (element) {
        case FacialElement::eyebrow: return {{"down", 0}, {"neutral", 1}, {"raised", 2}};
        case FacialElement::eye: return {{"closed", 0}, {"squint", 1}, {"open", 2}, {"wide", 3}};
        case FacialElement::vertical_mouth: return {{"closed", 0}, {"open", 1}, {"wide", 2}};
        case FacialElement::horizontal_mouth: return {{"relaxed", 0}, {"narrow", 1}, {"wide", 2}};
    }
    throw Error(ErrorCode::invalid_argument, "table4_labels: unknown facial element");
}

FacialStateLabels facial_state_labels(const EafContents& eaf, const std::vector<double>& frame_times_ms,
                                      const FacialStateLabelOptions& options) {
    FacialStateLabels out;
    for (int e = 0; e < facial_element_count; ++e) {
        const auto element = static_cast<FacialElement>(e);
        const EafReadTier* tier = eaf.tier(options.tiers[static_cast<std::size_t>(e)]);
        out.tier_found[static_cast<std::size_t>(e)] = tier != nullptr;
        if (!tier) {
            out.labels[static_cast<std::size_t>(e)].assign(frame_times_ms.size(), std::nullopt);
            continue;
        }
        FrameLabelOptions o;
        o.value_map = options.value_maps[static_cast<std::size_t>(e)].empty() ? table4_labels(element)
                                                                              : options.value_maps[static_cast<std::size_t>(e)];
        o.ignore_case = options.ignore_case;
        o.unknown_is_error = options.unknown_is_error;
        o.last_frame_end_ms = options.last_frame_end_ms;
        out.labels[static_cast<std::size_t>(e)] = frame_labels(*tier, frame_times_ms, o);
    }
    return out;
}

}  // namespace v1
}  // namespace slface
