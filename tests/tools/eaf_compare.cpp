// Compares two .eaf files as ELAN shows them, through the library's reader (read_eaf):
//
//   slface_eaf_compare EXPECTED.eaf ACTUAL.eaf
//
// The tiers (ID, linguistic type, vocabulary, annotator, participant, in order), each tier's
// annotations (start, end, value), the controlled vocabularies (ID, description, entries), the
// media URLs and the header properties except URN (unique per document). Not compared: what
// names the file itself (the DATE, the URN, the linked files' names). Prints one line per tier
// ("tier HeadYaw: 42 and 42 annotations, 0 differ") and every other difference; an annotation
// differs when the other file has no annotation with the same start, end and value.
// Exit 0 when nothing differs, 1 when something does, 2 when a file cannot be read.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <string>
#include <tuple>
#include <vector>

#include "slface/io/eaf.hpp"

namespace {

using Key = std::tuple<double, double, std::string>;

std::vector<Key> keys(const slface::EafReadTier& tier) {
    std::vector<Key> k;
    for (const auto& a : tier.annotations) k.emplace_back(a.start_ms, a.end_ms, a.value);
    std::sort(k.begin(), k.end());
    return k;
}

// The annotations of one side that the other lacks.
std::size_t missing_from(const std::vector<Key>& a, const std::vector<Key>& b) {
    std::vector<Key> only;
    std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(only));
    return only.size();
}

int compare_tiers(const slface::EafContents& x, const slface::EafContents& y) {
    int differences = 0;
    if (x.tiers.size() != y.tiers.size()) {
        std::printf("tiers: %zu and %zu\n", x.tiers.size(), y.tiers.size());
        ++differences;
    }
    for (std::size_t i = 0; i < x.tiers.size(); ++i) {
        const slface::EafReadTier& a = x.tiers[i];
        const slface::EafReadTier* b = y.tier(a.id);
        if (!b) {
            std::printf("tier %s: only in the first file\n", a.id.c_str());
            ++differences;
            continue;
        }
        if (i >= y.tiers.size() || y.tiers[i].id != a.id) {
            std::printf("tier %s: at another position\n", a.id.c_str());
            ++differences;
        }
        if (a.linguistic_type != b->linguistic_type || a.vocabulary_id != b->vocabulary_id ||
            a.annotator != b->annotator || a.participant != b->participant || a.parent_id != b->parent_id) {
            std::printf("tier %s: its type, vocabulary, annotator, participant or parent differs\n", a.id.c_str());
            ++differences;
        }
        const std::vector<Key> ka = keys(a), kb = keys(*b);
        const std::size_t differ = std::max(missing_from(ka, kb), missing_from(kb, ka));
        std::printf("tier %s: %zu and %zu annotations, %zu differ\n", a.id.c_str(), ka.size(), kb.size(), differ);
        if (differ || ka.size() != kb.size()) ++differences;
    }
    for (const auto& b : y.tiers)
        if (!x.tier(b.id)) {
            std::printf("tier %s: only in the second file\n", b.id.c_str());
            ++differences;
        }
    return differences;
}

bool same_vocabulary(const slface::ControlledVocabulary& a, const slface::ControlledVocabulary& b) {
    if (a.description != b.description || a.entries.size() != b.entries.size() || a.external_ref != b.external_ref)
        return false;
    for (std::size_t i = 0; i < a.entries.size(); ++i)
        if (a.entries[i].value != b.entries[i].value || a.entries[i].description != b.entries[i].description)
            return false;
    return true;
}

int compare_header(const slface::EafContents& x, const slface::EafContents& y) {
    int differences = 0;
    for (const auto& v : x.vocabularies) {
        const slface::ControlledVocabulary* w = y.vocabulary(v.id);
        if (!w || !same_vocabulary(v, *w)) {
            std::printf("vocabulary %s differs\n", v.id.c_str());
            ++differences;
        }
    }
    if (x.vocabularies.size() != y.vocabularies.size()) {
        std::printf("vocabularies: %zu and %zu\n", x.vocabularies.size(), y.vocabularies.size());
        ++differences;
    }
    auto px = x.properties, py = y.properties;
    px.erase("URN");
    py.erase("URN");
    for (const auto& [name, value] : px)
        if (!py.count(name) || py[name] != value) {
            std::printf("property %s: \"%s\" and \"%s\"\n", name.c_str(), value.c_str(),
                        py.count(name) ? py[name].c_str() : "(none)");
            ++differences;
        }
    for (const auto& [name, value] : py)
        if (!px.count(name)) {
            std::printf("property %s: only in the second file (\"%s\")\n", name.c_str(), value.c_str());
            ++differences;
        }
    const auto urls = [](const slface::EafContents& c) {
        std::vector<std::string> u;
        for (const auto& m : c.media) u.push_back(m.url);
        return u;
    };
    if (urls(x) != urls(y)) {
        std::printf("media URLs differ\n");
        ++differences;
    }
    if (x.linked_files.size() != y.linked_files.size()) {
        std::printf("linked files: %zu and %zu\n", x.linked_files.size(), y.linked_files.size());
        ++differences;
    }
    return differences;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 3) {
        std::cerr << "usage: slface_eaf_compare EXPECTED.eaf ACTUAL.eaf\n";
        return 2;
    }
    try {
        const slface::EafContents x = slface::read_eaf(argv[1]);
        const slface::EafContents y = slface::read_eaf(argv[2]);
        const int differences = compare_tiers(x, y) + compare_header(x, y);
        std::printf("%d difference%s\n", differences, differences == 1 ? "" : "s");
        return differences == 0 ? 0 : 1;
    } catch (const std::exception& e) {
        std::cerr << "slface_eaf_compare: " << e.what() << "\n";
        return 2;
    }
}
