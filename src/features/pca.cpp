// PCA of an element's features with Eigen's symmetric eigen-solver. Contracts in
// slface/features.hpp.
#include <cmath>
#include <istream>
#include <ostream>
#include <string>

#include <Eigen/Dense>

#include "slface/features/features.hpp"

namespace slface {
inline namespace v1 {

Pca::Pca() = default;

Pca Pca::fit(const std::vector<std::vector<double>>& X, int components, bool standardise, bool whiten) {
    if (X.empty()) throw Error(ErrorCode::invalid_argument, "PCA needs at least one sample");
    const std::size_t d = X.front().size();
    if (d == 0) throw Error(ErrorCode::invalid_argument, "PCA samples have no features");
    if (components < 1 || std::size_t(components) > d)
        throw Error(ErrorCode::invalid_argument,
                    "PCA components must be in 1.." + std::to_string(d) + ", got " + std::to_string(components));
    const std::size_t n = X.size();
    Eigen::MatrixXd M(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(d));
    for (std::size_t i = 0; i < n; ++i) {
        if (X[i].size() != d) throw Error(ErrorCode::invalid_argument, "PCA samples differ in length");
        for (std::size_t j = 0; j < d; ++j) {
            if (!std::isfinite(X[i][j])) throw Error(ErrorCode::invalid_argument, "PCA sample has a non-finite value");
            M(Eigen::Index(i), Eigen::Index(j)) = X[i][j];
        }
    }
    Pca p;
    p.d_ = int(d);
    p.k_ = components;
    p.standardise_ = standardise;
    p.whiten_ = whiten;
    const Eigen::RowVectorXd mean = M.colwise().mean();
    M.rowwise() -= mean;
    Eigen::RowVectorXd scale = Eigen::RowVectorXd::Ones(static_cast<Eigen::Index>(d));
    if (standardise) {
        for (Eigen::Index j = 0; j < Eigen::Index(d); ++j) {
            const double sd = std::sqrt(M.col(j).squaredNorm() / double(n));
            scale(j) = sd > 1e-12 ? sd : 1.0;  // a constant feature stays 0
        }
        M.array().rowwise() /= scale.array();
    }
    const Eigen::MatrixXd cov = (M.transpose() * M) / double(n);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(cov);
    if (solver.info() != Eigen::Success) throw Error(ErrorCode::internal, "PCA eigen-decomposition failed");
    // Eigen returns ascending eigenvalues.
    p.mean_.assign(mean.data(), mean.data() + d);
    p.scale_.assign(scale.data(), scale.data() + d);
    for (int k = 0; k < components; ++k) {
        const Eigen::Index col = Eigen::Index(d) - 1 - k;
        Eigen::VectorXd v = solver.eigenvectors().col(col);
        Eigen::Index big = 0;
        v.cwiseAbs().maxCoeff(&big);
        if (v(big) < 0) v = -v;
        p.eigenvalues_.push_back(std::max(0.0, solver.eigenvalues()(col)));
        for (std::size_t j = 0; j < d; ++j) p.basis_.push_back(v(Eigen::Index(j)));
    }
    return p;
}

std::vector<double> Pca::transform(const std::vector<double>& x) const {
    if (int(x.size()) != d_)
        throw Error(ErrorCode::invalid_argument,
                    "PCA input has " + std::to_string(x.size()) + " features, expected " + std::to_string(d_));
    std::vector<double> y(std::size_t(k_), 0.0);
    for (int k = 0; k < k_; ++k) {
        double s = 0.0;
        for (int j = 0; j < d_; ++j)
            s += basis_[std::size_t(k * d_ + j)] * (x[std::size_t(j)] - mean_[std::size_t(j)]) / scale_[std::size_t(j)];
        if (whiten_) s /= std::sqrt(std::max(eigenvalues_[std::size_t(k)], 1e-12));
        y[std::size_t(k)] = s;
    }
    return y;
}

std::vector<double> Pca::inverse_transform(const std::vector<double>& y) const {
    if (int(y.size()) != k_)
        throw Error(ErrorCode::invalid_argument,
                    "PCA output has " + std::to_string(y.size()) + " values, expected " + std::to_string(k_));
    std::vector<double> x(std::size_t(d_), 0.0);
    for (int k = 0; k < k_; ++k) {
        double c = y[std::size_t(k)];
        if (whiten_) c *= std::sqrt(std::max(eigenvalues_[std::size_t(k)], 1e-12));
        for (int j = 0; j < d_; ++j) x[std::size_t(j)] += c * basis_[std::size_t(k * d_ + j)];
    }
    for (int j = 0; j < d_; ++j) x[std::size_t(j)] = x[std::size_t(j)] * scale_[std::size_t(j)] + mean_[std::size_t(j)];
    return x;
}

int Pca::input_dims() const { return d_; }
int Pca::components() const { return k_; }
bool Pca::standardised() const { return standardise_; }
bool Pca::whitened() const { return whiten_; }
const std::vector<double>& Pca::mean() const { return mean_; }
const std::vector<double>& Pca::eigenvalues() const { return eigenvalues_; }
std::vector<double> Pca::component(int k) const {
    if (k < 0 || k >= k_) throw Error(ErrorCode::invalid_argument, "PCA component index out of range");
    return {basis_.begin() + std::ptrdiff_t(k * d_), basis_.begin() + std::ptrdiff_t((k + 1) * d_)};
}

void Pca::save(std::ostream& out) const {
    if (d_ == 0) throw Error(ErrorCode::invalid_argument, "cannot save an unfitted PCA");
    const auto old = out.precision(17);
    out << "pca v1 " << d_ << " " << k_ << " standardise " << int(standardise_) << " whiten " << int(whiten_) << "\nmean";
    for (double v : mean_) out << " " << v;
    out << "\nscale";
    for (double v : scale_) out << " " << v;
    out << "\neigenvalues";
    for (double v : eigenvalues_) out << " " << v;
    out << "\nbasis";
    for (double v : basis_) out << " " << v;
    out << "\nend pca\n";
    out.precision(old);
}

Pca Pca::load(std::istream& in) {
    auto fail = [](const std::string& what) { return Error(ErrorCode::model, "PCA model: " + what); };
    std::string word, version, w1, w2;
    Pca p;
    int st = 0, wh = 0;
    if (!(in >> word >> version) || word != "pca") throw fail("expected 'pca v1'");
    if (version != "v1") throw fail("version " + version + " is not supported (this library reads v1)");
    if (!(in >> p.d_ >> p.k_ >> w1 >> st >> w2 >> wh) || w1 != "standardise" || w2 != "whiten")
        throw fail("expected 'DIMS COMPONENTS standardise 0|1 whiten 0|1'");
    if (p.d_ < 1 || p.d_ > 100000 || p.k_ < 1 || p.k_ > p.d_) throw fail("bad dimensions");
    p.standardise_ = st != 0;
    p.whiten_ = wh != 0;
    auto read = [&](const char* name, std::vector<double>& v, std::size_t count) {
        if (!(in >> word) || word != name) throw fail(std::string("expected '") + name + "'");
        v.resize(count);
        for (double& x : v)
            if (!(in >> x) || !std::isfinite(x)) throw fail(std::string("short or bad '") + name + "' line");
    };
    read("mean", p.mean_, std::size_t(p.d_));
    read("scale", p.scale_, std::size_t(p.d_));
    read("eigenvalues", p.eigenvalues_, std::size_t(p.k_));
    read("basis", p.basis_, std::size_t(p.d_ * p.k_));
    for (double s : p.scale_)
        if (!(s > 0)) throw fail("scale must be positive");
    if (!(in >> word >> w1) || word != "end" || w1 != "pca") throw fail("expected 'end pca'");
    return p;
}

}  // namespace v1
}  // namespace slface
