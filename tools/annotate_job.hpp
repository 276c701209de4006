// One video annotated: what `slface annotate` does for its one video and `slface batch` for each
// of its videos, so that the two write the same files the same way (the refusals before the
// analysis, the outputs written to temporary files and committed together).
#pragma once

#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "args.hpp"
#include "outputs.hpp"
#include "slface/io/csv.hpp"
#include "slface/io/eaf.hpp"
#include "slface/io/pose_file.hpp"
#include "slface/io/track_eaf.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface::cli {

/// The options of annotate that set the analysis (not the files): the valued ones and the flags.
/// `slface batch` takes the same, for the whole batch and per video in a manifest.
const std::set<std::string>& analysis_valued_options();
const std::set<std::string>& analysis_flag_options();

/// What one annotate run reads, writes and how.
/// An output path that means standard output ("-": --csv and --pose-file only).
inline bool is_stdout(const std::optional<std::string>& path) { return path && *path == "-"; }

struct AnnotateJob {
    std::string video, output;
    std::optional<std::string> csv, merge, timeline, truth, overlay;
    std::optional<std::string> pose_file;  ///< the .pose file ("-": standard output)
    CsvFormat csv_format = CsvFormat::slface;
    PosePoints pose_points = PosePoints::shape68;
    bool timeseries = true, force = false, replace_ours = false;
    AnalyzerOptions options;
    TrackDocumentOptions document;
};

/// The analyzer's options of a command line (the analysis_valued_options and flags it has);
/// state_models resolved as annotate resolves it (the shipped states.txt, or "none" without one).
/// Throws UsageError for a value out of range.
AnalyzerOptions analyzer_options(const Args& args);

/// A duration as "12m05s" or "3h07m" (progress lines).
std::string clock_text(double seconds);

/// The results of run_annotate.
struct AnnotateResult {
    Track track;
    EafDocument doc;
    MergeResult merged;
    std::string backup;  ///< where an in-place merge kept the original ("" otherwise)
    bool have_states = false;
};

/// Hooks of run_annotate for a caller that keeps its own records (slface batch).
struct AnnotateHooks {
    /// After every refusal (prepare() done), before the analysis.
    std::function<void(const OutputSet&)> prepared;
    /// Before commit(), with the outputs written to their temporary files.
    std::function<void(const OutputSet&, const AnnotateResult&)> written;
};

/// The output paths of `job`, as run_annotate writes them: the .eaf, the time-series pair (when
/// job.timeseries), then --csv, --timeline, --overlay, --pose-file when given and not "-".
std::vector<std::string> annotate_output_paths(const AnnotateJob& job);

/// Annotates job.video with `analyzer` (made with job.options; `analyzer()` is called once, after
/// the checks, so that a caller may load the models only then): refuses what annotate refuses
/// before the analysis (Error), analyses, writes every output to its temporary file and commits
/// them together. `files` must be fresh; `progress` as VideoAnalyzer::analyze takes it.
AnnotateResult run_annotate(const AnnotateJob& job, const std::function<VideoAnalyzer&()>& analyzer, OutputSet& files,
                            const ProgressCallback& progress, const AnnotateHooks& hooks = {});

/// Refuses "-" where it cannot be standard output (-o, --timeline, --overlay, --truth, --merge)
/// and two outputs to standard output (UsageError, one line).
void check_stdout_outputs(const AnnotateJob& job);

/// The summary annotate prints on stdout (and the warning for a truncated video on stderr); on
/// stderr when an output went to standard output, so that stdout holds only that output.
void print_annotate_summary(const AnnotateJob& job, const AnnotateResult& result);

}  // namespace slface::cli
