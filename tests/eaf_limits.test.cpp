// Bounded work and robustness of reading, checking and merging .eaf files: hostile but
// well-formed inputs (deep nesting, huge files, long chains of references and tiers, IDs at the
// end of their range) are read or refused quickly and clearly, and a merge writes the input plus
// what it adds. Every file is generated here.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <climits>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "slface/io/eaf.hpp"
#include "test_support.hpp"

using namespace slface;
namespace fs = std::filesystem;

namespace {

void write(const fs::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::binary);
    out << text;
}

std::string read(const fs::path& p) { return slface_test::slurp(p); }

struct Outcome {
    bool threw = false;
    ErrorCode code = ErrorCode::internal;
    std::string message;
    double seconds = 0.0;
};

Outcome run(const std::function<void()>& f) {
    Outcome o;
    const auto t0 = std::chrono::steady_clock::now();
    try {
        f();
    } catch (const Error& e) {
        o.threw = true;
        o.code = e.code();
        o.message = e.what();
    }
    o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return o;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// An EAF with HEADER (given properties), TIME_ORDER (given slots), tiers, types and constraints;
// laid out as ELAN does (four spaces).
struct EafText {
    std::string properties = "        <PROPERTY NAME=\"lastUsedAnnotationId\">0</PROPERTY>\n";
    std::string slots;
    std::string tiers;
    std::string types = "    <LINGUISTIC_TYPE GRAPHIC_REFERENCES=\"false\" LINGUISTIC_TYPE_ID=\"default-lt\" TIME_ALIGNABLE=\"true\"/>\n";
    std::string extra;  // after the constraints

    std::string str() const {
        return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
               "<ANNOTATION_DOCUMENT AUTHOR=\"\" DATE=\"2024-01-01T00:00:00+00:00\" FORMAT=\"3.0\" VERSION=\"3.0\">\n"
               "    <HEADER MEDIA_FILE=\"\" TIME_UNITS=\"milliseconds\">\n" +
               properties + "    </HEADER>\n    <TIME_ORDER>\n" + slots + "    </TIME_ORDER>\n" + tiers + types +
               "    <CONSTRAINT DESCRIPTION=\"Symbolic subdivision\" STEREOTYPE=\"Symbolic_Subdivision\"/>\n"
               "    <CONSTRAINT DESCRIPTION=\"1-1 association\" STEREOTYPE=\"Symbolic_Association\"/>\n"
               "    <CONSTRAINT DESCRIPTION=\"Time subdivision\" STEREOTYPE=\"Time_Subdivision\"/>\n" +
               extra + "</ANNOTATION_DOCUMENT>\n";
    }
};

std::string slot(const std::string& id, long long t) {
    return "        <TIME_SLOT TIME_SLOT_ID=\"" + id + "\" TIME_VALUE=\"" + std::to_string(t) + "\"/>\n";
}
std::string slot(const std::string& id) { return "        <TIME_SLOT TIME_SLOT_ID=\"" + id + "\"/>\n"; }

std::string alignable(const std::string& id, const std::string& ts1, const std::string& ts2, const std::string& value) {
    return "        <ANNOTATION>\n            <ALIGNABLE_ANNOTATION ANNOTATION_ID=\"" + id + "\" TIME_SLOT_REF1=\"" + ts1 +
           "\" TIME_SLOT_REF2=\"" + ts2 + "\">\n                <ANNOTATION_VALUE>" + value +
           "</ANNOTATION_VALUE>\n            </ALIGNABLE_ANNOTATION>\n        </ANNOTATION>\n";
}

std::string reference(const std::string& id, const std::string& parent, const std::string& previous, const std::string& value) {
    return "        <ANNOTATION>\n            <REF_ANNOTATION ANNOTATION_ID=\"" + id + "\" ANNOTATION_REF=\"" + parent + "\"" +
           (previous.empty() ? std::string() : " PREVIOUS_ANNOTATION=\"" + previous + "\"") +
           ">\n                <ANNOTATION_VALUE>" + value + "</ANNOTATION_VALUE>\n            </REF_ANNOTATION>\n        </ANNOTATION>\n";
}

std::string tier(const std::string& id, const std::string& type, const std::string& parent, const std::string& body) {
    return "    <TIER LINGUISTIC_TYPE_REF=\"" + type + "\"" + (parent.empty() ? std::string() : " PARENT_REF=\"" + parent + "\"") +
           " TIER_ID=\"" + id + "\">\n" + body + "    </TIER>\n";
}

// A linguist's small file: one tier "utt" with one annotation a1 over [0, 100000).
EafText small_file() {
    EafText e;
    e.properties = "        <PROPERTY NAME=\"lastUsedAnnotationId\">1</PROPERTY>\n";
    e.slots = slot("ts1", 0) + slot("ts2", 100000);
    e.tiers = tier("utt", "default-lt", "", alignable("a1", "ts1", "ts2", "u"));
    return e;
}

EafDocument our_tiers() {
    EafDocument doc;
    doc.tiers = {{"HeadYaw", "", {{0, 400, "left"}, {400, 900, "right"}}}, {"HeadRoll", "", {{100, 300, "tilt"}}}};
    return doc;
}

std::string deep_license(std::size_t depth) {
    std::string s = "    <LICENSE>";
    for (std::size_t i = 0; i < depth; ++i) s += "<X>";
    for (std::size_t i = 0; i < depth; ++i) s += "</X>";
    return s + "</LICENSE>\n";
}

// The annotation IDs of every tier, and whether they are unique.
std::vector<std::string> annotation_ids(const EafContents& eaf) {
    std::vector<std::string> ids;
    for (const auto& t : eaf.tiers)
        for (const auto& a : t.annotations) ids.push_back(a.id);
    return ids;
}

}  // namespace

TEST_CASE("a file nested 100,000 deep is refused quickly by every reader", "[eaf_limits]") {
    const auto dir = slface_test::scratch_dir("eaf_limits_deep");
    const fs::path deep = dir / "deep.eaf";
    // The nesting goes into the LICENSE, where any content is well-formed XML.
    std::string text = small_file().str();
    text.insert(text.find("    <HEADER"), deep_license(100000));
    write(deep, text);
    const EafDocument doc = our_tiers();

    const Outcome r = run([&] { read_eaf(deep.string()); });
    const Outcome m = run([&] { merge_eaf(deep.string(), doc, (dir / "out.eaf").string()); });
    const Outcome c = run([&] { check_merge(deep.string(), {"HeadYaw"}); });
    std::vector<std::string> problems;
    const Outcome k = run([&] { problems = check_eaf(deep.string()); });
    for (const Outcome* o : {&r, &m, &c}) {
        INFO(o->message);
        CHECK(o->threw);
        CHECK(o->code == ErrorCode::decode);
        CHECK(contains(o->message, deep.string() + ":3: elements nested deeper than 256"));
        CHECK(o->seconds < 5.0);
    }
    REQUIRE(problems.size() == 1);
    CHECK(problems[0] == "line 3: elements nested deeper than 256");  // check-eaf prints the path
    CHECK(k.seconds < 5.0);
    CHECK_FALSE(fs::exists(dir / "out.eaf"));

    // 256 levels in all are taken: the LICENSE is at level 2, so 254 X inside it.
    std::string ok = small_file().str();
    ok.insert(ok.find("    <HEADER"), deep_license(254));
    write(dir / "ok.eaf", ok);
    CHECK_NOTHROW(read_eaf((dir / "ok.eaf").string()));
    CHECK_NOTHROW(check_merge((dir / "ok.eaf").string(), {"HeadYaw"}));
    std::string over = small_file().str();
    over.insert(over.find("    <HEADER"), deep_license(255));
    write(dir / "over.eaf", over);
    CHECK(run([&] { read_eaf((dir / "over.eaf").string()); }).code == ErrorCode::decode);
}

TEST_CASE("a file larger than 512 MiB is refused before it is read", "[eaf_limits]") {
    const auto dir = slface_test::scratch_dir("eaf_limits_size");
    const fs::path big = dir / "big.eaf";
    write(big, small_file().str());
    fs::resize_file(big, (std::uintmax_t{512} << 20) + 1);  // sparse: no disk used, no time
    const EafDocument doc = our_tiers();
    for (const auto& o : {run([&] { read_eaf(big.string()); }), run([&] { merge_eaf(big.string(), doc, (dir / "o.eaf").string()); }),
                          run([&] { check_merge(big.string(), {"HeadYaw"}); })}) {
        INFO(o.message);
        CHECK(o.code == ErrorCode::decode);
        CHECK(contains(o.message, big.string() + ": 536870913 bytes, larger than the 512 MiB an EAF file may have"));
        CHECK(o.seconds < 2.0);
    }
    const auto problems = check_eaf(big.string());
    REQUIRE(problems.size() == 1);
    CHECK(problems[0] == "536870913 bytes, larger than the 512 MiB an EAF file may have");
    // A directory is not a file to read.
    const Outcome d = run([&] { read_eaf(dir.string()); });
    CHECK(d.code == ErrorCode::io);
    CHECK(contains(d.message, "cannot read"));
}

TEST_CASE("50,000 annotations chained by PREVIOUS_ANNOTATION under one parent: read and merged", "[eaf_limits]") {
    const auto dir = slface_test::scratch_dir("eaf_limits_symsub");
    const int n = 50000;
    EafText e = small_file();
    std::string body;
    // Document order is the reverse of the PREVIOUS_ANNOTATION order: the chain decides.
    for (int i = n; i >= 1; --i)
        body += reference("a" + std::to_string(i + 1), "a1", i == 1 ? "" : "a" + std::to_string(i), "w" + std::to_string(i));
    e.tiers += tier("words", "sub", "utt", body);
    e.types += "    <LINGUISTIC_TYPE CONSTRAINTS=\"Symbolic_Subdivision\" GRAPHIC_REFERENCES=\"false\" LINGUISTIC_TYPE_ID=\"sub\" "
               "TIME_ALIGNABLE=\"false\"/>\n";
    e.properties = "        <PROPERTY NAME=\"lastUsedAnnotationId\">" + std::to_string(n + 1) + "</PROPERTY>\n";
    const fs::path file = dir / "chain.eaf";
    write(file, e.str());

    EafContents eaf;
    const Outcome r = run([&] { eaf = read_eaf(file.string()); });
    INFO(r.message);
    REQUIRE_FALSE(r.threw);
    CHECK(r.seconds < 5.0);
    const EafReadTier* words = eaf.tier("words");
    REQUIRE(words);
    REQUIRE(words->annotations.size() == static_cast<std::size_t>(n));
    // words->annotations[j] is w(n - j), the (n - j)-th of the chain: [(n-j-1) * 2, (n-j) * 2) ms.
    bool all_placed = true;
    for (int j = 0; j < n; ++j) {
        const auto& a = words->annotations[static_cast<std::size_t>(j)];
        const double step = 100000.0 / n, k = n - j - 1;
        all_placed = all_placed && a.value == "w" + std::to_string(n - j) && std::abs(a.start_ms - k * step) < 1e-6 &&
                     std::abs(a.end_ms - (k + 1) * step) < 1e-6 && a.interpolated;
    }
    CHECK(all_placed);

    const fs::path out = dir / "merged.eaf";
    const Outcome m = run([&] { merge_eaf(file.string(), our_tiers(), out.string()); });
    INFO(m.message);
    REQUIRE_FALSE(m.threw);
    CHECK(m.seconds < 5.0);
    const EafContents merged = read_eaf(out.string());
    CHECK(merged.tier("words")->annotations.size() == static_cast<std::size_t>(n));
    CHECK(merged.tier("HeadYaw")->annotations.size() == 2);
    CHECK(merged.properties.at("lastUsedAnnotationId") == std::to_string(n + 4));
    CHECK(check_eaf(out.string()).empty());
}

TEST_CASE("a chain of 50,000 references and one of 4,000 tiers: linear, no recursion", "[eaf_limits]") {
    const auto dir = slface_test::scratch_dir("eaf_limits_chains");
    SECTION("each reference annotation refers to the one before it") {
        const int n = 50000;
        EafText e = small_file();
        std::string body;
        for (int i = 2; i <= n + 1; ++i) body += reference("a" + std::to_string(i), "a" + std::to_string(i - 1), "", "r");
        e.tiers += tier("refs", "assoc", "utt", body);
        e.types += "    <LINGUISTIC_TYPE CONSTRAINTS=\"Symbolic_Association\" GRAPHIC_REFERENCES=\"false\" LINGUISTIC_TYPE_ID=\"assoc\" "
                   "TIME_ALIGNABLE=\"false\"/>\n";
        write(dir / "refs.eaf", e.str());
        EafContents eaf;
        const Outcome r = run([&] { eaf = read_eaf((dir / "refs.eaf").string()); });
        INFO(r.message);
        REQUIRE_FALSE(r.threw);
        CHECK(r.seconds < 5.0);
        const auto& last = eaf.tier("refs")->annotations.back();
        CHECK(last.start_ms == 0.0);
        CHECK(last.end_ms == 100000.0);
        const Outcome m = run([&] { merge_eaf((dir / "refs.eaf").string(), our_tiers(), (dir / "out.eaf").string()); });
        INFO(m.message);
        CHECK_FALSE(m.threw);
        CHECK(m.seconds < 5.0);

        // A loop of references is an error, not a hang or a crash.
        std::string loop = e.str();
        const std::string first = "ANNOTATION_ID=\"a2\" ANNOTATION_REF=\"a1\"";
        REQUIRE(contains(loop, first));
        loop.replace(loop.find(first), first.size(), "ANNOTATION_ID=\"a2\" ANNOTATION_REF=\"a" + std::to_string(n + 1) + "\"");
        write(dir / "loop.eaf", loop);
        const Outcome l = run([&] { read_eaf((dir / "loop.eaf").string()); });
        CHECK(l.code == ErrorCode::decode);
        CHECK(contains(l.message, "annotation references form a cycle"));
    }
    SECTION("4,000 tiers, each the child of the one above, with an association each") {
        const int n = 4000;
        EafText e = small_file();
        for (int i = 1; i <= n; ++i) {
            const std::string parent = i == 1 ? "utt" : "t" + std::to_string(i - 1);
            e.tiers += tier("t" + std::to_string(i), "assoc", parent,
                            reference("a" + std::to_string(i + 1), "a" + std::to_string(i), "", "v"));
        }
        e.types += "    <LINGUISTIC_TYPE CONSTRAINTS=\"Symbolic_Association\" GRAPHIC_REFERENCES=\"false\" LINGUISTIC_TYPE_ID=\"assoc\" "
                   "TIME_ALIGNABLE=\"false\"/>\n";
        write(dir / "tiers.eaf", e.str());
        EafContents eaf;
        const Outcome r = run([&] { eaf = read_eaf((dir / "tiers.eaf").string()); });
        INFO(r.message);
        REQUIRE_FALSE(r.threw);
        CHECK(r.seconds < 5.0);
        REQUIRE(eaf.tiers.size() == static_cast<std::size_t>(n + 1));
        CHECK(eaf.tiers.back().annotations.at(0).end_ms == 100000.0);
        const Outcome c = run([&] { check_merge((dir / "tiers.eaf").string(), {"HeadYaw"}); });
        CHECK_FALSE(c.threw);
        const Outcome m = run([&] { merge_eaf((dir / "tiers.eaf").string(), our_tiers(), (dir / "out.eaf").string()); });
        INFO(m.message);
        CHECK_FALSE(m.threw);
        CHECK(m.seconds < 5.0);
        CHECK(read_eaf((dir / "out.eaf").string()).tiers.size() == static_cast<std::size_t>(n + 3));

        // A loop of parent tiers is an error.
        std::string loop = e.str();
        const std::string top = "PARENT_REF=\"utt\" TIER_ID=\"t1\"";
        REQUIRE(contains(loop, top));
        loop.replace(loop.find(top), top.size(), "PARENT_REF=\"t" + std::to_string(n) + "\" TIER_ID=\"t1\"");
        write(dir / "loop.eaf", loop);
        const Outcome l = run([&] { read_eaf((dir / "loop.eaf").string()); });
        CHECK(l.code == ErrorCode::decode);
        CHECK(contains(l.message, "its parent tiers form a cycle"));
        CHECK(l.seconds < 5.0);
    }
}

TEST_CASE("a time subdivision of 50,000 unaligned slots is spread in linear time", "[eaf_limits]") {
    const auto dir = slface_test::scratch_dir("eaf_limits_timesub");
    const int n = 50000;
    EafText e;
    e.slots = slot("ts0", 0);
    for (int i = 1; i < n; ++i) e.slots += slot("ts" + std::to_string(i));
    e.slots += slot("ts" + std::to_string(n), 100000);
    std::string body;
    for (int i = 0; i < n; ++i)
        body += alignable("a" + std::to_string(i + 1), "ts" + std::to_string(i), "ts" + std::to_string(i + 1), "p");
    e.tiers = tier("parts", "default-lt", "", body);
    write(dir / "sub.eaf", e.str());
    EafContents eaf;
    const Outcome r = run([&] { eaf = read_eaf((dir / "sub.eaf").string()); });
    INFO(r.message);
    REQUIRE_FALSE(r.threw);
    CHECK(r.seconds < 5.0);
    const auto& parts = eaf.tier("parts")->annotations;
    REQUIRE(parts.size() == static_cast<std::size_t>(n));
    CHECK(parts[12345].start_ms == Approx(12345 * 2.0));
    CHECK(parts[12345].end_ms == Approx(12346 * 2.0));
    CHECK(parts[12345].interpolated);
}

TEST_CASE("merge keeps the file's bytes and white space; output = input + what is added", "[eaf_limits]") {
    const auto dir = slface_test::scratch_dir("eaf_limits_layout");
    const EafDocument doc = our_tiers();
    // What the merge adds to a plain file.
    const std::string plain = small_file().str();
    write(dir / "plain.eaf", plain);
    merge_eaf((dir / "plain.eaf").string(), doc, (dir / "plain-out.eaf").string());
    const std::string plain_out = read(dir / "plain-out.eaf");
    REQUIRE(plain_out.size() > plain.size());
    const std::size_t added = plain_out.size() - plain.size();

    SECTION("a deep-ish file (250 levels, 2,000 times): the output grows by what is added, not by re-indentation") {
        std::string text = small_file().str();
        std::string deep;
        for (int k = 0; k < 2000; ++k) {
            deep += "    <LICENSE>\n";
            for (int i = 0; i < 250; ++i) deep += "<X a=\"" + std::to_string(i) + "\">";
            deep += "text &amp; <![CDATA[ a /> b ]]>";
            for (int i = 0; i < 250; ++i) deep += "</X>";
            deep += "\n    </LICENSE>\n";
        }
        text.insert(text.find("    <HEADER"), deep);
        write(dir / "deep.eaf", text);
        const Outcome m = run([&] { merge_eaf((dir / "deep.eaf").string(), doc, (dir / "deep-out.eaf").string()); });
        INFO(m.message);
        REQUIRE_FALSE(m.threw);
        CHECK(m.seconds < 5.0);
        const std::string out = read(dir / "deep-out.eaf");
        CHECK(out.size() <= text.size() + added + 16);
        CHECK(out.size() + 16 >= text.size() + added);
        CHECK(contains(out, deep));  // byte for byte, the CDATA's "/>" included
    }
    SECTION("tabs, blank lines and comments stay; new nodes take the file's indentation") {
        std::string text = small_file().str();
        std::string tabbed;
        for (std::size_t i = 0; i < text.size(); ++i) {
            if (text.compare(i, 4, "    ") == 0 && (tabbed.empty() || tabbed.back() == '\n' || tabbed.back() == '\t')) {
                tabbed += '\t';
                i += 3;
            } else {
                tabbed += text[i];
            }
        }
        tabbed.insert(tabbed.find("\t<TIME_ORDER>"), "\n\t<!-- a linguist's note -->\n\n");
        write(dir / "tabs.eaf", tabbed);
        merge_eaf((dir / "tabs.eaf").string(), doc, (dir / "tabs-out.eaf").string());
        const std::string out = read(dir / "tabs-out.eaf");
        // Every original line is there, in order (lastUsedAnnotationId's aside).
        std::istringstream a(tabbed), b(out);
        std::vector<std::string> ol, ml;
        for (std::string l; std::getline(a, l);) ol.push_back(l);
        for (std::string l; std::getline(b, l);) ml.push_back(l);
        std::size_t j = 0, kept = 0;
        for (const auto& l : ol) {
            std::size_t k = j;
            while (k < ml.size() && ml[k] != l) ++k;
            if (k < ml.size()) {
                ++kept;
                j = k + 1;
            }
        }
        CHECK(kept == ol.size() - 1);
        CHECK(contains(out, "\n\t<TIER ANNOTATOR=\"libslface\" LINGUISTIC_TYPE_REF=\"default-lt\" TIER_ID=\"HeadYaw\">\n\t\t<ANNOTATION>\n"
                            "\t\t\t<ALIGNABLE_ANNOTATION "));
        CHECK(contains(out, "\n\t\t<TIME_SLOT TIME_SLOT_ID=\"ts3\" TIME_VALUE=\"0\"/>\n"));
        CHECK(check_eaf((dir / "tabs-out.eaf").string()).empty());
    }
    SECTION("an empty TIME_ORDER and no tiers, with a byte-order mark: new nodes indented inside") {
        EafText e;
        e.properties = "";
        std::string text = "\xEF\xBB\xBF" + e.str();
        const std::string empty_order = "    <TIME_ORDER>\n    </TIME_ORDER>\n";
        REQUIRE(contains(text, empty_order));
        text.replace(text.find(empty_order), empty_order.size(), "    <TIME_ORDER/>\n");
        const std::string empty_header = "<HEADER MEDIA_FILE=\"\" TIME_UNITS=\"milliseconds\">\n    </HEADER>";
        REQUIRE(contains(text, empty_header));
        text.replace(text.find(empty_header), empty_header.size(), "<HEADER MEDIA_FILE=\"\" TIME_UNITS=\"milliseconds\"/>");
        write(dir / "empty.eaf", text);
        merge_eaf((dir / "empty.eaf").string(), doc, (dir / "empty-out.eaf").string());
        const std::string out = read(dir / "empty-out.eaf");
        CHECK(out.compare(0, 3, "\xEF\xBB\xBF") == 0);
        CHECK(contains(out, "    <HEADER MEDIA_FILE=\"\" TIME_UNITS=\"milliseconds\">\n"
                            "        <PROPERTY NAME=\"slface:tier-digest:HeadYaw\">"));
        CHECK(contains(out, "    <TIME_ORDER>\n        <TIME_SLOT TIME_SLOT_ID=\"ts1\" TIME_VALUE=\"0\"/>\n"));
        CHECK(contains(out, "TIME_VALUE=\"900\"/>\n    </TIME_ORDER>\n    <TIER ANNOTATOR=\"libslface\""));
        CHECK(contains(out, "<PROPERTY NAME=\"lastUsedAnnotationId\">3</PROPERTY>\n    </HEADER>\n"));
        CHECK(check_eaf((dir / "empty-out.eaf").string()).empty());
    }
    SECTION("a file on one line stays on one line") {
        const std::string s = small_file().str();
        std::string flat;  // no white space between tags
        for (std::size_t i = 0; i < s.size(); ++i) {
            flat += s[i];
            if (s[i] != '>') continue;
            std::size_t j = i + 1;
            while (j < s.size() && (s[j] == ' ' || s[j] == '\n')) ++j;
            if (j < s.size() && s[j] == '<') i = j - 1;
        }
        REQUIRE(std::count(flat.begin(), flat.end(), '\n') == 1);
        write(dir / "flat.eaf", flat);
        merge_eaf((dir / "flat.eaf").string(), doc, (dir / "flat-out.eaf").string());
        const std::string out = read(dir / "flat-out.eaf");
        CHECK(out.find('\n') == out.find("<ANNOTATION_DOCUMENT") - 1);  // after the declaration
        CHECK(std::count(out.begin(), out.end(), '\n') == 2);           // and at the end
        CHECK(contains(out, "<TIER ANNOTATOR=\"libslface\" LINGUISTIC_TYPE_REF=\"default-lt\" TIER_ID=\"HeadYaw\"><ANNOTATION>"));
        CHECK(check_eaf((dir / "flat-out.eaf").string()).empty());
    }
}

TEST_CASE("annotation IDs stay valid and unique at the end of their range", "[eaf_limits]") {
    const auto dir = slface_test::scratch_dir("eaf_limits_ids");
    const EafDocument doc = our_tiers();
    SECTION("lastUsedAnnotationId 2^63-1: ELAN reads no int there and ignores it; so does the merge") {
        EafText e = small_file();
        e.properties = "        <PROPERTY NAME=\"lastUsedAnnotationId\">9223372036854775807</PROPERTY>\n";
        write(dir / "max.eaf", e.str());
        const MergeResult r = merge_eaf((dir / "max.eaf").string(), doc, (dir / "out.eaf").string());
        CHECK(r.annotations_added == 3);
        const EafContents merged = read_eaf((dir / "out.eaf").string());
        const auto ids = annotation_ids(merged);
        CHECK(std::set<std::string>(ids.begin(), ids.end()).size() == ids.size());
        CHECK(ids == std::vector<std::string>{"a1", "a2", "a3", "a4"});
        CHECK(merged.properties.at("lastUsedAnnotationId") == "4");
        CHECK(check_eaf((dir / "out.eaf").string()).empty());
    }
    SECTION("IDs past an int or past long long are ignored as numbers, kept clear of as IDs") {
        EafText e = small_file();
        e.tiers += tier("big", "default-lt", "",
                        alignable("a99999999999999999999999", "ts1", "ts2", "x") + alignable("a2147483648", "ts1", "ts2", "y"));
        write(dir / "big.eaf", e.str());
        merge_eaf((dir / "big.eaf").string(), doc, (dir / "out.eaf").string());
        const auto ids = annotation_ids(read_eaf((dir / "out.eaf").string()));
        CHECK(std::set<std::string>(ids.begin(), ids.end()).size() == ids.size());
        CHECK(ids.back() == "a4");
    }
    SECTION("a2147483647 in use: no annotation ID is left, the merge is refused, nothing written") {
        EafText e = small_file();
        e.tiers += tier("last", "default-lt", "", alignable("a2147483647", "ts1", "ts2", "x"));
        write(dir / "full.eaf", e.str());
        const Outcome m = run([&] { merge_eaf((dir / "full.eaf").string(), doc, (dir / "out.eaf").string()); });
        const Outcome c = run([&] { check_merge((dir / "full.eaf").string(), {"HeadYaw", "HeadRoll"}); });
        CHECK(m.code == ErrorCode::decode);
        CHECK(contains(m.message, "full.eaf: no annotation ID is left: \"a2147483647\" is the highest one ELAN can number"));
        CHECK(c.code == m.code);
        CHECK(c.message == m.message);
        CHECK_FALSE(fs::exists(dir / "out.eaf"));
    }
    SECTION("fewer IDs left than annotations added: refused, nothing written") {
        EafText e = small_file();
        e.properties = "        <PROPERTY NAME=\"lastUsedAnnotationId\">2147483645</PROPERTY>\n";
        write(dir / "near.eaf", e.str());
        CHECK_NOTHROW(check_merge((dir / "near.eaf").string(), {"HeadYaw"}));  // it cannot know how many
        const Outcome m = run([&] { merge_eaf((dir / "near.eaf").string(), doc, (dir / "out.eaf").string()); });
        CHECK(m.code == ErrorCode::decode);
        CHECK(contains(m.message, "no annotation ID is left"));
        CHECK_FALSE(fs::exists(dir / "out.eaf"));
        EafDocument two;
        two.tiers = {{"HeadYaw", "", {{0, 400, "left"}, {400, 900, "right"}}}};
        merge_eaf((dir / "near.eaf").string(), two, (dir / "out.eaf").string());
        const EafContents merged = read_eaf((dir / "out.eaf").string());
        CHECK(annotation_ids(merged).back() == "a2147483647");
        CHECK(merged.properties.at("lastUsedAnnotationId") == "2147483647");
    }
    SECTION("time slot IDs at the end of long long") {
        EafText e = small_file();
        e.slots += slot("ts9223372036854775807", 5);
        write(dir / "slots.eaf", e.str());
        const Outcome m = run([&] { merge_eaf((dir / "slots.eaf").string(), doc, (dir / "out.eaf").string()); });
        CHECK(m.code == ErrorCode::decode);
        CHECK(contains(m.message, "no time slot ID is left"));
    }
}

TEST_CASE("check_merge makes merge_eaf's checks, with its errors, and writes nothing", "[eaf_limits]") {
    const auto dir = slface_test::scratch_dir("eaf_limits_check_merge");
    const EafDocument doc = our_tiers();
    std::vector<std::string> ids;
    for (const auto& t : doc.tiers) ids.push_back(t.id);

    write(dir / "base.eaf", small_file().str());
    write_eaf(doc, (dir / "ours.eaf").string());  // our tiers, as we wrote them
    std::string edited = read(dir / "ours.eaf");
    const std::string value = ">left</ANNOTATION_VALUE>";
    REQUIRE(contains(edited, value));
    edited.replace(edited.find(value), value.size(), ">LEFT</ANNOTATION_VALUE>");
    write(dir / "edited.eaf", edited);
    EafText theirs = small_file();
    theirs.tiers += tier("HeadYaw", "default-lt", "", "");
    write(dir / "theirs.eaf", theirs.str());
    std::string parented = read(dir / "ours.eaf");
    parented.insert(parented.find("    <LINGUISTIC_TYPE "),
                    "    <TIER LINGUISTIC_TYPE_REF=\"default-lt\" PARENT_REF=\"HeadYaw\" TIER_ID=\"child\"/>\n");
    write(dir / "parented.eaf", parented);
    write(dir / "html.eaf", "<?xml version=\"1.0\"?>\n<html/>\n");
    write(dir / "noheader.eaf", "<?xml version=\"1.0\"?>\n<ANNOTATION_DOCUMENT>\n    <TIME_ORDER/>\n</ANNOTATION_DOCUMENT>\n");
    write(dir / "notime.eaf", "<?xml version=\"1.0\"?>\n<ANNOTATION_DOCUMENT>\n    <HEADER/>\n</ANNOTATION_DOCUMENT>\n");
    write(dir / "latin1.eaf", "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n<ANNOTATION_DOCUMENT/>\n");
    std::string bad_bytes = small_file().str();
    bad_bytes.replace(bad_bytes.find(">u<"), 3, ">\xe9t\xe9<");  // Latin-1 in a file that says nothing
    write(dir / "bytes.eaf", bad_bytes);
    write(dir / "utf16.eaf", std::string("\xff\xfe<\0?\0x\0", 8));
    write(dir / "broken.eaf", "<?xml version=\"1.0\"?>\n<ANNOTATION_DOCUMENT>\n  <HEADER>\n</ANNOTATION_DOCUMENT>\n");

    MergeOptions refuse, replace;
    replace.on_clash = TierClash::replace_ours;
    struct Case {
        std::string file;
        const MergeOptions* options;
        bool passes;
        std::string message;  // part of it
    };
    const std::vector<Case> cases = {
        {"base.eaf", &refuse, true, ""},
        {"ours.eaf", &replace, true, ""},
        {"ours.eaf", &refuse, false, "tier \"HeadYaw\" already exists (merge with replace_ours"},
        {"edited.eaf", &replace, false, "tier \"HeadYaw\" already exists and was edited since libslface wrote it"},
        {"theirs.eaf", &replace, false, "not written by libslface"},
        {"parented.eaf", &replace, false, "tier \"child\" depends on it"},
        {"missing.eaf", &refuse, false, "missing.eaf: cannot read"},
        {"html.eaf", &refuse, false, "html.eaf:2: not an EAF file: the root element is \"html\""},
        {"noheader.eaf", &refuse, false, "not an EAF file: no HEADER"},
        {"notime.eaf", &refuse, false, "not an EAF file: no TIME_ORDER"},
        {"latin1.eaf", &refuse, false, "latin1.eaf:1: encoding \"ISO-8859-1\"; only UTF-8"},
        {"bytes.eaf", &refuse, false, "bytes.eaf:13: not UTF-8 (byte 233)"},
        {"utf16.eaf", &refuse, false, "a UTF-16 or UTF-32 file"},
        {"broken.eaf", &refuse, false, "broken.eaf:4: not well-formed XML"},
    };
    for (const auto& c : cases) {
        const fs::path file = dir / c.file;
        const auto before = fs::exists(file) ? read(file) : std::string();
        const Outcome check = run([&] { check_merge(file.string(), ids, *c.options); });
        const Outcome merge = run([&] { merge_eaf(file.string(), doc, (dir / "out.eaf").string(), *c.options); });
        INFO(c.file << ": check_merge says \"" << check.message << "\", merge_eaf \"" << merge.message << "\"");
        CHECK(check.threw == !c.passes);
        CHECK(merge.threw == check.threw);
        CHECK(merge.code == check.code);
        CHECK(merge.message == check.message);
        if (!c.passes) CHECK(contains(check.message, c.message));
        if (fs::exists(file)) CHECK(read(file) == before);
        CHECK(fs::exists(dir / "out.eaf") == c.passes);
        fs::remove(dir / "out.eaf");
    }
    CHECK(run([&] { check_merge((dir / "ours.eaf").string(), ids); }).code == ErrorCode::exists);
    CHECK(run([&] { check_merge((dir / "missing.eaf").string(), ids); }).code == ErrorCode::io);
    CHECK(run([&] { check_merge((dir / "html.eaf").string(), ids); }).code == ErrorCode::decode);
    CHECK_NOTHROW(check_merge((dir / "ours.eaf").string(), {"Other"}));
    CHECK_NOTHROW(check_merge((dir / "ours.eaf").string(), {}));
}

TEST_CASE("merge adds the document's header properties the file lacks, in name order", "[eaf_limits]") {
    const auto dir = slface_test::scratch_dir("eaf_limits_properties");
    EafText e = small_file();
    e.properties += "        <PROPERTY NAME=\"Researcher\">J. Linguist</PROPERTY>\n"
                    "        <PROPERTY NAME=\"slface:frames-decoded\">10 of 10</PROPERTY>\n";
    write(dir / "base.eaf", e.str());
    EafDocument doc = our_tiers();
    doc.properties = {{"slface:frames-decoded", "75 of 75"}, {"Researcher", "someone else"}, {"slface:version", "1.2"},
                      {"Corpus", "ours"}};

    merge_eaf((dir / "base.eaf").string(), doc, (dir / "out.eaf").string());
    const std::string out = read(dir / "out.eaf");
    const EafContents merged = read_eaf((dir / "out.eaf").string());
    CHECK(merged.properties.at("Researcher") == "J. Linguist");        // theirs is left alone
    CHECK(merged.properties.at("slface:frames-decoded") == "10 of 10");  // no tier of ours replaced
    CHECK(merged.properties.at("slface:version") == "1.2");
    CHECK(merged.properties.at("Corpus") == "ours");
    // After their PROPERTYs, in name order, before our tiers' digests.
    const auto at = [&](const std::string& s) { return out.find(s); };
    CHECK(at("NAME=\"slface:frames-decoded\">10") < at("NAME=\"Corpus\""));
    CHECK(at("NAME=\"Corpus\"") < at("NAME=\"slface:version\""));
    CHECK(at("NAME=\"slface:version\"") < at("NAME=\"slface:tier-digest:HeadYaw\""));
    CHECK(at("NAME=\"slface:tier-digest:HeadYaw\"") < at("</HEADER>"));
    CHECK(check_eaf((dir / "out.eaf").string()).empty());

    // Replacing our tiers: the run's "slface:" properties take the new run's values; theirs stay.
    MergeOptions replace;
    replace.on_clash = TierClash::replace_ours;
    doc.properties["slface:version"] = "1.3";
    doc.properties["slface:frames-decoded"] = "80 of 80";
    doc.properties["Corpus"] = "changed";
    merge_eaf((dir / "out.eaf").string(), doc, (dir / "out.eaf").string(), replace);
    const EafContents again = read_eaf((dir / "out.eaf").string());
    CHECK(again.properties.at("slface:version") == "1.3");
    CHECK(again.properties.at("slface:frames-decoded") == "80 of 80");
    CHECK(again.properties.at("Corpus") == "ours");
    CHECK(again.properties.at("Researcher") == "J. Linguist");
    const std::string twice = read(dir / "out.eaf");
    std::size_t count = 0;
    for (auto p = twice.find("NAME=\"slface:version\""); p != std::string::npos; p = twice.find("NAME=\"slface:version\"", p + 1)) ++count;
    CHECK(count == 1);
    CHECK(check_eaf((dir / "out.eaf").string()).empty());
}

TEST_CASE("many tiers merged into a file with many vocabularies: no walk over the siblings per tier", "[eaf_limits]") {
    const auto dir = slface_test::scratch_dir("eaf_limits_many");
    EafText e = small_file();
    for (int i = 0; i < 30000; ++i) e.extra += "    <CONTROLLED_VOCABULARY CV_ID=\"cv" + std::to_string(i) + "\"/>\n";
    write(dir / "cvs.eaf", e.str());
    EafDocument doc;
    for (int i = 0; i < 3000; ++i) doc.tiers.push_back({"T" + std::to_string(i), "", {{10.0 * i, 10.0 * i + 5, "x"}}});
    const Outcome m = run([&] { merge_eaf((dir / "cvs.eaf").string(), doc, (dir / "out.eaf").string()); });
    INFO(m.message);
    REQUIRE_FALSE(m.threw);
    CHECK(m.seconds < 5.0);
    const EafContents merged = read_eaf((dir / "out.eaf").string());
    REQUIRE(merged.tiers.size() == 3001);
    for (std::size_t i = 0; i < 3000; i += 999) CHECK(merged.tiers[i + 1].id == "T" + std::to_string(i));  // in our order
    const std::string out = read(dir / "out.eaf");
    CHECK(out.find("TIER_ID=\"T2999\"") < out.find("<LINGUISTIC_TYPE "));
}
