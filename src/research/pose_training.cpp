#include "slface/research/pose_training.hpp"
#include "slface/core/video_reader.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <mutex>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/folds.hpp"

namespace slface {
inline namespace v1 {

namespace fs = std::filesystem;

namespace {

bool measure(const std::string& path, const FaceDetector& detector, const LandmarkDetector& landmarks, PoseSample& s) {
    const cv::Mat image = read_image(path);  // the pixel limit, checked from the header first
    const auto faces = detector.detect(image);
    if (faces.empty()) return false;
    const Box box = faces.front().box;  // the largest
    s.inputs = pose_inputs(image, landmarks.detect(image, box), box);
    return true;
}

std::vector<std::string> split_csv_line(const std::string& line) {
    std::vector<std::string> out;
    std::string cell;
    std::istringstream in(line);
    while (std::getline(in, cell, ',')) out.push_back(cell);
    return out;
}

// The numbers a synthetic sample is drawn over: every landmark coordinate, the box, the skin.
std::vector<double> flatten(const PoseInputs& in) {
    std::vector<double> v;
    for (const auto& p : in.landmarks.base) {
        v.push_back(p.x);
        v.push_back(p.y);
    }
    // The eye corners again through `extended`'s and `shape`'s copies are not needed: only the
    // base points, the box and the skin enter the pose features (and roll uses the base eyes).
    v.insert(v.end(), {in.box.x, in.box.y, in.box.width, in.box.height, in.skin.left, in.skin.right, in.skin.top,
                       in.skin.bottom, double(in.image_width), double(in.image_height)});
    return v;
}

PoseInputs unflatten(const std::vector<double>& v) {
    PoseInputs in;
    std::size_t k = 0;
    for (auto& p : in.landmarks.base) {
        p.x = float(v[k++]);
        p.y = float(v[k++]);
    }
    in.box = {float(v[k]), float(v[k + 1]), float(v[k + 2]), float(v[k + 3])};
    k += 4;
    in.skin = {std::clamp(v[k], 0.0, 1.0), std::clamp(v[k + 1], 0.0, 1.0), std::clamp(v[k + 2], 0.0, 1.0),
               std::clamp(v[k + 3], 0.0, 1.0)};
    in.image_width = int(std::lround(v[k + 4]));
    in.image_height = int(std::lround(v[k + 5]));
    return in;
}

std::pair<double, double> cell_of(const PoseSample& s) {
    return {nearest_grid_value(s.yaw, yaw_grid()), nearest_grid_value(s.pitch, pitch_grid())};
}

bool in_grid_range(const PoseSample& s) {
    return std::abs(s.yaw) <= yaw_grid().back() + 7.5 && std::abs(s.pitch) <= pitch_grid().back() + 7.5;
}

std::vector<double> features_of(const PoseSample& s, FeatureVariant v, PoseTarget t) { return pose_features(s.inputs, v, t); }

// The design matrix of `train` for one angle, with each row's identity as a group number.
struct Design {
    std::vector<std::vector<double>> X;
    std::vector<double> y;
    std::vector<int> groups;
};

Design design(const std::vector<PoseSample>& train, FeatureVariant v, PoseTarget t) {
    Design d;
    std::map<std::string, int> ids;
    for (const auto& s : train) {
        d.X.push_back(features_of(s, v, t));
        d.y.push_back(t == PoseTarget::yaw ? s.yaw : s.pitch);
        d.groups.push_back(ids.emplace(s.identity, int(ids.size())).first->second);
    }
    return d;
}

SvmParams search(const std::vector<PoseSample>& train, FeatureVariant v, PoseTarget t, const SvrGrid& grid, unsigned seed) {
    const Design d = design(train, v, t);
    return grid_search_svr(d.X, d.y, grid, d.groups, seed).best;
}

SvmModel fit(const std::vector<PoseSample>& train, FeatureVariant v, PoseTarget t, const SvrGrid& grid,
             const SvmParams* fixed, unsigned seed) {
    const Design d = design(train, v, t);
    const SvmParams p = fixed ? *fixed : grid_search_svr(d.X, d.y, grid, d.groups, seed).best;
    return SvmModel::train(SvmKind::epsilon_svr, d.X, d.y, p);
}

struct Tally {
    double abs_error = 0;
    std::size_t correct = 0, n = 0;
    void add(double estimate, double truth, const std::vector<double>& grid) {
        abs_error += std::abs(estimate - truth);
        correct += nearest_grid_value(estimate, grid) == nearest_grid_value(truth, grid);
        ++n;
    }
    PoseScore score() const {
        PoseScore s;
        s.tested = n;
        s.mae = n ? abs_error / double(n) : 0;
        s.accuracy = n ? 100.0 * double(correct) / double(n) : 0;
        return s;
    }
};

}  // namespace

PoseSample mirrored(const PoseSample& s) {
    PoseSample m = s;
    const float w = float(s.inputs.image_width);
    auto flip = [w](Point2 p) { return Point2{w - p.x, p.y}; };
    const auto& b = s.inputs.landmarks.base;
    auto& mb = m.inputs.landmarks.base;
    mb[base_face_centre] = flip(b[base_face_centre]);
    mb[base_nose] = flip(b[base_nose]);
    mb[base_left_eye_inner] = flip(b[base_right_eye_inner]);
    mb[base_right_eye_inner] = flip(b[base_left_eye_inner]);
    mb[base_mouth_left] = flip(b[base_mouth_right]);
    mb[base_mouth_right] = flip(b[base_mouth_left]);
    mb[base_left_eye_outer] = flip(b[base_right_eye_outer]);
    mb[base_right_eye_outer] = flip(b[base_left_eye_outer]);
    m.inputs.box.x = w - (s.inputs.box.x + s.inputs.box.width);
    std::swap(m.inputs.skin.left, m.inputs.skin.right);
    m.yaw = -s.yaw;
    m.roll = -s.roll;
    m.file = s.file + " (mirrored)";
    return m;
}

namespace {
std::vector<PoseSample> with_mirrors(std::vector<PoseSample> v) {
    const std::size_t n = v.size();
    for (std::size_t i = 0; i < n; ++i) v.push_back(mirrored(v[i]));
    return v;
}
}  // namespace

const std::vector<double>& yaw_grid() {
    static const std::vector<double> g{-45, -30, -15, 0, 15, 30, 45};
    return g;
}
const std::vector<double>& pitch_grid() {
    static const std::vector<double> g{-30, -15, 0, 15, 30};
    return g;
}
double nearest_grid_value(double angle, const std::vector<double>& grid) {
    double best = grid.front();
    for (double g : grid)
        if (std::abs(g - angle) < std::abs(best - angle)) best = g;
    return best;
}

namespace {
// The rows of a ground-truth CSV (file,identity,yaw,pitch,roll), files made relative to its folder.
std::vector<PoseSample> read_truth_csv(const std::string& csv_path) {
    std::ifstream in(csv_path);
    if (!in) throw Error(ErrorCode::io, csv_path + ": cannot open");
    std::string line;
    if (!std::getline(in, line) || line.rfind("file,identity,yaw,pitch,roll", 0) != 0)
        throw Error(ErrorCode::decode, csv_path + ": expected the header file,identity,yaw,pitch,roll");
    const fs::path folder = fs::path(csv_path).parent_path();
    std::vector<PoseSample> rows;
    int line_no = 1;
    while (std::getline(in, line)) {
        ++line_no;
        if (line.empty()) continue;
        const auto c = split_csv_line(line);
        const std::string where = csv_path + ":" + std::to_string(line_no);
        if (c.size() < 5) throw Error(ErrorCode::decode, where + ": expected 5 columns");
        PoseSample s;
        s.file = (folder / c[0]).string();
        s.identity = c[1];
        try {
            s.yaw = std::stod(c[2]);
            s.pitch = std::stod(c[3]);
            s.roll = std::stod(c[4]);
        } catch (const std::exception&) {
            throw Error(ErrorCode::decode, where + ": angles must be numbers");
        }
        if (!std::isfinite(s.yaw) || !std::isfinite(s.pitch) || !std::isfinite(s.roll))
            throw Error(ErrorCode::decode, where + ": angles must be finite");
        rows.push_back(std::move(s));
    }
    return rows;
}
}  // namespace

std::vector<PoseSample> load_pose_csv(const std::string& csv_path, const FaceDetector& detector,
                                      const LandmarkDetector& landmarks, PoseLoadStats* stats, const LoadProgress& progress) {
    std::vector<PoseSample> rows = read_truth_csv(csv_path);
    std::vector<PoseSample> out;
    PoseLoadStats st;
    for (std::size_t i = 0; i < rows.size(); ++i) {
        ++st.images;
        if (measure(rows[i].file, detector, landmarks, rows[i])) {
            ++st.faces;
            out.push_back(std::move(rows[i]));
        }
        if (progress && !progress(i + 1, rows.size())) throw Error(ErrorCode::cancelled, csv_path + ": cancelled");
    }
    if (stats) *stats = st;
    return out;
}

std::optional<ProfileDetection> profile_box_as_tracked(const ProfileDetector& profiles, const cv::Mat& image, int side) {
    // The surest detection on the side, as the tracker picks them (FaceTracker's profile_near).
    auto surest = [side](const std::vector<ProfileDetection>& found, const Box* around) {
        std::optional<ProfileDetection> best;
        for (const auto& p : found) {
            if (p.side != side || (around && iou(p.box, *around) < 0.2)) continue;
            if (!best || p.votes > best->votes) best = p;
        }
        return best;
    };
    const auto first = surest(profiles.detect(image), nullptr);
    if (!first) return std::nullopt;
    // The tracker follows a profile with the regional search, around the box it had: 1.8 times it.
    const Box& b = first->box;
    const Box region{b.x - 0.4f * b.width, b.y - 0.4f * b.height, 1.8f * b.width, 1.8f * b.height};
    if (auto again = surest(profiles.detect_in(image, region), &b)) return again;
    return first;
}

std::vector<ProfileYawSample> load_profile_yaw_csv(const std::string& csv_path, const ProfileDetector& profiles,
                                                   double min_abs_yaw, PoseLoadStats* stats, const LoadProgress& progress) {
    const std::vector<PoseSample> rows = read_truth_csv(csv_path);
    std::vector<ProfileYawSample> out;
    PoseLoadStats st;
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const PoseSample& r = rows[i];
        if (std::fabs(r.yaw) >= min_abs_yaw) {
            const cv::Mat image = read_image(r.file);
            cv::Mat mirror;
            cv::flip(image, mirror, 1);
            for (int pass = 0; pass < 2; ++pass) {
                ++st.images;
                const double yaw = pass == 0 ? r.yaw : -r.yaw;
                const cv::Mat& img = pass == 0 ? image : mirror;
                const int side = yaw < 0 ? -1 : 1;
                if (const auto p = profile_box_as_tracked(profiles, img, side)) {
                    ++st.faces;
                    out.push_back({r.file, r.identity, yaw, r.pitch, pass == 1, p->box,
                                   ProfileYaw::features(img, p->box, side)});
                }
            }
        }
        if (progress && !progress(i + 1, rows.size())) throw Error(ErrorCode::cancelled, csv_path + ": cancelled");
    }
    if (stats) *stats = st;
    return out;
}

const std::vector<double>& default_profile_yaw_penalties() {
    static const std::vector<double> penalties = {1, 10, 100, 300, 1000, 3000, 10000};
    return penalties;
}

ProfileYawFit train_profile_yaw(const std::vector<ProfileYawSample>& samples, const std::vector<double>& lambdas,
                                int folds, unsigned seed) {
    if (lambdas.empty()) throw Error(ErrorCode::invalid_argument, "profile yaw: no penalty to try");
    if (folds < 2 || samples.size() < 2 * std::size_t(folds))
        throw Error(ErrorCode::invalid_argument, "profile yaw: " + std::to_string(samples.size()) +
                                                     " samples are too few for " + std::to_string(folds) + " folds");
    // Folds of whole identities when there are at least `folds` of them (an unseen head's error),
    // else of whole files (an image with its mirror), drawn at random.
    std::map<std::string, int> identities, files;
    for (const auto& s : samples) {
        identities.emplace(s.identity, int(identities.size()));
        files.emplace(s.file, int(files.size()));
    }
    const bool by_identity = int(identities.size()) >= folds;
    std::vector<int> order(by_identity ? identities.size() : files.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = int(i);
    if (!by_identity) std::shuffle(order.begin(), order.end(), std::mt19937(seed));
    std::vector<int> fold(samples.size());
    for (std::size_t i = 0; i < samples.size(); ++i)
        fold[i] = order[std::size_t(by_identity ? identities.at(samples[i].identity) : files.at(samples[i].file))] % folds;
    double best_mae = HUGE_VAL, best_lambda = lambdas.front();
    std::vector<std::pair<double, double>> cv_mae;
    std::vector<double> cv_abs_yaw;
    for (const double lambda : lambdas) {
        std::vector<double> predicted(samples.size());
        for (int k = 0; k < folds; ++k) {
            std::vector<std::vector<float>> x;
            std::vector<double> y;
            for (std::size_t i = 0; i < samples.size(); ++i)
                if (fold[i] != k) {
                    x.push_back(samples[i].features);
                    y.push_back(std::fabs(samples[i].yaw));
                }
            if (x.size() < 2) throw Error(ErrorCode::invalid_argument, "profile yaw: a fold leaves too few samples");
            const ProfileYaw m = ProfileYaw::train(x, y, lambda);
            for (std::size_t i = 0; i < samples.size(); ++i)
                if (fold[i] == k) predicted[i] = m.abs_yaw(samples[i].features);
        }
        double mae = 0;
        for (std::size_t i = 0; i < samples.size(); ++i) mae += std::fabs(predicted[i] - std::fabs(samples[i].yaw));
        mae /= double(samples.size());
        cv_mae.emplace_back(lambda, mae);
        if (mae < best_mae) {
            best_mae = mae;
            best_lambda = lambda;
            cv_abs_yaw = predicted;
        }
    }
    std::vector<std::vector<float>> x;
    std::vector<double> y;
    for (const auto& s : samples) {
        x.push_back(s.features);
        y.push_back(std::fabs(s.yaw));
    }
    return ProfileYawFit{ProfileYaw::train(x, y, best_lambda), best_lambda, std::move(cv_mae), std::move(cv_abs_yaw),
                         by_identity};
}

std::vector<PoseSample> load_pointing04(const std::string& root, const FaceDetector& detector,
                                        const LandmarkDetector& landmarks, bool flip_yaw, PoseLoadStats* stats,
                                        const LoadProgress& progress) {
    std::error_code ec;
    if (!fs::is_directory(root, ec)) throw Error(ErrorCode::io, root + ": not a folder");
    const std::regex name(R"(personne(\d\d)(\d\d\d)([+-]\d+)([+-]\d+)\.jpe?g)", std::regex::icase);
    std::vector<std::pair<std::string, std::smatch>> files;
    std::vector<std::string> paths;
    for (const auto& e : fs::recursive_directory_iterator(root, ec))
        if (e.is_regular_file()) paths.push_back(e.path().string());
    std::sort(paths.begin(), paths.end());
    std::vector<PoseSample> out;
    PoseLoadStats st;
    std::size_t done = 0;
    for (const auto& p : paths) {
        const std::string base = fs::path(p).filename().string();
        std::smatch m;
        if (!std::regex_match(base, m, name)) continue;
        PoseSample s;
        s.file = p;
        s.identity = m[1].str();
        s.pitch = std::stod(m[3].str());
        s.yaw = std::stod(m[4].str()) * (flip_yaw ? -1.0 : 1.0);
        ++st.images;
        if (measure(p, detector, landmarks, s)) {
            ++st.faces;
            out.push_back(std::move(s));
        }
        if (progress && !progress(++done, paths.size())) throw Error(ErrorCode::cancelled, root + ": cancelled");
    }
    if (st.images == 0) throw Error(ErrorCode::decode, root + ": no Pointing'04 image (personneNNSSS+T+P.jpg) found");
    if (stats) *stats = st;
    return out;
}

std::vector<PoseSample> balance_set_b(const std::vector<PoseSample>& set_a, unsigned seed) {
    std::map<std::pair<double, double>, std::vector<const PoseSample*>> cells;
    for (const auto& s : set_a)
        if (!s.synthetic && in_grid_range(s)) cells[cell_of(s)].push_back(&s);
    std::size_t fullest = 0;
    for (const auto& c : cells) fullest = std::max(fullest, c.second.size());
    std::vector<PoseSample> out(set_a.begin(), set_a.end());
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> r(-0.75, 0.75);
    for (const auto& [cell, members] : cells) {
        const std::size_t dims = flatten(members.front()->inputs).size();
        std::vector<double> mean(dims, 0.0), sd(dims, 0.0);
        for (const auto* m : members) {
            const auto v = flatten(m->inputs);
            for (std::size_t i = 0; i < dims; ++i) mean[i] += v[i] / double(members.size());
        }
        for (const auto* m : members) {
            const auto v = flatten(m->inputs);
            for (std::size_t i = 0; i < dims; ++i) sd[i] += (v[i] - mean[i]) * (v[i] - mean[i]) / double(members.size());
        }
        for (double& d : sd) d = std::sqrt(d);
        double roll = 0;
        for (const auto* m : members) roll += m->roll / double(members.size());
        for (std::size_t k = members.size(); k < fullest; ++k) {
            std::vector<double> v(dims);
            for (std::size_t i = 0; i < dims; ++i) v[i] = mean[i] + r(rng) * sd[i];
            PoseSample s;
            s.file = "(synthetic)";
            s.identity = "synthetic";
            s.yaw = cell.first;  // the cell's pose: its samples vary only by the jitter of the renders
            s.pitch = cell.second;
            s.roll = roll;
            s.inputs = unflatten(v);
            s.synthetic = true;
            out.push_back(std::move(s));
        }
    }
    return out;
}

SvrHeadPose train_svr_head_pose(const std::vector<PoseSample>& samples, const PoseTrainOptions& o) {
    if (samples.size() < 10) throw Error(ErrorCode::invalid_argument, "training needs at least 10 samples with a face");
    std::vector<PoseSample> train = o.set_b ? balance_set_b(samples, o.seed) : samples;
    if (o.mirror) train = with_mirrors(std::move(train));
    SvmModel yaw = fit(train, o.yaw_variant, PoseTarget::yaw, o.grid, nullptr, o.seed);
    SvmModel pitch = fit(train, o.pitch_variant, PoseTarget::pitch, o.grid, nullptr, o.seed);
    return SvrHeadPose(std::move(yaw), o.yaw_variant, std::move(pitch), o.pitch_variant);
}

PoseEvaluation evaluate_pose(const std::vector<PoseSample>& all, const PnpHeadPose& pnp, const PoseEvalOptions& o) {
    std::vector<PoseSample> samples;
    for (const auto& s : all)
        if (!s.synthetic) samples.push_back(s);
    if (samples.size() < 10) throw Error(ErrorCode::invalid_argument, "evaluation needs at least 10 samples with a face");
    std::set<std::string> identities;
    for (const auto& s : samples) identities.insert(s.identity);
    if (o.protocol == Protocol::leave_one_identity_out && identities.size() < 2)
        throw Error(ErrorCode::invalid_argument, "leave-one-identity-out needs at least two identities");

    // The folds (one per identity, in name order, or one per sample): the test samples of each.
    std::vector<int> identity_rank;
    if (o.protocol == Protocol::leave_one_identity_out)
        for (const auto& s : samples)
            identity_rank.push_back(int(std::distance(identities.begin(), identities.find(s.identity))));
    const std::vector<int> fold_of = detail::assign_folds(samples.size(), 0, identity_rank);
    std::vector<std::vector<std::size_t>> folds(identity_rank.empty() ? samples.size() : identities.size());
    for (std::size_t i = 0; i < samples.size(); ++i) folds[std::size_t(fold_of[i])].push_back(i);

    PoseEvaluation ev;
    ev.samples = samples.size();
    ev.identities = identities.size();
    // PnP and roll: nothing to train.
    {
        Tally y, p;
        double roll = 0;
        std::map<std::pair<int, int>, cv::Mat> frames;
        for (const auto& s : samples) {
            cv::Mat& frame = frames[{s.inputs.image_width, s.inputs.image_height}];
            if (frame.empty()) frame = cv::Mat(s.inputs.image_height, s.inputs.image_width, CV_8UC1, cv::Scalar(0));
            FaceLandmarks lm = s.inputs.landmarks;
            const HeadPose e = pnp.estimate(frame, lm, s.inputs.box);
            y.add(e.yaw, s.yaw, yaw_grid());
            p.add(e.pitch, s.pitch, pitch_grid());
            roll += std::abs(roll_from_eyes(lm) - s.roll);
        }
        ev.pnp_yaw = y.score();
        ev.pnp_pitch = p.score();
        ev.roll_mae = roll / double(samples.size());
    }

    std::vector<int> variants = o.variants;
    if (variants.empty())
        for (int i = 0; i < 16; ++i) variants.push_back(i);
    ev.variants.resize(variants.size());
    std::atomic<std::size_t> next{0};
    std::mutex log_mutex;
    std::exception_ptr failure;
    auto work = [&] {
        try {
        for (std::size_t vi; (vi = next++) < variants.size();) {
            const FeatureVariant v = FeatureVariant::from_index(variants[vi], o.box_corners);
            VariantScores& out = ev.variants[vi];
            out.variant = v;
            for (int set_b = 0; set_b < 2; ++set_b)
                for (PoseTarget t : {PoseTarget::yaw, PoseTarget::pitch}) {
                    const auto& grid = t == PoseTarget::yaw ? yaw_grid() : pitch_grid();
                    // Sample-out folds are too many to search each: one search on all the data.
                    std::optional<SvmParams> shared;
                    if (o.protocol == Protocol::leave_one_sample_out) {
                        std::vector<PoseSample> all_train = set_b ? balance_set_b(samples, o.seed) : samples;
                        if (o.mirror) all_train = with_mirrors(std::move(all_train));
                        shared = search(all_train, v, t, o.grid, o.seed);
                    }
                    Tally tally;
                    for (const auto& test : folds) {
                        std::vector<PoseSample> train;
                        std::size_t ti = 0;
                        for (std::size_t i = 0; i < samples.size(); ++i) {
                            if (ti < test.size() && test[ti] == i) {
                                ++ti;
                                continue;
                            }
                            train.push_back(samples[i]);
                        }
                        if (set_b) train = balance_set_b(train, o.seed);
                        if (o.mirror) train = with_mirrors(std::move(train));
                        const SvmModel m = fit(train, v, t, o.grid, shared ? &*shared : nullptr, o.seed);
                        for (std::size_t i : test) {
                            const auto& s = samples[i];
                            tally.add(m.predict(features_of(s, v, t)), t == PoseTarget::yaw ? s.yaw : s.pitch, grid);
                        }
                    }
                    (t == PoseTarget::yaw ? (set_b ? out.yaw_b : out.yaw_a) : (set_b ? out.pitch_b : out.pitch_a)) = tally.score();
                }
            if (o.log) {
                std::lock_guard<std::mutex> lock(log_mutex);
                o.log("variant " + std::to_string(v.index() + 1) + "/16 (" + v.name() + ") done");
            }
        }
        } catch (...) {
            std::lock_guard<std::mutex> lock(log_mutex);
            failure = std::current_exception();
            next = variants.size();
        }
    };
    std::vector<std::thread> pool;
    for (int i = 0; i < std::max(1, o.threads); ++i) pool.emplace_back(work);
    for (auto& t : pool) t.join();
    if (failure) std::rethrow_exception(failure);
    return ev;
}

}  // namespace v1
}  // namespace slface
