// StateClassifier on real features: the first 300 frames of cap13_edit2.mp4 and franck.mp4
// analysed by the pipeline, labelled from data/annotations; training with the shipped recipe,
// the file round trip (v2) and the shipped v1 file, the pipeline's estimate_states against
// classify, unknown, and malformed files. Also the fold helper shared by the SVM users.
#include <catch2/catch.hpp>

#include <fstream>
#include <map>
#include <sstream>

#include "core/folds.hpp"
#include "slface/io/eaf.hpp"
#include "slface/pipeline/analyzer.hpp"
#include "slface/states/state_classifier.hpp"
#include "test_support.hpp"

using namespace slface;
namespace fs = std::filesystem;

namespace {

fs::path repo() { return fs::path(SLFACE_TEST_SOURCE_DIR).parent_path(); }

constexpr long frames_analysed = 300;

AnalyzerOptions analyzer_options(const std::string& states) {
    AnalyzerOptions o;
    o.state_models = states;
    o.max_frames = frames_analysed;
    return o;
}

struct Video {
    Track track;            // analysed without state models
    LabelledSequence labelled;
};

// The video analysed once per test run, with its hand labels (as train-states reads them).
const Video& video(const std::string& name) {
    static std::map<std::string, Video> cache;
    auto it = cache.find(name);
    if (it != cache.end()) return it->second;
    VideoAnalyzer analyzer(analyzer_options("none"));
    Video v;
    v.track = analyzer.analyze(slface_test::media(name + ".mp4"));
    std::vector<double> times;
    for (const auto& f : v.track.frames) {
        times.push_back(f.time_ms);
        v.labelled.features.push_back(f.features);
    }
    FacialStateLabelOptions opts;
    opts.last_frame_end_ms = v.track.duration_ms;
    const FacialStateLabels labels = facial_state_labels(read_eaf((repo() / "data" / "annotations" / (name + ".eaf")).string()), times, opts);
    for (int e = 0; e < facial_element_count; ++e)
        for (const auto& l : labels.labels[std::size_t(e)]) v.labelled.truth[std::size_t(e)].push_back(l.value_or(unknown_state));
    return cache.emplace(name, std::move(v)).first->second;
}

std::vector<LabelledSequence> both() { return {video("cap13_edit2").labelled, video("franck").labelled}; }

const StateClassifier& trained() {
    static const StateClassifier c = StateClassifier::train(both());
    return c;
}

void check_same(const std::vector<FrameStates>& a, const std::vector<FrameStates>& b) {
    REQUIRE(a.size() == b.size());
    long differ = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
        for (int e = 0; e < facial_element_count; ++e)
            differ += a[i][std::size_t(e)].state != b[i][std::size_t(e)].state ||
                      a[i][std::size_t(e)].confidence != b[i][std::size_t(e)].confidence;
    CHECK(differ == 0);
}

std::string text_of(const StateClassifier& c) {
    std::ostringstream s;
    c.save(s);
    return s.str();
}

// The Error of loading `text`, or a failure when it loads.
Error load_error(const std::string& text) {
    std::istringstream in(text);
    try {
        StateClassifier::load(in);
    } catch (const Error& e) {
        return e;
    }
    FAIL("loaded: " << text.substr(0, 80));
    return Error(ErrorCode::internal, "");
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
    const auto at = s.find(from);
    REQUIRE(at != std::string::npos);
    return s.replace(at, from.size(), to);
}

}  // namespace

TEST_CASE("the default options are the shipped recipe and train on real features", "[state_classifier]") {
    const StateTrainingOptions o;
    CHECK(o.baseline.method == BaselineMethod::median);
    CHECK(o.baseline.frames == 0);
    CHECK(o.baseline.scale_mouth);
    CHECK_FALSE(o.baseline.scale_eyes);
    CHECK(o.median_window == 5);
    CHECK(o.elements[1]->labels == LabelSet::absolute);
    CHECK(o.elements[2]->pca_components == 4);
    CHECK(o.elements[3]->classifier == ClassifierKind::svm);
    CHECK_FALSE(o.elements[3]->svm.probability);
    CHECK(o.elements[3]->svm.balance_classes);

    StateTrainingReport report;
    const StateClassifier c = StateClassifier::train(both(), {}, &report);
    const auto labels = c.labels();
    for (int e = 0; e < facial_element_count; ++e) {
        INFO(element_name(FacialElement(e)) << ": " << report[std::size_t(e)].note);
        CHECK(report[std::size_t(e)].trained);
        CHECK(report[std::size_t(e)].frames > 500);  // of 600 frames, nearly all labelled and measured
        REQUIRE(labels[std::size_t(e)]);
        CHECK(*labels[std::size_t(e)] == (e == 1 ? LabelSet::absolute : LabelSet::progressive));
        REQUIRE(c.get(FacialElement(e)));
        CHECK(c.get(FacialElement(e))->pca_components() == std::vector<int>{4, 2, 4, 3}[std::size_t(e)]);
    }
    CHECK(c.get(FacialElement::horizontal_mouth)->classifier() == ClassifierKind::svm);
    // The report's frames are the training samples' (training_samples, group = video).
    const auto samples = training_samples(both(), FacialElement::eye, LabelSet::absolute, o.baseline);
    CHECK(long(samples.size()) == report[1].frames);
    CHECK(samples.front().group == 0);
    CHECK(samples.back().group == 1);
    CHECK(report[1].state_frames.size() == 2);
    CHECK(report[1].state_frames[0] + report[1].state_frames[1] == report[1].frames);

    // On its own training videos the eye is right most of the time (the MCC over labelled frames).
    const auto& cap13 = video("cap13_edit2").labelled;
    const auto states = c.classify(cap13.features);
    REQUIRE(states.size() == cap13.features.size());
    ConfusionMatrix cm(2);
    for (std::size_t i = 0; i < states.size(); ++i)
        cm.add(absolute_state(FacialElement::eye, cap13.truth[1][i]), states[i][1].state);
    INFO("cap13 eye MCC " << cm.mcc() << " over " << cm.total() << " frames");
    CHECK(cm.total() > 250);
    CHECK(cm.mcc() > 0.5);
}

TEST_CASE("a saved and loaded classifier predicts identically, and its file is v2", "[state_classifier]") {
    const StateClassifier& c = trained();
    const auto dir = slface_test::scratch_dir("state_classifier_roundtrip");
    const std::string path = (dir / "states.txt").string();
    c.save(path);
    const StateClassifier back = StateClassifier::load(path);
    CHECK(back.median_window() == 5);
    CHECK(back.baseline().scale_mouth);
    CHECK(back.labels() == c.labels());
    for (const char* name : {"cap13_edit2", "franck"}) {
        INFO(name);
        check_same(c.classify(video(name).labelled.features), back.classify(video(name).labelled.features));
    }
    const std::string text = text_of(c);
    CHECK(text.rfind("slface-states v2\nbaseline median 0 scale_mouth\nmedian 5\nelements 4\n", 0) == 0);
    CHECK(text_of(back) == text);
    // The median window is the file's: 3 is saved, loaded, and used by classify().
    StateClassifier three = StateClassifier::load(path);
    three.set_median_window(3);
    std::istringstream in3(text_of(three));
    const StateClassifier three_back = StateClassifier::load(in3);
    CHECK(three_back.median_window() == 3);
    const auto& features = video("franck").labelled.features;
    check_same(three_back.classify(features), c.classify(features, 3));
}

// The v1 file is the models/states.txt shipped until 2026-12-25 (tests/data/README.md): files
// written before issue 10 still load.
TEST_CASE("a v1 models file loads, as v1, and classifies real features", "[state_classifier]") {
    const std::string shipped = slface_test::data_dir() + "/models/states_v1.txt";
    const std::string v1 = slface_test::slurp(shipped);
    REQUIRE(v1.rfind("slface-states v1\n", 0) == 0);
    const StateClassifier c = StateClassifier::load(shipped);
    CHECK(c.median_window() == 5);
    CHECK(c.baseline().method == BaselineMethod::median);
    CHECK(c.baseline().scale_mouth);
    REQUIRE(c.labels()[1]);
    CHECK(*c.labels()[1] == LabelSet::absolute);
    // Saving writes v2: the v1 text plus the median line, nothing else changed.
    std::string v2 = text_of(c);
    CHECK(replace(replace(v2, "slface-states v2\n", "slface-states v1\n"), "median 5\n", "") == v1);
    // Every frame whose eyes were seen gets a known eye state (issue 11: a covered eye's
    // features are unmeasured), save where the median filter reaches one that was not.
    const auto& track = video("cap13_edit2").track;
    const auto states = c.classify(video("cap13_edit2").labelled.features);
    auto seen = [&](std::size_t i) {
        return i < track.frames.size() && track.frames[i].features && track.frames[i].features->element_measured(FacialElement::eye);
    };
    std::size_t checked = 0;
    for (std::size_t i = 2; i + 2 < states.size(); ++i) {
        INFO("frame " << i);
        if (!track.frames[i].features) CHECK_FALSE(states[i][1].known());
        if (seen(i - 2) && seen(i - 1) && seen(i) && seen(i + 1) && seen(i + 2)) {
            CHECK(states[i][1].known());
            ++checked;
        }
    }
    CHECK(checked > states.size() * 9 / 10);
}

TEST_CASE("estimate_states writes into a Track what classify gives, and so does the pipeline", "[state_classifier]") {
    const auto dir = slface_test::scratch_dir("state_classifier_pipeline");
    const std::string path = (dir / "states.txt").string();
    trained().save(path);
    const Video& v = video("cap13_edit2");
    // What the pipeline classifies: the features with a covered eye's openness the other's.
    std::vector<std::optional<FacialFeatures>> classified;
    for (const auto& f : v.track.frames) classified.push_back(classified_features(f));
    const auto expected = trained().classify(classified);

    Track copy = v.track;
    estimate_states(copy, trained());
    CHECK(copy.state_labels == trained().labels());
    std::vector<FrameStates> got;
    for (const auto& f : copy.frames) got.push_back(f.states);
    check_same(got, expected);

    // The whole pipeline with the saved file: the same features, the same states.
    VideoAnalyzer analyzer(analyzer_options(path));
    REQUIRE(analyzer.state_models());
    const Track piped = analyzer.analyze(slface_test::media("cap13_edit2.mp4"));
    REQUIRE(piped.frames.size() == v.track.frames.size());
    got.clear();
    for (const auto& f : piped.frames) got.push_back(f.states);
    check_same(got, expected);
    CHECK(piped.state_labels == trained().labels());
}

TEST_CASE("unknown where there is no face, the element is not measured, or there is no model", "[state_classifier]") {
    const auto& frames = video("cap13_edit2").labelled.features;
    std::size_t first = 0;
    while (first < frames.size() && !frames[first]) ++first;
    REQUIRE(first + 20 < frames.size());
    // Twenty real frames; frame 5 without a face, frame 10 without the eyes measured.
    std::vector<std::optional<FacialFeatures>> seq(frames.begin() + long(first), frames.begin() + long(first) + 20);
    for (const auto& f : seq) REQUIRE(f);
    seq[5] = std::nullopt;
    seq[10]->measured[feat_eye_openness] = false;
    for (std::optional<int> window : {std::optional<int>(), std::optional<int>(1)}) {
        const auto states = trained().classify(seq, window);
        for (int e = 0; e < facial_element_count; ++e) {
            CHECK_FALSE(states[5][std::size_t(e)].known());
            CHECK(states[5][std::size_t(e)].confidence == 0.0);
        }
        CHECK_FALSE(states[10][1].known());
        CHECK(states[10][0].known());
        CHECK(states[11][1].known());
    }
    CHECK(trained().classify({}).empty());

    // An element not trained has no label set and is always unknown.
    StateTrainingOptions o;
    o.elements[0] = std::nullopt;
    StateTrainingReport report;
    const StateClassifier no_brows = StateClassifier::train(both(), o, &report);
    CHECK_FALSE(report[0].trained);
    CHECK_FALSE(no_brows.labels()[0]);
    CHECK_FALSE(no_brows.get(FacialElement::eyebrow));
    for (const auto& s : no_brows.classify(seq)) CHECK_FALSE(s[0].known());
    // An empty classifier: everything unknown.
    for (const auto& s : StateClassifier().classify(seq))
        for (const auto& p : s) CHECK_FALSE(p.known());
}

TEST_CASE("bad training input and options are refused with the reason", "[state_classifier]") {
    auto videos = both();
    auto code_and_text = [&](const std::vector<LabelledSequence>& v, const StateTrainingOptions& o, const std::string& part) {
        try {
            StateClassifier::train(v, o);
            FAIL("trained");
        } catch (const Error& e) {
            CHECK(e.code() == ErrorCode::invalid_argument);
            INFO(e.what());
            CHECK(std::string(e.what()).find(part) != std::string::npos);
        }
    };
    StateTrainingOptions o;
    o.median_window = 4;
    code_and_text(videos, o, "median window 4");
    o = {};
    o.baseline.frames = -1;
    code_and_text(videos, o, "baseline");
    auto bad = videos;
    bad[0].truth[0][3] = 7;
    code_and_text(bad, {}, "truth state 7");
    bad = videos;
    bad[0].truth_labels = bad[1].truth_labels = LabelSet::absolute;
    for (auto& v : bad)
        for (int e = 0; e < facial_element_count; ++e)
            for (int& s : v.truth[std::size_t(e)]) s = absolute_state(FacialElement(e), s);
    code_and_text(bad, {}, "cannot be trained from absolute truth");
    // One state only: skipped and reported, or an error when asked.
    bad = videos;
    for (auto& v : bad)
        for (int& s : v.truth[0]) s = s == unknown_state ? s : 1;
    StateTrainingReport report;
    StateClassifier::train(bad, {}, &report);
    CHECK_FALSE(report[0].trained);
    CHECK(report[0].note.find("at least two states") != std::string::npos);
    o = {};
    o.skip_untrainable = false;
    code_and_text(bad, o, "2 different states");
    CHECK_THROWS_AS(trained().classify(videos[0].features, 2), Error);
    StateClassifier c;
    CHECK_THROWS_AS(c.set_median_window(-3), Error);
}

TEST_CASE("a malformed states file gives Error(model) naming the problem", "[state_classifier]") {
    const std::string good = text_of(trained());
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"hello world\n", "not a state model file"},
        {"slface-states v9\n", "version v9 is not supported"},
        {replace(good, "median 5\n", ""), "expected 'median WINDOW'"},
        {replace(good, "median 5\n", "median 4\n"), "median window 4"},
        {replace(good, "baseline median", "baseline mean"), "unknown baseline method 'mean'"},
        {replace(good, "elements 4", "elements 9"), "expected 'elements N'"},
        {replace(good, "features 2 E_0 E_1", "features 2 E_0 E_9"), "feature 1 is 'E_9'"},
        {good.substr(0, good.size() / 2), "model"},
        {good.substr(0, good.find("\nend svc")), "expected 'end svc'"},
        {replace(good, "end slface-states", "end"), "expected 'end slface-states'"},
    };
    for (const auto& [text, part] : cases) {
        INFO(part);
        const Error e = load_error(text);
        INFO(e.what());
        CHECK(e.code() == ErrorCode::model);
        CHECK(std::string(e.what()).find(part) != std::string::npos);
    }
    // Two models of one element: the vertical mouth's block replaced by the eye's.
    const auto block = [&](const std::string& name) {
        const auto at = good.find("element_model v1 " + name + " ");
        return good.substr(at, good.find("end element_model\n", at) + 18 - at);
    };
    const std::string twice = replace(good, block("v_mouth"), block("eye"));
    const Error e2 = load_error(twice);
    INFO(e2.what());
    CHECK(std::string(e2.what()).find("two models for eye") != std::string::npos);
    // From a file: the message names it; a missing file is Error(io).
    const auto dir = slface_test::scratch_dir("state_classifier_bad");
    std::ofstream(dir / "bad.txt") << "slface-states v9\n";
    try {
        StateClassifier::load((dir / "bad.txt").string());
        FAIL("loaded");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::model);
        CHECK(std::string(e.what()).find("bad.txt") != std::string::npos);
    }
    try {
        StateClassifier::load((dir / "missing.txt").string());
        FAIL("loaded");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::io);
    }
}

TEST_CASE("one fold assignment: whole groups, shuffled rows, one fold per group", "[folds]") {
    using detail::assign_folds;
    // Enough groups: the i-th distinct group (ascending) in fold i % k.
    CHECK(assign_folds(6, 2, {30, 10, 20, 10, 30, 40}) == std::vector<int>{0, 0, 1, 0, 0, 1});
    // Fewer groups than folds, or none: shuffled rows, balanced folds, deterministic per seed.
    const auto a = assign_folds(10, 3, {1, 1, 1, 1, 1, 2, 2, 2, 2, 2}, 7);
    CHECK(a == assign_folds(10, 3, {}, 7));
    std::array<int, 3> count{};
    for (int f : a) ++count[std::size_t(f)];
    CHECK(count == std::array<int, 3>{4, 3, 3});
    CHECK(assign_folds(10, 3, {}, 7) != assign_folds(10, 3, {}, 8));
    // Leave one group out, and one row each.
    CHECK(assign_folds(5, 0, {8, 3, 8, 5, 3}) == std::vector<int>{2, 0, 2, 1, 0});
    CHECK(assign_folds(3, 0) == std::vector<int>{0, 1, 2});
    CHECK_THROWS_AS(assign_folds(3, 1), Error);
    CHECK_THROWS_AS(assign_folds(3, 2, {1, 2}), Error);
}
