// Reading .eaf files and merging our tiers into a linguist's file. The merge is proven on ELAN's
// own sample (when ../shared is there) and on a file written by write_eaf (always): every node
// of the original is found, identical and in order, in the merged file, by a small XML parser of
// the test's own (independent of the pugixml the library uses).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "slface/io/eaf.hpp"
#include "slface/io/track_eaf.hpp"
#include "test_support.hpp"

using namespace slface;
namespace fs = std::filesystem;

namespace {

// ---- a small XML parser: elements, attributes (in order), text, comments; enough for EAF.
struct Node {
    std::string name;  // "#comment" for a comment
    std::vector<std::pair<std::string, std::string>> attributes;
    std::string text;  // the concatenated character data directly inside, whitespace-trimmed
    std::vector<std::unique_ptr<Node>> children;

    const Node* child(const std::string& n) const {
        for (const auto& c : children)
            if (c->name == n) return c.get();
        return nullptr;
    }
    std::string attribute(const std::string& n) const {
        for (const auto& [k, v] : attributes)
            if (k == n) return v;
        return {};
    }
};

std::string decode_entities(const std::string& s) {
    std::string out;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i] != '&') {
            out.push_back(s[i]);
            continue;
        }
        const std::size_t semi = s.find(';', i);
        REQUIRE(semi != std::string::npos);
        const std::string e = s.substr(i + 1, semi - i - 1);
        if (e == "lt") out += '<';
        else if (e == "gt") out += '>';
        else if (e == "amp") out += '&';
        else if (e == "quot") out += '"';
        else if (e == "apos") out += '\'';
        else if (!e.empty() && e[0] == '#') {
            const unsigned long cp = e[1] == 'x' ? std::stoul(e.substr(2), nullptr, 16) : std::stoul(e.substr(1));
            REQUIRE(cp < 0x80);  // enough for these files
            out.push_back(static_cast<char>(cp));
        } else FAIL("unknown entity &" << e << ";");
        i = semi;
    }
    return out;
}

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return {};
    return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

std::unique_ptr<Node> parse_xml(const std::string& x) {
    auto doc = std::make_unique<Node>();
    doc->name = "#document";
    std::vector<Node*> open{doc.get()};
    std::size_t i = 0;
    while (i < x.size()) {
        if (x[i] != '<') {
            const std::size_t lt = x.find('<', i);
            open.back()->text += decode_entities(x.substr(i, lt - i));
            i = lt == std::string::npos ? x.size() : lt;
            continue;
        }
        if (x.compare(i, 4, "<!--") == 0) {
            const std::size_t end = x.find("-->", i);
            auto c = std::make_unique<Node>();
            c->name = "#comment";
            c->text = x.substr(i + 4, end - i - 4);
            open.back()->children.push_back(std::move(c));
            i = end + 3;
        } else if (x.compare(i, 2, "<?") == 0) {
            i = x.find("?>", i) + 2;
        } else if (x.compare(i, 2, "</") == 0) {
            const std::size_t gt = x.find('>', i);
            REQUIRE(x.substr(i + 2, gt - i - 2) == open.back()->name);
            open.back()->text = trim(open.back()->text);
            open.pop_back();
            i = gt + 1;
        } else {
            auto n = std::make_unique<Node>();
            std::size_t j = i + 1;
            while (j < x.size() && !std::isspace(static_cast<unsigned char>(x[j])) && x[j] != '>' && x[j] != '/') ++j;
            n->name = x.substr(i + 1, j - i - 1);
            for (;;) {
                while (std::isspace(static_cast<unsigned char>(x[j]))) ++j;
                if (x[j] == '>' || x[j] == '/') break;
                const std::size_t eq = x.find('=', j);
                const std::string key = trim(x.substr(j, eq - j));
                const char quote = x[eq + 1];
                const std::size_t close = x.find(quote, eq + 2);
                n->attributes.emplace_back(key, decode_entities(x.substr(eq + 2, close - eq - 2)));
                j = close + 1;
            }
            Node* raw = n.get();
            open.back()->children.push_back(std::move(n));
            if (x[j] == '/') {
                i = j + 2;
            } else {
                open.push_back(raw);
                i = j + 1;
            }
        }
    }
    REQUIRE(open.size() == 1);
    return doc;
}

std::string read(const fs::path& p) { return slface_test::slurp(p); }

void write(const fs::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::binary);
    out << text;
}

std::string joined(const std::vector<std::string>& lines) {
    std::string s;
    for (const auto& l : lines) s += l + "\n";
    return s;
}

// Same name, attributes (and their order), text and, recursively, children: identical.
bool identical(const Node& a, const Node& b) {
    if (a.name != b.name || a.attributes != b.attributes || a.text != b.text || a.children.size() != b.children.size())
        return false;
    for (std::size_t i = 0; i < a.children.size(); ++i)
        if (!identical(*a.children[i], *b.children[i])) return false;
    return true;
}

// Every node of `original` is in `merged` at the same place: the children of each original node
// appear, in order, among the merged node's children (which may have more: what was added, which
// goes to `added`). The one text allowed to differ is lastUsedAnnotationId's.
struct Containment {
    std::vector<std::string> problems;
    std::vector<const Node*> added;
    std::size_t compared = 0;

    void walk(const Node& o, const Node& m, const std::string& path) {
        ++compared;
        if (o.name != m.name) problems.push_back(path + ": " + o.name + " became " + m.name);
        if (o.attributes != m.attributes) problems.push_back(path + ": attributes changed");
        const bool last_used = o.name == "PROPERTY" && o.attribute("NAME") == "lastUsedAnnotationId";
        if (o.text != m.text && !last_used) problems.push_back(path + ": text \"" + o.text + "\" became \"" + m.text + "\"");
        std::size_t j = 0;
        for (std::size_t i = 0; i < o.children.size(); ++i) {
            const Node& oc = *o.children[i];
            // The next merged child that is the same node: same name and attributes (an ID names it).
            std::size_t k = j;
            while (k < m.children.size() && !(m.children[k]->name == oc.name && m.children[k]->attributes == oc.attributes)) ++k;
            if (k == m.children.size()) {
                problems.push_back(path + "/" + oc.name + "[" + std::to_string(i) + "]: missing from the merged file");
                continue;
            }
            for (; j < k; ++j) added.push_back(m.children[j].get());
            walk(oc, *m.children[k], path + "/" + oc.name);
            j = k + 1;
        }
        for (; j < m.children.size(); ++j) added.push_back(m.children[j].get());
    }
};

// A track with turns, a nod, a tilt and a gap, 3 s at 25 fps (as in elan.test.cpp).
Track sample_track(const std::string& video_path) {
    Track t;
    t.video.path = video_path;
    t.video.fps = 25.0;
    for (int i = 0; i < 75; ++i) {
        TrackFrame f;
        f.index = i;
        f.time_ms = i * 40.0;
        if (!(i >= 30 && i < 35)) {
            HeadPose p;
            p.yaw = i < 15 ? 0.0 : (i < 30 ? 25.0 : (i < 50 ? -25.0 : 0.0));
            p.pitch = (i >= 55 && i < 65) ? 15.0 : 0.0;
            p.roll = i < 40 ? 12.0 : -12.0;
            f.box = Box{100, 80, 120, 120};
            f.pose = p;
            f.smoothed = p;
        }
        t.frames.push_back(f);
    }
    t.duration_ms = 75 * 40.0;
    analyze_track(t);  // what the pipeline does at the end of every video
    return t;
}

void require_schema_valid(const fs::path& file) {
    const std::string shared = slface_test::shared_dir();
    if (shared.empty()) {
        WARN("../shared not found: " << file << " checked by check_eaf only, not by the EAF 3.0 schema");
        return;
    }
    const std::string log = file.string() + ".xmllint.log";
    const int rc = std::system(("xmllint --noout --schema '" + shared + "/schemas/EAFv3.0.xsd' '" + file.string() + "' > '" +
                                log + "' 2>&1")
                                   .c_str());
    INFO(read(log));
    REQUIRE(rc == 0);
    fs::remove(log);
}

void require_check_eaf(const fs::path& file) {
    const auto problems = check_eaf(file.string());
    INFO(file << ":\n" << joined(problems));
    REQUIRE(problems.empty());
}

// The original's lines appear, in order, in the merged text: the bytes of what was there are kept
// (except the one line of lastUsedAnnotationId).
std::size_t lines_kept(const std::string& original, const std::string& merged, std::size_t* total) {
    std::vector<std::string> o, m;
    std::istringstream a(original), b(merged);
    for (std::string l; std::getline(a, l);) o.push_back(l);
    for (std::string l; std::getline(b, l);) m.push_back(l);
    std::size_t j = 0, kept = 0;
    for (const auto& line : o) {
        std::size_t k = j;
        while (k < m.size() && m[k] != line) ++k;
        if (k < m.size()) {
            ++kept;
            j = k + 1;
        }
    }
    *total = o.size();
    return kept;
}

std::vector<std::string> ids_of(const std::vector<const Node*>& nodes, const std::string& element, const std::string& attribute) {
    std::vector<std::string> out;
    for (const Node* n : nodes)
        if (n->name == element) out.push_back(n->attribute(attribute));
    return out;
}

ErrorCode code_of(const std::function<void()>& f, std::string* message = nullptr) {
    try {
        f();
    } catch (const Error& e) {
        if (message) *message = e.what();
        return e.code();
    }
    return ErrorCode::internal;
}

// Checks that `merged` holds all of `original_path`'s content and that what was added is ours.
void require_contains_original(const std::string& original_text, const fs::path& merged, const EafDocument& added) {
    const auto o = parse_xml(original_text);
    const auto m = parse_xml(read(merged));
    Containment c;
    c.walk(*o, *m, "");
    INFO(joined(c.problems));
    CHECK(c.problems.empty());
    CHECK(c.compared > 10);
    std::set<std::string> our_tiers;
    for (const auto& t : added.tiers) our_tiers.insert(t.id);
    std::set<std::string> allowed{"TIER", "TIME_SLOT", "LINGUISTIC_TYPE", "CONTROLLED_VOCABULARY", "LANGUAGE",
                                  "PROPERTY", "MEDIA_DESCRIPTOR", "LINKED_FILE_DESCRIPTOR"};
    for (const Node* n : c.added) {
        INFO("added " << n->name);
        CHECK(allowed.count(n->name) == 1);
        if (n->name == "TIER") CHECK(our_tiers.count(n->attribute("TIER_ID")) == 1);
        // Our tiers' digests, and the run's own properties (track_document's slface:frames-decoded, ...).
        if (n->name == "PROPERTY")
            CHECK((n->attribute("NAME").rfind("slface:tier-digest:", 0) == 0 || added.properties.count(n->attribute("NAME")) == 1));
    }
    CHECK(ids_of(c.added, "TIER", "TIER_ID").size() == added.tiers.size());
}

EafDocument head_pose_with_links(const fs::path& dir, const std::string& eaf_name) {
    const Track track = sample_track((dir / "franck.mp4").string());
    EafDocument doc = head_pose_document(track);
    doc.linked_files = write_time_series_files(head_pose_time_series(track), (dir / eaf_name).string(), true);
    return doc;
}

}  // namespace

TEST_CASE("read_eaf: ELAN's sample, every tier with its times", "[eaf_read]") {
    const std::string shared = slface_test::shared_dir();
    if (shared.empty()) {
        WARN("../shared not found: the ELAN sample cannot be read");
        return;
    }
    const std::string path = shared + "/elan/elan-sample-3.0.eaf";
    const EafContents eaf = read_eaf(path);
    const auto xml = parse_xml(read(path));
    const Node& root = *xml->child("ANNOTATION_DOCUMENT");

    // Tiers and annotation counts, as the file has them.
    std::vector<std::string> tier_ids;
    std::map<std::string, std::size_t> counts;
    std::map<std::string, std::string> slot_value;
    for (const auto& ts : root.child("TIME_ORDER")->children) slot_value[ts->attribute("TIME_SLOT_ID")] = ts->attribute("TIME_VALUE");
    std::size_t checked_times = 0;
    for (const auto& t : root.children) {
        if (t->name != "TIER") continue;
        tier_ids.push_back(t->attribute("TIER_ID"));
        const EafReadTier* read_tier = eaf.tier(t->attribute("TIER_ID"));
        REQUIRE(read_tier != nullptr);
        std::size_t k = 0;
        for (const auto& ann : t->children) {
            const Node& a = *ann->children.at(0);
            REQUIRE(k < read_tier->annotations.size());
            const EafAnnotation& r = read_tier->annotations[k++];
            CHECK(r.id == a.attribute("ANNOTATION_ID"));
            CHECK(r.value == a.child("ANNOTATION_VALUE")->text);
            CHECK(r.end_ms > r.start_ms);
            if (a.name == "ALIGNABLE_ANNOTATION") {
                const std::string v1 = slot_value[a.attribute("TIME_SLOT_REF1")], v2 = slot_value[a.attribute("TIME_SLOT_REF2")];
                if (!v1.empty()) CHECK(r.start_ms == Approx(std::stod(v1)));
                if (!v2.empty()) CHECK(r.end_ms == Approx(std::stod(v2)));
                CHECK(r.interpolated == (v1.empty() || v2.empty()));
                ++checked_times;
            } else {
                CHECK(r.parent_id == a.attribute("ANNOTATION_REF"));
            }
        }
        counts[t->attribute("TIER_ID")] = k;
        CHECK(read_tier->annotations.size() == k);
    }
    REQUIRE(eaf.tiers.size() == tier_ids.size());
    for (std::size_t i = 0; i < tier_ids.size(); ++i) CHECK(eaf.tiers[i].id == tier_ids[i]);
    CHECK(checked_times > 1000);

    // Dependent tiers lie within their parents: a time subdivision's children fill the parent,
    // a symbolic subdivision splits it evenly, an association has the parent's interval.
    const EafReadTier* text = eaf.tier("text");
    const EafReadTier* timesub = eaf.tier("words-timesub");
    const EafReadTier* symsub = eaf.tier("words-symsub");
    const EafReadTier* pos = eaf.tier("words-pos");
    REQUIRE(text);
    REQUIRE(timesub);
    REQUIRE(symsub);
    REQUIRE(pos);
    CHECK(timesub->constraint == "Time_Subdivision");
    CHECK(symsub->constraint == "Symbolic_Subdivision");
    CHECK(pos->vocabulary_id == "POS");
    CHECK(pos->parent_id == "words-symsub");
    const auto& first = text->annotations.front();
    double covered = 0.0;
    for (const auto& w : timesub->annotations)
        if (w.start_ms >= first.start_ms && w.end_ms <= first.end_ms) covered += w.end_ms - w.start_ms;
    CHECK(covered == Approx(first.end_ms - first.start_ms));
    std::map<std::string, const EafAnnotation*> symsub_by_id;
    for (const auto& w : symsub->annotations) symsub_by_id[w.id] = &w;
    std::vector<const EafAnnotation*> words_of_first;
    for (const auto& w : symsub->annotations)
        if (w.parent_id == first.id) words_of_first.push_back(&w);
    REQUIRE(words_of_first.size() > 1);
    for (const auto* w : words_of_first)
        CHECK(w->end_ms - w->start_ms == Approx((first.end_ms - first.start_ms) / static_cast<double>(words_of_first.size())));
    for (const auto& p : pos->annotations) {
        const auto parent = symsub_by_id.find(p.parent_id);
        REQUIRE(parent != symsub_by_id.end());
        CHECK(p.start_ms == parent->second->start_ms);
        CHECK(p.end_ms == parent->second->end_ms);
    }

    // Vocabularies, media, links.
    const ControlledVocabulary* posv = eaf.vocabulary("POS");
    REQUIRE(posv);
    REQUIRE(posv->entries.size() == 3);
    CHECK(posv->entries[0].value == "v");
    CHECK(posv->entries[0].description == "verb");
    CHECK(posv->entries[2].id == "cveid6");
    REQUIRE(eaf.vocabulary("Contact 2011"));
    CHECK(eaf.vocabulary("Contact 2011")->external_ref == "er5");
    REQUIRE(eaf.media.size() == 1);
    CHECK(eaf.media[0].mime_type == "audio/x-wav");
    CHECK(eaf.media[0].path == "/Users/Shared/MPI/DemoMaterial/yele/r03_v20_s5.wav");
    REQUIRE(eaf.linked_files.size() == 2);
    CHECK(eaf.linked_files[1].mime_type == "text/xml");
    CHECK(eaf.properties.at("lastUsedAnnotationId") == "8778");
}

TEST_CASE("merge into ELAN's sample: every original node kept, valid, backed up", "[eaf_merge]") {
    const std::string shared = slface_test::shared_dir();
    if (shared.empty()) {
        WARN("../shared not found: the merge into the ELAN sample cannot be tested");
        return;
    }
    const auto dir = slface_test::scratch_dir("eaf_merge_sample");
    const fs::path eaf = dir / "linguist.eaf";
    fs::copy_file(shared + "/elan/elan-sample-3.0.eaf", eaf);
    const std::string original = read(eaf);
    const EafDocument doc = head_pose_with_links(dir, "linguist.eaf");
    std::size_t ours = 0;
    for (const auto& t : doc.tiers) ours += t.segments.size();
    REQUIRE(ours > 5);

    const MergeResult r = merge_eaf(eaf.string(), doc, eaf.string());
    CHECK(r.added_tiers == std::vector<std::string>{"HeadYaw", "HeadPitch", "HeadRoll"});
    CHECK(r.replaced_tiers.empty());
    CHECK(r.annotations_added == ours);
    CHECK(r.media_added);  // the sample names a .wav elsewhere
    REQUIRE(r.backup_path == eaf.string() + ".bak");
    CHECK(read(r.backup_path) == original);

    require_check_eaf(eaf);
    require_schema_valid(eaf);
    require_contains_original(original, eaf, doc);
    std::size_t total = 0;
    const std::size_t kept = lines_kept(original, read(eaf), &total);
    CHECK(kept == total - 1);  // only lastUsedAnnotationId's line differs

    // What was added reads back as written, with fresh IDs.
    const EafContents merged = read_eaf(eaf.string());
    CHECK(merged.properties.at("lastUsedAnnotationId") == std::to_string(8778 + ours));
    for (const auto& t : doc.tiers) {
        const EafReadTier* back = merged.tier(t.id);
        REQUIRE(back);
        CHECK(back->annotator == eaf_slface_annotator);
        REQUIRE(back->annotations.size() == t.segments.size());
        for (std::size_t i = 0; i < t.segments.size(); ++i) {
            CHECK(back->annotations[i].start_ms == Approx(t.segments[i].start_ms).margin(0.5));
            CHECK(back->annotations[i].end_ms == Approx(t.segments[i].end_ms).margin(0.5));
            CHECK(back->annotations[i].value == t.segments[i].value);
            CHECK(std::stol(back->annotations[i].id.substr(1)) > 8778);
        }
    }
    CHECK(merged.tiers.size() == 9);
    REQUIRE(merged.media.size() == 2);
    CHECK(merged.media[0].mime_type == "audio/x-wav");  // theirs stays first (ELAN's master media)
    REQUIRE(merged.linked_files.size() == 4);
    CHECK(merged.linked_files[2].path == (dir / "linguist_timeseries.csv").string());
    CHECK(merged.linked_files[3].path == (dir / "linguist_tsconf.xml").string());

    SECTION("merging again: refused, then replaced when asked, with a second backup") {
        const std::string once = read(eaf);
        std::string message;
        CHECK(code_of([&] { merge_eaf(eaf.string(), doc, eaf.string()); }, &message) == ErrorCode::exists);
        CHECK(message.find("tier \"HeadYaw\" already exists") != std::string::npos);
        CHECK(read(eaf) == once);
        CHECK_FALSE(fs::exists(eaf.string() + ".bak.1"));

        MergeOptions replace;
        replace.on_clash = TierClash::replace_ours;
        const MergeResult again = merge_eaf(eaf.string(), doc, eaf.string(), replace);
        CHECK(again.replaced_tiers == std::vector<std::string>{"HeadYaw", "HeadPitch", "HeadRoll"});
        CHECK(again.added_tiers.empty());
        CHECK_FALSE(again.media_added);  // ours is there now
        CHECK(again.backup_path == eaf.string() + ".bak.1");
        CHECK(read(eaf.string() + ".bak") == original);
        CHECK(read(eaf.string() + ".bak.1") == once);
        require_check_eaf(eaf);
        require_schema_valid(eaf);
        require_contains_original(original, eaf, doc);
        const std::string twice = read(eaf);
        // No duplicates: the old tiers, slots, types, vocabularies and digests are gone.
        const auto count = [](const std::string& text, const std::string& what) {
            std::size_t n = 0;
            for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
            return n;
        };
        CHECK(count(twice, "TIER_ID=\"HeadYaw\"") == 1);
        CHECK(count(twice, "CV_ID=\"HeadYawDirection") == 1);
        CHECK(count(twice, "LINGUISTIC_TYPE_ID=\"HeadYawDirection") == 1);
        CHECK(count(twice, "slface:tier-digest:HeadYaw") == 1);
        CHECK(count(twice, "<TIME_SLOT ") == count(once, "<TIME_SLOT "));
        CHECK(count(twice, "<TIME_SLOT ") > count(original, "<TIME_SLOT "));
        CHECK(count(twice, "<MEDIA_DESCRIPTOR ") == 2);
        CHECK(count(twice, "<LINKED_FILE_DESCRIPTOR ") == 4);
        CHECK(twice.size() == once.size());
    }

    SECTION("a tier edited since we wrote it, or a linguist's tier, is never replaced") {
        const std::string once = read(eaf);
        MergeOptions replace;
        replace.on_clash = TierClash::replace_ours;
        // A linguist changes one of our values in ELAN.
        const auto at = once.find(">frontal</ANNOTATION_VALUE>");
        REQUIRE(at != std::string::npos);
        std::string edited = once;
        edited.replace(at, std::string(">frontal<").size(), ">right<");
        write(eaf, edited);
        std::string message;
        CHECK(code_of([&] { merge_eaf(eaf.string(), doc, eaf.string(), replace); }, &message) == ErrorCode::exists);
        CHECK(message.find("edited since libslface wrote it") != std::string::npos);
        CHECK(read(eaf) == edited);

        EafDocument theirs;
        theirs.tiers = {{"gestures", "", {{0, 100, "x"}}}};
        CHECK(code_of([&] { merge_eaf(eaf.string(), theirs, eaf.string(), replace); }, &message) == ErrorCode::exists);
        CHECK(message.find("not written by libslface") != std::string::npos);
        theirs.tiers = {{"text", "", {{0, 100, "x"}}}};
        CHECK(code_of([&] { merge_eaf(eaf.string(), theirs, eaf.string(), replace); }, &message) == ErrorCode::exists);
        CHECK(read(eaf) == edited);
        CHECK_FALSE(fs::exists(eaf.string() + ".bak.1"));
    }
}

TEST_CASE("merge into a file written by write_eaf (no ../shared needed)", "[eaf_merge]") {
    const auto dir = slface_test::scratch_dir("eaf_merge_ours");
    // A "linguist's" file: their own tiers, one vocabulary sharing our ID with other content.
    EafDocument theirs;
    theirs.media_path = (dir / "franck.mp4").string();
    theirs.author = "J. Linguist";
    theirs.vocabularies = {{"HeadYawDirection", "my own idea of yaw", {{"l", "left"}, {"r", "right"}}},
                           {"Gloss", "glosses", {{"HOUSE", "house"}, {"TREE", "tree"}}}};
    theirs.tiers = {{"Gloss-RH", "Gloss", {{100, 900, "HOUSE"}, {1200, 2000, "TREE"}}, "J. Linguist"},
                    {"Notes", "", {{0, 3000, "a note with <markup> & \"quotes\""}}, "J. Linguist"},
                    {"YawByHand", "HeadYawDirection", {{500, 800, "l"}}, "J. Linguist"}};
    const fs::path base = dir / "theirs.eaf";
    write_eaf(theirs, base.string());
    const std::string original = read(base);
    require_check_eaf(base);

    const EafDocument doc = head_pose_with_links(dir, "merged.eaf");
    const fs::path out = dir / "merged.eaf";
    const MergeResult r = merge_eaf(base.string(), doc, out.string());
    CHECK(r.backup_path.empty());
    CHECK_FALSE(r.media_added);  // the same video
    CHECK(read(base) == original);
    require_check_eaf(out);
    require_schema_valid(out);
    require_contains_original(original, out, doc);

    const EafContents merged = read_eaf(out.string());
    REQUIRE(merged.tiers.size() == 6);
    // Their vocabulary kept its ID; ours, different, was renamed; their tier still uses theirs.
    REQUIRE(merged.vocabulary("HeadYawDirection"));
    CHECK(merged.vocabulary("HeadYawDirection")->description == "my own idea of yaw");
    REQUIRE(merged.vocabulary("HeadYawDirection-2"));
    CHECK(merged.vocabulary("HeadYawDirection-2")->entries.size() == 3);
    CHECK(merged.tier("YawByHand")->vocabulary_id == "HeadYawDirection");
    CHECK(merged.tier("HeadYaw")->vocabulary_id == "HeadYawDirection-2");
    CHECK(merged.tier("HeadPitch")->vocabulary_id == "HeadPitchDirection");
    CHECK(merged.tier("Notes")->annotations.at(0).value == "a note with <markup> & \"quotes\"");
    CHECK(merged.media.size() == 1);
    // IDs: annotations after theirs (a1..a4), no slot ID twice.
    std::set<std::string> ids;
    std::size_t annotations = 0;
    for (const auto& t : merged.tiers)
        for (const auto& a : t.annotations) {
            ids.insert(a.id);
            ++annotations;
        }
    CHECK(ids.size() == annotations);
    CHECK(merged.properties.at("lastUsedAnnotationId") == std::to_string(annotations));
    // Reading back our own tiers gives the segments we wrote.
    for (const auto& t : doc.tiers) {
        REQUIRE(merged.tier(t.id));
        const auto segments = merged.tier(t.id)->segments();
        REQUIRE(segments.size() == t.segments.size());
        for (std::size_t i = 0; i < segments.size(); ++i) {
            CHECK(segments[i].value == t.segments[i].value);
            CHECK(segments[i].start_ms == Approx(t.segments[i].start_ms).margin(0.5));
            CHECK(segments[i].end_ms == Approx(t.segments[i].end_ms).margin(0.5));
        }
    }

    // out_path exists: refused without overwrite, nothing changes; allowed with it.
    const std::string merged_text = read(out);
    CHECK(code_of([&] { merge_eaf(base.string(), doc, out.string()); }) == ErrorCode::exists);
    CHECK(read(out) == merged_text);
    MergeOptions overwrite;
    overwrite.overwrite = true;
    merge_eaf(base.string(), doc, out.string(), overwrite);
    require_check_eaf(out);

    // In place, twice with replace_ours: backups .bak and .bak.1, the tiers replaced.
    MergeOptions replace;
    replace.on_clash = TierClash::replace_ours;
    CHECK(merge_eaf(out.string(), doc, out.string(), replace).backup_path == out.string() + ".bak");
    CHECK(merge_eaf(out.string(), doc, out.string(), replace).backup_path == out.string() + ".bak.1");
    require_check_eaf(out);
    require_contains_original(original, out, doc);
    CHECK(read_eaf(out.string()).tiers.size() == 6);
    // Our renamed vocabulary and its type are found again, not renamed once more.
    CHECK(read_eaf(out.string()).tier("HeadYaw")->vocabulary_id == "HeadYawDirection-2");
    CHECK(read_eaf(out.string()).tier("HeadYaw")->linguistic_type == "HeadYawDirection-2");
    CHECK(read(out).find("HeadYawDirection-3") == std::string::npos);
    // A tier that depends on one of ours keeps it from being replaced.
    std::string with_child = read(out);
    const std::string anchor = "    <LINGUISTIC_TYPE ";
    const auto at = with_child.find(anchor);
    REQUIRE(at != std::string::npos);
    with_child.insert(at, "    <TIER LINGUISTIC_TYPE_REF=\"default-lt\" PARENT_REF=\"HeadYaw\" TIER_ID=\"YawNotes\"/>\n");
    write(out, with_child);
    std::string message;
    CHECK(code_of([&] { merge_eaf(out.string(), doc, out.string(), replace); }, &message) == ErrorCode::exists);
    CHECK(message.find("depends on it") != std::string::npos);
}

TEST_CASE("read_eaf and merge_eaf: clear errors for bad inputs", "[eaf_read]") {
    const auto dir = slface_test::scratch_dir("eaf_bad_inputs");
    std::string message;
    CHECK(code_of([&] { read_eaf((dir / "missing.eaf").string()); }, &message) == ErrorCode::io);
    CHECK(message.find("missing.eaf: cannot read") != std::string::npos);

    write(dir / "broken.eaf", "<?xml version=\"1.0\"?>\n<ANNOTATION_DOCUMENT>\n  <HEADER>\n</ANNOTATION_DOCUMENT>\n");
    CHECK(code_of([&] { read_eaf((dir / "broken.eaf").string()); }, &message) == ErrorCode::decode);
    CHECK(message.find("broken.eaf:4: not well-formed XML") != std::string::npos);

    write(dir / "other.eaf", "<?xml version=\"1.0\"?>\n<html><body/></html>\n");
    CHECK(code_of([&] { read_eaf((dir / "other.eaf").string()); }, &message) == ErrorCode::decode);
    CHECK(message.find("not an EAF file") != std::string::npos);

    EafDocument doc;
    doc.tiers = {{"T", "", {{0, 100, "a"}, {100, 200, "b"}}}};
    write_eaf(doc, (dir / "good.eaf").string());
    std::string text = read(dir / "good.eaf");
    const auto at = text.find("TIME_SLOT_REF2=\"ts3\"");
    REQUIRE(at != std::string::npos);
    text.replace(at, std::string("TIME_SLOT_REF2=\"ts3\"").size(), "TIME_SLOT_REF2=\"ts9\"");
    write(dir / "dangling.eaf", text);
    CHECK(code_of([&] { read_eaf((dir / "dangling.eaf").string()); }, &message) == ErrorCode::decode);
    CHECK(message.find("dangling.eaf:") != std::string::npos);
    CHECK(message.find("unresolved time slot \"ts9\"") != std::string::npos);

    // Merging into bad files writes nothing.
    CHECK(code_of([&] { merge_eaf((dir / "missing.eaf").string(), doc, (dir / "out.eaf").string()); }) == ErrorCode::io);
    CHECK(code_of([&] { merge_eaf((dir / "broken.eaf").string(), doc, (dir / "out.eaf").string()); }) == ErrorCode::decode);
    CHECK(code_of([&] { merge_eaf((dir / "other.eaf").string(), doc, (dir / "out.eaf").string()); }) == ErrorCode::decode);
    write(dir / "latin1.eaf", "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n<ANNOTATION_DOCUMENT/>\n");
    CHECK(code_of([&] { merge_eaf((dir / "latin1.eaf").string(), doc, (dir / "out.eaf").string()); }, &message) ==
          ErrorCode::decode);
    CHECK(message.find("only UTF-8") != std::string::npos);
    EafDocument invalid;
    invalid.tiers = {{"X", "nope", {}}};
    CHECK(code_of([&] { merge_eaf((dir / "good.eaf").string(), invalid, (dir / "out.eaf").string()); }) ==
          ErrorCode::invalid_argument);
    CHECK_FALSE(fs::exists(dir / "out.eaf"));
    CHECK_FALSE(fs::exists(dir / "good.eaf.bak"));
}

TEST_CASE("frame labels from facial-state tiers", "[eaf_read]") {
    const auto dir = slface_test::scratch_dir("eaf_frame_labels");
    EafDocument doc;
    doc.tiers = {
        {"Eyes", "", {{0, 200, "open"}, {200, 330, "closed"}, {500, 1000, "Squint "}}},
        {"Eyebrows", "", {{0, 400, "raised"}, {400, 800, ""} /* empty: written, no label */}},
        {"MouthVertical", "", {{100, 300, "yawning"}}},
    };
    // An empty value is dropped by write_eaf only when its span rounds to nothing; keep it.
    write_eaf(doc, (dir / "states.eaf").string());
    const EafContents eaf = read_eaf((dir / "states.eaf").string());

    // 25 fps: frame k over [40k, 40k + 40), midpoint 40k + 20.
    std::vector<double> times;
    for (int k = 0; k < 25; ++k) times.push_back(40.0 * k);
    const auto values = frame_values(*eaf.tier("Eyes"), times);
    REQUIRE(values.size() == 25);
    CHECK(values[0] == std::optional<std::string>("open"));
    CHECK(values[4] == std::optional<std::string>("open"));     // mid 180
    CHECK(values[5] == std::optional<std::string>("closed"));   // mid 220
    CHECK(values[7] == std::optional<std::string>("closed"));   // mid 300 < 330
    CHECK_FALSE(values[8].has_value());                          // mid 340: a gap
    CHECK_FALSE(values[11].has_value());                         // mid 460
    CHECK(values[12] == std::optional<std::string>("Squint "));  // mid 500 = start (inclusive)
    CHECK(values[24] == std::optional<std::string>("Squint "));  // the last frame lasts 40 ms too

    FacialStateLabelOptions tolerant;  // MouthVertical holds "yawning", no Table 4 label (below)
    tolerant.unknown_is_error = false;
    const FacialStateLabels labels = facial_state_labels(eaf, times, tolerant);
    CHECK(labels.tier_found[0]);
    CHECK(labels.tier_found[1]);
    CHECK_FALSE(labels.tier_found[3]);  // no MouthHorizontal tier
    const auto& eye = labels.labels[static_cast<int>(FacialElement::eye)];
    CHECK(eye[0] == std::optional<int>(2));
    CHECK(eye[5] == std::optional<int>(0));
    CHECK(eye[12] == std::optional<int>(1));  // "Squint " after trimming and case folding
    const auto& brow = labels.labels[static_cast<int>(FacialElement::eyebrow)];
    CHECK(brow[0] == std::optional<int>(2));
    CHECK_FALSE(brow[12].has_value());  // the empty annotation
    CHECK(std::none_of(labels.labels[3].begin(), labels.labels[3].end(), [](const auto& v) { return v.has_value(); }));

    // "yawning" is no Table 4 label: an error naming it, or no label when asked.
    FacialStateLabelOptions strict;
    std::string message;
    CHECK(code_of([&] { facial_state_labels(eaf, times, strict); }, &message) == ErrorCode::invalid_argument);
    CHECK(message.find("\"MouthVertical\"") != std::string::npos);
    CHECK(message.find("\"yawning\"") != std::string::npos);
    FacialStateLabelOptions lenient;
    lenient.unknown_is_error = false;
    lenient.value_maps[static_cast<int>(FacialElement::eye)] = {{"open", 1}, {"closed", 0}};  // the absolute labels
    lenient.last_frame_end_ms = 960.0;
    const auto l2 = facial_state_labels(eaf, times, lenient);
    CHECK(l2.labels[2][3] == std::nullopt);
    CHECK(l2.labels[1][0] == std::optional<int>(1));
    CHECK(l2.labels[1][12] == std::nullopt);  // squint not mapped
    // Configurable tier names.
    FacialStateLabelOptions renamed;
    renamed.tiers[static_cast<int>(FacialElement::eye)] = "Eyebrows";
    renamed.value_maps[static_cast<int>(FacialElement::eye)] = {{"raised", 7}};
    renamed.unknown_is_error = false;
    CHECK(facial_state_labels(eaf, times, renamed).labels[1][0] == std::optional<int>(7));

    // Degenerate inputs.
    CHECK(frame_values(*eaf.tier("Eyes"), {}).empty());
    CHECK(frame_values(*eaf.tier("Eyes"), {100.0}) == std::vector<std::optional<std::string>>{std::string("open")});
    CHECK(code_of([&] { frame_values(*eaf.tier("Eyes"), {0.0, 80.0, 40.0}); }) == ErrorCode::invalid_argument);
    CHECK(table4_labels(FacialElement::eye).at("wide") == 3);
    CHECK(table4_labels(FacialElement::horizontal_mouth).at("relaxed") == 0);
}

TEST_CASE("frame labels from a real tier of ELAN's sample match a direct search", "[eaf_read]") {
    const std::string shared = slface_test::shared_dir();
    if (shared.empty()) {
        WARN("../shared not found");
        return;
    }
    const EafContents eaf = read_eaf(shared + "/elan/elan-sample-3.0.eaf");
    const EafReadTier* gestures = eaf.tier("gestures");
    REQUIRE(gestures);
    std::vector<double> times;
    for (int k = 0; k < 2000; ++k) times.push_back(k * 40.0);
    FrameLabelOptions o;
    o.value_map = {{"prep", 0}, {"hold", 1}, {"stroke", 2}, {"retr", 3}};
    const auto labels = frame_labels(*gestures, times, o);
    std::size_t labelled = 0;
    for (std::size_t k = 0; k < times.size(); ++k) {
        const double mid = times[k] + 20.0;
        std::optional<int> expected;
        for (const auto& a : gestures->annotations)
            if (a.start_ms <= mid && mid < a.end_ms && !a.value.empty()) expected = o.value_map.at(a.value);
        CHECK(labels[k] == expected);
        labelled += expected.has_value();
    }
    CHECK(labelled > 100);
}

// ---- issue 11: the Occlusion tier goes into a linguist's file, and is replaced, like our others.

namespace {

// sample_track with what covered the face: the mouth in frames 10..19, both eyes in 20..24, the
// face in 50..52 (the runs the pipeline makes of occlusion_label, written here by hand).
Track occluded_sample_track(const std::string& video) {
    Track t = sample_track(video);
    for (auto& f : t.frames) {
        if (!f.box) continue;
        Visibility v;
        const std::int64_t i = f.index;
        if (i >= 10 && i < 20) v[std::size_t(FaceRegion::mouth)].visible = 0.1f;
        if (i >= 20 && i < 25) v[std::size_t(FaceRegion::left_eye)].visible = v[std::size_t(FaceRegion::right_eye)].visible = 0.2f;
        if (i >= 50 && i < 53) v[std::size_t(FaceRegion::face)].visible = 0.0f;
        f.visibility = v;
    }
    t.occlusions = {{400, 800, "mouth"}, {800, 1000, "eyes"}, {2000, 2120, "face"}};
    return t;
}

std::size_t entries_of(const EafContents& c, const std::string& cv) {
    return c.vocabulary(cv) ? c.vocabulary(cv)->entries.size() : 0;
}

}  // namespace

TEST_CASE("the Occlusion tier merges into a linguist's file and replace_ours replaces it", "[eaf_merge]") {
    const auto dir = slface_test::scratch_dir("eaf_merge_occlusion");
    EafDocument theirs;
    theirs.media_path = (dir / "franck.mp4").string();
    theirs.author = "J. Linguist";
    // Their own "occlusion" vocabulary, other than ours: theirs keeps its ID, ours is renamed.
    theirs.vocabularies = {{"occlusion", "hands over the face, by hand", {{"hand", "a hand"}}}};
    theirs.tiers = {{"Hands", "occlusion", {{100, 900, "hand"}}, "J. Linguist"}};
    const fs::path base = dir / "theirs.eaf";
    write_eaf(theirs, base.string());
    const std::string original = read(base);

    const Track track = occluded_sample_track((dir / "franck.mp4").string());
    const EafDocument doc = track_document(track);
    const fs::path out = dir / "merged.eaf";
    const MergeResult r = merge_eaf(base.string(), doc, out.string());
    CHECK(std::count(r.added_tiers.begin(), r.added_tiers.end(), "Occlusion") == 1);
    require_check_eaf(out);
    require_schema_valid(out);
    require_contains_original(original, out, doc);
    {
        const EafContents merged = read_eaf(out.string());
        const EafReadTier* occlusion = merged.tier("Occlusion");
        REQUIRE(occlusion);
        CHECK(occlusion->vocabulary_id == "occlusion-2");
        CHECK(entries_of(merged, "occlusion-2") == occlusion_vocabulary().size());
        CHECK(merged.tier("Hands")->vocabulary_id == "occlusion");
        CHECK(entries_of(merged, "occlusion") == 1);
        const auto segments = occlusion->segments();
        REQUIRE(segments.size() == 3);
        for (std::size_t i = 0; i < 3; ++i) {
            CHECK(segments[i].value == track.occlusions[i].value);
            CHECK(segments[i].start_ms == track.occlusions[i].start_ms);
            CHECK(segments[i].end_ms == track.occlusions[i].end_ms);
        }
        for (const auto& a : occlusion->annotations) CHECK(!a.cve_ref.empty());
    }

    // Refused when it is there (the Occlusion tier too), replaced in place with replace_ours:
    // a new run's occlusions, the same one vocabulary of ours, the linguist's untouched.
    std::string message;
    EafDocument only_occlusion = doc;
    only_occlusion.tiers.erase(std::remove_if(only_occlusion.tiers.begin(), only_occlusion.tiers.end(),
                                              [](const EafTier& t) { return t.id != "Occlusion"; }),
                               only_occlusion.tiers.end());
    CHECK(code_of([&] { merge_eaf(out.string(), only_occlusion, out.string()); }, &message) == ErrorCode::exists);
    CHECK(message.find("Occlusion") != std::string::npos);
    Track again = track;
    again.occlusions = {{1000, 1200, "mouth + left eye"}};
    const EafDocument replacing = track_document(again);
    MergeOptions replace;
    replace.on_clash = TierClash::replace_ours;
    const MergeResult replaced = merge_eaf(out.string(), replacing, out.string(), replace);
    CHECK(std::count(replaced.replaced_tiers.begin(), replaced.replaced_tiers.end(), "Occlusion") == 1);
    require_check_eaf(out);
    require_schema_valid(out);
    require_contains_original(original, out, replacing);
    const EafContents after = read_eaf(out.string());
    REQUIRE(after.tier("Occlusion"));
    const auto segments = after.tier("Occlusion")->segments();
    REQUIRE(segments.size() == 1);
    CHECK(segments[0].value == "mouth + left eye");
    CHECK(after.tier("Occlusion")->vocabulary_id == "occlusion-2");
    CHECK(!after.vocabulary("occlusion-3"));
    CHECK(after.tier("Hands")->annotations.size() == 1);

    // Edited since (a value changed by hand): no longer ours to replace.
    std::string edited = read(out);
    const auto at = edited.find(">mouth + left eye<");
    REQUIRE(at != std::string::npos);
    edited.replace(at, 18, ">mouth + right eye<");
    write(out, edited);
    CHECK(code_of([&] { merge_eaf(out.string(), replacing, out.string(), replace); }, &message) == ErrorCode::exists);
    CHECK(message.find("edited since libslface wrote it") != std::string::npos);
    CHECK(read(out) == edited);
}
