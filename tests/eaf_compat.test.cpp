// check_eaf and the file URLs, held against the two programs that matter: ELAN, which reads
// and writes the files, and pympi-ling, which many linguists use to write them.
//  - pympi-ling: the test writes files the way pympi-ling 1.70's Eaf/to_eaf does (its element
//    and attribute order, its IDs starting at ts2/a2, a new pair of slots per annotation, slots
//    in creation order, its "lastUsedAnnotation" 0 property instead of lastUsedAnnotationId,
//    ref annotations after the alignable ones); ELAN opens such files, so check_eaf must pass
//    them with warnings only.
//  - ELAN: its URL rules are ported here from its source (nl.mpi.util.FileUtility
//    pathToURLString / getRelativePath / getAbsolutePath / urlToAbsPath, ElanFrame2.checkMedia,
//    LinkedFileDescriptorUtil's source-url match), and what write_eaf writes must be what
//    ELAN writes for the same file and lead ELAN's reading rule back to it.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "slface/io/eaf.hpp"
#include "test_support.hpp"

using namespace slface;
namespace fs = std::filesystem;

namespace {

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

bool has(const std::vector<std::string>& lines, const std::string& what) { return joined(lines).find(what) != std::string::npos; }

std::string replaced(std::string s, const std::string& from, const std::string& to) {
    const auto pos = s.find(from);
    REQUIRE(pos != std::string::npos);
    return s.replace(pos, from.size(), to);
}

// xmllint's verdict with the given schema.
bool schema_valid(const fs::path& file, const std::string& version, std::string* log = nullptr) {
    const std::string out = file.string() + ".xmllint.log";
    const std::string cmd = "xmllint --noout --schema '" + slface_test::schema_path(version) + "' '" + file.string() + "' > '" +
                            out + "' 2>&1";
    const int rc = std::system(cmd.c_str());
    if (log) *log = read(out);
    fs::remove(out);
    return rc == 0;
}

// ---------------------------------------------------------------------------------------------
// pympi-ling's writer (pympi/Elan.py, version 1.70: Eaf.__init__, add_*, generate_ts_id,
// generate_annotation_id, to_adocument, indent; ElementTree's serialisation).

using Attrs = std::vector<std::pair<std::string, std::string>>;  // in insertion order, as dicts

struct XmlElement {
    std::string name;
    Attrs attrs;
    std::string text;
    std::vector<XmlElement> children;
};

std::string et_escape(const std::string& s, bool attribute) {
    std::string out;
    for (char c : s) {
        if (c == '&') out += "&amp;";
        else if (c == '<') out += "&lt;";
        else if (c == '>') out += "&gt;";
        else if (attribute && c == '"') out += "&quot;";
        else if (attribute && c == '\n') out += "&#10;";
        else out.push_back(c);
    }
    return out;
}

// ElementTree.write after pympi's indent(): a tab per level, "<x />" for an empty element.
void et_write(const XmlElement& e, int level, std::string& out) {
    out += "<" + e.name;
    for (const auto& [k, v] : e.attrs) out += " " + k + "=\"" + et_escape(v, true) + "\"";
    if (e.children.empty() && e.text.empty()) {
        out += " />";
        return;
    }
    out += ">" + et_escape(e.text, false);
    for (const auto& c : e.children) {
        out += "\n" + std::string(static_cast<std::size_t>(level + 1), '\t');
        et_write(c, level + 1, out);
    }
    if (!e.children.empty()) out += "\n" + std::string(static_cast<std::size_t>(level), '\t');
    out += "</" + e.name + ">";
}

struct PympiEaf {
    struct Tier {
        std::string id;
        Attrs attrs;
        std::vector<std::tuple<std::string, std::string, std::string, std::string>> aligned;  // id, ts1, ts2, value
        std::vector<std::tuple<std::string, std::string, std::string, std::string>> refs;     // id, ref, value, prev
    };
    int maxts = 1, maxaid = 1;
    std::vector<std::pair<std::string, long long>> timeslots;
    std::vector<Tier> tiers;
    std::vector<Attrs> linguistic_types;
    std::vector<std::tuple<std::string, std::string, std::string>> languages;
    std::vector<std::pair<std::string, std::string>> locales;
    struct Cv {
        std::string id;
        std::vector<std::pair<std::string, std::string>> descriptions;  // lang, text
        std::vector<std::pair<std::string, std::vector<std::tuple<std::string, std::string, std::string>>>> entries;
        std::string ext_ref;
    };
    std::vector<Cv> vocabularies;
    std::vector<Attrs> media;
    std::vector<std::pair<std::string, std::string>> properties;
    std::vector<std::tuple<std::string, std::string, std::string>> external_refs;

    PympiEaf() {
        add_linguistic_type("default-lt");
        properties.emplace_back("lastUsedAnnotation", "0");
        add_tier("default");
    }
    void add_linguistic_type(const std::string& id, const std::string& constraint = "", bool alignable = true,
                             const std::string& cv = "") {
        Attrs a{{"LINGUISTIC_TYPE_ID", id}, {"TIME_ALIGNABLE", alignable ? "true" : "false"}, {"GRAPHIC_REFERENCES", "false"}};
        if (!constraint.empty()) a.emplace_back("CONSTRAINTS", constraint);
        if (!cv.empty()) a.emplace_back("CONTROLLED_VOCABULARY_REF", cv);  // set by the user in the dict
        linguistic_types.push_back(a);
    }
    void add_tier(const std::string& id, const std::string& ling = "default-lt", const std::string& parent = "",
                  const std::string& part = "", const std::string& ann = "", const std::string& language = "") {
        Attrs a{{"TIER_ID", id}, {"LINGUISTIC_TYPE_REF", ling}};
        if (!parent.empty()) a.emplace_back("PARENT_REF", parent);
        if (!part.empty()) a.emplace_back("PARTICIPANT", part);
        if (!language.empty()) a.emplace_back("LANG_REF", language);
        if (!ann.empty()) a.emplace_back("ANNOTATOR", ann);
        tiers.push_back({id, a, {}, {}});
    }
    Tier& tier(const std::string& id) {
        for (auto& t : tiers)
            if (t.id == id) return t;
        FAIL("no tier " << id);
        return tiers.front();
    }
    std::string generate_ts_id(long long time) {
        const std::string ts = "ts" + std::to_string(++maxts);  // maxts starts at 1: the first slot is ts2
        timeslots.emplace_back(ts, time);
        return ts;
    }
    std::string generate_annotation_id() { return "a" + std::to_string(++maxaid); }  // likewise a2
    std::string add_annotation(const std::string& tier_id, long long start, long long end, const std::string& value) {
        REQUIRE(start < end);  // pympi refuses zero and negative lengths, and negative starts
        REQUIRE(start >= 0);
        const std::string s = generate_ts_id(start), e = generate_ts_id(end);
        const std::string aid = generate_annotation_id();
        tier(tier_id).aligned.emplace_back(aid, s, e, value);
        return aid;
    }
    long long slot(const std::string& id) const {
        for (const auto& [k, v] : timeslots)
            if (k == id) return v;
        return -1;
    }
    // The first annotation of tier2 (in insertion order) whose interval holds `time`.
    std::string add_ref_annotation(const std::string& tier_id, const std::string& tier2, long long time, const std::string& value,
                                   const std::string& prev = "") {
        std::string ann;
        for (const auto& [aid, b, e, v] : tier(tier2).aligned) {
            (void)v;
            if (slot(b) <= time && slot(e) >= time) {
                ann = aid;
                break;
            }
        }
        REQUIRE(!ann.empty());
        const std::string aid = generate_annotation_id();
        tier(tier_id).refs.emplace_back(aid, ann, value, prev);
        return aid;
    }

    std::string to_eaf() const {
        XmlElement doc{"ANNOTATION_DOCUMENT",
                       {{"AUTHOR", "pympi"},
                        {"DATE", "2024-03-01T12:00:00+01:00"},
                        {"VERSION", "2.8"},
                        {"FORMAT", "2.8"},
                        {"xmlns:xsi", "http://www.w3.org/2001/XMLSchema-instance"},
                        {"xsi:noNamespaceSchemaLocation", "http://www.mpi.nl/tools/elan/EAFv2.8.xsd"}},
                       "",
                       {}};
        XmlElement header{"HEADER", {}, "", {}};  // pympi's header dict starts empty
        for (const auto& m : media) header.children.push_back({"MEDIA_DESCRIPTOR", m, "", {}});
        for (const auto& [k, v] : properties) header.children.push_back({"PROPERTY", {{"NAME", k}}, v, {}});
        doc.children.push_back(header);
        XmlElement order{"TIME_ORDER", {}, "", {}};
        auto sorted = timeslots;  // to_adocument sorts by the number in the ID: creation order
        std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) {
            return std::stol(a.first.substr(2)) < std::stol(b.first.substr(2));
        });
        for (const auto& [id, t] : sorted)
            order.children.push_back({"TIME_SLOT", {{"TIME_SLOT_ID", id}, {"TIME_VALUE", std::to_string(t)}}, "", {}});
        doc.children.push_back(order);
        for (const auto& t : tiers) {
            XmlElement tier{"TIER", t.attrs, "", {}};
            for (const auto& [aid, s, e, v] : t.aligned)
                tier.children.push_back(
                    {"ANNOTATION",
                     {},
                     "",
                     {{"ALIGNABLE_ANNOTATION", {{"ANNOTATION_ID", aid}, {"TIME_SLOT_REF1", s}, {"TIME_SLOT_REF2", e}}, "",
                       {{"ANNOTATION_VALUE", {}, v, {}}}}}});
            for (const auto& [aid, ref, v, prev] : t.refs) {
                Attrs a{{"ANNOTATION_ID", aid}, {"ANNOTATION_REF", ref}};
                if (!prev.empty()) a.emplace_back("PREVIOUS_ANNOTATION", prev);
                tier.children.push_back({"ANNOTATION", {}, "", {{"REF_ANNOTATION", a, "", {{"ANNOTATION_VALUE", {}, v, {}}}}}});
            }
            doc.children.push_back(tier);
        }
        for (const auto& lt : linguistic_types) doc.children.push_back({"LINGUISTIC_TYPE", lt, "", {}});
        for (const auto& [code, country] : locales) {
            Attrs a{{"LANGUAGE_CODE", code}};
            if (!country.empty()) a.emplace_back("COUNTRY_CODE", country);
            doc.children.push_back({"LOCALE", a, "", {}});
        }
        for (const auto& [id, def, label] : languages)
            doc.children.push_back({"LANGUAGE", {{"LANG_ID", id}, {"LANG_DEF", def}, {"LANG_LABEL", label}}, "", {}});
        const char* constraints[][2] = {
            {"Time_Subdivision", "Time subdivision of parent annotation's time interval, no time gaps allowed within this interval"},
            {"Symbolic_Subdivision", "Symbolic subdivision of a parent annotation. Annotations refering to the same parent are ordered"},
            {"Symbolic_Association", "1-1 association with a parent annotation"},
            {"Included_In", "Time alignable annotations within the parent annotation's time interval, gaps are allowed"}};
        for (const auto& c : constraints) doc.children.push_back({"CONSTRAINT", {{"STEREOTYPE", c[0]}, {"DESCRIPTION", c[1]}}, "", {}});
        for (const auto& cv : vocabularies) {
            Attrs a{{"CV_ID", cv.id}};
            if (!cv.ext_ref.empty()) a.emplace_back("EXT_REF", cv.ext_ref);
            XmlElement e{"CONTROLLED_VOCABULARY", a, "", {}};
            for (const auto& [lang, text] : cv.descriptions) e.children.push_back({"DESCRIPTION", {{"LANG_REF", lang}}, text, {}});
            for (const auto& [cveid, values] : cv.entries) {
                XmlElement entry{"CV_ENTRY_ML", {{"CVE_ID", cveid}}, "", {}};
                for (const auto& [value, lang, description] : values) {
                    Attrs va{{"LANG_REF", lang}};
                    if (!description.empty()) va.emplace_back("DESCRIPTION", description);
                    entry.children.push_back({"CVE_VALUE", va, value, {}});
                }
                e.children.push_back(entry);
            }
            doc.children.push_back(e);
        }
        for (const auto& [id, type, value] : external_refs)
            doc.children.push_back({"EXTERNAL_REF", {{"EXT_REF_ID", id}, {"TYPE", type}, {"VALUE", value}}, "", {}});
        std::string out = "<?xml version='1.0' encoding='UTF-8'?>\n";
        et_write(doc, 0, out);
        return out + "\n";
    }
};

// What a pympi-ling user writes for a short session: annotations entered in the order a
// script finds them (not in time order, tiers interleaved), a vocabulary tier with a value
// outside it, two overlapping glosses, reference tiers of both symbolic kinds.
PympiEaf pympi_session(const std::string& media_url = "") {
    PympiEaf eaf;
    if (!media_url.empty()) eaf.media.push_back({{"MEDIA_URL", media_url}, {"MIME_TYPE", "video/mp4"}});
    eaf.languages.emplace_back("eng", "http://cdb.iso.org/lg/CDB-00138502-001", "English (eng)");
    eaf.vocabularies.push_back({"Hands", {{"eng", "the hand that signs"}}, {{"cv-r", {{"right", "eng", "right hand"}}}, {"cv-l", {{"left", "eng", ""}}}}, ""});
    eaf.add_linguistic_type("gloss");
    eaf.add_linguistic_type("hand", "", true, "Hands");
    eaf.add_linguistic_type("translation", "Symbolic_Association", false);
    eaf.add_linguistic_type("morph", "Symbolic_Subdivision", false);
    eaf.add_tier("Gloss", "gloss", "", "S1", "RA");
    eaf.add_tier("Hand", "hand", "", "S1");
    eaf.add_tier("Translation", "translation", "Gloss", "", "", "eng");
    eaf.add_tier("Morph", "morph", "Gloss");
    eaf.add_annotation("Gloss", 2000, 2600, "HOUSE");
    eaf.add_annotation("Hand", 2000, 2600, "right");
    eaf.add_annotation("Gloss", 500, 1200, "I");
    eaf.add_annotation("Hand", 400, 1300, "both");  // not in the vocabulary: pympi does not check
    eaf.add_annotation("Gloss", 1100, 1900, "GO");   // overlaps "I": pympi does not check
    eaf.add_annotation("default", 0, 300, "start");
    eaf.add_ref_annotation("Translation", "Gloss", 2300, "house");
    eaf.add_ref_annotation("Translation", "Gloss", 800, "I");
    const std::string m1 = eaf.add_ref_annotation("Morph", "Gloss", 2300, "HOU");
    eaf.add_ref_annotation("Morph", "Gloss", 2300, "SE", m1);
    return eaf;
}

// ---------------------------------------------------------------------------------------------
// ELAN's URL rules, ported from its source (nl.mpi.util.FileUtility, ElanFrame2.checkMedia).

// Java's String.split("/"): trailing empty strings dropped, leading ones kept.
std::vector<std::string> java_split(const std::string& s) {
    std::vector<std::string> parts;
    std::size_t start = 0;
    while (true) {
        const std::size_t slash = s.find('/', start);
        parts.push_back(s.substr(start, slash == std::string::npos ? std::string::npos : slash - start));
        if (slash == std::string::npos) break;
        start = slash + 1;
    }
    while (!parts.empty() && parts.back().empty()) parts.pop_back();
    return parts;
}

std::string elan_path_to_url_string(std::string path) {  // FileUtility.pathToURLString
    if (path.rfind("file:", 0) == 0) path = path.substr(5);
    int n = 0;
    while (!path.empty() && path[0] == '/') {
        path = path.substr(1);
        ++n;
    }
    return (n == 2 ? "file://" : "file:///") + path;
}

std::string elan_url_to_abs_path(std::string f) {  // FileUtility.urlToAbsPath (POSIX paths)
    if (f.rfind("file:", 0) == 0) {
        f = f.substr(5);
        if (f.rfind("///", 0) == 0) f = f.substr(2);
    }
    return f;
}

// FileUtility.getRelativePath; nullopt where ELAN returns null.
std::optional<std::string> elan_get_relative_path(const std::string& reference, const std::string& resource) {
    if (resource.rfind("../", 0) == 0 || resource.rfind("./", 0) == 0) return resource;
    const std::string ref = elan_url_to_abs_path(reference), res = elan_url_to_abs_path(resource);
    std::size_t ns_ref = 0, ns_res = 0;
    while (ns_ref < ref.size() && ref[ns_ref] == '/') ++ns_ref;
    while (ns_res < res.size() && res[ns_res] == '/') ++ns_res;
    if (ns_ref != ns_res) return std::nullopt;
    auto ref2 = java_split(ref), res2 = java_split(res);
    const std::vector<std::string> rf(ref2.begin() + static_cast<long>(ns_ref), ref2.end());
    const std::vector<std::string> rs(res2.begin() + static_cast<long>(ns_res), res2.end());
    if (!rf.empty() && !rs.empty() && rf[0] != rs[0]) return std::nullopt;
    std::size_t i = 0;
    while (i < std::min(rf.size(), rs.size()) && rf[i] == rs[i]) ++i;
    std::size_t rest = i;
    std::string out;
    if (i == rf.size() - 1) {
        out = "./";
    } else if (i == rf.size()) {
        out = "./";
        --rest;
    } else {
        while (i < rf.size() - 1) {
            out += "../";
            ++i;
        }
    }
    for (i = rest; i + 1 < rs.size(); ++i) out += rs[i] + "/";
    return out + rs[i];
}

std::string elan_get_absolute_path(const std::string& reference, const std::string& resource) {  // FileUtility.getAbsolutePath
    if (resource.rfind("../", 0) != 0 && resource.rfind("./", 0) != 0) return resource;
    const auto rf = java_split(elan_url_to_abs_path(reference));
    const auto rs = java_split(elan_url_to_abs_path(resource));
    std::size_t i = 0;
    while (i < rs.size() && rs[i] == "..") ++i;
    const std::size_t base = i;
    std::string out;
    for (std::size_t s = 0; s + base + 1 < rf.size(); ++s) out += rf[s] + "/";
    if (resource.rfind("./", 0) == 0) i = 1;
    for (; i + 1 < rs.size(); ++i) out += rs[i] + "/";
    return out + rs[i];
}

// new File(name).exists(): java.io.File drops repeated slashes; no decoding of anything.
bool java_file_exists(std::string name) {
    for (std::size_t k; (k = name.find("//")) != std::string::npos;) name.erase(k, 1);
    std::error_code ec;
    return fs::exists(name, ec);
}

// ElanFrame2.checkMedia for one descriptor: the file ELAN opens, or "" (it asks the user).
std::string elan_finds(const std::string& url, const std::string& relative_url, const fs::path& eaf) {
    const std::string eaf_dir = fs::absolute(eaf).parent_path().string();
    const std::string full_eaf_url = elan_path_to_url_string(fs::absolute(eaf).string());
    const std::size_t colon = url.find(':');
    std::string file_name = colon == std::string::npos ? url : url.substr(colon + 1);
    if (java_file_exists(file_name)) return fs::path(elan_url_to_abs_path("file:" + file_name)).lexically_normal().string();
    const std::string local = fs::path(file_name).filename().string();
    if (java_file_exists(eaf_dir + "/" + local)) return eaf_dir + "/" + local;
    if (!relative_url.empty()) {
        std::string rel = relative_url;
        if (rel.rfind("file:/", 0) == 0) rel = rel.substr(6);
        const std::string abs = elan_get_absolute_path(full_eaf_url, rel);
        if (java_file_exists(abs)) return fs::path(abs).lexically_normal().string();
    }
    for (const char* dir : {"/../Media/", "/../media/"})
        if (java_file_exists(eaf_dir + dir + local)) return fs::path(eaf_dir + dir + local).lexically_normal().string();
    return {};
}

std::string attribute_of(const std::string& text, const std::string& element, const std::string& attribute, std::size_t nth = 0) {
    const std::regex re("<" + element + "[^>]*\\s" + attribute + "=\"([^\"]*)\"");
    std::size_t k = 0;
    for (std::sregex_iterator it(text.begin(), text.end(), re), end; it != end; ++it, ++k)
        if (k == nth) return (*it)[1].str();
    return "<missing>";
}

std::string xml_unescape(std::string s) {
    for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{{"&quot;", "\""}, {"&apos;", "'"}, {"&lt;", "<"}, {"&gt;", ">"}, {"&amp;", "&"}})
        for (std::size_t k; (k = s.find(from)) != std::string::npos;) s.replace(k, from.size(), to);
    return s;
}

Track tiny_track(const std::string& video) {
    Track t;
    t.video.path = video;
    t.video.fps = 25.0;
    for (int i = 0; i < 50; ++i) {
        TrackFrame f;
        f.index = i;
        f.time_ms = i * 40.0;
        HeadPose p;
        p.yaw = i < 25 ? 0.0 : 25.0;
        f.box = Box{10, 10, 50, 50};
        f.pose = p;
        f.smoothed = p;
        t.frames.push_back(f);
    }
    t.duration_ms = 2000.0;
    analyze_track(t);  // what the pipeline does at the end of every video
    return t;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST_CASE("pympi-ling's files pass check_eaf with warnings only, as ELAN opens them", "[eaf_compat]") {
    const auto dir = slface_test::scratch_dir("eaf_compat_pympi");
    const auto file = dir / "session.eaf";
    write(file, pympi_session().to_eaf());
    const std::string text = read(file);
    INFO(text);
    // The emulation is faithful where it matters: pympi's IDs, its slot order, its property.
    REQUIRE(text.find("<TIME_SLOT TIME_SLOT_ID=\"ts2\" TIME_VALUE=\"2000\" />") != std::string::npos);
    REQUIRE(text.find("<PROPERTY NAME=\"lastUsedAnnotation\">0</PROPERTY>") != std::string::npos);
    REQUIRE(text.find("lastUsedAnnotationId") == std::string::npos);
    REQUIRE(text.find("ANNOTATION_ID=\"a2\"") != std::string::npos);
    std::string log;
    CHECK(schema_valid(file, "2.8", &log));  // pympi writes EAF 2.8; ELAN's schema accepts it
    INFO(log);

    const EafCheckReport report = check_eaf_report(file.string());
    INFO("errors:\n" << joined(report.errors) << "warnings:\n" << joined(report.warnings));
    CHECK(report.errors.empty());
    CHECK(check_eaf(file.string()).empty());
    CHECK(has(report.warnings, "the time slots are not in time order (ELAN sorts them)"));
    CHECK(has(report.warnings, "no PROPERTY lastUsedAnnotationId"));
    CHECK(has(report.warnings, "value \"both\" is not in vocabulary \"Hands\""));
    CHECK(has(report.warnings, "overlaps"));
    CHECK(report.warnings.size() == 4);

    // read_eaf takes the slots by ID, whatever their order.
    const EafContents eaf = read_eaf(file.string());
    const auto* gloss = eaf.tier("Gloss");
    REQUIRE(gloss);
    REQUIRE(gloss->annotations.size() == 3);
    CHECK(gloss->annotations[1].value == "I");
    CHECK(gloss->annotations[1].start_ms == Approx(500.0));
    CHECK(gloss->annotations[1].end_ms == Approx(1200.0));
    const auto* morph = eaf.tier("Morph");
    REQUIRE(morph);
    REQUIRE(morph->annotations.size() == 2);
    CHECK(morph->annotations[0].start_ms == Approx(2000.0));
    CHECK(morph->annotations[1].end_ms == Approx(2600.0));

    // Merged with our tiers, the file still opens in ELAN: warnings, no error.
    const auto merged = dir / "merged.eaf";
    merge_eaf(file.string(), head_pose_document(tiny_track((dir / "v.mp4").string())), merged.string());
    const EafCheckReport after = check_eaf_report(merged.string());
    INFO("merged errors:\n" << joined(after.errors));
    CHECK(after.errors.empty());
    CHECK(has(after.warnings, "not in time order"));
}

TEST_CASE("slface check-eaf prints warnings and errors, exits 0 with warnings only, 1 with an error", "[eaf_compat]") {
    const auto dir = slface_test::scratch_dir("eaf_compat_cli");
    const std::string pympi = pympi_session().to_eaf();
    write(dir / "pympi.eaf", pympi);
    write(dir / "broken.eaf", replaced(pympi, "TIME_SLOT_REF2=\"ts3\"", "TIME_SLOT_REF2=\"ts99\""));
    const std::string q = "'" + (dir / "pympi.eaf").string() + "'";

    auto r = slface_test::run_program("slface", "check-eaf " + q, dir);
    INFO(r.out << r.err);
    CHECK(r.status == 0);
    CHECK(r.out.find((dir / "pympi.eaf").string() + ": warning: ") != std::string::npos);
    CHECK(r.out.find(": error: ") == std::string::npos);
    CHECK(r.out.find((dir / "pympi.eaf").string() + ": ok (4 warnings)") != std::string::npos);

    r = slface_test::run_program("slface", "check-eaf --strict " + q, dir);
    CHECK(r.status == 1);
    CHECK(r.out.find(": ok") == std::string::npos);
    CHECK(r.out.find(": warning: ") != std::string::npos);

    r = slface_test::run_program("slface", "check-eaf " + q + " '" + (dir / "broken.eaf").string() + "'", dir);
    CHECK(r.status == 1);
    CHECK(r.out.find((dir / "broken.eaf").string() + ": error: ") != std::string::npos);
    CHECK(r.out.find("\"ts99\" is not a time slot") != std::string::npos);

    r = slface_test::run_program("slface", "check-eaf --help", dir);
    CHECK(r.status == 0);
    CHECK(r.out.find("--strict") != std::string::npos);
    CHECK(r.out.find("warnings") != std::string::npos);
    CHECK(r.out.find("Exit status: 0 when no file has an error") != std::string::npos);
}

TEST_CASE("ELAN's sample and the linguist fixture have no error; broken files still do", "[eaf_compat]") {
    for (const std::string& file : {slface_test::linguist_eaf(), slface_test::shared_dir().empty()
                                                                     ? std::string()
                                                                     : slface_test::shared_dir() + "/elan/elan-sample-3.0.eaf"}) {
        if (file.empty()) continue;
        const auto report = check_eaf_report(file);
        INFO(file << "\n" << joined(report.errors) << joined(report.warnings));
        CHECK(report.errors.empty());
        CHECK(report.warnings.empty());
    }

    const auto dir = slface_test::scratch_dir("eaf_compat_broken");
    const std::string base = read(slface_test::linguist_eaf());
    struct Case {
        const char* name;
        std::string text;
        const char* expected;
    };
    const std::vector<Case> errors = {
        {"dangling slot", replaced(base, "TIME_SLOT_REF2=\"ts11\">", "TIME_SLOT_REF2=\"ts42\">"), "\"ts42\" is not a time slot"},
        {"duplicate annotation ID", replaced(base, "ANNOTATION_ID=\"a3\"", "ANNOTATION_ID=\"a2\""), "duplicate ID \"a2\""},
        {"duplicate slot ID", replaced(base, "TIME_SLOT_ID=\"ts13\"", "TIME_SLOT_ID=\"ts12\""), "duplicate ID \"ts12\""},
        {"parent cycle",
         replaced(replaced(base, "PARTICIPANT=\"Signer A\" TIER_ID=\"Gloss@A\"", "PARENT_REF=\"Function@A\" PARTICIPANT=\"Signer A\" TIER_ID=\"Gloss@A\""),
                  "LINGUISTIC_TYPE_REF=\"Gloss\" PARENT_REF", "LINGUISTIC_TYPE_REF=\"Translation\" PARENT_REF"),
         "its parent tiers form a cycle"},
        {"PREVIOUS_ANNOTATION loop",
         replaced(base, "ANNOTATION_ID=\"a11\" ANNOTATION_REF=\"a1\">", "ANNOTATION_ID=\"a11\" ANNOTATION_REF=\"a1\" PREVIOUS_ANNOTATION=\"a12\">"),
         "PREVIOUS_ANNOTATION links form a loop"},
        {"two first children", replaced(base, " PREVIOUS_ANNOTATION=\"a11\"", ""), "both come first under a1"},
        {"unknown linguistic type", replaced(base, "LINGUISTIC_TYPE_REF=\"default-lt\" TIER_ID=\"Comments\"", "LINGUISTIC_TYPE_REF=\"notes\" TIER_ID=\"Comments\""),
         "unknown linguistic type \"notes\""},
        {"unknown parent tier", replaced(base, "PARENT_REF=\"Morph@A\"", "PARENT_REF=\"Morph@C\""), "unknown parent tier \"Morph@C\""},
        {"time not a number", replaced(base, "TIME_VALUE=\"3000\"", "TIME_VALUE=\"3.0s\""), "is not an integer"},
        {"dangling parent annotation", replaced(base, "ANNOTATION_ID=\"a15\" ANNOTATION_REF=\"a2\"", "ANNOTATION_ID=\"a15\" ANNOTATION_REF=\"a99\""),
         "\"a99\" is not an annotation"},
        {"unknown constraint", replaced(base, "CONSTRAINTS=\"Included_In\"", "CONSTRAINTS=\"Included\""), "unknown constraint \"Included\""},
        {"not well-formed", base.substr(0, base.size() / 3), "not well-formed XML"},
    };
    for (const auto& c : errors) {
        const auto file = dir / (std::string(c.name) + ".eaf");
        write(file, c.text);
        const auto report = check_eaf_report(file.string());
        INFO(c.name << ":\n" << joined(report.errors));
        CHECK(has(report.errors, c.expected));
    }
    // Tolerated by ELAN: warnings only.
    const std::vector<Case> warnings = {
        {"annotation ID equal to a slot ID", replaced(base, "ANNOTATION_ID=\"a10\"", "ANNOTATION_ID=\"ts1\""),
         "duplicate ID \"ts1\" (ALIGNABLE_ANNOTATION; first used by TIME_SLOT"},
        {"CVE_REF to no entry", replaced(base, "CVE_REF=\"phase-retr\" TIME_SLOT_REF1=\"ts4\"", "CVE_REF=\"phase-hold\" TIME_SLOT_REF1=\"ts4\""),
         "CVE_REF \"phase-hold\" is not an entry"},
        {"no lastUsedAnnotationId", replaced(base, "<PROPERTY NAME=\"lastUsedAnnotationId\">17</PROPERTY>", ""), "no PROPERTY lastUsedAnnotationId"},
        {"unknown tier language", replaced(base, "LANG_REF=\"eng\" LINGUISTIC_TYPE_REF=\"Translation\"", "LANG_REF=\"deu\" LINGUISTIC_TYPE_REF=\"Translation\""),
         "unknown language \"deu\""},
    };
    for (const auto& c : warnings) {
        const auto file = dir / (std::string(c.name) + ".eaf");
        write(file, c.text);
        const auto report = check_eaf_report(file.string());
        INFO(c.name << ":\nerrors:\n" << joined(report.errors) << "warnings:\n" << joined(report.warnings));
        CHECK(report.errors.empty());
        CHECK(has(report.warnings, c.expected));
    }
}

TEST_CASE("check_eaf is linear in the number of chained tiers", "[eaf_compat]") {
    const auto dir = slface_test::scratch_dir("eaf_compat_chain");
    auto chained = [&](int n, bool loop) {
        std::string s = R"(<?xml version="1.0" encoding="UTF-8"?>
<ANNOTATION_DOCUMENT AUTHOR="" DATE="2024-01-01T00:00:00+00:00" FORMAT="3.0" VERSION="3.0">
<HEADER MEDIA_FILE="" TIME_UNITS="milliseconds"/>
<TIME_ORDER/>
)";
        for (int i = 0; i < n; ++i) {
            const std::string parent = i > 0 ? "t" + std::to_string(i - 1) : (loop ? "t" + std::to_string(n - 1) : "");
            s += "<TIER LINGUISTIC_TYPE_REF=\"" + std::string(i > 0 || loop ? "sub" : "top") + "\"" +
                 (parent.empty() ? "" : " PARENT_REF=\"" + parent + "\"") + " TIER_ID=\"t" + std::to_string(i) + "\"/>\n";
        }
        s += R"(<LINGUISTIC_TYPE LINGUISTIC_TYPE_ID="top" TIME_ALIGNABLE="true"/>
<LINGUISTIC_TYPE CONSTRAINTS="Symbolic_Association" LINGUISTIC_TYPE_ID="sub" TIME_ALIGNABLE="false"/>
<CONSTRAINT DESCRIPTION="1-1 association with a parent annotation" STEREOTYPE="Symbolic_Association"/>
</ANNOTATION_DOCUMENT>
)";
        return s;
    };
    for (const int n : {4000, 20000}) {
        write(dir / "chain.eaf", chained(n, false));
        const auto t0 = std::chrono::steady_clock::now();
        const auto report = check_eaf_report((dir / "chain.eaf").string());
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        INFO(n << " chained tiers: " << s << " s\n" << joined(report.errors));
        CHECK(report.errors.empty());
        CHECK(s < 5.0);  // a generous bound; the quadratic walk took 23 s for 4,000

        write(dir / "loop.eaf", chained(n, true));
        const auto t1 = std::chrono::steady_clock::now();
        const auto looped = check_eaf_report((dir / "loop.eaf").string());
        const double s2 = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
        INFO(n << " tiers in one loop: " << s2 << " s");
        CHECK(looped.errors.size() == static_cast<std::size_t>(n));
        CHECK(has(looped.errors, "tier \"t0\": its parent tiers form a cycle"));
        CHECK(s2 < 5.0);
    }
}

TEST_CASE("file URLs are exactly what ELAN writes, and ELAN's reading rule finds the files", "[eaf_compat]") {
    const auto root = slface_test::scratch_dir("eaf_compat_urls");
    const std::vector<std::string> names = {"plain.mp4", "my clip.mp4", "take #2.mp4", "100% done.mp4", "café é.mp4",
                                            "a%20b.mp4" /* a literal %20, not an escape */, "séance #3 100% x.mp4"};
    for (const auto& name : names) {
        INFO("media file " << name);
        const fs::path session = root / "séance 1 #A" / name.substr(0, name.find('.'));
        fs::create_directories(session / "media");
        fs::create_directories(session / "eaf" / "deep");
        const fs::path media = session / "media" / name;
        write(media, "not really a video");
        const fs::path eaf = session / "eaf" / "deep" / "x.eaf";

        EafDocument doc;
        doc.media_path = media.string();
        doc.tiers = {{"T", "", {{0.0, 100.0, "x"}}}};
        TimeSeries series;
        series.times_ms = {0.0, 40.0};
        series.columns = {{"yaw", {0.5, 1.0}, "degrees", "", -60.0, 60.0, {}}};
        doc.linked_files = write_time_series_files(series, eaf.string());
        write_eaf(doc, eaf.string());
        const std::string text = read(eaf);

        // Written as ELAN writes them: pathToURLString, getRelativePath(eaf URL, media URL).
        const std::string media_url = xml_unescape(attribute_of(text, "MEDIA_DESCRIPTOR", "MEDIA_URL"));
        const std::string relative = xml_unescape(attribute_of(text, "MEDIA_DESCRIPTOR", "RELATIVE_MEDIA_URL"));
        CHECK(media_url == elan_path_to_url_string(fs::absolute(media).string()));
        const auto expected_rel = elan_get_relative_path(elan_path_to_url_string(fs::absolute(eaf).string()), media_url);
        REQUIRE(expected_rel.has_value());
        CHECK(relative == *expected_rel);
        CHECK(relative == "../../media/" + name);
        const std::string csv_url = xml_unescape(attribute_of(text, "LINKED_FILE_DESCRIPTOR", "LINK_URL", 0));
        const std::string csv_rel = xml_unescape(attribute_of(text, "LINKED_FILE_DESCRIPTOR", "RELATIVE_LINK_URL", 0));
        CHECK(csv_url == elan_path_to_url_string(fs::absolute(doc.linked_files[0].path).string()));
        CHECK(csv_rel == "./x_timeseries.csv");
        // The _tsconf.xml's source-url is the CSV's LINK_URL, character for character.
        const std::string conf = read(doc.linked_files[1].path);
        CHECK(xml_unescape(attribute_of(conf, "tracksource", "source-url")) == csv_url);
        const auto report = check_eaf_report(eaf.string());
        INFO(joined(report.errors) << joined(report.warnings));
        CHECK(report.errors.empty());
        CHECK(report.warnings.empty());
        // The schema's xsd:anyURI, as libxml2 checks it, takes spaces and accented letters but
        // not a second '#' or a '%' without two hex digits after it. ELAN writes such URLs all
        // the same (its parser reports schema errors and reads on), and so do we.
        const bool strict_uri = std::count(media_url.begin(), media_url.end(), '#') <= 1 &&
                                std::regex_match(media_url, std::regex("([^%]|%[0-9A-Fa-f]{2})*"));
        std::string log;
        CHECK(schema_valid(eaf, "3.0", &log) == strict_uri);

        if (name == "my clip.mp4") {
            // What older slface wrote: a percent-encoded LINK_URL beside a raw source-url; ELAN
            // matches the two character for character and shows no track.
            const std::string encoded = replaced(text, "LINK_URL=\"" + csv_url.substr(0, csv_url.rfind('/')),
                                                 "LINK_URL=\"" + std::regex_replace(csv_url.substr(0, csv_url.rfind('/')), std::regex(" "), "%20"));
            const fs::path old_eaf = eaf.parent_path() / "old.eaf";
            write(old_eaf, encoded);
            const auto old_report = check_eaf_report(old_eaf.string());
            CHECK(old_report.errors.empty());
            CHECK(has(old_report.warnings, "is not a LINK_URL of this document: ELAN will not show its tracks"));
            fs::remove(old_eaf);
        }

        // ELAN finds the files; so does read_eaf.
        CHECK(elan_finds(media_url, relative, eaf) == fs::absolute(media).lexically_normal().string());
        CHECK(elan_finds(csv_url, csv_rel, eaf) == fs::absolute(doc.linked_files[0].path).lexically_normal().string());
        EafContents back = read_eaf(eaf.string());
        REQUIRE(back.media.size() == 1);
        CHECK(back.media[0].path == fs::absolute(media).lexically_normal().string());
        CHECK(back.linked_files.at(0).path == fs::absolute(doc.linked_files[0].path).lexically_normal().string());

        // The session folder moved: the absolute URLs are stale, the relative ones lead there.
        const fs::path moved = session.parent_path() / (session.filename().string() + " moved");
        fs::rename(session, moved);
        const fs::path eaf2 = moved / "eaf" / "deep" / "x.eaf";
        CHECK(elan_finds(media_url, relative, eaf2) == (moved / "media" / name).string());
        back = read_eaf(eaf2.string());
        CHECK(back.media[0].path == (moved / "media" / name).string());
        CHECK(back.linked_files.at(0).path == (moved / "eaf" / "deep" / "x_timeseries.csv").string());
    }
}

TEST_CASE("percent-encoded URLs of older files: read_eaf finds the file, check_eaf warns that ELAN will not", "[eaf_compat]") {
    const auto dir = slface_test::scratch_dir("eaf_compat_encoded");
    fs::create_directories(dir / "media");
    write(dir / "media" / "my clip é.mp4", "x");
    // What slface wrote before: every byte outside RFC 3986's unreserved set as %XX.
    const std::string abs = fs::absolute(dir).string();
    std::string encoded_abs;
    for (unsigned char c : abs + "/media/my clip é.mp4") {
        if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') {
            encoded_abs.push_back(static_cast<char>(c));
        } else {
            char buf[4];
            std::snprintf(buf, sizeof buf, "%%%02X", c);
            encoded_abs += buf;
        }
    }
    const std::string url = "file://" + encoded_abs, rel = "./media/my%20clip%20%C3%A9.mp4";
    std::string text = read(slface_test::linguist_eaf());
    text = replaced(text, "MEDIA_URL=\"file:///corpus/NGT/séance 3/media/signer A.mp4\" MIME_TYPE=\"video/mp4\" RELATIVE_MEDIA_URL=\"../media/signer A.mp4\"",
                    "MEDIA_URL=\"" + url + "\" MIME_TYPE=\"video/mp4\" RELATIVE_MEDIA_URL=\"" + rel + "\"");
    const auto eaf = dir / "old.eaf";
    write(eaf, text);

    CHECK(elan_finds(url, rel, eaf).empty());  // the fault the issue found: ELAN asks for the file
    const EafContents back = read_eaf(eaf.string());
    CHECK(back.media.at(0).path == (dir / "media" / "my clip é.mp4").string());
    const auto report = check_eaf_report(eaf.string());
    INFO(joined(report.errors) << joined(report.warnings));
    CHECK(report.errors.empty());
    CHECK(has(report.warnings, "is percent-encoded: ELAN does not decode it and will not find"));

    // Merging into it adds our media as ELAN writes it, beside the old descriptor it keeps.
    EafDocument ours;
    ours.media_path = (dir / "media" / "my clip é.mp4").string();
    ours.tiers = {{"Ours", "", {{0.0, 100.0, "x"}}}};
    const auto merged = dir / "merged.eaf";
    const MergeResult r = merge_eaf(eaf.string(), ours, merged.string());
    CHECK_FALSE(r.media_added);  // the same file, found through the decoded URL
}

TEST_CASE("a path ELAN cannot be given is refused, nothing written", "[eaf_compat]") {
    const auto dir = slface_test::scratch_dir("eaf_compat_bad_path");
    EafDocument doc;
    doc.tiers = {{"T", "", {{0.0, 100.0, "x"}}}};
    for (const std::string& bad : {(dir / "bad\xff\xfename.mp4").string(), (dir / "line\nbreak.mp4").string()}) {
        doc.media_path = bad;
        try {
            write_eaf(doc, (dir / "x.eaf").string());
            FAIL("written");
        } catch (const Error& e) {
            CHECK(e.code() == ErrorCode::invalid_argument);
        }
        CHECK_FALSE(fs::exists(dir / "x.eaf"));
    }
    // A media folder that shares no first folder with the .eaf: ELAN writes no relative URL.
    // (The first folder is chosen unlike the scratch folder's, wherever the clone is.)
    const std::string first = fs::absolute(dir).begin()->string() == "/" ? (++fs::absolute(dir).begin())->string() : "";
    const std::string other = first == "srv" ? "opt" : "srv";
    const std::string media = "/" + other + "/slface elsewhere/v.mp4";
    doc.media_path = media;
    write_eaf(doc, (dir / "x.eaf").string());
    const std::string text = read(dir / "x.eaf");
    CHECK(attribute_of(text, "MEDIA_DESCRIPTOR", "MEDIA_URL") == "file://" + media);
    CHECK(text.find("RELATIVE_MEDIA_URL") == std::string::npos);
    CHECK_FALSE(elan_get_relative_path(elan_path_to_url_string(fs::absolute(dir / "x.eaf").string()), "file://" + media)
                    .has_value());
}

TEST_CASE("the linguist fixture: read with its dependent tiers, merged into, still valid", "[eaf_compat]") {
    const auto dir = slface_test::scratch_dir("eaf_compat_linguist");
    const auto eaf = dir / "linguist.eaf";
    fs::copy_file(slface_test::linguist_eaf(), eaf);
    const std::string original = read(eaf);

    const EafContents in = read_eaf(eaf.string());
    REQUIRE(in.tiers.size() == 8);
    CHECK(in.media.size() == 3);
    CHECK(in.media[0].path == "/corpus/NGT/séance 3/media/signer A.mp4");  // ELAN's raw URL, not there
    CHECK(in.linked_files.size() == 1);
    const auto* phase = in.tier("Phase@A");
    REQUIRE(phase);
    CHECK(phase->constraint == "Time_Subdivision");
    REQUIRE(phase->annotations.size() == 5);
    // HUIS (1000-2200 ms) in three phases over two unaligned slots: 400 ms each, as ELAN shows it.
    CHECK(phase->annotations[0].end_ms == Approx(1400.0));
    CHECK(phase->annotations[1].end_ms == Approx(1800.0));
    CHECK(phase->annotations[1].interpolated);
    const auto* morph = in.tier("Morph@A");
    REQUIRE(morph);
    REQUIRE(morph->annotations.size() == 3);
    CHECK(morph->annotations[0].end_ms == Approx(1600.0));
    const auto* function = in.tier("Function@A");
    REQUIRE(function);
    CHECK(function->annotations[1].start_ms == Approx(1600.0));
    REQUIRE(in.vocabulary("Phases"));
    CHECK(in.vocabulary("Phases")->entries.size() == 3);
    REQUIRE(in.vocabulary("Mouthings"));
    CHECK(in.vocabulary("Mouthings")->external_ref == "ecv1");

    const auto merged = dir / "merged.eaf";
    const MergeResult r = merge_eaf(eaf.string(), head_pose_document(tiny_track((dir / "v.mp4").string())), merged.string());
    CHECK(r.added_tiers.size() == 3);
    CHECK(read(eaf) == original);
    const auto report = check_eaf_report(merged.string());
    INFO(joined(report.errors) << joined(report.warnings));
    CHECK(report.errors.empty());
    CHECK(report.warnings.empty());
    std::string log;
    CHECK(schema_valid(merged, "3.0", &log));
    INFO(log);
    const EafContents out = read_eaf(merged.string());
    CHECK(out.tiers.size() == 11);
}
