#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <sstream>

#include "slface/core/svm.hpp"

using namespace slface;

namespace {
// A smooth function of two inputs plus noise: what an SVR should learn.
void make_data(std::vector<std::vector<double>>& X, std::vector<double>& y, int n, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    std::normal_distribution<double> noise(0, 0.3);
    for (int i = 0; i < n; ++i) {
        const double a = u(rng), b = u(rng);
        X.push_back({a, b, 100.0 * b});  // a badly scaled duplicate: standardisation must cope
        y.push_back(30 * std::sin(2 * a) + 10 * b + noise(rng));
    }
}
}  // namespace

TEST_CASE("an epsilon-SVR learns a smooth function and predicts held-out points") {
    std::vector<std::vector<double>> X, Xt;
    std::vector<double> y, yt;
    make_data(X, y, 300, 1);
    make_data(Xt, yt, 100, 2);
    const SvmModel m = SvmModel::train(SvmKind::epsilon_svr, X, y, {100.0, 0.3, 0.5});
    double mae = 0, spread = 0;
    for (std::size_t i = 0; i < Xt.size(); ++i) {
        mae += std::abs(m.predict(Xt[i]) - yt[i]) / Xt.size();
        spread += std::abs(yt[i]) / Xt.size();
    }
    INFO("MAE " << mae << " of mean |y| " << spread);
    CHECK(mae < 2.0);
    CHECK(m.support_vectors() > 0);
    CHECK(m.dimensions() == 3);
}

TEST_CASE("a saved SVM loads back and predicts the same") {
    std::vector<std::vector<double>> X;
    std::vector<double> y;
    make_data(X, y, 120, 3);
    const SvmModel m = SvmModel::train(SvmKind::epsilon_svr, X, y, {10.0, 0.5, 1.0});
    std::stringstream text;
    m.save(text);
    const SvmModel back = SvmModel::load(text);
    CHECK(back.params().C == m.params().C);
    CHECK(back.params().gamma == m.params().gamma);
    for (const auto& x : X) CHECK(back.predict(x) == Approx(m.predict(x)).margin(1e-9));
}

TEST_CASE("a C-SVC separates two classes") {
    std::vector<std::vector<double>> X;
    std::vector<double> y;
    for (int i = 0; i < 100; ++i) {
        const double t = i / 100.0;
        X.push_back({t, 1 - t});
        y.push_back(t > 0.5 ? 1 : 0);
    }
    const SvmModel m = SvmModel::train(SvmKind::c_svc, X, y, {10.0, 1.0, 0.1});
    CHECK(m.predict({0.1, 0.9}) == 0);
    CHECK(m.predict({0.9, 0.1}) == 1);
}

TEST_CASE("grid search picks parameters that beat a poor fixed choice") {
    std::vector<std::vector<double>> X;
    std::vector<double> y;
    make_data(X, y, 150, 4);
    const GridSearchResult r = grid_search_svr(X, y, SvrGrid{});
    CHECK(r.mean_absolute_error < 4.0);
    CHECK(r.best.C >= 1.0);
}

TEST_CASE("bad SVM input and broken model text are refused") {
    CHECK_THROWS_AS(SvmModel::train(SvmKind::epsilon_svr, {}, {}, {}), Error);
    CHECK_THROWS_AS(SvmModel::train(SvmKind::epsilon_svr, {{1, 2}, {3}}, {1, 2}, {}), Error);
    const SvmModel m = SvmModel::train(SvmKind::epsilon_svr, {{0.0}, {1.0}, {2.0}, {3.0}}, {0, 1, 2, 3}, {});
    CHECK_THROWS_AS(m.predict({1.0, 2.0}), Error);
    for (const std::string text : {"", "svm v9 epsilon_svr 1 C 1 gamma 1 epsilon 1\n", "svm v1 epsilon_svr 1 C 1 gamma 1 epsilon 1\nmean 0\nscale 1\nlibsvm 10\nshort"}) {
        std::istringstream in(text);
        try {
            SvmModel::load(in);
            FAIL("loaded");
        } catch (const Error& e) {
            CHECK(e.code() == ErrorCode::model);
        }
    }
}
