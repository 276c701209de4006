#include "slface/core/svm.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <istream>
#include <map>
#include <mutex>
#include <numeric>
#include <ostream>
#include <random>
#include <sstream>
#include <unistd.h>

#include "core/folds.hpp"
#include "core/libsvm.hpp"

namespace slface {
inline namespace v1 {

namespace {

using detail::LibsvmModel;

}  // namespace

struct SvmModel::Impl {
    SvmKind kind = SvmKind::epsilon_svr;
    SvmParams params;
    std::vector<double> mean, scale;
    std::shared_ptr<const LibsvmModel> model;
    std::vector<double> standardise(const std::vector<double>& x) const {
        if (x.size() != mean.size())
            throw Error(ErrorCode::invalid_argument, "SVM input has " + std::to_string(x.size()) + " features, model expects " +
                                                         std::to_string(mean.size()));
        std::vector<double> z(x.size());
        for (std::size_t i = 0; i < x.size(); ++i) z[i] = (x[i] - mean[i]) / scale[i];
        return z;
    }
};

SvmModel::SvmModel() : impl_(std::make_unique<Impl>()) {}
SvmModel::SvmModel(SvmModel&&) noexcept = default;
SvmModel& SvmModel::operator=(SvmModel&&) noexcept = default;
SvmModel::~SvmModel() = default;

SvmModel SvmModel::train(SvmKind kind, const std::vector<std::vector<double>>& X, const std::vector<double>& y,
                         const SvmParams& params) {
    if (X.empty() || X.size() != y.size()) throw Error(ErrorCode::invalid_argument, "SVM training needs as many targets as rows, and some rows");
    const std::size_t d = X.front().size();
    for (const auto& row : X)
        if (row.size() != d || d == 0) throw Error(ErrorCode::invalid_argument, "SVM training rows differ in length");
    SvmModel m;
    m.impl_->kind = kind;
    m.impl_->params = params;
    m.impl_->mean.assign(d, 0.0);
    m.impl_->scale.assign(d, 0.0);
    for (const auto& row : X)
        for (std::size_t i = 0; i < d; ++i) m.impl_->mean[i] += row[i] / double(X.size());
    for (const auto& row : X)
        for (std::size_t i = 0; i < d; ++i) m.impl_->scale[i] += (row[i] - m.impl_->mean[i]) * (row[i] - m.impl_->mean[i]) / double(X.size());
    for (double& s : m.impl_->scale) s = s > 1e-12 ? std::sqrt(s) : 1.0;  // a constant feature stays 0

    std::vector<std::vector<double>> Z;
    Z.reserve(X.size());
    for (const auto& row : X) Z.push_back(m.impl_->standardise(row));
    detail::LibsvmTrainParams p;
    p.type = kind == SvmKind::epsilon_svr ? detail::LibsvmType::epsilon_svr : detail::LibsvmType::c_svc;
    p.C = params.C;
    p.gamma = params.gamma;
    p.epsilon = params.epsilon;
    // The model kept is the one its saved text gives (libsvm writes support vectors with 8
    // digits), so that a saved and loaded model predicts exactly as the trained one.
    m.impl_->model = LibsvmModel::parse_libsvm_text(LibsvmModel::train(Z, y, p)->libsvm_text());
    return m;
}

double SvmModel::predict(const std::vector<double>& x) const {
    return impl_->model->predict(impl_->standardise(x));
}

void SvmModel::save(std::ostream& out) const {
    const std::string text = impl_->model->libsvm_text();
    out.precision(17);
    out << "svm v1 " << (impl_->kind == SvmKind::epsilon_svr ? "epsilon_svr" : "c_svc") << " " << impl_->mean.size()
        << " C " << impl_->params.C << " gamma " << impl_->params.gamma << " epsilon " << impl_->params.epsilon << "\n";
    out << "mean";
    for (double v : impl_->mean) out << " " << v;
    out << "\nscale";
    for (double v : impl_->scale) out << " " << v;
    out << "\nlibsvm " << text.size() << "\n" << text << "end svm\n";
}

SvmModel SvmModel::load(std::istream& in) {
    auto fail = [](const std::string& what) { return Error(ErrorCode::model, "SVM model: " + what); };
    std::string word, version, kind;
    std::size_t d = 0;
    SvmModel m;
    std::string k1, k2, k3;
    if (!(in >> word >> version >> kind >> d >> k1 >> m.impl_->params.C >> k2 >> m.impl_->params.gamma >> k3 >>
          m.impl_->params.epsilon) ||
        word != "svm" || k1 != "C" || k2 != "gamma" || k3 != "epsilon")
        throw fail("expected 'svm v1 KIND DIMS C .. gamma .. epsilon ..'");
    if (version != "v1") throw fail("version " + version + " is not supported (this library reads v1)");
    if (kind == "epsilon_svr") m.impl_->kind = SvmKind::epsilon_svr;
    else if (kind == "c_svc") m.impl_->kind = SvmKind::c_svc;
    else throw fail("unknown kind " + kind);
    if (d == 0 || d > 100000) throw fail("bad dimension count");
    auto read_vector = [&](const char* name, std::vector<double>& v) {
        if (!(in >> word) || word != name) throw fail(std::string("expected '") + name + "'");
        v.resize(d);
        for (double& x : v)
            if (!(in >> x)) throw fail(std::string("short '") + name + "' line");
    };
    read_vector("mean", m.impl_->mean);
    read_vector("scale", m.impl_->scale);
    std::size_t bytes = 0;
    if (!(in >> word >> bytes) || word != "libsvm" || bytes == 0 || bytes > (1u << 30)) throw fail("expected 'libsvm BYTES'");
    in.get();  // the newline
    std::string text(bytes, '\0');
    if (!in.read(text.data(), std::streamsize(bytes))) throw fail("libsvm text is cut short");
    if (!(in >> word >> kind) || word != "end" || kind != "svm") throw fail("expected 'end svm'");
    m.impl_->model = LibsvmModel::parse_libsvm_text(text);
    if (std::size_t(m.impl_->model->dimensions()) > d) throw fail("libsvm part has more features than the model");
    return m;
}

SvmKind SvmModel::kind() const { return impl_->kind; }
const SvmParams& SvmModel::params() const { return impl_->params; }
std::size_t SvmModel::dimensions() const { return impl_->mean.size(); }
int SvmModel::support_vectors() const { return impl_->model->support_vectors(); }

GridSearchResult grid_search_svr(const std::vector<std::vector<double>>& X, const std::vector<double>& y,
                                 const SvrGrid& grid, const std::vector<int>& groups, unsigned seed) {
    if (X.size() < 4) throw Error(ErrorCode::invalid_argument, "grid search needs at least 4 samples");
    const int k = std::max(2, grid.folds);
    const std::vector<int> fold = detail::assign_folds(X.size(), k, groups, seed);
    GridSearchResult best;
    best.mean_absolute_error = std::numeric_limits<double>::infinity();
    const double dims = double(X.front().size());
    for (double C : grid.C)
        for (double g : grid.gamma_times_dims)
            for (double e : grid.epsilon) {
                const SvmParams p{C, g / dims, e};
                double abs_error = 0.0;
                std::size_t n = 0;
                for (int f = 0; f < k; ++f) {
                    std::vector<std::vector<double>> tx;
                    std::vector<double> ty;
                    for (std::size_t i = 0; i < X.size(); ++i)
                        if (fold[i] != f) {
                            tx.push_back(X[i]);
                            ty.push_back(y[i]);
                        }
                    if (tx.empty() || tx.size() == X.size()) continue;
                    const SvmModel model = SvmModel::train(SvmKind::epsilon_svr, tx, ty, p);
                    for (std::size_t i = 0; i < X.size(); ++i)
                        if (fold[i] == f) {
                            abs_error += std::abs(model.predict(X[i]) - y[i]);
                            ++n;
                        }
                }
                const double mae = n ? abs_error / double(n) : std::numeric_limits<double>::infinity();
                if (mae < best.mean_absolute_error) {
                    best.mean_absolute_error = mae;
                    best.best = p;
                }
            }
    return best;
}

}  // namespace v1
}  // namespace slface
