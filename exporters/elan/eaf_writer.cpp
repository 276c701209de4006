// EAF 3.0 writer. The layout follows what ELAN itself writes (attributes in alphabetical order,
// four-space indentation, the four CONSTRAINT stereotypes, "default-lt"), so that a file opened
// and saved again in ELAN differs from ours as little as possible, and every element comes in
// the order the schema's sequence requires:
// HEADER, TIME_ORDER, TIER*, LINGUISTIC_TYPE*, LOCALE*, LANGUAGE*, CONSTRAINT*,
// CONTROLLED_VOCABULARY*.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <charconv>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <cerrno>
#include <cstdlib>
#include <string>

#include <pugixml.hpp>

#include "core/atomic_file.hpp"
#include "core/csv_text.hpp"
#include "slface/io/eaf.hpp"
#include "slface/core/types.hpp"
#include "elan/eaf_detail.hpp"

namespace slface {
inline namespace v1 {
// The helpers shared with eaf_reader.cpp and eaf_merge.cpp are declared in eaf_detail.hpp.

namespace {

namespace fs = std::filesystem;

// The language of our vocabularies' values and descriptions, with the ISO 639-3 definition
// URL and label exactly as ELAN writes them for English.
constexpr const char* kLangId = "eng";
constexpr const char* kLangDef = "http://cdb.iso.org/lg/CDB-00138502-001";
constexpr const char* kLangLabel = "English (eng)";

[[noreturn]] void invalid(const std::string& what) {
    throw Error(ErrorCode::invalid_argument, "write_eaf: " + what);
}

// XML 1.0 cannot carry most control characters, not even as character references; they have
// no place in an annotation anyway.
std::string xml_safe(const std::string& s) {
    std::string out;
    out.reserve(s.size());
    for (unsigned char c : s)
        if (c >= 0x20 || c == '\t' || c == '\n' || c == '\r') out.push_back(static_cast<char>(c));
    return out;
}

// xsd:dateTime with the local UTC offset, e.g. 2024-05-01T10:14:04+02:00 (as ELAN writes it).
std::string iso8601_now() {
    const std::time_t now = std::time(nullptr);
    std::tm local{};
    localtime_r(&now, &local);
    char date[32], zone[8];
    std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%S", &local);
    std::strftime(zone, sizeof zone, "%z", &local);  // +0200
    std::string z = zone;
    if (z.size() == 5) z.insert(3, ":");
    else z = "Z";
    return std::string(date) + z;
}

// A random (version 4) UUID: ELAN identifies documents by urn:nl-mpi-tools-elan-eaf:<uuid>.
std::string uuid_v4() {
    std::random_device rd;
    std::mt19937_64 rng((static_cast<std::uint64_t>(rd()) << 32) ^ rd());
    unsigned char b[16];
    for (int i = 0; i < 16; i += 8) {
        const std::uint64_t v = rng();
        for (int k = 0; k < 8; ++k) b[i + k] = static_cast<unsigned char>(v >> (8 * k));
    }
    b[6] = static_cast<unsigned char>((b[6] & 0x0f) | 0x40);  // version 4
    b[8] = static_cast<unsigned char>((b[8] & 0x3f) | 0x80);  // RFC 4122 variant
    static const char* hex = "0123456789abcdef";
    std::string s;
    for (int i = 0; i < 16; ++i) {
        if (i == 4 || i == 6 || i == 8 || i == 10) s.push_back('-');
        s.push_back(hex[b[i] >> 4]);
        s.push_back(hex[b[i] & 15]);
    }
    return s;
}

// ELAN's own mapping (MediaDescriptorUtility.mimeTypeForExtension): it knows MPEG-1/2, MPEG-4,
// QuickTime and WAV by name and calls every other video "video/*". Its isVideoType() knows only
// these four video types, so "video/webm" or "video/x-matroska" could make ELAN treat a video
// as something else; "video/*" is what ELAN would write for .avi, .mkv, .webm, ...
std::string mime_for(const std::string& media_path) {
    std::string ext = fs::path(media_path).extension().string();
    if (!ext.empty()) ext.erase(0, 1);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext == "mpg" || ext == "mpeg") return "video/mpeg";
    if (ext == "mp4" || ext == "mpg4" || ext == "m4v") return "video/mp4";
    if (ext == "mov" || ext == "qt") return "video/quicktime";
    if (ext == "wav") return "audio/x-wav";
    return "video/*";
}

// CVE_ID of entry i: its own id, else "cveid<i>" as ELAN numbers them.
std::string entry_id(const ControlledVocabulary& cv, std::size_t i) {
    return cv.entries[i].id.empty() ? "cveid" + std::to_string(i) : cv.entries[i].id;
}

struct PlacedAnnotation {
    long long start = 0, end = 0;
    std::size_t slot1 = 0, slot2 = 0;  // indexes into the slot list
    const Segment* segment = nullptr;
};

struct Slot {
    long long time = 0;
    std::size_t tier = 0;
    std::size_t seq = 0;  // creation order within the tier
    std::string id;
};

}  // namespace

namespace eaf_detail {

namespace {

// ELAN's FileUtility.pathToURLString: "file:///" + the path without its leading slashes (two
// leading slashes, a network path, give "file://"). No percent-encoding: ELAN turns these URLs
// back into files by cutting off "file:" (FileUtility.urlToAbsPath, MediaDescriptorUtility.
// checkLinkStatus), so "my%20clip.mp4" would name a file that does not exist.
std::string elan_file_url(std::string path) {
    int slashes = 0;
    while (!path.empty() && path.front() == '/') {
        path.erase(0, 1);
        ++slashes;
    }
    return (slashes == 2 ? "file://" : "file:///") + path;
}

// What XML 1.0 can carry in an attribute, as it is: valid UTF-8 without control characters.
// A path with anything else cannot be written so that ELAN finds the file.
void check_url_path(const std::string& path) {
    for (std::size_t i = 0; i < path.size();) {
        const auto c = static_cast<unsigned char>(path[i]);
        if (c < 0x20 || c == 0x7f) invalid("the path \"" + path + "\" has a control character; ELAN cannot link such a file");
        std::size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xe ? 3 : (c >> 3) == 0x1e ? 4 : 0;
        bool ok = n != 0 && i + n <= path.size() && !(n == 2 && c < 0xc2);
        for (std::size_t k = 1; ok && k < n; ++k) ok = (static_cast<unsigned char>(path[i + k]) & 0xc0) == 0x80;
        if (!ok) invalid("the path \"" + path + "\" is not valid UTF-8; an EAF file cannot name it");
        i += n;
    }
}

}  // namespace

FileUrls file_urls(const std::string& file_path, const std::string& eaf_path) {
    // Lexical, not canonical: ELAN resolves the relative URL against the .eaf's path as the
    // user sees it, symlinks included, and the file need not exist yet.
    const fs::path media = fs::absolute(fs::path(file_path)).lexically_normal();
    const fs::path eaf = fs::absolute(fs::path(eaf_path)).lexically_normal();
    std::string abs = media.generic_string();
    check_url_path(abs);
    FileUrls urls;
    urls.absolute = elan_file_url(abs);
    // ELAN's FileUtility.getRelativePath(eaf URL, media URL), with which its StoreCommand sets
    // RELATIVE_MEDIA_URL and RELATIVE_LINK_URL: "./" when the file is in the .eaf's folder or
    // below, else one "../" per folder up; none at all when the two paths differ from their
    // first component on (ELAN takes that for another drive).
    std::vector<std::string> ref, res;
    for (const auto& part : eaf) if (part != "/" && !part.empty()) ref.push_back(part.string());
    for (const auto& part : media) if (part != "/" && !part.empty()) res.push_back(part.string());
    if (!ref.empty() && !res.empty() && ref.front() != res.front()) return urls;
    std::size_t i = 0;
    while (i < ref.size() && i < res.size() && ref[i] == res[i]) ++i;
    std::size_t rest = i;
    std::string rel;
    if (i + 1 == ref.size()) {
        rel = "./";
    } else if (i == ref.size()) {  // the file is the .eaf itself
        rel = "./";
        --rest;
    } else {
        for (; i + 1 < ref.size(); ++i) rel += "../";
    }
    if (rest >= res.size()) return urls;  // the .eaf lies inside "file_path": not a file
    for (std::size_t k = rest; k < res.size(); ++k) rel += (k > rest ? "/" : "") + res[k];
    urls.relative = rel;
    return urls;
}

std::optional<long long> parse_integer(const char* s) {
    if (!s || !*s) return std::nullopt;
    errno = 0;
    char* end = nullptr;
    const long long v = std::strtoll(s, &end, 10);
    if (errno != 0 || *end != '\0') return std::nullopt;
    return v;
}

std::string percent_decode(const std::string& s) {
    std::string out;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
            std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
            out.push_back(static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16)));
            i += 2;
        } else {
            out.push_back(s[i]);
        }
    }
    return out;
}

namespace {

// The path part of a file URL as ELAN takes it (FileUtility.urlToAbsPath): what follows
// "file:", leading slashes reduced to one (java.io.File does that). Empty for another scheme
// ("http://", "rtsp://": not a local file). A value without a scheme is a path already.
std::string url_path(const std::string& url) {
    std::string p;
    if (url.rfind("file:", 0) == 0) p = url.substr(5);
    else if (url.find("://") != std::string::npos) return {};
    else p = url;
    if (p.size() > 1 && p[0] == '/')
        while (p.size() > 1 && p[1] == '/') p.erase(0, 1);
    return p;
}

// Whether `s` has a %XX escape and nothing that a percent-encoder would have escaped (a space,
// a non-ASCII byte): then it was written encoded (by slface before 2026-12, or another tool)
// and the decoded form is the file's name.
bool looks_encoded(const std::string& s) {
    bool escape = false;
    for (std::size_t i = 0; i < s.size(); ++i) {
        const auto c = static_cast<unsigned char>(s[i]);
        if (c == ' ' || c >= 0x80) return false;
        if (c == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
            std::isxdigit(static_cast<unsigned char>(s[i + 2])))
            escape = true;
    }
    return escape;
}

}  // namespace

// ELAN's way to the file (ElanFrame2.checkMedia, MediaDescriptorUtility.checkLinkStatus,
// FileUtility.getAbsolutePath), step by step, the first that exists: the absolute URL's path;
// a file of that name in the .eaf's folder; the relative URL ("file:/" in front removed)
// resolved against the .eaf's folder; a file of that name in ../Media or ../media. ELAN never
// decodes %XX; here each step also tries the decoded form, for URLs that older slface
// versions and other tools percent-encoded. When nothing exists: the absolute URL's path
// (decoded when it looks encoded). Two departures, where ELAN would use its own working
// folder: a relative URL without "./" or "../", and a MEDIA_URL that is a relative path, are
// taken from the .eaf's folder. "" for a URL of another scheme.
namespace {

std::string find_local(const std::string& url, const std::string& relative_url, const std::string& eaf_path, bool decode) {
    const fs::path eaf_dir = fs::absolute(fs::path(eaf_path)).parent_path();
    auto resolve = [&](std::string p) -> fs::path {
        while (p.size() > 1 && p[0] == '/' && p[1] == '/') p.erase(0, 1);
        const fs::path path(p);
        return (path.is_absolute() ? path : eaf_dir / path).lexically_normal();
    };
    std::error_code ec;
    auto exists = [&](const fs::path& p) { return !p.empty() && fs::exists(p, ec); };
    // Each candidate as written, then (when decoding) with the part taken from the URL decoded;
    // `base` is a folder of ours and is never decoded.
    std::vector<fs::path> candidates;
    auto add = [&](const fs::path& base, const std::string& part) {
        if (part.empty()) return;
        candidates.push_back(resolve(base.empty() ? part : (base / part).string()));
        const std::string decoded = decode ? percent_decode(part) : part;
        if (decoded != part) candidates.push_back(resolve(base.empty() ? decoded : (base / decoded).string()));
    };

    const std::string abs = url_path(url);
    add({}, abs);
    const std::string name = abs.empty() ? std::string() : fs::path(abs).filename().string();
    add(eaf_dir, name);
    if (!relative_url.empty() && relative_url.find("://") == std::string::npos) {
        std::string r = relative_url;
        if (r.rfind("file:/", 0) == 0) r.erase(0, 6);
        else if (r.rfind("file:", 0) == 0) r.erase(0, 5);
        add({}, r);
    }
    add(eaf_dir / ".." / "Media", name);
    add(eaf_dir / ".." / "media", name);
    for (const auto& c : candidates)
        if (exists(c)) return c.string();
    if (abs.empty() || !decode) return {};
    return resolve(looks_encoded(abs) ? percent_decode(abs) : abs).string();
}

}  // namespace

std::string local_path(const std::string& url, const std::string& relative_url, const std::string& eaf_path) {
    return find_local(url, relative_url, eaf_path, true);
}

std::string elan_local_path(const std::string& url, const std::string& relative_url, const std::string& eaf_path) {
    return find_local(url, relative_url, eaf_path, false);
}

// FNV-1a (64 bit) over "start,end,value\n" of each annotation: a fingerprint, not a security
// measure; it tells whether a tier still holds what libslface wrote.
std::string tier_digest(const std::vector<DigestItem>& annotations) {
    std::uint64_t h = 1469598103934665603ULL;
    auto feed = [&](const std::string& s) {
        for (unsigned char c : s) {
            h ^= c;
            h *= 1099511628211ULL;
        }
    };
    for (const auto& a : annotations) feed(std::to_string(a.start) + "," + std::to_string(a.end) + "," + a.value + "\n");
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
}

// pugixml ends an empty element with " />", ELAN (Java's serializer) with "/>". pugixml always
// escapes ">" in text and attribute values, so outside comments "/>" only ever closes a tag.
// ELAN writes empty elements as "<X/>"; pugixml as "<X />". The space goes, outside comments,
// as the text streams through (a match may straddle two pieces: the last 3 bytes wait).
EmptyTagWriter::EmptyTagWriter(std::function<void(const std::string&)> sink) : sink_(std::move(sink)) {}

void EmptyTagWriter::write(const void* data, std::size_t size) {
    pending_.append(static_cast<const char*>(data), size);
    process(false);
}

void EmptyTagWriter::finish() { process(true); }

void EmptyTagWriter::process(bool final) {
    const std::size_t keep = final ? 0 : 3;  // "<!--" needs 4 bytes from i
    std::size_t i = 0;
    while (i + keep < pending_.size()) {
        if (in_comment_) {
            if (pending_.compare(i, 3, "-->") == 0) {
                out_ += "-->";
                i += 3;
                in_comment_ = false;
            } else {
                out_.push_back(pending_[i++]);
            }
        } else if (pending_.compare(i, 4, "<!--") == 0) {
            out_ += "<!--";
            i += 4;
            in_comment_ = true;
        } else if (pending_.compare(i, 3, " />") == 0) {
            out_ += "/>";
            i += 3;
        } else {
            out_.push_back(pending_[i++]);
        }
    }
    pending_.erase(0, i);
    if (final || out_.size() >= (std::size_t(1) << 16)) {
        if (!out_.empty()) sink_(out_);
        out_.clear();
    }
}

std::string elan_empty_tags(const std::string& xml) {
    std::string out;
    out.reserve(xml.size());
    EmptyTagWriter writer([&out](const std::string& piece) { out += piece; });
    writer.write(xml.data(), xml.size());
    writer.finish();
    return out;
}

std::string tier_digest_property(const std::string& tier_id) { return "slface:tier-digest:" + tier_id; }

// ELAN's LinkedFileDescriptor types: "text/xml" for XML (its _tsconf.xml files), "text/plain"
// for the CSV and text files its time-series readers take.
std::string linked_mime_for(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    return ext == ".xml" ? "text/xml" : "text/plain";
}

namespace {

using Vocabularies = std::map<std::string, const ControlledVocabulary*>;

// The check of the input: the file must pass check_eaf, so refuse what would not.
Vocabularies check_document(const EafDocument& doc) {
    Vocabularies vocabularies;
    for (const auto& cv : doc.vocabularies) {
        if (cv.id.empty()) invalid("a controlled vocabulary has an empty id");
        if (!vocabularies.emplace(cv.id, &cv).second) invalid("duplicate controlled vocabulary " + cv.id);
        std::set<std::string> values, entry_ids;
        for (std::size_t i = 0; i < cv.entries.size(); ++i) {
            const auto& e = cv.entries[i];
            if (e.value.empty()) invalid("vocabulary " + cv.id + " has an empty value");
            if (!values.insert(e.value).second) invalid("vocabulary " + cv.id + " lists " + e.value + " twice");
            if (!entry_ids.insert(entry_id(cv, i)).second)
                invalid("vocabulary " + cv.id + " has the entry ID " + entry_id(cv, i) + " twice");
        }
    }
    std::set<std::string> tier_ids;
    for (const auto& tier : doc.tiers) {
        if (tier.id.empty()) invalid("a tier has an empty id");
        if (!tier_ids.insert(tier.id).second) invalid("duplicate tier " + tier.id);
        if (!tier.vocabulary_id.empty() && !vocabularies.count(tier.vocabulary_id))
            invalid("tier " + tier.id + " refers to the unknown vocabulary " + tier.vocabulary_id);
    }
    return vocabularies;
}

// The annotations of every tier on their time slots, and the slots in document order.
struct Placement {
    std::vector<std::vector<PlacedAnnotation>> placed;  // by tier
    std::vector<Slot> slots;
    std::vector<std::size_t> order;  // slot indexes in document order
    std::size_t annotation_count = 0;
};

// One tier's segments as annotations: integer milliseconds; what rounds to nothing is dropped.
void place_tier(const EafTier& tier, std::size_t t, const ControlledVocabulary* cv, Placement& p) {
    std::size_t seq = 0;
    for (const auto& seg : tier.segments) {
        if (!std::isfinite(seg.start_ms) || !std::isfinite(seg.end_ms))
            invalid("tier " + tier.id + ": a segment has a non-finite time");
        const long long start = std::llround(seg.start_ms), end = std::llround(seg.end_ms);
        if (start < 0) invalid("tier " + tier.id + ": a segment starts before 0 ms");
        if (end > 0xffffffffLL) invalid("tier " + tier.id + ": a segment ends after 2^32 ms");
        if (end <= start) continue;
        if (cv && std::none_of(cv->entries.begin(), cv->entries.end(),
                               [&](const VocabularyEntry& e) { return e.value == seg.value; }))
            invalid("tier " + tier.id + ": \"" + seg.value + "\" is not in vocabulary " + cv->id);
        auto& list = p.placed[t];
        PlacedAnnotation a;
        a.start = start;
        a.end = end;
        a.segment = &seg;
        if (!list.empty() && start < list.back().end)
            invalid("tier " + tier.id + ": segments overlap or are out of order at " +
                    std::to_string(start) + " ms");
        // Adjacent annotations of one tier share their boundary slot: dragging it in ELAN
        // moves both. Tiers never share slots, so editing one tier leaves the others alone.
        if (!list.empty() && list.back().end == start) {
            a.slot1 = list.back().slot2;
        } else {
            a.slot1 = p.slots.size();
            p.slots.push_back({start, t, seq++, {}});
        }
        a.slot2 = p.slots.size();
        p.slots.push_back({end, t, seq++, {}});
        list.push_back(a);
    }
}

Placement place_annotations(const EafDocument& doc, Vocabularies& vocabularies) {
    Placement p;
    p.placed.resize(doc.tiers.size());
    for (std::size_t t = 0; t < doc.tiers.size(); ++t) {
        const auto& tier = doc.tiers[t];
        const ControlledVocabulary* cv = tier.vocabulary_id.empty() ? nullptr : vocabularies[tier.vocabulary_id];
        place_tier(tier, t, cv, p);
    }
    // TIME_SLOTs ascend in document order (ELAN's own files do; check_eaf requires it).
    auto& slots = p.slots;
    p.order.resize(slots.size());
    for (std::size_t i = 0; i < p.order.size(); ++i) p.order[i] = i;
    std::stable_sort(p.order.begin(), p.order.end(), [&](std::size_t a, std::size_t b) {
        if (slots[a].time != slots[b].time) return slots[a].time < slots[b].time;
        if (slots[a].tier != slots[b].tier) return slots[a].tier < slots[b].tier;
        return slots[a].seq < slots[b].seq;
    });
    for (std::size_t k = 0; k < p.order.size(); ++k) slots[p.order[k]].id = "ts" + std::to_string(k + 1);
    for (const auto& list : p.placed) p.annotation_count += list.size();
    return p;
}

void write_files(pugi::xml_node header, const EafDocument& doc, const std::string& eaf_path) {
    if (!doc.media_path.empty()) {
        const FileUrls urls = file_urls(doc.media_path, eaf_path);
        auto md = header.append_child("MEDIA_DESCRIPTOR");
        md.append_attribute("MEDIA_URL") = urls.absolute.c_str();
        const std::string mime = doc.mime_type.empty() ? mime_for(doc.media_path) : xml_safe(doc.mime_type);
        md.append_attribute("MIME_TYPE") = mime.c_str();
        if (!urls.relative.empty()) md.append_attribute("RELATIVE_MEDIA_URL") = urls.relative.c_str();
    }
    for (const auto& link : doc.linked_files) {
        if (link.path.empty()) invalid("a linked file has an empty path");
        const FileUrls urls = file_urls(link.path, eaf_path);
        auto lfd = header.append_child("LINKED_FILE_DESCRIPTOR");
        lfd.append_attribute("LINK_URL") = urls.absolute.c_str();
        const std::string mime = link.mime_type.empty() ? linked_mime_for(link.path) : xml_safe(link.mime_type);
        lfd.append_attribute("MIME_TYPE") = mime.c_str();
        if (!urls.relative.empty()) lfd.append_attribute("RELATIVE_LINK_URL") = urls.relative.c_str();
        if (link.time_origin_ms != 0) lfd.append_attribute("TIME_ORIGIN") = std::to_string(link.time_origin_ms).c_str();
    }
}

void write_header(pugi::xml_node root, const EafDocument& doc, const std::string& eaf_path, const Placement& p) {
    auto header = root.append_child("HEADER");
    header.append_attribute("MEDIA_FILE") = "";
    header.append_attribute("TIME_UNITS") = "milliseconds";
    write_files(header, doc, eaf_path);
    auto urn = header.append_child("PROPERTY");
    urn.append_attribute("NAME") = "URN";
    urn.text().set(("urn:nl-mpi-tools-elan-eaf:" + uuid_v4()).c_str());
    auto last_id = header.append_child("PROPERTY");
    last_id.append_attribute("NAME") = "lastUsedAnnotationId";
    last_id.text().set(std::to_string(p.annotation_count).c_str());
    for (const auto& [name, text] : doc.properties) {
        if (name.empty() || name == "URN" || name == "lastUsedAnnotationId")
            invalid("header property \"" + name + "\" is the writer's own or empty");
        auto prop = header.append_child("PROPERTY");
        prop.append_attribute("NAME") = xml_safe(name).c_str();
        prop.text().set(xml_safe(text).c_str());
    }
    for (std::size_t t = 0; t < doc.tiers.size(); ++t) {
        std::vector<DigestItem> items;
        for (const auto& a : p.placed[t]) items.push_back({a.start, a.end, xml_safe(a.segment->value)});
        auto digest = header.append_child("PROPERTY");
        digest.append_attribute("NAME") = tier_digest_property(xml_safe(doc.tiers[t].id)).c_str();
        digest.text().set(tier_digest(items).c_str());
    }
}

// The big parts of a document (the time slots, each tier's annotations) are not in its DOM:
// their parent holds this element, and write_eaf_document prints them in its place in slices,
// each slice's nodes made and printed at their depth, so that memory does not grow with them.
constexpr const char* splice_tag = "SLFACE_SPLICE";
constexpr std::size_t splice_slice = 4096;

void write_time_order(pugi::xml_node root, const Placement& p) {
    auto time_order = root.append_child("TIME_ORDER");
    if (!p.order.empty()) time_order.append_child(splice_tag);
}

// Slots [from, to) of the document order as TIME_SLOT nodes of `parent`.
void add_time_slots(pugi::xml_node parent, const Placement& p, std::size_t from, std::size_t to) {
    for (std::size_t i = from; i < to; ++i) {
        const std::size_t k = p.order[i];
        auto ts = parent.append_child("TIME_SLOT");
        ts.append_attribute("TIME_SLOT_ID") = p.slots[k].id.c_str();
        ts.append_attribute("TIME_VALUE") = std::to_string(p.slots[k].time).c_str();
    }
}

void write_tiers(pugi::xml_node root, const EafDocument& doc, Vocabularies& vocabularies, const Placement& p,
                 const std::string& free_type) {
    for (std::size_t t = 0; t < doc.tiers.size(); ++t) {
        const auto& tier = doc.tiers[t];
        const ControlledVocabulary* cv = tier.vocabulary_id.empty() ? nullptr : vocabularies[tier.vocabulary_id];
        auto node = root.append_child("TIER");
        node.append_attribute("ANNOTATOR") =
            (tier.annotator.empty() ? std::string(eaf_slface_annotator) : xml_safe(tier.annotator)).c_str();
        node.append_attribute("LINGUISTIC_TYPE_REF") = (cv ? xml_safe(cv->id) : free_type).c_str();
        node.append_attribute("TIER_ID") = xml_safe(tier.id).c_str();
        if (!p.placed[t].empty()) node.append_child(splice_tag);
    }
}

// Annotations [from, to) of tier t as ANNOTATION nodes of `parent`; `first_id` is the number
// of the first one's ANNOTATION_ID (they are numbered across the tiers in document order).
void add_annotations(pugi::xml_node parent, const EafDocument& doc, Vocabularies& vocabularies, const Placement& p,
                     std::size_t t, std::size_t from, std::size_t to, std::size_t first_id) {
    const auto& tier = doc.tiers[t];
    const ControlledVocabulary* cv = tier.vocabulary_id.empty() ? nullptr : vocabularies[tier.vocabulary_id];
    for (std::size_t i = from; i < to; ++i) {
        const PlacedAnnotation& a = p.placed[t][i];
        auto ann = parent.append_child("ANNOTATION").append_child("ALIGNABLE_ANNOTATION");
        ann.append_attribute("ANNOTATION_ID") = ("a" + std::to_string(first_id + (i - from))).c_str();
        if (cv) {
            // ELAN links a value to its vocabulary entry by CVE_REF (since EAF 2.8).
            const auto it = std::find_if(cv->entries.begin(), cv->entries.end(),
                                         [&](const VocabularyEntry& e) { return e.value == a.segment->value; });
            ann.append_attribute("CVE_REF") =
                xml_safe(entry_id(*cv, static_cast<std::size_t>(it - cv->entries.begin()))).c_str();
        }
        ann.append_attribute("TIME_SLOT_REF1") = p.slots[a.slot1].id.c_str();
        ann.append_attribute("TIME_SLOT_REF2") = p.slots[a.slot2].id.c_str();
        ann.append_child("ANNOTATION_VALUE").text().set(xml_safe(a.segment->value).c_str());
    }
}

// The linguistic types, ELAN's locale, language and constraints.
void write_types(pugi::xml_node root, const EafDocument& doc, const std::string& free_type) {
    auto add_type = [&](const std::string& id, const std::string& cv_id) {
        auto lt = root.append_child("LINGUISTIC_TYPE");
        if (!cv_id.empty()) lt.append_attribute("CONTROLLED_VOCABULARY_REF") = xml_safe(cv_id).c_str();
        lt.append_attribute("GRAPHIC_REFERENCES") = "false";
        lt.append_attribute("LINGUISTIC_TYPE_ID") = xml_safe(id).c_str();
        lt.append_attribute("TIME_ALIGNABLE") = "true";
    };
    add_type(free_type, "");
    for (const auto& cv : doc.vocabularies) add_type(cv.id, cv.id);

    auto locale = root.append_child("LOCALE");
    locale.append_attribute("LANGUAGE_CODE") = "en";
    auto language = root.append_child("LANGUAGE");
    language.append_attribute("LANG_DEF") = kLangDef;
    language.append_attribute("LANG_ID") = kLangId;
    language.append_attribute("LANG_LABEL") = kLangLabel;

    // ELAN writes these four in every document; with them, child tiers added later in ELAN
    // behave as in any ELAN-made file.
    static const char* const constraints[][2] = {
        {"Time_Subdivision", "Time subdivision of parent annotation's time interval, no time gaps allowed within this interval"},
        {"Symbolic_Subdivision", "Symbolic subdivision of a parent annotation. Annotations refering to the same parent are ordered"},
        {"Symbolic_Association", "1-1 association with a parent annotation"},
        {"Included_In", "Time alignable annotations within the parent annotation's time interval, gaps are allowed"},
    };
    for (const auto& c : constraints) {
        auto node = root.append_child("CONSTRAINT");
        node.append_attribute("DESCRIPTION") = c[1];
        node.append_attribute("STEREOTYPE") = c[0];
    }
}

void write_vocabularies(pugi::xml_node root, const EafDocument& doc) {
    for (const auto& cv : doc.vocabularies) {
        auto node = root.append_child("CONTROLLED_VOCABULARY");
        node.append_attribute("CV_ID") = xml_safe(cv.id).c_str();
        auto desc = node.append_child("DESCRIPTION");
        desc.append_attribute("LANG_REF") = kLangId;
        desc.text().set(xml_safe(cv.description).c_str());
        for (std::size_t i = 0; i < cv.entries.size(); ++i) {
            auto entry = node.append_child("CV_ENTRY_ML");
            entry.append_attribute("CVE_ID") = xml_safe(entry_id(cv, i)).c_str();
            auto value = entry.append_child("CVE_VALUE");
            value.append_attribute("DESCRIPTION") = xml_safe(cv.entries[i].description).c_str();
            value.append_attribute("LANG_REF") = kLangId;
            value.text().set(xml_safe(cv.entries[i].value).c_str());
        }
    }
}

}  // namespace

void write_eaf_document(const EafDocument& doc, const std::string& eaf_path, const std::function<void(const std::string&)>& sink) {
    Vocabularies vocabularies = check_document(doc);
    const Placement placement = place_annotations(doc, vocabularies);

    pugi::xml_document xml;
    auto decl = xml.append_child(pugi::node_declaration);
    decl.append_attribute("version") = "1.0";
    decl.append_attribute("encoding") = "UTF-8";

    auto root = xml.append_child("ANNOTATION_DOCUMENT");
    root.append_attribute("AUTHOR") = xml_safe(doc.author).c_str();
    root.append_attribute("DATE") = iso8601_now().c_str();
    root.append_attribute("FORMAT") = "3.0";
    root.append_attribute("VERSION") = "3.0";
    root.append_attribute("xmlns:xsi") = "http://www.w3.org/2001/XMLSchema-instance";
    root.append_attribute("xsi:noNamespaceSchemaLocation") = "http://www.mpi.nl/tools/elan/EAFv3.0.xsd";

    write_header(root, doc, eaf_path, placement);
    write_time_order(root, placement);
    // Free-text tiers use ELAN's default type; a tier with a vocabulary uses a type named
    // after it (type and vocabulary IDs live in separate key spaces in the schema).
    const bool default_taken = vocabularies.count("default-lt") > 0;
    const std::string free_type = default_taken ? "default-free-text-lt" : "default-lt";
    write_tiers(root, doc, vocabularies, placement, free_type);
    write_types(root, doc, free_type);
    write_vocabularies(root, doc);

    // The skeleton's text, then each splice's place filled slice by slice, in document order:
    // the time slots, then the tiers with annotations.
    struct Collect : pugi::xml_writer {
        std::string text;
        void write(const void* data, std::size_t size) override { text.append(static_cast<const char*>(data), size); }
    } skeleton;
    xml.save(skeleton, "    ", pugi::format_indent, pugi::encoding_utf8);
    EmptyTagWriter writer(sink);
    auto print_slices = [&](std::size_t count, const std::function<void(pugi::xml_node, std::size_t, std::size_t)>& add) {
        for (std::size_t from = 0; from < count; from += splice_slice) {
            pugi::xml_document slice;
            auto parent = slice.append_child("slice");
            add(parent, from, std::min(count, from + splice_slice));
            for (auto child : parent.children()) child.print(writer, "    ", pugi::format_indent, pugi::encoding_utf8, 2);
        }
    };
    std::vector<std::function<void()>> splices;
    if (!placement.order.empty())
        splices.push_back([&] {
            print_slices(placement.order.size(),
                         [&](pugi::xml_node parent, std::size_t from, std::size_t to) { add_time_slots(parent, placement, from, to); });
        });
    std::size_t next_annotation = 1;
    for (std::size_t t = 0; t < doc.tiers.size(); ++t) {
        const std::size_t n = placement.placed[t].size();
        if (n == 0) continue;
        const std::size_t first = next_annotation;
        next_annotation += n;
        splices.push_back([&, t, n, first] {
            print_slices(n, [&](pugi::xml_node parent, std::size_t from, std::size_t to) {
                add_annotations(parent, doc, vocabularies, placement, t, from, to, first + from);
            });
        });
    }
    const std::string mark = std::string("        <") + splice_tag + " />\n";
    std::size_t at = 0;
    for (const auto& splice : splices) {
        const std::size_t found = skeleton.text.find(mark, at);
        if (found == std::string::npos) throw Error(ErrorCode::internal, "write_eaf: a splice of the document is missing");
        writer.write(skeleton.text.data() + at, found - at);
        splice();
        at = found + mark.size();
    }
    if (skeleton.text.find(mark, at) != std::string::npos) throw Error(ErrorCode::internal, "write_eaf: a splice is left over");
    writer.write(skeleton.text.data() + at, skeleton.text.size() - at);
    writer.finish();
}

std::string eaf_document_xml(const EafDocument& doc, const std::string& eaf_path) {
    std::string out;
    write_eaf_document(doc, eaf_path, [&out](const std::string& piece) { out += piece; });
    return out;
}

}  // namespace eaf_detail

void write_eaf(const EafDocument& doc, const std::string& eaf_path, bool overwrite) {
    // Written as pugixml saves it: an 11-hour video's 40 MB document is never one string.
    slface::detail::AtomicFileWriter file(eaf_path, overwrite);
    eaf_detail::write_eaf_document(doc, eaf_path, [&file](const std::string& piece) { file.write(piece); });
    file.commit();
}

// ---- time series

namespace {

// Locale-independent fixed-point text (a program that called setlocale must not get commas).
std::string fixed(double v, int decimals) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
    return std::string(buf, r.ptr);
}

std::string general(double v) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

void check_series(const TimeSeries& series, const char* fn) {
    auto bad = [&](const std::string& what) { throw Error(ErrorCode::invalid_argument, std::string(fn) + ": " + what); };
    std::set<std::string> names;
    for (const auto& c : series.columns) {
        if (c.name.empty()) bad("a column has no name");
        if (c.name.find_first_of(",\t;\n\r") != std::string::npos) bad("column name \"" + c.name + "\" has a separator in it");
        if (!names.insert(c.name).second) bad("two columns are named " + c.name);
        if (series.sample ? !c.values.empty() : c.values.size() != series.times_ms.size())
            bad("column " + c.name + " has " + std::to_string(c.values.size()) + " values for " +
                std::to_string(series.sample ? 0 : series.times_ms.size()) + " times");
        if (!(std::isfinite(c.min) && std::isfinite(c.max) && c.max > c.min)) bad("column " + c.name + ": range max <= min");
    }
    if (series.sample && !series.times_ms.empty()) bad("a series made on demand has times_ms too");
    std::vector<std::optional<double>> row(series.columns.size());
    double previous = 0.0;
    for (std::size_t i = 0; i < series.size(); ++i) {
        double t = 0.0;
        series.at(i, t, row.data());
        if (!std::isfinite(t) || t < 0.0) bad("time " + std::to_string(i) + " is not a finite time >= 0");
        if (i > 0 && t < previous) bad("times do not ascend at sample " + std::to_string(i));
        previous = t;
        for (std::size_t c = 0; c < row.size(); ++c)
            if (row[c] && !std::isfinite(*row[c])) bad("column " + series.columns[c].name + " has a non-finite value");
    }
}

}  // namespace

TimeSeries head_pose_time_series(const Track& track) {
    TimeSeries ts;
    ts.columns = {
        {"yaw", {}, "degrees", "head yaw, smoothed: > 0 the nose turns toward the image's right", -60.0, 60.0, {220, 40, 40}},
        {"pitch", {}, "degrees", "head pitch, smoothed: > 0 the face tilts up", -60.0, 60.0, {40, 160, 40}},
        {"roll", {}, "degrees", "head roll, smoothed: > 0 the head leans toward the image's left", -45.0, 45.0, {40, 80, 220}}};
    ts.count = track.frames.size();
    ts.sample = [&track](std::size_t i, double& time_ms, std::optional<double>* v) {
        const TrackFrame& f = track.frames[i];
        time_ms = f.time_ms;
        const auto& p = f.smoothed;
        v[0] = p ? std::optional<double>(p->yaw) : std::nullopt;
        v[1] = p ? std::optional<double>(p->pitch) : std::nullopt;
        v[2] = p ? std::optional<double>(p->roll) : std::nullopt;
    };
    return ts;
}

void write_time_series_csv(const TimeSeries& series, const std::string& csv_path, bool overwrite) {
    check_series(series, "write_time_series_csv");
    // ELAN's CSVReader skips lines starting with "#", guesses the separator by counting, reads
    // a time with a "." as seconds.milliseconds and parses values with Float.parseFloat, which
    // takes "NaN" (an empty cell would be a parse error, and a missing trailing cell 0).
    slface::detail::AtomicFileWriter file(csv_path, overwrite);
    std::string out = "# time_s";
    for (const auto& c : series.columns) out += "," + slface::detail::csv_field(c.name);
    out += "\n";
    std::vector<std::optional<double>> row(series.columns.size());
    for (std::size_t i = 0; i < series.size(); ++i) {
        double t = 0.0;
        series.at(i, t, row.data());
        out += fixed(t / 1000.0, 3);
        for (const auto& v : row) {
            out.push_back(',');
            out += v ? fixed(*v, 3) : std::string("NaN");
        }
        out.push_back('\n');
        if (out.size() >= (1u << 16)) {  // written as it goes: hours of samples are never one string
            file.write(out);
            out.clear();
        }
    }
    file.write(out);
    file.commit();
}

std::string tsconf_path_for(const std::string& eaf_path) {
    fs::path p(eaf_path);
    std::string name = p.filename().string();
    if (name.size() > 4) {
        std::string ext = name.substr(name.size() - 4);
        std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
        if (ext == ".eaf") name.erase(name.size() - 4);
    }
    return (p.parent_path() / (name + "_tsconf.xml")).string();
}

void write_tsconf(const TimeSeries& series, const std::string& csv_path, const std::string& tsconf_path, bool overwrite,
                  long long time_origin_ms) {
    check_series(series, "write_tsconf");
    if (series.columns.empty()) throw Error(ErrorCode::invalid_argument, "write_tsconf: no columns");
    // The layout of ELAN's TSConfigurationEncoder: a <tracksource> per linked file, with the
    // provider as a property, and a <track> per column (zero-based column indexes).
    pugi::xml_document xml;
    auto decl = xml.append_child(pugi::node_declaration);
    decl.append_attribute("version") = "1.0";
    decl.append_attribute("encoding") = "UTF-8";
    auto root = xml.append_child("timeseries");
    root.append_attribute("date") = iso8601_now().c_str();
    root.append_attribute("version") = "1.0";
    auto source = root.append_child("tracksource");
    source.append_attribute("sample-type") = "Discontinuous Rate";
    // Exactly the LINK_URL that write_eaf gives the CSV (the same function makes both):
    // ELAN's LinkedFileDescriptorUtil shows a track source only when its source-url equals
    // one of the document's LINK_URLs, and its CSV reader opens the path after "file:".
    const std::string source_url = eaf_detail::file_urls(csv_path, tsconf_path).absolute;
    source.append_attribute("source-url") = source_url.c_str();
    source.append_attribute("time-column") = "0";
    if (time_origin_ms != 0) source.append_attribute("time-origin") = std::to_string(time_origin_ms).c_str();
    auto provider = source.append_child("property");
    provider.append_attribute("key") = "provider";
    provider.append_attribute("value") = "mpi.eudico.client.annotator.timeseries.csv.CSVServiceProvider";
    for (std::size_t c = 0; c < series.columns.size(); ++c) {
        const auto& col = series.columns[c];
        auto track = source.append_child("track");
        track.append_attribute("derivative") = "0";
        track.append_attribute("name") = xml_safe(col.name).c_str();
        auto detect = track.append_child("property");
        detect.append_attribute("key") = "detect-range";
        detect.append_attribute("value") = "false";
        auto pos = track.append_child("sample-position").append_child("pos");
        pos.append_attribute("col") = std::to_string(c + 1).c_str();
        pos.append_attribute("row") = "0";
        track.append_child("description").text().set(xml_safe(col.description).c_str());
        track.append_child("units").text().set(xml_safe(col.units).c_str());
        auto range = track.append_child("range");
        range.append_attribute("max") = general(col.max).c_str();
        range.append_attribute("min") = general(col.min).c_str();
        track.append_child("color").text().set((std::to_string(int{col.colour.r}) + "," + std::to_string(int{col.colour.g}) +
                                                "," + std::to_string(int{col.colour.b}))
                                                   .c_str());
    }
    std::ostringstream out;
    xml.save(out, "    ", pugi::format_indent, pugi::encoding_utf8);
    slface::detail::write_file_atomically(tsconf_path, eaf_detail::elan_empty_tags(out.str()), overwrite);
}

std::vector<LinkedFile> write_time_series_files(const TimeSeries& series, const std::string& eaf_path, bool overwrite) {
    const std::string conf = tsconf_path_for(eaf_path);
    const std::string csv = conf.substr(0, conf.size() - std::string("_tsconf.xml").size()) + "_timeseries.csv";
    write_time_series_csv(series, csv, overwrite);
    write_tsconf(series, csv, conf, overwrite);
    return {LinkedFile{csv, "text/plain", 0}, LinkedFile{conf, "text/xml", 0}};
}

}  // namespace v1
}  // namespace slface
