// slface batch: many videos in one process (the models loaded once), several at a time, resumable,
// with a summary; shards of a batch for a cluster, and the sbatch script that runs them on Slurm.
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>
#include <cmath>

#include "../src/core/atomic_file.hpp"
#include "annotate_job.hpp"
#include "batch.hpp"
#include "slface/core/version.hpp"
#include "slface/face/landmarks.hpp"

namespace slface::cli {

namespace {
namespace fs = std::filesystem;

const char* batch_help =
    "usage: slface batch (FOLDER | --manifest LIST.csv) --out-dir DIR [options] [annotate options]\n"
    "       slface batch --summary DIR\n"
    "       slface batch --slurm-script FILE --shards N (FOLDER | --manifest LIST.csv) --out-dir DIR [...]\n"
    "\n"
    "Annotates many videos as `slface annotate` would, each to its own .eaf (with its time series,\n"
    "and with --csv its per-frame CSV), in one process: the models are loaded once and --jobs\n"
    "videos are analysed at a time.\n"
    "\n"
    "FOLDER: every video under it (recursively; --ext, default mp4,mov,avi,mkv,mpg,mpeg,m4v,webm,\n"
    "mts,m2ts,mxf,wmv,flv,ogv, any case), each written to DIR/<its path under FOLDER>.eaf.\n"
    "LIST.csv: a header line naming the columns, then one video per line:\n"
    "  video     the video (required; relative paths are relative to the manifest's folder)\n"
    "  output    the .eaf to write (default DIR/<video name>.eaf)\n"
    "  merge     an existing .eaf to merge the tiers into (as annotate --merge: the file itself\n"
    "            is never changed unless output is the same file, merged in place with a backup)\n"
    "  options   annotate's analysis options for this video, e.g. \"--pose svr --min-hold 300\"\n"
    "\n"
    "Resuming: beside each .eaf a record (OUT.eaf.slface-record) keeps the input's size,\n"
    "modification time and content hash, the options, the models' keys and each output's size.\n"
    "A video whose record matches and whose outputs are all there as written is skipped, so a\n"
    "batch that was killed (SIGKILL, a power cut, a pre-empted cluster job) and is run again with\n"
    "the same command does only what was left. Outputs appear together and complete, or not at\n"
    "all (a video cut off half-way leaves none of its outputs and is done again). An existing\n"
    "output that no earlier batch run wrote is refused (that video fails) unless --force.\n"
    "\n"
    "A video that fails (unreadable, not a video, an output refused) is reported with its\n"
    "one-line error and the batch goes on. The summary lists every video of the run (status\n"
    "done, skipped or failed; frames, faces found, seconds, the error): DIR/.slface-batch/\n"
    "summary.csv and .jsonl (summary-shard-K-of-N with --shard), rewritten as videos finish.\n"
    "Exit status: 0 every video done or skipped; 3 some failed; 2 a usage error; 1 the batch\n"
    "could not run at all.\n"
    "\n"
    "  --manifest LIST.csv      the videos and their outputs (instead of FOLDER)\n"
    "  --out-dir DIR            where the outputs (FOLDER, or manifest rows without output) and\n"
    "                           the summary go (created when missing)\n"
    "  --jobs N                 videos analysed at a time (default: the cores this process may\n"
    "                           use, its CPU affinity: a cluster task's allocation)\n"
    "  --ext LIST               FOLDER: the extensions to take, comma-separated (e.g. mp4,mov)\n"
    "  --csv                    also each video's per-frame CSV, OUT.csv beside OUT.eaf\n"
    "  --format FORMAT          with --csv: slface (default) or openface, as in annotate\n"
    "  --pose-files             also each video's .pose file, OUT.pose beside OUT.eaf\n"
    "                           (annotate's --pose-file; --pose-points 68 or 22 as there)\n"
    "  --no-timeseries, --no-occlusion, --replace-ours   as in annotate\n"
    "  --force                  replace existing outputs that no earlier batch run wrote\n"
    "  --shard K/N              only the K-th of N shares of the videos (1 <= K <= N): the same\n"
    "                           partition on every machine, whatever the order of listing (the\n"
    "                           videos are dealt largest first to the share with fewest bytes)\n"
    "  --dry-run                what this run (or shard) would do: one line per video, \"run\" or\n"
    "                           \"skip\" (done before), the video and its .eaf; nothing is written\n"
    "  --progress               machine-readable progress on stderr: one JSON object per line,\n"
    "                           {\"event\":\"progress\",...} at most once a second and\n"
    "                           {\"event\":\"video\",...} as each video ends\n"
    "  --quiet                  no progress line (default: one line redrawn on a terminal, else a\n"
    "                           line per video)\n"
    "  --summary DIR            gather the shards' summaries in DIR/.slface-batch into summary.csv\n"
    "                           and .jsonl and print the totals (exit 0, or 3 when a video failed\n"
    "                           or a shard's summary is missing)\n"
    "  --slurm-script FILE      write an sbatch script that runs the batch as a Slurm job array,\n"
    "                           one task per shard (--shards N, default 4), each task's log in\n"
    "                           DIR/.slface-batch/logs; the time and memory per task come from a\n"
    "                           short measured run on this machine (--time-per-task MINUTES and\n"
    "                           --mem-per-task MB set them instead); --cpus-per-task N (default 2)\n"
    "                           is the task's --jobs; --partition NAME adds #SBATCH --partition.\n"
    "                           Then: sbatch FILE; when it is done: slface batch --summary DIR\n"
    "\n"
    "Annotate's analysis options (--pose, --landmarks, --states, the thresholds, ...; see\n"
    "slface annotate --help) apply to every video; a manifest's options column adds to them.\n"
    "--threads (per video) defaults to the cores divided by --jobs (at least 1).\n";

using clock_type = std::chrono::steady_clock;
double seconds_since(clock_type::time_point t) { return std::chrono::duration<double>(clock_type::now() - t).count(); }

// What the whole batch was asked to do.
struct BatchSettings {
    std::vector<BatchEntry> entries;  // this shard's videos, in order
    std::string out_dir, summary_prefix;
    std::vector<std::string> analysis_argv;  // the command line's analysis options, as given
    int jobs = 1;
    bool csv = false, timeseries = true, occlusion = true, force = false, replace_ours = false;
    CsvFormat csv_format = CsvFormat::slface;
    std::optional<PosePoints> pose;  // --pose-files: OUT.pose beside each OUT.eaf, these points
    bool progress_lines = false, redraw = false, quiet = false;
};

// Keys of the files that decide whether an earlier result still holds: computed once per path.
class ModelKeys {
public:
    std::string of(const AnalyzerOptions& o) {
        std::string text;
        auto add = [&](const std::string& path) {
            const FileKey k = key(path);
            text += "|" + path + "=" + std::to_string(k.size) + ":" + k.hash;
        };
        add(o.shape_predictor_path.empty() ? LandmarkDetector::default_model_path() : o.shape_predictor_path);
        if (o.state_models != "none") add(o.state_models);
        std::error_code ec;
        const std::string dir = o.models_dir.empty() ? default_models_dir() : o.models_dir;
        std::vector<std::string> files;
        for (const auto& e : fs::directory_iterator(dir, ec))
            if (e.is_regular_file()) files.push_back(e.path().string());
        std::sort(files.begin(), files.end());
        for (const auto& f : files) add(f);
        return text;
    }

private:
    FileKey key(const std::string& path) {
        const std::lock_guard<std::mutex> lock(mutex_);
        auto it = keys_.find(path);
        if (it == keys_.end()) it = keys_.emplace(path, file_key(path)).first;
        return it->second;
    }
    std::mutex mutex_;
    std::map<std::string, FileKey> keys_;
};

// One VideoAnalyzer per distinct set of analysis options, shared by the threads (the models are
// read-only: several streams may run on one analyzer at once).
class AnalyzerPool {
public:
    VideoAnalyzer& get(const std::string& key, const AnalyzerOptions& options) {
        const std::lock_guard<std::mutex> lock(mutex_);
        auto& slot = analyzers_[key];
        if (!slot) slot = std::make_unique<VideoAnalyzer>(options);
        return *slot;
    }

private:
    std::mutex mutex_;
    std::map<std::string, std::unique_ptr<VideoAnalyzer>> analyzers_;
};

// The cores this process may run on (its CPU affinity: a Slurm task's allocation where the
// cluster pins tasks), at least 1.
int available_cores() {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (::sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return CPU_COUNT(&set);
    return int(std::max(1u, std::thread::hardware_concurrency()));
}

// The analysis options of one video: the batch's, then the manifest row's (a later value wins).
Args video_args(const BatchSettings& s, const BatchEntry& e) {
    std::vector<std::string> argv = s.analysis_argv;
    argv.insert(argv.end(), e.options.begin(), e.options.end());
    try {
        return Args(argv, analysis_valued_options(), analysis_flag_options());
    } catch (const UsageError& err) {
        throw Error(ErrorCode::invalid_argument, std::string("the options column: ") + err.what());
    }
}

// The options as one string, in a fixed order (what the record compares).
std::string options_text(const Args& args, const BatchSettings& s) {
    std::string text = "slface " + version();
    for (const auto& name : analysis_valued_options())
        if (const auto v = args.value(name); v && name != "--threads" && name != "--spill-dir")
            text += " " + name + "=" + *v;  // threads, spill folder: the same results
    for (const auto& name : analysis_flag_options())
        if (args.flag(name)) text += " " + name;
    if (s.csv) text += " --csv";
    if (s.csv_format != CsvFormat::slface) text += std::string(" --format=") + csv_format_name(s.csv_format);
    if (s.pose) text += std::string(" --pose-files --pose-points=") + pose_points_name(*s.pose);
    if (!s.timeseries) text += " --no-timeseries";
    if (!s.occlusion) text += " --no-occlusion";
    return text;
}

// The whole batch's progress, shared by the threads.
class BatchProgress {
public:
    BatchProgress(const BatchSettings& s, std::vector<SummaryRow>& rows) : s_(s), rows_(rows) {
        for (const auto& e : s.entries) total_bytes_ += double(std::max<std::uintmax_t>(e.size, 1));
        running_.resize(s.entries.size(), -1.0);
    }
    // A video's own progress, 0..1 (from its analysis).
    void video(std::size_t i, double fraction) {
        const std::lock_guard<std::mutex> lock(mutex_);
        running_[i] = fraction;
        draw(false);
    }
    // A video finished (any status): its row is final.
    void finished(std::size_t i, const SummaryRow& row) {
        const std::lock_guard<std::mutex> lock(mutex_);
        rows_[i] = row;
        running_[i] = -1.0;
        const double bytes = double(std::max<std::uintmax_t>(s_.entries[i].size, 1));
        (row.status == "skipped" ? skipped_bytes_ : done_bytes_) += bytes;
        ++(row.status == "done" ? done_ : row.status == "skipped" ? skipped_ : failed_);
        if (row.status == "failed") report_failure(row);
        if (s_.progress_lines) std::fprintf(stderr, "%s\n", video_event(row).c_str());
        else if (!s_.quiet && !s_.redraw && row.status == "done")
            std::fprintf(stderr, "batch: [%d/%zu] %s %s (%lld frames, %s)\n", count(), rows_.size(), row.status.c_str(),
                         row.video.c_str(), (long long)row.frames, clock_text(row.seconds).c_str());
        write_partial();
        draw(true);
    }
    int count() const { return done_ + skipped_ + failed_; }
    int done() const { return done_; }
    int skipped() const { return skipped_; }
    int failed() const { return failed_; }

private:
    void report_failure(const SummaryRow& row) const {
        if (s_.redraw) std::fprintf(stderr, "\r\033[K");
        std::fprintf(stderr, "slface batch: %s\n", row.error.c_str());
    }
    static std::string video_event(const SummaryRow& r) {
        char secs[32];
        std::snprintf(secs, sizeof secs, "%.2f", r.seconds);
        return "{\"event\":\"video\",\"video\":" + json_string(r.video) + ",\"output\":" + json_string(r.output) +
               ",\"status\":" + json_string(r.status) + ",\"frames\":" + std::to_string(r.frames) +
               ",\"faces\":" + std::to_string(r.faces) + ",\"seconds\":" + secs + ",\"error\":" + json_string(r.error) + "}";
    }
    // The summary so far (the videos that finished), so that a killed batch leaves one too.
    void write_partial() const {
        std::vector<SummaryRow> so_far;
        for (const auto& r : rows_)
            if (!r.status.empty()) so_far.push_back(r);
        try {
            write_summary(so_far, s_.summary_prefix);
        } catch (const Error& e) {
            std::fprintf(stderr, "slface batch: warning: %s\n", e.what());
        }
    }
    // Fraction of the work done, by bytes; the ETA from the rate of the videos analysed (skipped
    // ones take no time and do not count towards the rate).
    void draw(bool now) {
        if (s_.quiet && !s_.progress_lines) return;
        if (!s_.redraw && !s_.progress_lines) return;
        const double elapsed = seconds_since(started_);
        if (!now && elapsed - last_ < 1.0) return;
        last_ = elapsed;
        double work = done_bytes_;
        for (std::size_t i = 0; i < running_.size(); ++i)
            if (running_[i] >= 0) work += running_[i] * double(std::max<std::uintmax_t>(s_.entries[i].size, 1));
        const double left = std::max(0.0, total_bytes_ - skipped_bytes_ - work);
        const double fraction = total_bytes_ > 0 ? (work + skipped_bytes_) / total_bytes_ : 1.0;
        const double eta = work > 0 ? elapsed * left / work : -1.0;
        if (s_.progress_lines) {
            std::fprintf(stderr,
                         "{\"event\":\"progress\",\"videos_done\":%d,\"videos_total\":%zu,\"done\":%d,\"skipped\":%d,"
                         "\"failed\":%d,\"fraction\":%.4f,\"elapsed_s\":%.1f,\"eta_s\":%.0f}\n",
                         count(), rows_.size(), done_, skipped_, failed_, fraction, elapsed, eta);
        } else {
            std::fprintf(stderr, "\r\033[Kbatch: %d/%zu videos (%d skipped, %d failed)  %3.0f%%  %s", count(), rows_.size(),
                         skipped_, failed_, 100 * fraction, eta >= 0 ? (clock_text(eta) + " left").c_str() : "");
        }
        std::fflush(stderr);
    }

    const BatchSettings& s_;
    std::vector<SummaryRow>& rows_;
    std::mutex mutex_;
    std::vector<double> running_;
    double total_bytes_ = 0, done_bytes_ = 0, skipped_bytes_ = 0, last_ = -1e9;
    int done_ = 0, skipped_ = 0, failed_ = 0;
    clock_type::time_point started_ = clock_type::now();
};

// What every thread shares.
struct BatchContext {
    const BatchSettings& settings;
    ModelKeys models;
    AnalyzerPool analyzers;
    BatchProgress& progress;
};

AnnotateJob make_job(const BatchSettings& s, const BatchEntry& e, const Args& args) {
    AnnotateJob job;
    job.video = e.video;
    job.output = e.output;
    job.merge = e.merge;
    if (s.csv) job.csv = (fs::path(e.output).replace_extension(".csv")).string();
    job.csv_format = s.csv_format;
    if (s.pose) {
        job.pose_file = (fs::path(e.output).replace_extension(".pose")).string();
        job.pose_points = *s.pose;
    }
    job.timeseries = s.timeseries;
    job.document.occlusion = s.occlusion;
    job.replace_ours = s.replace_ours && e.merge;
    try {
        job.options = analyzer_options(args);
    } catch (const UsageError& err) {
        throw Error(ErrorCode::invalid_argument, std::string("the options column: ") + err.what());
    }
    job.options.progress_every = 25;
    // Threads per video: the cores left to each of the videos at a time (1 when every core has
    // a video: workers would only add the fits of missed guesses).
    if (!args.value("--threads")) {
        const int cores = available_cores();
        job.options.threads = std::max(1, cores / std::max(1, s.jobs));
    }
    return job;
}

bool same_file(const std::string& a, const std::string& b) {
    std::error_code ec1, ec2;
    return fs::weakly_canonical(fs::absolute(a), ec1) == fs::weakly_canonical(fs::absolute(b), ec2);
}

// True when `record` says the video was done exactly so, and every output is still as written.
bool still_done(const BatchRecord& r, const AnnotateJob& job, const std::string& options, const std::string& video) {
    if (r.status != "done" || r.options != options || r.video != video) return false;
    const auto paths = annotate_output_paths(job);
    if (r.outputs.size() != paths.size()) return false;
    for (std::size_t i = 0; i < paths.size(); ++i) {
        const auto now = stat_key(paths[i]);
        if (r.outputs[i].first != paths[i] || !now || now->size != r.outputs[i].second.size ||
            now->mtime_ns != r.outputs[i].second.mtime_ns)
            return false;
    }
    const bool in_place = job.merge && same_file(*job.merge, job.output);
    if (job.merge && !in_place && (!r.merge || !(file_key(*job.merge) == *r.merge))) return false;
    const auto input = stat_key(job.video);
    return input && input->size == r.input.size && input->mtime_ns == r.input.mtime_ns &&
           file_key(job.video) == r.input;
}

// Whether every output that exists now was written by an earlier batch run and left as it was:
// listed in its record, and (when that run finished) of the size and time it had then. An output
// changed since (a linguist's edits in ELAN) is not replaced without --force.
// Returns the first existing output that is not ours, or nullopt.
std::optional<std::string> output_not_ours(const std::optional<BatchRecord>& r, const AnnotateJob& job) {
    for (const auto& p : annotate_output_paths(job)) {
        const auto now = stat_key(p);
        if (!now) continue;
        if (job.merge && same_file(*job.merge, p)) continue;  // merged in place: kept with a backup
        if (!r) return p;
        const auto it = std::find_if(r->outputs.begin(), r->outputs.end(), [&](const auto& o) { return o.first == p; });
        if (it == r->outputs.end()) return p;
        if (r->status == "done" && (now->size != it->second.size || now->mtime_ns != it->second.mtime_ns)) return p;
    }
    return std::nullopt;
}

// One video: skipped when its record still holds, else annotated with a record before (running)
// and after (done). Never throws: a failure is the row's error.
SummaryRow process_entry(BatchContext& c, std::size_t index) {
    const BatchEntry& e = c.settings.entries[index];
    SummaryRow row{e.video, e.output, "failed", 0, 0, 0.0, ""};
    const auto started = clock_type::now();
    try {
        const Args args = video_args(c.settings, e);
        AnnotateJob job = make_job(c.settings, e, args);
        const std::string options = options_text(args, c.settings) + c.models.of(job.options);
        const std::string video = fs::absolute(e.video).lexically_normal().string();
        const std::string rec_path = record_path(job.output);
        const std::optional<BatchRecord> previous = read_record(rec_path);
        if (previous && still_done(*previous, job, options, video)) {
            row.status = "skipped";
            row.frames = previous->frames;
            row.faces = previous->faces;
            return row;
        }
        const auto foreign = output_not_ours(previous, job);
        if (foreign && !c.settings.force)
            throw Error(ErrorCode::exists, *foreign + ": file exists, and no earlier batch run left it as it is now "
                                                      "(edited since?); use --force to replace it");
        const bool ours = previous && !foreign;
        job.force = c.settings.force || ours;
        if (ours && job.merge && same_file(*job.merge, job.output)) job.replace_ours = true;  // our tiers are in it
        fs::create_directories(fs::path(fs::absolute(job.output)).parent_path());
        BatchRecord record;
        record.video = video;
        record.input = file_key(job.video);
        record.options = options;
        if (job.merge && !same_file(*job.merge, job.output)) record.merge = file_key(*job.merge);
        for (const auto& p : annotate_output_paths(job)) record.outputs.emplace_back(p, FileKey{});
        AnnotateHooks hooks;
        hooks.prepared = [&](const OutputSet&) {
            record.status = "running";  // the outputs about to be written are ours, even if cut off
            write_record(record, rec_path);
        };
        hooks.written = [&](const OutputSet& files, const AnnotateResult& r) {
            for (std::size_t i = 0; i < files.output_count() && i < record.outputs.size(); ++i)
                record.outputs[i].second = stat_key(files.temporary_path(i)).value_or(FileKey{});
            record.frames = std::int64_t(r.track.frames.size());
            record.faces = std::int64_t(r.track.faces_found());
        };
        OutputSet files(job.force);
        const ProgressCallback progress = [&c, index](const Progress& p) {
            if (p.frames_total > 0) c.progress.video(index, std::min(1.0, double(p.frames_done) / double(p.frames_total)));
            return true;
        };
        run_annotate(job, [&]() -> VideoAnalyzer& { return c.analyzers.get(options, job.options); }, files, progress, hooks);
        record.status = "done";
        write_record(record, rec_path);
        row.status = "done";
        row.frames = record.frames;
        row.faces = record.faces;
    } catch (const std::exception& err) {
        row.status = "failed";
        row.error = err.what();
        if (row.error.rfind(e.video, 0) != 0) row.error = e.video + ": " + row.error;
    }
    row.seconds = seconds_since(started);
    return row;
}

// Runs every entry, settings.jobs at a time; the rows in the entries' order.
std::vector<SummaryRow> run_batch(const BatchSettings& settings) {
    std::vector<SummaryRow> rows(settings.entries.size());
    BatchProgress progress(settings, rows);
    BatchContext context{settings, {}, {}, progress};
    std::atomic<std::size_t> next{0};
    auto worker = [&] {
        for (std::size_t i; (i = next.fetch_add(1)) < settings.entries.size();) progress.finished(i, process_entry(context, i));
    };
    const int threads = std::max(1, std::min<int>(settings.jobs, int(settings.entries.size())));
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    if (settings.redraw && !settings.quiet) std::fprintf(stderr, "\n");
    write_summary(rows, settings.summary_prefix);
    return rows;
}

// The counts of a summary's rows, printed; the exit status (0, or 3 when a video failed).
int print_totals(const std::vector<SummaryRow>& rows, const std::string& summary_prefix) {
    int done = 0, skipped = 0, failed = 0;
    std::int64_t frames = 0;
    for (const auto& r : rows) {
        (r.status == "done" ? done : r.status == "skipped" ? skipped : failed) += 1;
        frames += r.frames;
    }
    std::printf("batch: %zu videos: %d done, %d skipped (done before), %d failed; %lld frames\n", rows.size(), done,
                skipped, failed, (long long)frames);
    std::printf("summary: %s.csv, %s.jsonl\n", summary_prefix.c_str(), summary_prefix.c_str());
    return failed ? 3 : 0;
}

std::string batch_dir(const std::string& out_dir) { return (fs::path(out_dir) / ".slface-batch").string(); }

// --summary DIR: the shards' summaries gathered into one.
int gather_summaries(const std::string& out_dir) {
    const std::string dir = batch_dir(out_dir);
    std::map<int, std::string> shards;  // K -> file, all of the same N
    int n = 0;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        int k = 0, of = 0;
        char tail[16] = {0};
        const std::string name = e.path().filename().string();
        if (std::sscanf(name.c_str(), "summary-shard-%d-of-%d.cs%1s", &k, &of, tail) != 3 || std::string(tail) != "v") continue;
        if (n != 0 && of != n) throw Error(ErrorCode::invalid_argument, dir + ": summaries of shards of " + std::to_string(n) +
                                                                        " and of " + std::to_string(of) + " are mixed");
        n = of;
        shards[k] = e.path().string();
    }
    if (ec) throw Error(ErrorCode::io, dir + ": cannot list: " + ec.message());
    if (shards.empty()) throw Error(ErrorCode::io, dir + ": no shard summaries (summary-shard-K-of-N.csv) there");
    std::vector<SummaryRow> rows;
    std::string missing;
    for (int k = 1; k <= n; ++k) {
        if (!shards.count(k)) {
            missing += (missing.empty() ? "" : ", ") + std::to_string(k);
            continue;
        }
        const auto part = read_summary_csv(shards[k]);
        rows.insert(rows.end(), part.begin(), part.end());
    }
    const std::string prefix = (fs::path(dir) / "summary").string();
    write_summary(rows, prefix);
    int status = print_totals(rows, prefix);
    if (!missing.empty()) {
        std::fprintf(stderr, "slface batch: no summary from shard %s of %d (not run, or still running)\n", missing.c_str(), n);
        status = 3;
    }
    return status;
}

// A word for a bash script, single-quoted.
std::string shell_quote(const std::string& w) {
    std::string out = "'";
    for (char c : w) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

double resident_mb() {
    std::ifstream statm("/proc/self/statm");
    long pages = 0, resident = 0;
    statm >> pages >> resident;
    return double(resident) * double(::sysconf(_SC_PAGESIZE)) / 1e6;
}

// What a short run of the largest video measured on this machine.
struct Throughput {
    double seconds_per_frame = 0, model_seconds = 0, base_mb = 0, mb_per_frame = 0;
    std::int64_t frames = 0;
    std::string video;
};

Throughput measure_throughput(const BatchSettings& s) {
    const auto largest = std::max_element(s.entries.begin(), s.entries.end(),
                                          [](const BatchEntry& a, const BatchEntry& b) { return a.size < b.size; });
    Throughput t;
    t.video = largest->video;
    AnalyzerOptions options = analyzer_options(video_args(s, *largest));
    options.max_frames = 150;
    const auto loading = clock_type::now();
    VideoAnalyzer analyzer(options);
    t.model_seconds = seconds_since(loading);
    t.base_mb = resident_mb();
    const auto started = clock_type::now();
    const Track track = analyzer.analyze(largest->video);
    t.frames = std::int64_t(track.frames.size());
    t.seconds_per_frame = seconds_since(started) / double(std::max<std::int64_t>(1, t.frames));
    t.mb_per_frame = std::max(0.002, (resident_mb() - t.base_mb) / double(std::max<std::int64_t>(1, t.frames)));
    return t;
}

// Per shard: the frames to analyse and the longest video's frames.
std::vector<std::pair<std::int64_t, std::int64_t>> shard_frames(const std::vector<BatchEntry>& all, int n) {
    std::vector<std::pair<std::int64_t, std::int64_t>> out;
    for (int k = 1; k <= n; ++k) {
        std::int64_t sum = 0, longest = 0;
        for (const auto& e : shard_entries(all, k, n)) {
            std::int64_t f = 0;
            try {
                f = probe_video(e.video).frame_count;
            } catch (const Error&) {
            }  // a bad video fails quickly in the task
            sum += f;
            longest = std::max(longest, f);
        }
        out.emplace_back(sum, longest);
    }
    return out;
}
const std::set<std::string> batch_valued = {"--manifest", "--out-dir", "--jobs", "--ext", "--shard", "--summary",
                                            "--slurm-script", "--shards", "--time-per-task", "--mem-per-task",
                                            "--cpus-per-task", "--partition", "--format", "--pose-points", "--pose-file"};
const std::set<std::string> batch_flags = {"--dry-run", "--csv", "--pose-files", "--no-timeseries", "--no-occlusion", "--replace-ours", "--force",
                                           "--progress", "--quiet", "--help"};
// What the sbatch script passes on to each task: the batch, without the options of the script itself.
const std::set<std::string> not_passed_on = {"--shard", "--summary", "--slurm-script", "--shards", "--time-per-task",
                                             "--mem-per-task", "--cpus-per-task", "--partition", "--jobs",
                                             "--progress", "--quiet", "--help", "--dry-run"};
const std::set<std::string> path_options = {"--manifest", "--out-dir", "--models", "--shape-predictor", "--states"};

std::string absolute(const std::string& p) { return fs::absolute(p).lexically_normal().string(); }

std::vector<std::string> passed_on(const Args& args) {
    std::vector<std::string> words;
    for (const auto& p : args.positionals()) words.push_back(absolute(p));
    std::set<std::string> valued = batch_valued;
    valued.insert(analysis_valued_options().begin(), analysis_valued_options().end());
    for (const auto& name : valued) {
        const auto v = args.value(name);
        if (!v || not_passed_on.count(name)) continue;
        words.push_back(name);
        words.push_back(path_options.count(name) && *v != "none" ? absolute(*v) : *v);
    }
    for (const auto& name : batch_flags)
        if (args.flag(name) && !not_passed_on.count(name)) words.push_back(name);
    for (const auto& name : analysis_flag_options())
        if (args.flag(name)) words.push_back(name);
    return words;
}

std::string self_path() {
    std::error_code ec;
    const auto p = fs::read_symlink("/proc/self/exe", ec);
    return ec ? std::string("slface") : p.string();
}

// --slurm-script FILE: the sbatch array script of this batch, one task per shard.
int write_slurm_script(const Args& args, const BatchSettings& s, const std::vector<BatchEntry>& all) {
    const std::string file = *args.value("--slurm-script");
    const int n = int(args.integer("--shards", 4, 1, 100000));
    const int cpus = int(args.integer("--cpus-per-task", 2, 1, 1024));
    if (all.empty()) throw UsageError("no videos in the batch: nothing to write a script for");
    std::string measured = "not measured (--time-per-task and --mem-per-task given)";
    double minutes = args.number("--time-per-task", 0, 0, 1e7), mb = args.number("--mem-per-task", 0, 0, 1e9);
    if (minutes <= 0 || mb <= 0) {
        const Throughput t = measure_throughput(s);
        const auto frames = shard_frames(all, n);
        std::int64_t most = 0, longest = 0, total = 0;
        for (const auto& [sum, one] : frames) {
            most = std::max(most, sum);
            longest = std::max(longest, one);
            total += sum;
        }
        // Twice the measured time (other load, slower nodes) plus start-up and hashing, at least 10 min.
        if (minutes <= 0) minutes = std::max(10.0, 2.0 * double(most) * t.seconds_per_frame / std::min(cpus, 2) / 60.0 + 5.0);
        // Per video: its frames' records in memory up to the spill limit (AnalyzerOptions::
        // spill_after_frames; past it they are in a temporary file), then about 100 bytes a
        // frame of whole-video series (docs/RESULTS.md, "Whole corpora": 87 bytes measured).
        const auto held = std::int64_t(AnalyzerOptions().spill_after_frames);
        const double per_video = t.mb_per_frame * double(std::min(longest, held)) + 1e-4 * double(std::max<std::int64_t>(0, longest - held));
        if (mb <= 0) mb = std::max(500.0, 1.5 * (t.base_mb + double(cpus) * (64.0 + per_video)));
        char line[512];
        std::snprintf(line, sizeof line,
                      "%lld frames of %s in %.1f s (%.1f frames/s, one video at a time), models loaded in %.1f s, "
                      "%.0f MB resident after loading; the batch: %zu videos, %lld frames, the largest shard %lld",
                      (long long)t.frames, t.video.c_str(), t.seconds_per_frame * double(t.frames), 1.0 / t.seconds_per_frame,
                      t.model_seconds, t.base_mb, all.size(), (long long)total, (long long)most);
        measured = line;
    }
    const std::string logs = (fs::path(absolute(s.out_dir)) / ".slface-batch" / "logs").string();
    fs::create_directories(logs);  // Slurm does not create the --output folder
    std::ostringstream o;
    o << "#!/bin/bash\n"
      << "# slface batch as a Slurm job array: one task per shard of the batch (slface " << version() << ").\n"
      << "# Measured when written: " << measured << ".\n"
      << "#   submit:          sbatch " << file << "\n"
      << "#   follow:          squeue --me ; tail " << logs << "/slurm-<job>_<task>.log\n"
      << "#   when all ended:  " << self_path() << " batch --summary " << absolute(s.out_dir) << "\n"
      << "# A task that is cut off (time limit, pre-emption) and run again goes on where it stopped.\n"
      << "#SBATCH --job-name=slface-batch\n"
      << "#SBATCH --array=0-" << n - 1 << "\n"
      << "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=" << cpus << "\n"
      << "#SBATCH --time=" << long(std::ceil(minutes)) << "\n"
      << "#SBATCH --mem=" << long(std::ceil(mb / 100.0) * 100) << "M\n"
      << "#SBATCH --output=" << logs << "/slurm-%A_%a.log\n"
      << "#SBATCH --open-mode=append\n#SBATCH --requeue\n";
    if (const auto part = args.value("--partition")) o << "#SBATCH --partition=" << *part << "\n";
    o << "set -u\nexec " << shell_quote(self_path()) << " batch --shard \"$((SLURM_ARRAY_TASK_ID + 1))/" << n
      << "\" --jobs \"${SLURM_CPUS_PER_TASK:-" << cpus << "}\" --progress";
    for (const auto& w : passed_on(args)) o << " " << shell_quote(w);
    o << "\n";
    detail::write_file_atomically(file, o.str(), args.flag("--force"));
    fs::permissions(file, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
    std::printf("wrote %s: %d tasks, %d CPUs, %ld min and %ld MB each\nsubmit it with: sbatch %s\n", file.c_str(), n,
                cpus, long(std::ceil(minutes)), long(std::ceil(mb / 100.0) * 100), file.c_str());
    return 0;
}
// --dry-run: what each video of this run would be.
int dry_run(const BatchSettings& s) {
    ModelKeys models;
    for (const auto& e : s.entries) {
        std::string what = "run";
        try {
            const Args args = video_args(s, e);
            const AnnotateJob job = make_job(s, e, args);
            const auto previous = read_record(record_path(job.output));
            const std::string video = fs::absolute(e.video).lexically_normal().string();
            if (previous && still_done(*previous, job, options_text(args, s) + models.of(job.options), video)) what = "skip";
        } catch (const std::exception& err) {
            what = std::string("fail (") + err.what() + ")";
        }
        std::printf("%s\t%s\t%s\n", what.c_str(), e.video.c_str(), e.output.c_str());
    }
    return 0;
}

// The settings of a batch command line (not --summary).
BatchSettings parse_settings(const Args& args, std::vector<BatchEntry>& all) {
    BatchSettings s;
    const auto out_dir = args.value("--out-dir");
    if (!out_dir) throw UsageError("--out-dir DIR is required (the outputs and the summary go there)");
    s.out_dir = *out_dir;
    const auto manifest = args.value("--manifest");
    if (manifest && !args.positionals().empty()) throw UsageError("give a FOLDER or --manifest, not both");
    if (!manifest && args.positionals().size() != 1) throw UsageError("expected one FOLDER or --manifest LIST.csv (see --help)");
    if (manifest && args.value("--ext")) throw UsageError("--ext goes with a FOLDER, not with --manifest");
    std::vector<std::string> ext = default_video_extensions();
    if (const auto list = args.value("--ext")) {
        ext.clear();
        std::stringstream in(*list);
        for (std::string e; std::getline(in, e, ',');)
            if (!e.empty()) ext.push_back("." + (e[0] == '.' ? e.substr(1) : e));
        for (auto& e : ext) std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    }
    all = manifest ? plan_manifest(*manifest, s.out_dir) : plan_folder(args.positionals().front(), s.out_dir, ext);
    s.entries = all;
    s.summary_prefix = (fs::path(batch_dir(s.out_dir)) / "summary").string();
    if (const auto shard = args.value("--shard")) {
        const auto [k, n] = parse_shard(*shard);
        s.entries = shard_entries(all, k, n);
        s.summary_prefix += "-shard-" + std::to_string(k) + "-of-" + std::to_string(n);
    }
    s.jobs = int(args.integer("--jobs", long(available_cores()), 1, 1024));
    for (const auto& name : analysis_valued_options())
        for (const auto& v : args.values(name)) s.analysis_argv.insert(s.analysis_argv.end(), {name, v});
    for (const auto& name : analysis_flag_options())
        if (args.flag(name)) s.analysis_argv.push_back(name);
    (void)analyzer_options(Args(s.analysis_argv, analysis_valued_options(), analysis_flag_options()));  // usage errors now
    s.csv = args.flag("--csv");
    if (args.value("--pose-file"))
        throw UsageError("batch writes one .pose per video: give --pose-files (OUT.pose beside each OUT.eaf), not --pose-file");
    if (const auto format = args.value("--format")) {
        if (!s.csv) throw UsageError("--format is the layout of --csv: give --csv too");
        const auto parsed = parse_csv_format(*format);
        if (!parsed) throw UsageError("--format must be slface or openface, not '" + *format + "'");
        s.csv_format = *parsed;
    }
    if (args.flag("--pose-files")) s.pose = PosePoints::shape68;
    if (const auto points = args.value("--pose-points")) {
        if (!s.pose) throw UsageError("--pose-points goes with --pose-files");
        const auto parsed = parse_pose_points(*points);
        if (!parsed) throw UsageError("--pose-points must be 68 or 22, not '" + *points + "'");
        s.pose = *parsed;
    }
    s.timeseries = !args.flag("--no-timeseries");
    s.occlusion = !args.flag("--no-occlusion");
    s.force = args.flag("--force");
    s.replace_ours = args.flag("--replace-ours");
    s.progress_lines = args.flag("--progress");
    s.quiet = args.flag("--quiet");
    s.redraw = !s.progress_lines && !s.quiet && stderr_is_terminal();
    return s;
}

}  // namespace

int cmd_batch(const std::vector<std::string>& argv) {
    std::set<std::string> valued = analysis_valued_options(), flags = analysis_flag_options();
    valued.insert(batch_valued.begin(), batch_valued.end());
    flags.insert(batch_flags.begin(), batch_flags.end());
    const Args args(argv, valued, flags, {{"-h", "--help"}, {"-j", "--jobs"}, {"-q", "--quiet"}, {"-f", "--force"}});
    if (args.flag("--help")) {
        std::cout << batch_help;
        return 0;
    }
    if (const auto dir = args.value("--summary")) {
        if (argv.size() != 2) throw UsageError("--summary DIR takes nothing else");
        return gather_summaries(*dir);
    }
    std::vector<BatchEntry> all;
    const BatchSettings settings = parse_settings(args, all);
    if (args.value("--slurm-script")) return write_slurm_script(args, settings, all);
    for (const char* only : {"--shards", "--time-per-task", "--mem-per-task", "--cpus-per-task", "--partition"})
        if (args.value(only)) throw UsageError(std::string(only) + " goes with --slurm-script");
    fs::create_directories(batch_dir(settings.out_dir));
    if (settings.entries.empty()) {
        write_summary({}, settings.summary_prefix);
        std::printf("batch: no videos%s\n", args.value("--shard") ? " in this shard" : "");
        return 0;
    }
    if (args.flag("--dry-run")) return dry_run(settings);
    const auto rows = run_batch(settings);
    return print_totals(rows, settings.summary_prefix);
}

}  // namespace slface::cli
