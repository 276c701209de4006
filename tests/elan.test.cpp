// The EAF writer, the checker and the CSV export: files written from hand-made tracks, checked
// by check_eaf and by the EAF 3.0 schema through xmllint (../shared's copy, else the project's
// own in tests/data); broken files must be caught; existing files must survive. How check_eaf
// compares with ELAN and pympi-ling, and the URLs with ELAN's, is in eaf_compat.test.cpp.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "slface/io/csv.hpp"
#include "slface/io/eaf.hpp"
#include "test_support.hpp"

using namespace slface;
namespace fs = std::filesystem;

namespace {

std::string read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void write(const fs::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::binary);
    out << text;
}

std::size_t count(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + what.size())) ++n;
    return n;
}

std::string joined(const std::vector<std::string>& lines) {
    std::string s;
    for (const auto& l : lines) s += l + "\n";
    return s;
}

// Schema validation through xmllint.
void require_schema_valid(const fs::path& file) {
    const std::string cmd = "xmllint --noout --schema '" + slface_test::schema_path() + "' '" + file.string() +
                            "' > '" + file.string() + ".xmllint.log' 2>&1";
    const int rc = std::system(cmd.c_str());
    INFO(read(file.string() + ".xmllint.log"));
    REQUIRE(rc == 0);
    fs::remove(file.string() + ".xmllint.log");
}

// A track with every kind of movement and a gap: turns, a nod, a tilt, 3 s at 25 fps.
Track sample_track(const std::string& video_path) {
    Track t;
    t.video.path = video_path;
    t.video.fps = 25.0;
    t.video.width = 360;
    t.video.height = 288;
    for (int i = 0; i < 75; ++i) {
        TrackFrame f;
        f.index = i;
        f.time_ms = i * 40.0;
        const bool face = !(i >= 30 && i < 35);
        if (face) {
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
    t.frames.back().time_ms = 74 * 40.0;
    t.duration_ms = 75 * 40.0;
    analyze_track(t);  // what the pipeline does at the end of every video
    return t;
}

std::string attribute_of(const std::string& text, const std::string& element, const std::string& attribute) {
    const std::regex re("<" + element + "[^>]*\\s" + attribute + "=\"([^\"]*)\"");
    std::smatch m;
    return std::regex_search(text, m, re) ? m[1].str() : std::string("<missing>");
}

// A small hand-written EAF with a time-aligned tier with a vocabulary and a symbolic child
// tier; the broken variants below each change one thing.
struct MiniEaf {
    std::string slots = R"(<TIME_SLOT TIME_SLOT_ID="ts1" TIME_VALUE="0"/>
        <TIME_SLOT TIME_SLOT_ID="ts2" TIME_VALUE="100"/>
        <TIME_SLOT TIME_SLOT_ID="ts3" TIME_VALUE="100"/>
        <TIME_SLOT TIME_SLOT_ID="ts4" TIME_VALUE="200"/>)";
    std::string a1 = R"(<ALIGNABLE_ANNOTATION ANNOTATION_ID="a1" TIME_SLOT_REF1="ts1" TIME_SLOT_REF2="ts2"><ANNOTATION_VALUE>left</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION>)";
    std::string a2 = R"(<ALIGNABLE_ANNOTATION ANNOTATION_ID="a2" TIME_SLOT_REF1="ts3" TIME_SLOT_REF2="ts4"><ANNOTATION_VALUE>right</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION>)";
    std::string a3 = R"(<REF_ANNOTATION ANNOTATION_ID="a3" ANNOTATION_REF="a1"><ANNOTATION_VALUE>note</ANNOTATION_VALUE></REF_ANNOTATION>)";
    std::string last_used = "3";

    std::string text() const {
        return R"(<?xml version="1.0" encoding="UTF-8"?>
<ANNOTATION_DOCUMENT AUTHOR="" DATE="2024-01-01T00:00:00+00:00" FORMAT="3.0" VERSION="3.0" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.mpi.nl/tools/elan/EAFv3.0.xsd">
    <HEADER MEDIA_FILE="" TIME_UNITS="milliseconds">
        <PROPERTY NAME="lastUsedAnnotationId">)" + last_used + R"(</PROPERTY>
    </HEADER>
    <TIME_ORDER>
        )" + slots + R"(
    </TIME_ORDER>
    <TIER LINGUISTIC_TYPE_REF="dir" TIER_ID="Yaw">
        <ANNOTATION>)" + a1 + R"(</ANNOTATION>
        <ANNOTATION>)" + a2 + R"(</ANNOTATION>
    </TIER>
    <TIER LINGUISTIC_TYPE_REF="note" PARENT_REF="Yaw" TIER_ID="Note">
        <ANNOTATION>)" + a3 + R"EAF(</ANNOTATION>
    </TIER>
    <LINGUISTIC_TYPE CONTROLLED_VOCABULARY_REF="Dir" GRAPHIC_REFERENCES="false" LINGUISTIC_TYPE_ID="dir" TIME_ALIGNABLE="true"/>
    <LINGUISTIC_TYPE CONSTRAINTS="Symbolic_Association" GRAPHIC_REFERENCES="false" LINGUISTIC_TYPE_ID="note" TIME_ALIGNABLE="false"/>
    <LANGUAGE LANG_DEF="http://cdb.iso.org/lg/CDB-00138502-001" LANG_ID="eng" LANG_LABEL="English (eng)"/>
    <CONSTRAINT DESCRIPTION="1-1 association with a parent annotation" STEREOTYPE="Symbolic_Association"/>
    <CONTROLLED_VOCABULARY CV_ID="Dir">
        <DESCRIPTION LANG_REF="eng">directions</DESCRIPTION>
        <CV_ENTRY_ML CVE_ID="c0"><CVE_VALUE DESCRIPTION="to the left" LANG_REF="eng">left</CVE_VALUE></CV_ENTRY_ML>
        <CV_ENTRY_ML CVE_ID="c1"><CVE_VALUE DESCRIPTION="to the right" LANG_REF="eng">right</CVE_VALUE></CV_ENTRY_ML>
    </CONTROLLED_VOCABULARY>
</ANNOTATION_DOCUMENT>
)EAF";
    }
};

std::string replaced(std::string s, const std::string& from, const std::string& to) {
    const auto pos = s.find(from);
    REQUIRE(pos != std::string::npos);
    return s.replace(pos, from.size(), to);
}

std::vector<fs::path> files_in(const fs::path& dir) {
    std::vector<fs::path> out;
    for (const auto& e : fs::recursive_directory_iterator(dir)) out.push_back(e.path());
    return out;
}

}  // namespace

TEST_CASE("ELAN's own sample and the project's linguist file pass check_eaf", "[elan]") {
    {
        const auto report = check_eaf_report(slface_test::linguist_eaf());
        INFO(joined(report.errors) << joined(report.warnings));
        CHECK(report.errors.empty());
        CHECK(report.warnings.empty());
        require_schema_valid(slface_test::linguist_eaf());
    }
    const std::string shared = slface_test::shared_dir();
    if (shared.empty()) return;  // the ELAN sample is not ours to copy; the fixture above stands in
    const auto report = check_eaf_report(shared + "/elan/elan-sample-3.0.eaf");
    INFO(joined(report.errors) << joined(report.warnings));
    CHECK(report.errors.empty());
    CHECK(report.warnings.empty());
}

TEST_CASE("head-pose EAF: valid, checked, and says what it means", "[elan]") {
    const auto dir = slface_test::scratch_dir("elan_head_pose");
    const Track track = sample_track((dir / "franck.mp4").string());
    const EafDocument doc = head_pose_document(track);

    REQUIRE(doc.tiers.size() == 3);
    CHECK(doc.tiers[0].id == "HeadYaw");
    CHECK(doc.tiers[1].id == "HeadPitch");
    CHECK(doc.tiers[2].id == "HeadRoll");
    CHECK(doc.tiers[0].vocabulary_id == "HeadYawDirection");
    CHECK(doc.media_path == track.video.path);
    REQUIRE(doc.vocabularies.size() == 3);
    bool right_described = false;
    for (const auto& e : doc.vocabularies[0].entries)
        if (e.value == "right") right_described = e.description.find("image's right (the signer's left)") != std::string::npos;
    CHECK(right_described);

    // Yaw: frontal, right, [gap], left, frontal; no segment covers the gap (1200..1400 ms).
    const auto& yaw = doc.tiers[0].segments;
    REQUIRE(yaw.size() == 4);
    CHECK(yaw[0].value == "frontal");
    CHECK(yaw[1].value == "right");
    CHECK(yaw[1].end_ms == Approx(1200.0));
    CHECK(yaw[2].value == "left");
    CHECK(yaw[2].start_ms == Approx(1400.0));
    CHECK(yaw[3].value == "frontal");
    // Roll > 0 leans left.
    CHECK(doc.tiers[2].segments.front().value == "left");
    CHECK(doc.tiers[2].segments.back().value == "right");

    const auto eaf = dir / "franck.eaf";
    write_eaf(doc, eaf.string());
    const auto problems = check_eaf(eaf.string());
    INFO(joined(problems));
    CHECK(problems.empty());
    require_schema_valid(eaf);

    const std::string text = read(eaf);
    CHECK(text.rfind("<?xml version=\"1.0\" encoding=\"UTF-8\"?>", 0) == 0);
    CHECK(std::regex_search(text, std::regex(R"RE(DATE="\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(Z|[+-]\d\d:\d\d)")RE")));
    CHECK(std::regex_search(text, std::regex(
        R"(<PROPERTY NAME="URN">urn:nl-mpi-tools-elan-eaf:[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}</PROPERTY>)")));
    std::size_t annotations = 0;
    for (const auto& t : doc.tiers) annotations += t.segments.size();
    CHECK(text.find("<PROPERTY NAME=\"lastUsedAnnotationId\">" + std::to_string(annotations) + "</PROPERTY>") !=
          std::string::npos);
    CHECK(count(text, "<ALIGNABLE_ANNOTATION ") == annotations);
    CHECK(attribute_of(text, "MEDIA_DESCRIPTOR", "RELATIVE_MEDIA_URL") == "./franck.mp4");
    CHECK(attribute_of(text, "MEDIA_DESCRIPTOR", "MIME_TYPE") == "video/mp4");
    CHECK(attribute_of(text, "MEDIA_DESCRIPTOR", "MEDIA_URL") == "file://" + fs::absolute(track.video.path).string());
    CHECK(attribute_of(text, "LINGUISTIC_TYPE[^>]*LINGUISTIC_TYPE_ID=\"HeadYawDirection\"", "TIME_ALIGNABLE") == "true");
    CHECK(text.find("CONTROLLED_VOCABULARY_REF=\"HeadRollDirection\"") != std::string::npos);
    const bool right_written =
        text.find("<CVE_VALUE DESCRIPTION=\"nose turned toward the image&apos;s right (the signer&apos;s left)\" LANG_REF=\"eng\">right</CVE_VALUE>") != std::string::npos ||
        text.find("<CVE_VALUE DESCRIPTION=\"nose turned toward the image's right (the signer's left)\" LANG_REF=\"eng\">right</CVE_VALUE>") != std::string::npos;
    CHECK(right_written);
}

TEST_CASE("time slots: integer ms, ascending, shared by adjacent annotations of a tier", "[elan]") {
    const auto dir = slface_test::scratch_dir("elan_slots");
    EafDocument doc;
    doc.vocabularies = {{"V", "values", {{"x", "an x"}, {"y", "a y"}}}};
    doc.tiers = {
        {"A", "V", {{0.0, 100.4, "x"}, {100.4, 200.0, "y"}, {300.2, 300.4, "x"} /* rounds to nothing */}},
        {"B", "", {{50.0, 150.0, "free text & <markup>"}}},
    };
    const auto eaf = dir / "slots.eaf";
    write_eaf(doc, eaf.string());
    const std::string text = read(eaf);
    INFO(text);
    CHECK(check_eaf(eaf.string()).empty());
    require_schema_valid(eaf);

    // A: 0, 100 (shared), 200; B: 50, 150. Five slots in time order.
    CHECK(count(text, "<TIME_SLOT ") == 5);
    const std::regex slot_re(R"RE(<TIME_SLOT TIME_SLOT_ID="ts(\d+)" TIME_VALUE="(\d+)")RE");
    std::vector<int> ids, values;
    for (std::sregex_iterator it(text.begin(), text.end(), slot_re), end; it != end; ++it) {
        ids.push_back(std::stoi((*it)[1]));
        values.push_back(std::stoi((*it)[2]));
    }
    CHECK(ids == std::vector<int>{1, 2, 3, 4, 5});
    CHECK(values == std::vector<int>{0, 50, 100, 150, 200});
    CHECK(count(text, "<ALIGNABLE_ANNOTATION ") == 3);  // the empty one is gone
    CHECK(text.find("ANNOTATION_ID=\"a3\"") != std::string::npos);
    CHECK(text.find("<PROPERTY NAME=\"lastUsedAnnotationId\">3</PROPERTY>") != std::string::npos);
    CHECK(text.find("free text &amp; &lt;markup&gt;") != std::string::npos);
    CHECK(text.find("LINGUISTIC_TYPE_ID=\"default-lt\"") != std::string::npos);
    // The two annotations of A meet in one slot.
    CHECK(std::regex_search(text, std::regex(R"(TIME_SLOT_REF1="ts1" TIME_SLOT_REF2="ts3")")));
    CHECK(std::regex_search(text, std::regex(R"(TIME_SLOT_REF1="ts3" TIME_SLOT_REF2="ts5")")));
}

TEST_CASE("a long document is written as it is made: ELAN's empty tags across the pieces, readable", "[elan]") {
    const auto dir = slface_test::scratch_dir("elan_long_document");
    EafDocument doc;
    doc.vocabularies = {{"V", "values", {{"x", "an x"}, {"y", "a y"}}}};
    EafTier tier{"A", "V", {}};
    for (int k = 0; k < 6000; ++k) tier.segments.push_back({80.0 * k, 80.0 * k + 40.0, k % 2 ? "x" : "y"});
    doc.tiers = {tier};
    const auto eaf = dir / "long.eaf";
    write_eaf(doc, eaf.string());
    const std::string text = read(eaf);
    CHECK(text.size() > 4 * 65536);  // many pieces, so matches straddle them
    CHECK(text.find(" />") == std::string::npos);
    std::size_t empty_slots = 0;
    for (std::size_t at = 0; (at = text.find("<TIME_SLOT ", at)) != std::string::npos; ++at)
        empty_slots += text.compare(text.find('>', at) - 1, 2, "/>") == 0;
    CHECK(empty_slots == 12000);
    CHECK(check_eaf(eaf.string()).empty());
    const EafContents back = read_eaf(eaf.string());
    REQUIRE(back.tiers.size() == 1);
    CHECK(back.tiers[0].annotations.size() == 6000);
}

TEST_CASE("write_eaf refuses documents that would not pass check_eaf", "[elan]") {
    const auto dir = slface_test::scratch_dir("elan_invalid");
    EafDocument doc;
    doc.vocabularies = {{"V", "values", {{"x", ""}}}};
    auto code_of = [&](const EafDocument& d) {
        try {
            write_eaf(d, (dir / "bad.eaf").string());
        } catch (const Error& e) {
            return e.code();
        }
        return ErrorCode::internal;
    };
    doc.tiers = {{"A", "V", {{0, 100, "not-in-vocabulary"}}}};
    CHECK(code_of(doc) == ErrorCode::invalid_argument);
    doc.tiers = {{"A", "V", {{0, 100, "x"}, {50, 150, "x"}}}};
    CHECK(code_of(doc) == ErrorCode::invalid_argument);
    doc.tiers = {{"A", "missing", {}}};
    CHECK(code_of(doc) == ErrorCode::invalid_argument);
    doc.tiers = {{"A", "", {}}, {"A", "", {}}};
    CHECK(code_of(doc) == ErrorCode::invalid_argument);
    CHECK(files_in(dir).empty());
}

TEST_CASE("media URLs: absolute file URL, relative to the .eaf's folder, as ELAN writes them", "[elan]") {
    const auto dir = slface_test::scratch_dir("elan_urls");
    fs::create_directories(dir / "media");
    fs::create_directories(dir / "eaf" / "deep");
    EafDocument doc;
    doc.media_path = (dir / "media" / "my clip é.avi").string();

    write_eaf(doc, (dir / "eaf" / "deep" / "x.eaf").string());
    std::string text = read(dir / "eaf" / "deep" / "x.eaf");
    // No percent-encoding: ELAN never decodes (see eaf_compat.test.cpp).
    CHECK(attribute_of(text, "MEDIA_DESCRIPTOR", "RELATIVE_MEDIA_URL") == "../../media/my clip é.avi");
    CHECK(attribute_of(text, "MEDIA_DESCRIPTOR", "MEDIA_URL") ==
          "file://" + fs::absolute(dir).string() + "/media/my clip é.avi");
    CHECK(attribute_of(text, "MEDIA_DESCRIPTOR", "MIME_TYPE") == "video/*");  // what ELAN writes for .avi
    CHECK(check_eaf((dir / "eaf" / "deep" / "x.eaf").string()).empty());
    require_schema_valid(dir / "eaf" / "deep" / "x.eaf");

    doc.media_path = (dir / "media" / "clip.MOV").string();
    write_eaf(doc, (dir / "media" / "y.eaf").string());
    text = read(dir / "media" / "y.eaf");
    CHECK(attribute_of(text, "MEDIA_DESCRIPTOR", "RELATIVE_MEDIA_URL") == "./clip.MOV");
    CHECK(attribute_of(text, "MEDIA_DESCRIPTOR", "MIME_TYPE") == "video/quicktime");

    doc.mime_type = "video/webm";
    write_eaf(doc, (dir / "media" / "z.eaf").string());
    CHECK(attribute_of(read(dir / "media" / "z.eaf"), "MEDIA_DESCRIPTOR", "MIME_TYPE") == "video/webm");

    doc.media_path.clear();
    write_eaf(doc, (dir / "none.eaf").string());
    CHECK(read(dir / "none.eaf").find("MEDIA_DESCRIPTOR") == std::string::npos);
    require_schema_valid(dir / "none.eaf");
}

TEST_CASE("an existing file is never clobbered and no temporary file is left behind", "[elan]") {
    const auto dir = slface_test::scratch_dir("elan_atomic");
    const auto eaf = dir / "out.eaf";
    EafDocument first;
    first.tiers = {{"First", "", {{0, 100, "one"}}}};
    EafDocument second;
    second.tiers = {{"Second", "", {{0, 100, "two"}}}};

    write_eaf(first, eaf.string());
    const std::string before = read(eaf);
    try {
        write_eaf(second, eaf.string());
        FAIL("an existing file was overwritten without permission");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::exists);
        CHECK(std::string(e.what()).find("file exists (use --force to overwrite)") != std::string::npos);
        CHECK(std::string(e.what()).find(eaf.string()) != std::string::npos);
    }
    CHECK(read(eaf) == before);
    CHECK(files_in(dir).size() == 1);

    write_eaf(second, eaf.string(), /*overwrite=*/true);
    CHECK(read(eaf).find("TIER_ID=\"Second\"") != std::string::npos);
    CHECK(files_in(dir).size() == 1);

    // A folder that does not exist: a clear io error and nothing written anywhere.
    try {
        write_eaf(first, (dir / "missing" / "out.eaf").string());
        FAIL("wrote into a missing folder");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::io);
        CHECK(std::string(e.what()).find("does not exist") != std::string::npos);
    }
    // A folder that cannot be written to (as root, permissions do not stop us; then skip).
    fs::create_directories(dir / "locked");
    fs::permissions(dir / "locked", fs::perms::owner_read | fs::perms::owner_exec);
    try {
        write_eaf(first, (dir / "locked" / "out.eaf").string());
        WARN("the folder's permissions did not stop the write (running as root?)");
        fs::remove(dir / "locked" / "out.eaf");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::io);
    }
    fs::permissions(dir / "locked", fs::perms::owner_all);
    CHECK(files_in(dir / "locked").empty());
    CHECK(files_in(dir).size() == 2);  // out.eaf and locked/
}

TEST_CASE("check_eaf reports each kind of broken file, as an error or a warning", "[elan]") {
    const auto dir = slface_test::scratch_dir("elan_broken");
    MiniEaf good;
    write(dir / "good.eaf", good.text());
    {
        const auto report = check_eaf_report((dir / "good.eaf").string());
        INFO(joined(report.errors) << joined(report.warnings));
        REQUIRE(report.errors.empty());
        REQUIRE(report.warnings.empty());
    }
    require_schema_valid(dir / "good.eaf");

    enum Level { error, warning };
    struct Case {
        const char* name;
        std::string text;
        const char* expected;
        Level level = error;
    };
    std::vector<Case> cases;
    {
        MiniEaf m;
        m.a2 = replaced(m.a2, "ANNOTATION_ID=\"a2\"", "ANNOTATION_ID=\"a1\"");
        cases.push_back({"duplicate annotation ID", m.text(), "duplicate ID \"a1\""});
    }
    {
        MiniEaf m;
        m.a2 = replaced(m.a2, "TIME_SLOT_REF2=\"ts4\"", "TIME_SLOT_REF2=\"ts9\"");
        cases.push_back({"dangling TIME_SLOT_REF", m.text(), "\"ts9\" is not a time slot"});
    }
    {
        MiniEaf m;  // a1 0..100 and a2 50..200 on one tier; the slots still ascend
        m.slots = replaced(m.slots, "TIME_SLOT_ID=\"ts2\" TIME_VALUE=\"100\"", "TIME_SLOT_ID=\"ts2\" TIME_VALUE=\"50\"");
        m.a1 = replaced(m.a1, "TIME_SLOT_REF2=\"ts2\"", "TIME_SLOT_REF2=\"ts3\"");
        m.a2 = replaced(m.a2, "TIME_SLOT_REF1=\"ts3\"", "TIME_SLOT_REF1=\"ts2\"");
        cases.push_back({"overlapping annotations", m.text(), "overlaps", warning});
    }
    {
        MiniEaf m;
        m.slots = replaced(m.slots, "TIME_SLOT_ID=\"ts3\" TIME_VALUE=\"100\"", "TIME_SLOT_ID=\"ts3\" TIME_VALUE=\"90\"");
        cases.push_back({"descending time values", m.text(), "not in time order (ELAN sorts them)", warning});
    }
    {
        MiniEaf m;
        m.a2 = replaced(m.a2, "TIME_SLOT_REF1=\"ts3\" TIME_SLOT_REF2=\"ts4\"", "TIME_SLOT_REF1=\"ts4\" TIME_SLOT_REF2=\"ts3\"");
        cases.push_back({"an annotation that ends before it starts", m.text(), "before its start"});
    }
    {
        MiniEaf m;
        m.last_used = "2";
        cases.push_back({"wrong lastUsedAnnotationId", m.text(), "lastUsedAnnotationId is 2 but annotation a3 exists", warning});
    }
    {
        MiniEaf m;
        m.a2 = replaced(m.a2, ">right<", ">up<");
        cases.push_back({"a value not in the vocabulary", m.text(), "\"up\" is not in vocabulary \"Dir\"", warning});
    }
    {
        MiniEaf m;
        m.a3 = replaced(m.a3, "ANNOTATION_REF=\"a1\"", "ANNOTATION_REF=\"a7\"");
        cases.push_back({"a dangling ANNOTATION_REF", m.text(), "\"a7\" is not an annotation"});
    }
    {
        MiniEaf m;
        m.a3 += R"(</ANNOTATION><ANNOTATION><REF_ANNOTATION ANNOTATION_ID="a4" ANNOTATION_REF="a1"><ANNOTATION_VALUE>again</ANNOTATION_VALUE></REF_ANNOTATION>)";
        m.last_used = "4";
        cases.push_back({"two associations of one parent", m.text(), "already has an associated annotation"});
    }
    {
        MiniEaf m;
        std::string t = replaced(m.text(), "PARENT_REF=\"Yaw\"", "PARENT_REF=\"Nope\"");
        cases.push_back({"a dangling PARENT_REF", t, "unknown parent tier \"Nope\""});
    }
    {
        MiniEaf m;
        std::string t = m.text();
        cases.push_back({"not well-formed XML", t.substr(0, t.size() / 2), "not well-formed XML"});
    }

    for (const auto& c : cases) {
        const auto file = dir / (std::string(c.name) + ".eaf");
        write(file, c.text);
        const auto report = check_eaf_report(file.string());
        INFO(c.name << ":\nerrors:\n" << joined(report.errors) << "warnings:\n" << joined(report.warnings));
        if (c.level == error) {
            CHECK(joined(report.errors).find(c.expected) != std::string::npos);
            CHECK(check_eaf(file.string()) == report.errors);
        } else {
            CHECK(report.errors.empty());
            CHECK(joined(report.warnings).find(c.expected) != std::string::npos);
        }
    }

    const auto missing = check_eaf((dir / "no-such-file.eaf").string());
    REQUIRE(missing.size() == 1);
    CHECK(missing[0].find("cannot read") != std::string::npos);
}

TEST_CASE("check_eaf: times should lie in the media when the media is at hand", "[elan]") {
    std::string video;
    try {
        video = slface_test::media("franck.mp4");
    } catch (const std::exception& e) {
        WARN(e.what());
        return;
    }
    const auto dir = slface_test::scratch_dir("elan_media_length");
    const VideoInfo info = probe_video(video);
    REQUIRE(info.fps > 0.0);
    REQUIRE(info.frame_count > 0);
    const double length_ms = static_cast<double>(info.frame_count) * 1000.0 / info.fps;

    EafDocument doc;
    doc.media_path = video;
    doc.tiers = {{"T", "", {{0.0, length_ms, "the whole video"}}}};
    write_eaf(doc, (dir / "inside.eaf").string());
    const auto inside = check_eaf_report((dir / "inside.eaf").string());
    INFO(joined(inside.errors) << joined(inside.warnings));
    CHECK(inside.errors.empty());
    CHECK(inside.warnings.empty());

    // ELAN shows such annotations past the end: a warning.
    doc.tiers = {{"T", "", {{0.0, length_ms + 60'000.0, "a minute too long"}}}};
    write_eaf(doc, (dir / "outside.eaf").string());
    const auto outside = check_eaf_report((dir / "outside.eaf").string());
    CHECK(outside.errors.empty());
    CHECK(joined(outside.warnings).find("past the end of the media") != std::string::npos);
}

TEST_CASE("check_eaf catches a broken copy of a file we wrote", "[elan]") {
    const auto dir = slface_test::scratch_dir("elan_broken_ours");
    const Track track = sample_track((dir / "v.mp4").string());
    write_eaf(head_pose_document(track), (dir / "ours.eaf").string());
    const std::string text = read(dir / "ours.eaf");
    REQUIRE(check_eaf((dir / "ours.eaf").string()).empty());

    write(dir / "dup.eaf", replaced(text, "ANNOTATION_ID=\"a2\"", "ANNOTATION_ID=\"a1\""));
    CHECK_FALSE(check_eaf((dir / "dup.eaf").string()).empty());
    write(dir / "cv.eaf", replaced(text, ">frontal</ANNOTATION_VALUE>", ">sideways</ANNOTATION_VALUE>"));
    CHECK(joined(check_eaf_report((dir / "cv.eaf").string()).warnings).find("\"sideways\" is not in vocabulary") !=
          std::string::npos);
}

TEST_CASE("frames CSV: the header, one row per frame, empty cells without a face", "[csv]") {
    const auto dir = slface_test::scratch_dir("csv_frames");
    Track track;
    track.video.fps = 24.0;
    for (int i = 0; i < 4; ++i) {
        TrackFrame f;
        f.index = i;
        f.time_ms = i * 1000.0 / 24.0;
        if (i != 2) {
            f.box = Box{1, 2, 3, 4};
            f.pose = HeadPose{50.0, 50.0, 50.0};  // raw: must not be what is written
            f.smoothed = HeadPose{5.0 + i, -3.004, 1.255};
        }
        track.frames.push_back(f);
    }
    // Frame 1: found by the tracker, a trusted pose, the mouth and the image-left eye covered
    // (the Track's occlusion segment says so, until frame 2); frame 3 held, a flagged pose, no
    // visibility.
    track.frames[1].face_source = TrackSource::tracked;
    track.frames[1].pose_confidence = 0.82349;
    Visibility seen;
    const float visible[] = {0.2f, 0.49949f, 0.9f, 1.0f, 0.5f, 0.75f};
    for (int r = 0; r < face_region_count; ++r) seen[std::size_t(r)].visible = visible[r];
    track.frames[1].visibility = seen;
    track.frames[3].face_source = TrackSource::held;
    track.frames[3].pose_confidence = 0.25;
    track.occlusions = {{track.frames[1].time_ms, track.frames[2].time_ms, "mouth + left eye"}};
    const auto csv = dir / "frames.csv";
    write_frames_csv(track, csv.string());
    const std::string text = read(csv);
    std::vector<std::string> lines;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) lines.push_back(line);

    const std::string header =
        "frame,time_ms,face,yaw,pitch,roll,eyebrow,eye,mouth_v,mouth_h,head_movement,blink,face_source,pose_confidence,"
        "vis_mouth,vis_left_eye,vis_right_eye,vis_left_brow,vis_right_brow,vis_face,occlusion";
    REQUIRE(lines.size() == 5);
    CHECK(lines[0] == header);
    // A pose without face_source or confidence (a TrackFrame made by hand): trusted, 1.
    CHECK(lines[1] == "0,0,0,5.00,-3.00,1.25,,,,,,,,1.000,,,,,,,");
    CHECK(lines[2] == "1,41.667,0,6.00,-3.00,1.25,,,,,,,tracked,0.823,0.200,0.499,0.900,1.000,0.500,0.750,mouth + left eye");
    CHECK(lines[3] == "2,83.333,,,,,,,,,,,,,,,,,,,");
    CHECK(lines[4] == "3,125,0,8.00,-3.00,1.25,,,,,,,held,0.250,,,,,,,");
    for (const auto& l : lines) CHECK(std::count(l.begin(), l.end(), ',') == 20);

    // Refused when it exists, replaced when allowed.
    CHECK_THROWS_AS(write_frames_csv(Track(), csv.string()), Error);
    CHECK(read(csv) == text);
    write_frames_csv(Track(), csv.string(), true);
    CHECK(read(csv) == header + "\n");
    CHECK(files_in(dir).size() == 1);
}

TEST_CASE("time series for ELAN: CSV, _tsconf.xml and linked files in the EAF", "[elan]") {
    const auto dir = slface_test::scratch_dir("elan_time_series");
    const Track track = sample_track((dir / "v.mp4").string());
    const TimeSeries series = head_pose_time_series(track);  // made on demand from the track
    REQUIRE(series.columns.size() == 3);
    REQUIRE(series.size() == track.frames.size());
    CHECK(series.times_ms.empty());
    const TimeSeries held = series.held();
    REQUIRE(held.times_ms.size() == track.frames.size());
    for (std::size_t i = 0; i < track.frames.size(); ++i) {
        CHECK(held.times_ms[i] == track.frames[i].time_ms);
        const auto& p = track.frames[i].smoothed;
        CHECK(held.columns[0].values[i].has_value() == p.has_value());
        if (p) CHECK((*held.columns[0].values[i] == p->yaw && *held.columns[1].values[i] == p->pitch &&
                      *held.columns[2].values[i] == p->roll));
    }

    const auto eaf = dir / "v.eaf";
    EafDocument doc = head_pose_document(track);
    doc.linked_files = write_time_series_files(series, eaf.string());
    REQUIRE(doc.linked_files.size() == 2);
    CHECK(doc.linked_files[0].path == (dir / "v_timeseries.csv").string());
    CHECK(doc.linked_files[1].path == (dir / "v_tsconf.xml").string());
    CHECK(tsconf_path_for(eaf.string()) == (dir / "v_tsconf.xml").string());

    // The CSV: a comment header, times in s.mmm (what ELAN reads as seconds), NaN in the gap.
    std::vector<std::string> lines;
    {
        std::istringstream in(read(dir / "v_timeseries.csv"));
        for (std::string l; std::getline(in, l);) lines.push_back(l);
    }
    REQUIRE(lines.size() == 76);
    CHECK(lines[0] == "# time_s,yaw,pitch,roll");
    CHECK(lines[1] == "0.000,0.000,0.000,12.000");
    CHECK(lines[17] == "0.640,25.000,0.000,12.000");
    CHECK(lines[31] == "1.200,NaN,NaN,NaN");
    CHECK(lines[75] == "2.960,0.000,0.000,-12.000");

    // The configuration ELAN's TimeSeriesViewer reads.
    const std::string conf = read(dir / "v_tsconf.xml");
    INFO(conf);
    CHECK(std::regex_search(conf, std::regex(R"(<timeseries date="[^"]+" version="1.0">)")));
    CHECK(conf.find("<tracksource sample-type=\"Discontinuous Rate\" source-url=\"file://" +
                    fs::absolute(dir / "v_timeseries.csv").string() + "\" time-column=\"0\">") != std::string::npos);
    CHECK(conf.find("<property key=\"provider\" value=\"mpi.eudico.client.annotator.timeseries.csv.CSVServiceProvider\"/>") !=
          std::string::npos);
    CHECK(count(conf, "<track derivative=\"0\" name=") == 3);
    CHECK(conf.find("<track derivative=\"0\" name=\"pitch\">") != std::string::npos);
    CHECK(conf.find("<pos col=\"2\" row=\"0\"/>") != std::string::npos);
    CHECK(conf.find("<range max=\"45\" min=\"-45\"/>") != std::string::npos);
    CHECK(conf.find("<units>degrees</units>") != std::string::npos);
    CHECK(std::regex_search(conf, std::regex(R"(<color>\d+,\d+,\d+</color>)")));

    write_eaf(doc, eaf.string());
    const std::string text = read(eaf);
    {
        // No warning either: the _tsconf.xml's source-url is the CSV's LINK_URL.
        const auto report = check_eaf_report(eaf.string());
        INFO(joined(report.errors) << joined(report.warnings));
        CHECK(report.errors.empty());
        CHECK(report.warnings.empty());
    }
    require_schema_valid(eaf);
    CHECK(text.find("<LINKED_FILE_DESCRIPTOR LINK_URL=\"file://" + fs::absolute(dir).string() +
                    "/v_timeseries.csv\" MIME_TYPE=\"text/plain\" RELATIVE_LINK_URL=\"./v_timeseries.csv\"/>") != std::string::npos);
    CHECK(text.find("MIME_TYPE=\"text/xml\" RELATIVE_LINK_URL=\"./v_tsconf.xml\"/>") != std::string::npos);

    // Read back: the same links, tiers and segments.
    const EafContents back = read_eaf(eaf.string());
    REQUIRE(back.linked_files.size() == 2);
    CHECK(back.linked_files[0].path == doc.linked_files[0].path);
    CHECK(back.linked_files[1].mime_type == "text/xml");
    REQUIRE(back.tiers.size() == doc.tiers.size());
    for (std::size_t t = 0; t < doc.tiers.size(); ++t) {
        CHECK(back.tiers[t].id == doc.tiers[t].id);
        CHECK(back.tiers[t].vocabulary_id == doc.tiers[t].vocabulary_id);
        CHECK(back.tiers[t].annotator == "libslface");
        const auto segments = back.tiers[t].segments();
        REQUIRE(segments.size() == doc.tiers[t].segments.size());
        for (std::size_t i = 0; i < segments.size(); ++i) {
            CHECK(segments[i].value == doc.tiers[t].segments[i].value);
            CHECK(segments[i].start_ms == Approx(doc.tiers[t].segments[i].start_ms).margin(0.5));
            CHECK(segments[i].end_ms == Approx(doc.tiers[t].segments[i].end_ms).margin(0.5));
        }
    }
    REQUIRE(back.vocabularies.size() == 3);
    CHECK(back.vocabularies[0].entries.size() == 3);
    CHECK(back.vocabularies[0].entries[0].id == "cveid0");
    CHECK(back.properties.count("slface:tier-digest:HeadYaw") == 1);

    // Refused: existing files without overwrite, and malformed series.
    CHECK_THROWS_AS(write_time_series_files(series, eaf.string()), Error);
    // The vector form writes the same bytes as the series made on demand.
    write_time_series_csv(held, (dir / "held.csv").string());
    CHECK(read(dir / "held.csv") == read(dir / "v_timeseries.csv"));
    TimeSeries bad = held;
    bad.columns[0].values.pop_back();
    CHECK_THROWS_AS(write_time_series_csv(bad, (dir / "bad.csv").string()), Error);
    bad = held;
    bad.columns[1].name = "yaw";
    CHECK_THROWS_AS(write_tsconf(bad, (dir / "x.csv").string(), (dir / "bad_tsconf.xml").string()), Error);
    bad = held;
    std::swap(bad.times_ms[3], bad.times_ms[4]);
    CHECK_THROWS_AS(write_time_series_csv(bad, (dir / "bad.csv").string()), Error);
    CHECK_FALSE(fs::exists(dir / "bad.csv"));
    CHECK_FALSE(fs::exists(dir / "bad_tsconf.xml"));
    // An empty track gives an empty series and a CSV of just the header.
    const TimeSeries empty = head_pose_time_series(Track());
    write_time_series_csv(empty, (dir / "empty.csv").string());
    CHECK(read(dir / "empty.csv") == "# time_s,yaw,pitch,roll\n");
}
