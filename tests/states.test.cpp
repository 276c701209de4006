// Facial element states: label sets, median filter, MCC, naive Bayes, SVM, element models and
// their files, training and leave-one-group-out; synthetic data for the maths, dlib's eye
// openness on cap13_edit2.mp4 for a real case.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>

#include <opencv2/videoio.hpp>

#include "slface/face/face_tracker.hpp"
#include "slface/features/features.hpp"
#include "slface/face/landmarks.hpp"
#include "slface/states/state_classifier.hpp"
#include "slface/states/states.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {

// Three Gaussian clusters in 2-D (the eye element's size), `n` per class, in `groups` videos.
std::vector<StateSample> clusters(int n, int groups, unsigned seed, double spread = 0.3) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0.0, spread);
    const double centre[3][2] = {{0.1, 0.1}, {0.25, 0.3}, {0.45, 0.4}};
    std::vector<StateSample> out;
    for (int i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c)
            out.push_back({{centre[c][0] + 0.1 * g(rng), centre[c][1] + 0.1 * g(rng)}, c, i % groups, 3 * i + c});
    return out;
}

}  // namespace

TEST_CASE("Table 4's label sets and the progressive-to-absolute mapping", "[states]") {
    CHECK(state_count(FacialElement::eyebrow, LabelSet::progressive) == 3);
    CHECK(state_count(FacialElement::eye, LabelSet::progressive) == 4);
    CHECK(state_count(FacialElement::vertical_mouth, LabelSet::progressive) == 3);
    CHECK(state_count(FacialElement::horizontal_mouth, LabelSet::progressive) == 3);
    for (int e = 0; e < facial_element_count; ++e) CHECK(state_count(FacialElement(e), LabelSet::absolute) == 2);
    CHECK(std::string(state_name(FacialElement::eye, LabelSet::progressive, 1)) == "squint");
    CHECK(std::string(state_name(FacialElement::horizontal_mouth, LabelSet::absolute, 1)) == "shifted");
    CHECK(std::string(state_name(FacialElement::eye, LabelSet::absolute, unknown_state)) == "unknown");
    CHECK(parse_state(FacialElement::eyebrow, LabelSet::progressive, "raised") == 2);
    CHECK_FALSE(parse_state(FacialElement::eyebrow, LabelSet::progressive, "wide"));
    CHECK(absolute_state(FacialElement::eyebrow, 0) == 1);
    CHECK(absolute_state(FacialElement::eyebrow, 1) == 0);
    CHECK(absolute_state(FacialElement::eyebrow, 2) == 1);
    CHECK(absolute_state(FacialElement::eye, 0) == 0);
    for (int s : {1, 2, 3}) CHECK(absolute_state(FacialElement::eye, s) == 1);
    CHECK(absolute_state(FacialElement::vertical_mouth, 2) == 1);
    CHECK(absolute_state(FacialElement::horizontal_mouth, 0) == 0);
    CHECK(absolute_state(FacialElement::horizontal_mouth, 1) == 1);
    CHECK(absolute_state(FacialElement::eye, unknown_state) == unknown_state);
    CHECK_THROWS_AS(absolute_state(FacialElement::eyebrow, 3), Error);
    CHECK(parse_element("v_mouth") == FacialElement::vertical_mouth);
    CHECK(parse_classifier("svm") == ClassifierKind::svm);
}

TEST_CASE("MCC against hand-computed confusion matrices", "[states][mcc]") {
    SECTION("binary equals the classical formula") {
        // TP 6, FN 2, FP 1, TN 11 (class 1 positive):
        // (6 x 11 - 1 x 2) / sqrt((6+1)(6+2)(11+1)(11+2)) = 64 / sqrt(8736) = 0.684746...
        ConfusionMatrix m(2);
        for (int i = 0; i < 6; ++i) m.add(1, 1);
        for (int i = 0; i < 2; ++i) m.add(1, 0);
        m.add(0, 1);
        for (int i = 0; i < 11; ++i) m.add(0, 0);
        CHECK(m.total() == 20);
        CHECK(m.mcc() == Approx(64.0 / std::sqrt(8736.0)));
        CHECK(m.accuracy() == Approx(17.0 / 20.0));
    }
    SECTION("three classes (Gorodkin)") {
        // [[5,1,0],[1,3,1],[0,1,4]]: s 16, c 12, t = p = (6,5,5), sum p t = 86:
        // (12 x 16 - 86) / (256 - 86) = 106 / 170.
        ConfusionMatrix m(3);
        const int rows[3][3] = {{5, 1, 0}, {1, 3, 1}, {0, 1, 4}};
        for (int t = 0; t < 3; ++t)
            for (int p = 0; p < 3; ++p)
                for (int i = 0; i < rows[t][p]; ++i) m.add(t, p);
        CHECK(m.mcc() == Approx(106.0 / 170.0));
        // Unknown in truth or prediction is ignored and tallied.
        m.add(unknown_state, 2);
        m.add(1, unknown_state);
        CHECK(m.mcc() == Approx(106.0 / 170.0));
        CHECK(m.ignored() == 2);
        CHECK_THROWS_AS(m.add(3, 0), Error);
    }
    SECTION("perfect, inverted, all-one-class, empty") {
        CHECK(mcc({0, 1, 2, 3, 1, 2}, {0, 1, 2, 3, 1, 2}, 4) == Approx(1.0));
        CHECK(mcc({0, 1, 0, 1}, {1, 0, 1, 0}, 2) == Approx(-1.0));
        CHECK(mcc({0, 1, 2, 1}, {1, 1, 1, 1}, 3) == 0.0);  // all predictions one class
        CHECK(mcc({1, 1, 1}, {0, 1, 2}, 3) == 0.0);        // all truth one class
        CHECK(mcc({}, {}, 3) == 0.0);
        CHECK(mcc({unknown_state, unknown_state}, {0, 1}, 2) == 0.0);
        CHECK_THROWS_AS(mcc({0}, {0, 1}, 2), Error);
    }
}

TEST_CASE("the median filter keeps unknown frames unknown", "[states]") {
    const int U = unknown_state;
    // A one-frame blip is removed; two-frame runs survive a 5-frame median only if the
    // neighbours do not outvote them.
    CHECK(median_filter_states(std::vector<int>{1, 1, 2, 1, 1, 1}, 5) == std::vector<int>{1, 1, 1, 1, 1, 1});
    CHECK(median_filter_states(std::vector<int>{0, 0, 0, 2, 2, 2, 2}, 5) == std::vector<int>{0, 0, 0, 2, 2, 2, 2});
    // Unknown stays unknown and is not counted in its neighbours' windows.
    CHECK(median_filter_states(std::vector<int>{1, U, 2, 2, U, 1}, 5) == std::vector<int>{1, U, 2, 2, U, 1});
    CHECK(median_filter_states(std::vector<int>{1, U, 2, 1, 2, U, 1}, 5) == std::vector<int>{1, U, 2, 2, 2, U, 1});
    CHECK(median_filter_states(std::vector<int>{U, U, U}, 5) == std::vector<int>{U, U, U});
    // Even number of known states: the one nearer the frame's own state.
    CHECK(median_filter_states(std::vector<int>{0, 3, U, U}, 5) == std::vector<int>{0, 3, U, U});
    // Window 0 or 1: unchanged; even windows are refused.
    CHECK(median_filter_states(std::vector<int>{0, 2, 0}, 1) == std::vector<int>{0, 2, 0});
    CHECK_THROWS_AS(median_filter_states(std::vector<int>{0}, 4), Error);
    CHECK(median_filter_states(std::vector<int>{}, 5).empty());
    // Confidence: the mean over the window's frames with the output state.
    const auto f = median_filter_states(std::vector<StatePrediction>{{1, 0.8}, {1, 0.6}, {2, 0.9}, {1, 0.4}, {}}, 5);
    CHECK(f[2].state == 1);
    CHECK(f[2].confidence == Approx((0.8 + 0.6 + 0.4) / 3.0));
    CHECK_FALSE(f[4].known());
    CHECK(f[4].confidence == 0.0);
}

TEST_CASE("Gaussian naive Bayes on separable data, with a variance floor", "[states][nb]") {
    std::vector<std::vector<double>> X;
    std::vector<int> y;
    std::mt19937 rng(5);
    std::normal_distribution<double> g;
    for (int i = 0; i < 100; ++i)
        for (int c = 0; c < 3; ++c) {
            X.push_back({3.0 * c + g(rng), 1.0});  // the second feature is constant in every class
            y.push_back(c);
        }
    const auto nb = GaussianNaiveBayes::fit(X, y, 4, {});  // class 3 is never seen
    int right = 0;
    for (std::size_t i = 0; i < X.size(); ++i) {
        const auto p = nb.posterior(X[i]);
        double sum = 0;
        for (double v : p) sum += v;
        CHECK(sum == Approx(1.0));
        CHECK(p[3] == 0.0);
        right += nb.predict(X[i]).state == y[i];
    }
    CHECK(right >= 260);  // centres 3 sigma apart: the Bayes rule is right about 91% of the time
    CHECK(nb.predict({0.0, 1.0}).confidence > 0.9);
    CHECK(nb.predict({1.5, 1.0}).confidence < 0.7);  // halfway between two centres
    // A constant feature off its value does not give NaN or a hard zero everywhere.
    const auto p = nb.posterior({6.0, 1.5});
    CHECK(p[2] > 0.5);
    std::stringstream s;
    nb.save(s);
    const auto loaded = GaussianNaiveBayes::load(s);
    CHECK(loaded.posterior({1.2, 1.0}) == nb.posterior({1.2, 1.0}));
    CHECK_THROWS_AS(GaussianNaiveBayes::fit({}, {}, 2), Error);
    CHECK_THROWS_AS(GaussianNaiveBayes::fit({{1.0}}, {2}, 2), Error);
}

TEST_CASE("element models with NB and SVM separate synthetic states and survive save and load", "[states][svm]") {
    const auto train = clusters(60, 3, 1), test = clusters(40, 3, 2);
    std::vector<double> test_mcc;
    StateClassifier set;
    for (ClassifierKind kind : {ClassifierKind::naive_bayes, ClassifierKind::svm}) {
        INFO(classifier_name(kind));
        ElementModelOptions o;
        o.classifier = kind;
        o.labels = LabelSet::progressive;
        // The eye element has 4 progressive states; the data use 3 of them.
        const ElementModel m = train_element_model(train, FacialElement::eye, o);
        const ConfusionMatrix cm = evaluate_element_model(m, test, 0);
        INFO("MCC " << cm.mcc());
        CHECK(cm.mcc() > 0.85);
        CHECK(cm.total() == 120);
        const auto p = m.predict(std::vector<double>{0.45, 0.4});
        CHECK(p.state == 2);
        CHECK(p.confidence > 0.5);
        CHECK(p.confidence <= 1.0);
    }
    // The grid search picks C and gamma from the grid by cross-validation over the groups.
    ElementModelOptions grid;
    grid.classifier = ClassifierKind::svm;
    grid.svm.grid_search = true;
    grid.svm.grid_C = {0.01, 10.0};
    grid.svm.grid_gamma_times_dims = {1.0};
    const ElementModel searched = train_element_model(train, FacialElement::eye, grid);
    CHECK(searched.svm_options().C == 10.0);  // C = 0.01 underfits three classes
    CHECK(searched.svm_options().gamma == Approx(0.5));
    CHECK(evaluate_element_model(searched, test, 0).mcc() > 0.85);
    // XOR: not linearly separable; the RBF SVM separates it.
    std::vector<StateSample> xr;
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 400; ++i) {
        const double a = u(rng), b = u(rng);
        if (std::abs(a) < 0.1 || std::abs(b) < 0.1) continue;
        xr.push_back({{a, b}, (a > 0) == (b > 0) ? 1 : 0, i % 2, i});
    }
    ElementModelOptions svm;
    svm.classifier = ClassifierKind::svm;
    svm.labels = LabelSet::absolute;
    svm.svm.gamma = 2.0;
    const auto logo = leave_one_group_out(xr, FacialElement::eye, svm, 0);
    REQUIRE(logo.size() == 2);
    for (const auto& g : logo) {
        REQUIRE(g.mcc);
        CHECK(*g.mcc > 0.8);
    }

    // A full set (SVM with and without probabilities, NB) saved and loaded gives identical predictions.
    ElementModelOptions o;
    o.classifier = ClassifierKind::svm;
    o.svm.probability = true;
    set.set(train_element_model(train, FacialElement::eye, o));
    o.svm.probability = false;
    std::vector<StateSample> mouth;
    for (const auto& s : train)
        mouth.push_back({{s.features[0], s.features[1], 1.0 / (s.features[0] + s.features[1]), s.features[0] - s.features[1]},
                         s.state, s.group, s.frame});
    set.set(train_element_model(mouth, FacialElement::vertical_mouth, o));
    o.classifier = ClassifierKind::naive_bayes;
    std::vector<StateSample> hmouth;
    for (const auto& s : mouth)
        hmouth.push_back({{s.features[0], s.features[1], s.features[2], s.features[0] * 2, s.features[1] - 1}, s.state % 3, s.group, s.frame});
    set.set(train_element_model(hmouth, FacialElement::horizontal_mouth, o));
    set.set_baseline({BaselineMethod::median, 250, true});
    const auto dir = slface_test::scratch_dir("states_roundtrip");
    const std::string path = (dir / "states.txt").string();
    set.save(path);
    const StateClassifier loaded = StateClassifier::load(path);
    CHECK(loaded.baseline().method == BaselineMethod::median);
    CHECK(loaded.baseline().frames == 250);
    CHECK(loaded.baseline().scale_eyes);
    CHECK_FALSE(loaded.get(FacialElement::eyebrow));
    for (FacialElement e : {FacialElement::eye, FacialElement::vertical_mouth, FacialElement::horizontal_mouth}) {
        REQUIRE(loaded.get(e));
        CHECK(loaded.get(e)->classifier() == set.get(e)->classifier());
        const auto& samples = e == FacialElement::eye ? test : e == FacialElement::vertical_mouth ? mouth : hmouth;
        for (std::size_t i = 0; i < samples.size(); i += 7) {
            const auto a = set.get(e)->predict(samples[i].features), b = loaded.get(e)->predict(samples[i].features);
            CHECK(a.state == b.state);
            CHECK(a.confidence == b.confidence);
        }
    }
    // Saving the loaded set writes the same text.
    std::stringstream s1, s2;
    set.save(s1);
    loaded.save(s2);
    CHECK(s1.str() == s2.str());
    // Broken files are refused with the reason.
    std::stringstream truncated(s1.str().substr(0, s1.str().size() / 2));
    CHECK_THROWS_AS(StateClassifier::load(truncated), Error);
    std::stringstream other("slface-states v9\n");
    try {
        StateClassifier::load(other);
        FAIL("a v9 file was accepted");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::model);
        CHECK(std::string(e.what()).find("v9") != std::string::npos);
    }
    CHECK_THROWS_AS(StateClassifier::load((dir / "missing.txt").string()), Error);
}

TEST_CASE("degenerate inputs give unknown or a clear Error", "[states]") {
    ElementModelOptions o;
    try {
        train_element_model({}, FacialElement::eye, o);
        FAIL("empty training set accepted");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::invalid_argument);
        CHECK(std::string(e.what()).find("at least 2 samples") != std::string::npos);
    }
    std::vector<StateSample> one_class;
    for (int i = 0; i < 10; ++i) one_class.push_back({{0.1 * i, 0.2}, 2, 0, i});
    for (ClassifierKind kind : {ClassifierKind::naive_bayes, ClassifierKind::svm}) {
        o.classifier = kind;
        try {
            train_element_model(one_class, FacialElement::eye, o);
            FAIL("one class accepted");
        } catch (const Error& e) {
            CHECK(std::string(e.what()).find("2 different states") != std::string::npos);
        }
    }
    std::vector<StateSample> wrong = one_class;
    wrong[0].state = 4;  // no such progressive eye state
    CHECK_THROWS_AS(train_element_model(wrong, FacialElement::eye, o), Error);
    wrong = one_class;
    wrong[0].features = {0.1};
    wrong[1].state = 0;
    CHECK_THROWS_AS(train_element_model(wrong, FacialElement::eye, o), Error);

    // Leave-one-group-out where a fold's training part has one class: that fold has no MCC.
    std::vector<StateSample> s = clusters(20, 1, 4);
    for (auto& x : s) x.group = x.state == 0 ? 7 : 8;  // group 7 is all state 0
    s.push_back({{0.1, 0.1}, 0, 8, 1000});
    o.classifier = ClassifierKind::naive_bayes;
    const auto logo = leave_one_group_out(s, FacialElement::eye, o, 5);
    REQUIRE(logo.size() == 2);
    CHECK(logo[0].group == 7);
    CHECK(logo[0].mcc);     // trained on group 8 (states 0, 1, 2)
    CHECK_FALSE(logo[1].mcc);  // trained on group 7 alone (state 0 only)
    CHECK_FALSE(logo[1].note.empty());
    CHECK(leave_one_group_out({}, FacialElement::eye, o).empty());

    // Unmeasured element or non-finite input: unknown.
    const ElementModel m = train_element_model(clusters(20, 1, 4), FacialElement::eye, o);
    FacialFeatures f;
    CHECK_FALSE(m.predict(f).known());
    f.measured.fill(true);
    f.value[feat_eye_openness] = 0.45;
    f.value[feat_eye_openness + 1] = 0.4;
    CHECK(m.predict(f).state == 2);
    f.measured[feat_eye_openness + 1] = false;
    CHECK_FALSE(m.predict(f).known());
    CHECK_FALSE(m.predict(std::vector<double>{NAN, 0.1}).known());
    CHECK_THROWS_AS(m.predict(std::vector<double>{0.1}), Error);
    StateClassifier set;
    set.set(train_element_model(clusters(20, 1, 4), FacialElement::eye, o));
    const auto all = set.classify({FacialFeatures{}, std::nullopt});
    REQUIRE(all.size() == 2);
    for (const auto& frame : all)
        for (const auto& p : frame) CHECK_FALSE(p.known());
}

TEST_CASE("eye state from dlib's eye openness on cap13_edit2, one part trained, the other tested", "[states][video]") {
    // Frames 0-239 of cap13_edit2.mp4, tracked. Labels: eye closed where the mean openness of
    // the two eyes is below 0.215 — a threshold set by looking at a contact sheet of the eyes
    // (lids down at frames 98-115 read 0.15-0.20, half-closed 56-62 and 93-97 about 0.21-0.24,
    // ordinary open 0.26-0.32). Two groups made of alternate 10-frame blocks, so that each
    // holds part of the long closing at 97-115 (the median filter runs within each block).
    cv::VideoCapture cap(slface_test::media("cap13_edit2.mp4"));
    REQUIRE(cap.isOpened());
    static const LandmarkDetector landmarks;
    FaceTracker tracker;
    std::vector<StateSample> samples;
    cv::Mat frame;
    for (int i = 0; i < 240 && cap.read(frame); ++i) {
        const auto t = tracker.next(frame);
        if (!t) continue;
        const FaceLandmarks lm = landmarks.detect(frame, t->box);
        tracker.update(lm);
        const auto v = element_features(compute_facial_features(lm.extended), FacialElement::eye);
        if (!v) continue;
        const int state = ((*v)[0] + (*v)[1]) / 2.0 < 0.215 ? 0 : 1;
        samples.push_back({*v, state, (i / 10) % 2, i});
    }
    REQUIRE(samples.size() > 200);
    int closed = 0;
    for (const auto& s : samples) closed += s.state == 0;
    INFO(closed << " closed frames of " << samples.size());
    CHECK(closed >= 15);
    for (ClassifierKind kind : {ClassifierKind::naive_bayes, ClassifierKind::svm}) {
        ElementModelOptions o;
        o.classifier = kind;
        o.labels = LabelSet::absolute;
        const auto logo = leave_one_group_out(samples, FacialElement::eye, o, 5);
        REQUIRE(logo.size() == 2);
        for (const auto& g : logo) {
            INFO(classifier_name(kind) << " group " << g.group << " " << g.note);
            REQUIRE(g.mcc);
            std::printf("cap13 eye closed/open, %s, held-out group %d: MCC %.3f over %ld frames\n", classifier_name(kind), g.group,
                        *g.mcc, g.confusion.total());
            CHECK(*g.mcc > 0.6);
        }
    }
}
