// ELAN .eaf (EAF 3.0) export, reading, merging and checks. The writer lays out tiers it is given
// or builds them from a Track's results; it never recomputes analysis. The reader gives the
// tiers of any .eaf (ELAN's or ours) with their times resolved, and per-frame labels for
// training; the merge adds our tiers to a linguist's file without touching anything in it.
//
// Thread-safety: every function here is reentrant; none keeps state between calls.
#pragma once

#include <array>
#include <cstddef>
#include <map>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "slface/features/features.hpp"
#include "slface/pipeline/segments.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface {
inline namespace v1 {

/// The ANNOTATOR that marks a tier as written by libslface (see merge_eaf's replace_ours).
constexpr const char* eaf_slface_annotator = "libslface";

struct VocabularyEntry {
    std::string value;
    std::string description;
    std::string id = {};  ///< CVE_ID; empty when writing: "cveid<index>"
};

struct ControlledVocabulary {
    std::string id;
    std::string description;
    std::vector<VocabularyEntry> entries;
    /// Read only: the EXT_REF of an external vocabulary (its entries live elsewhere; empty here).
    std::string external_ref = {};
};

struct EafTier {
    std::string id;               ///< TIER_ID
    std::string vocabulary_id;    ///< empty: free text
    std::vector<Segment> segments;  ///< ordered, non-overlapping
    std::string annotator = {};   ///< ANNOTATOR; empty: eaf_slface_annotator
};

/// A file linked to the document (ELAN's LINKED_FILE_DESCRIPTOR: a time-series CSV, its
/// _tsconf.xml, ...). Written, like the media, as an absolute file URL and a relative one,
/// exactly as ELAN writes them (see EafDocument::media_path).
struct LinkedFile {
    std::string path;
    std::string mime_type = {};  ///< empty: "text/xml" for .xml, "text/plain" for anything else
    long long time_origin_ms = 0;  ///< TIME_ORIGIN (written when not 0): the file's offset to the media
};

struct EafDocument {
    /// The video. Written as ELAN writes a file it links (FileUtility.pathToURLString and
    /// getRelativePath): MEDIA_URL "file:///<absolute path>" and RELATIVE_MEDIA_URL "./<name>"
    /// or "../<folder>/<name>" from the .eaf's folder (none when the two paths share no first
    /// folder), both without percent-encoding: ELAN never decodes URLs, so spaces, '#', '%' and
    /// accented letters stay as they are (a URL with two '#' or a '%' not followed by two hex
    /// digits is then not an xsd:anyURI to strict schema validators such as xmllint; ELAN
    /// writes it so all the same and reads it). A path that is not valid UTF-8 or has a
    /// control character cannot be written: Error(invalid_argument).
    std::string media_path;
    std::string mime_type;    ///< empty = guessed from the extension
    std::string author;
    std::vector<ControlledVocabulary> vocabularies;
    std::vector<EafTier> tiers;
    std::vector<LinkedFile> linked_files = {};
    /// Extra header PROPERTYs (NAME -> text), written after URN and lastUsedAnnotationId, in
    /// name order; merge_eaf adds those the existing file does not have. Names starting with
    /// "slface:" are the library's (e.g. "slface:frames-decoded"); URN and
    /// lastUsedAnnotationId are the writer's own and are refused here.
    std::map<std::string, std::string> properties = {};
};

SLFACE_API EafDocument head_pose_document(const Track& track);

/// Writes `doc` as EAF 3.0 to `eaf_path`, atomically (a temporary file in the same folder,
/// then a rename). `eaf_path`'s folder is where the relative media and link URLs start from.
/// Each tier carries ANNOTATOR (EafTier::annotator, else eaf_slface_annotator) and a header
/// PROPERTY "slface:tier-digest:<TIER_ID>" fingerprinting its annotations, so that merge_eaf
/// can tell a tier that is still as written from one a linguist has edited.
/// Throws Error(invalid_argument) for a document that would not pass check_eaf, Error(exists)
/// when the file exists and !overwrite, Error(io) when it cannot write.
SLFACE_API void write_eaf(const EafDocument& doc, const std::string& eaf_path, bool overwrite = false);

/// What check_eaf_report finds in an .eaf file, judged as ELAN judges it (from ELAN's source:
/// its EAF parsers, ACM28TranscriptionStore, TimeOrderImpl, ElanFrame2.checkMedia).
/// One line per problem, "line <n>: <what>" when it has a place in the file.
struct EafCheckReport {
    /// What ELAN refuses to open or opens and misreads: not well-formed XML, a reference that
    /// does not resolve (time slot, parent annotation, linguistic type, parent tier), a
    /// duplicate ID within one kind (slots, annotations, tiers, types, vocabularies), a parent
    /// chain or PREVIOUS_ANNOTATION chain that loops, a non-integer or negative time, an
    /// annotation that ends before it starts, an annotation that does not fit its tier's type.
    std::vector<std::string> errors;
    /// What ELAN opens as meant: time slots out of time order, no or a low
    /// lastUsedAnnotationId, a value outside its vocabulary, overlapping annotations on a
    /// tier, a 0 ms annotation, times past the end of the media, unknown language or locale
    /// references, schema-only faults (an ID shared by two kinds, no CONSTRAINT element), a
    /// percent-encoded file URL ELAN will not find, a _tsconf.xml source-url that is no LINK_URL.
    std::vector<std::string> warnings;
};

/// Checks the .eaf at `eaf_path` (EAF 2.7 to 3.0) in time and memory linear in its size.
/// A file that cannot be read gives one error "<path>: cannot read: <reason>". Never throws
/// for a bad file.
SLFACE_API EafCheckReport check_eaf_report(const std::string& eaf_path);

/// check_eaf_report(eaf_path).errors: empty when ELAN opens the file as it is meant.
SLFACE_API std::vector<std::string> check_eaf(const std::string& eaf_path);

// ---------------------------------------------------------------------------------------------
// Time series for ELAN's time-series viewer: a CSV of continuous values and its _tsconf.xml.

// Rgb (an 8-bit colour) is in slface/types.hpp, shared with the plots.

/// One column of continuous values, one value per sample (std::nullopt: not measured).
struct TimeSeriesColumn {
    std::string name;         ///< the track's name in ELAN (unique within the series)
    std::vector<std::optional<double>> values;
    std::string units = {};   ///< e.g. "degrees"
    std::string description = {};
    double min = -1.0, max = 1.0;  ///< the range ELAN shows
    Rgb colour = {};
};

/// Samples at times_ms (ascending); every column has times_ms.size() values.
///
/// Or, for a series too long to hold (hours of video), made on demand: `count` samples, and
/// times_ms and every column's values empty; sample(i, time_ms, values) gives sample i's time
/// and its value of each column, in the columns' order (`values` has columns.size() places).
/// The writers read the samples in order, twice (checking, then writing). head_pose_time_series
/// and track_time_series make this form from the Track, which must outlive the series; held()
/// gives the vector form.
struct TimeSeries {
    std::vector<double> times_ms;
    std::vector<TimeSeriesColumn> columns;
    std::size_t count = 0;
    std::function<void(std::size_t, double&, std::optional<double>*)> sample;

    /// The number of samples, in either form.
    std::size_t size() const { return sample ? count : times_ms.size(); }
    /// Sample i's time and values (values: columns.size() places), in either form. In the
    /// vector form a column without a value for i gives none.
    void at(std::size_t i, double& time_ms, std::optional<double>* values) const {
        if (sample) return sample(i, time_ms, values);
        time_ms = times_ms[i];
        for (std::size_t c = 0; c < columns.size(); ++c)
            values[c] = i < columns[c].values.size() ? columns[c].values[i] : std::nullopt;
    }
    /// The vector form (a copy of a series that is already in it).
    TimeSeries held() const {
        if (!sample) return *this;
        TimeSeries out;
        out.columns = columns;
        out.times_ms.resize(count);
        for (auto& c : out.columns) c.values.assign(count, std::nullopt);
        std::vector<std::optional<double>> row(columns.size());
        for (std::size_t i = 0; i < count; ++i) {
            sample(i, out.times_ms[i], row.data());
            for (std::size_t c = 0; c < columns.size(); ++c) out.columns[c].values[i] = row[c];
        }
        return out;
    }
};

/// yaw, pitch and roll (smoothed, degrees, range -60..60 / -60..60 / -45..45) of each frame
/// of `track` at the frame's time; frames without a face have no value.
SLFACE_API TimeSeries head_pose_time_series(const Track& track);

/// Writes `series` as a CSV that ELAN's CSV time-series reader takes: a comment line ("#")
/// naming the columns, then one line per sample: the time in seconds with millisecond
/// decimals (column 0; ELAN reads "s.mmm" as seconds), then the columns (1, 2, ...), "NaN"
/// where a value is missing. Atomic, as write_eaf.
/// Requires: times ascend and are finite; every column has one value per time, finite or none.
/// Throws Error(invalid_argument) otherwise, Error(exists) / Error(io) as write_eaf.
SLFACE_API void write_time_series_csv(const TimeSeries& series, const std::string& csv_path, bool overwrite = false);

/// "<folder>/<name>_tsconf.xml" for "<folder>/<name>.eaf": the name ELAN looks for.
SLFACE_API std::string tsconf_path_for(const std::string& eaf_path);

/// Writes ELAN's time-series configuration (<timeseries version="1.0">, one <tracksource> with
/// ELAN's CSV provider, time column 0, sample-type "Discontinuous Rate", and one <track> per
/// column: its sample position (row 0, column index + 1), description, units, range, colour)
/// for the CSV at `csv_path`, as written by write_time_series_csv. Its source-url is the CSV's
/// file URL exactly as write_eaf writes it in LINK_URL (ELAN shows the tracks only when the two
/// are equal). Atomic, as write_eaf.
/// Throws Error(invalid_argument) for an empty or unnamed column list, duplicate names, or a
/// range with max <= min; Error(exists) / Error(io) as write_eaf.
SLFACE_API void write_tsconf(const TimeSeries& series, const std::string& csv_path, const std::string& tsconf_path,
                             bool overwrite = false, long long time_origin_ms = 0);

/// Writes "<name>_timeseries.csv" and "<name>_tsconf.xml" beside `eaf_path` and returns the
/// two LinkedFile entries to put in EafDocument::linked_files (CSV first, then the config, as
/// ELAN lists them). Nothing is written when the first file cannot be.
SLFACE_API std::vector<LinkedFile> write_time_series_files(const TimeSeries& series, const std::string& eaf_path,
                                                           bool overwrite = false);

// ---------------------------------------------------------------------------------------------
// Reading.

/// One annotation with its times in ms. Alignable annotations take their time slots' values;
/// slots without a value (inside a time subdivision) are spread evenly between the nearest
/// aligned slots of the same chain, as ELAN shows them. Reference annotations inherit their
/// parent's interval; on a Symbolic_Subdivision tier the parent's interval is divided evenly
/// among its children in PREVIOUS_ANNOTATION order.
struct EafAnnotation {
    std::string id;
    double start_ms = 0.0, end_ms = 0.0;
    std::string value;
    std::string parent_id;  ///< ANNOTATION_REF (reference annotations); empty for alignable ones
    std::string cve_ref;    ///< CVE_REF, if any
    bool interpolated = false;  ///< a time came from an unaligned slot or a subdivided parent
};

struct SLFACE_API EafReadTier {
    std::string id;
    std::string parent_id;          ///< PARENT_REF, empty for a top-level tier
    std::string linguistic_type;    ///< LINGUISTIC_TYPE_REF
    std::string constraint;         ///< the type's CONSTRAINTS ("" for an independent tier)
    std::string vocabulary_id;      ///< the type's CONTROLLED_VOCABULARY_REF, "" for free text
    std::string annotator, participant;
    bool time_alignable = true;
    std::vector<EafAnnotation> annotations;  ///< in document order

    /// The annotations as segments (value and times), in document order.
    std::vector<Segment> segments() const;
};

/// A MEDIA_DESCRIPTOR or LINKED_FILE_DESCRIPTOR as read: the URLs as written, and `path`, the
/// local file they name, found as ELAN finds it (ElanFrame2.checkMedia), the first that
/// exists: the absolute URL's path; a file of that name in the .eaf's folder; the relative
/// URL resolved against the .eaf's folder; a file of that name in ../Media or ../media. Each
/// step also tries the %XX-decoded form (URLs written by older slface versions and other
/// tools; ELAN itself does not decode). When none exists, the absolute URL's path (decoded
/// when it has %XX escapes and no space or non-ASCII letter). Empty for a non-file URL.
struct EafFileRef {
    std::string url, relative_url, mime_type, path;
    long long time_origin_ms = 0;
};

struct SLFACE_API EafContents {
    std::string path;
    std::vector<EafFileRef> media, linked_files;
    std::vector<ControlledVocabulary> vocabularies;  ///< the first CVE_VALUE of each entry
    std::vector<EafReadTier> tiers;                  ///< in document order
    std::map<std::string, std::string> properties;   ///< header PROPERTYs by NAME (the last wins)

    /// The tier with TIER_ID `id`, or nullptr.
    const EafReadTier* tier(const std::string& id) const;
    /// The vocabulary with CV_ID `id`, or nullptr.
    const ControlledVocabulary* vocabulary(const std::string& id) const;
};

/// Reads an .eaf (EAF 2.7 to 3.0). Throws Error(io) "<path>: cannot read: <reason>" for a
/// missing or unreadable file; Error(decode) with the file and line for what is not XML, not an
/// ANNOTATION_DOCUMENT, or not resolvable: an annotation whose time slot or parent annotation
/// does not exist, an unaligned slot with no aligned neighbour to place it, a tier whose
/// linguistic type does not exist, a parent chain that loops.
/// Bounded work for any input: a file larger than 512 MiB ("<path>: ... larger than the 512 MiB
/// an EAF file may have") or with elements nested more than 256 deep ("<path>:<line>: elements
/// nested deeper than 256") is refused with Error(decode) (the same limits as merge_eaf,
/// check_merge and check_eaf); beyond that, time is linear in the file's size (n log n through
/// the ID maps), whatever the chains of parent tiers, reference annotations or subdivisions.
SLFACE_API EafContents read_eaf(const std::string& eaf_path);

// ---------------------------------------------------------------------------------------------
// Frame labels, for training the facial-state classifiers from hand-annotated tiers.

struct FrameLabelOptions {
    /// Annotation value -> label. Values are compared after trimming white space, and without
    /// regard to ASCII case when ignore_case.
    std::map<std::string, int> value_map;
    bool ignore_case = true;
    /// A non-empty value that is not in value_map: true, Error(invalid_argument) naming the tier,
    /// the annotation and the value; false, the frames it covers get no label.
    bool unknown_is_error = true;
    /// End of the last frame; std::nullopt: the last frame lasts as long as the one before it.
    std::optional<double> last_frame_end_ms;
};

/// The value of the annotation of `tier` covering the midpoint of each frame (frame k shown
/// over [frame_times_ms[k], frame_times_ms[k+1])), std::nullopt where none does or the value
/// is empty. An annotation covers [start, end).
/// Requires: frame_times_ms ascending (else Error(invalid_argument)). Empty in, empty out.
SLFACE_API std::vector<std::optional<std::string>> frame_values(const EafReadTier& tier,
                                                                const std::vector<double>& frame_times_ms,
                                                                std::optional<double> last_frame_end_ms = std::nullopt);

/// frame_values mapped through options.value_map.
SLFACE_API std::vector<std::optional<int>> frame_labels(const EafReadTier& tier, const std::vector<double>& frame_times_ms,
                                                        const FrameLabelOptions& options);

/// The Table 4 progressive labels of `element` as a value map, in the words of the hand-labelled
/// tiers: eyebrow down 0 / neutral 1 / raised 2; eye closed 0 / squint 1 / open 2 / wide 3;
/// vertical mouth closed 0 / open 1 / wide 2; horizontal mouth relaxed 0 / narrow 1 / wide 2.
SLFACE_API std::map<std::string, int> table4_labels(FacialElement element);

struct FacialStateLabelOptions {
    /// The tier of each element, indexed by FacialElement.
    std::array<std::string, facial_element_count> tiers{{"Eyebrows", "Eyes", "MouthVertical", "MouthHorizontal"}};
    /// The value map of each element; an empty map means table4_labels(element).
    std::array<std::map<std::string, int>, facial_element_count> value_maps{};
    bool ignore_case = true;
    bool unknown_is_error = true;
    std::optional<double> last_frame_end_ms;
};

/// Per-frame labels of the four facial elements.
struct FacialStateLabels {
    /// labels[element][frame]; all std::nullopt for an element whose tier is not in the file.
    std::array<std::vector<std::optional<int>>, facial_element_count> labels;
    std::array<bool, facial_element_count> tier_found{};
};

/// frame_labels of each element's tier of `eaf` (see FacialStateLabelOptions).
SLFACE_API FacialStateLabels facial_state_labels(const EafContents& eaf, const std::vector<double>& frame_times_ms,
                                                 const FacialStateLabelOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Merging our tiers into an existing file.

enum class TierClash {
    refuse,        ///< a tier ID that already exists is an error
    replace_ours,  ///< replace a tier libslface wrote and nobody edited since (see merge_eaf)
};

struct MergeOptions {
    TierClash on_clash = TierClash::refuse;
    /// Replace out_path when it is another, existing file. (Merging in place always replaces the
    /// file, after keeping a backup.)
    bool overwrite = false;
};

struct MergeResult {
    std::vector<std::string> added_tiers, replaced_tiers;
    std::size_t annotations_added = 0;
    std::string backup_path;  ///< the backup of the original when merged in place, else empty
    bool media_added = false;  ///< our MEDIA_DESCRIPTOR was added (the file named other media)
};

/// Adds the tiers of `added` (with their vocabularies, linguistic types, time slots, linked files
/// and media) to the .eaf at `existing_path` and writes the result to `out_path`, atomically.
///
/// Ensures: every element, attribute, text and comment of the existing file is kept as it was, in
/// its order, with the white space between elements as it was (line ends become "\n", as XML
/// reads them; outside the root element, one line per node; characters are escaped as pugixml
/// does, which may change how a text is spelled, "&apos;" as "'", never what it says), except the text of PROPERTY lastUsedAnnotationId (raised past the new
/// annotations), the "slface:" PROPERTYs described below, and, with replace_ours, the replaced
/// tiers with what only they used (their time slots, digest properties, and linguistic types and
/// vocabularies no other tier uses). The output is the input plus what is added: its size is
/// linear in theirs and ours. New nodes go where the schema's order puts them (time slots in
/// time order among the existing ones), indented like their neighbours. New IDs never clash:
/// time slots continue "ts<N>" and annotations "a<N>" past the highest in use (and past
/// lastUsedAnnotationId when ELAN can read it: an int, as ELAN parses it; otherwise ELAN, and
/// so the merge, ignore it and it is set to the highest annotation ID); annotation numbers stay
/// within ELAN's int (at most a2147483647); a vocabulary or linguistic type whose ID exists is
/// reused when it is identical and renamed ("<id>-2", ...) when it is not. The LANGUAGE "eng"
/// our vocabularies use is added when missing. Our MEDIA_DESCRIPTOR is added only when no
/// existing one names the same file, linked files likewise.
/// Header properties (EafDocument::properties): those the existing file has no PROPERTY of that
/// NAME for are added after its PROPERTYs, in name order, before our tiers' digests. One it has
/// is left as it is, except an "slface:" property (it describes the run that wrote our tiers)
/// when tiers of ours are replaced: it takes the new run's value.
///
/// A tier ID that already exists: with TierClash::refuse, Error(exists) naming it; with
/// replace_ours, the tier is replaced when its ANNOTATOR is eaf_slface_annotator, its digest
/// property (if any) still matches its annotations, and no tier depends on it; otherwise
/// Error(exists) saying why. Nothing is written when anything is refused.
///
/// When out_path is existing_path, the original bytes are first kept in "<file>.bak" (or the
/// first free of "<file>.bak.1", ".bak.2", ...; an older backup is never replaced).
/// Otherwise an existing out_path is replaced only with options.overwrite (else Error(exists)).
/// Throws, in this order: what check_merge(existing_path, <the tier IDs of added>, options)
/// throws for the existing file itself (as read_eaf for an unreadable or oversized file,
/// Error(decode) for a non-UTF-8 one, one without HEADER or TIME_ORDER, or one with no annotation
/// or time-slot ID left); as write_eaf for an invalid `added` (Error(invalid_argument)); the
/// tier clashes as check_merge; Error(decode) when the IDs left are fewer than the annotations
/// added; Error(io) when it cannot write.
SLFACE_API MergeResult merge_eaf(const std::string& existing_path, const EafDocument& added,
                                 const std::string& out_path, const MergeOptions& options = {});

/// Every check merge_eaf makes before it writes, without writing anything: that the existing
/// file is readable, within the limits of read_eaf (512 MiB, 256 levels), UTF-8, an
/// ANNOTATION_DOCUMENT with HEADER and TIME_ORDER, with annotation and time-slot IDs left, and
/// that tiers with these IDs (as they will be written: no control characters) can go in under
/// options.on_clash (refuse: none exists; replace_ours: each existing one is ours, unedited, and
/// no tier depends on it). Throws exactly the Error merge_eaf would throw for that file and a
/// valid document with these tiers (the same code does both); returns when merge_eaf would get
/// as far as writing. What it cannot know without the document: whether the document is valid,
/// and whether more annotations are added than IDs are left. Run it before a long analysis
/// whose result is to be merged. options.overwrite plays no part (the output is not looked at).
SLFACE_API void check_merge(const std::string& existing_path, const std::vector<std::string>& tier_ids,
                            const MergeOptions& options = {});

}  // namespace v1
}  // namespace slface
