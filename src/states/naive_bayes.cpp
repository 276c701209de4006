// Gaussian naive Bayes with a variance floor. Contracts in slface/states.hpp.
#include <cmath>
#include <istream>
#include <limits>
#include <ostream>

#include "slface/states/states.hpp"

namespace slface {
inline namespace v1 {

namespace {
constexpr double log_two_pi = 1.8378770664093453;
}

GaussianNaiveBayes::GaussianNaiveBayes() = default;

GaussianNaiveBayes GaussianNaiveBayes::fit(const std::vector<std::vector<double>>& X, const std::vector<int>& y, int classes,
                                           const NaiveBayesOptions& options) {
    if (X.empty() || X.size() != y.size())
        throw Error(ErrorCode::invalid_argument, "naive Bayes needs some samples and one label per sample");
    if (classes < 1) throw Error(ErrorCode::invalid_argument, "naive Bayes needs at least one class");
    if (!(options.variance_floor >= 0)) throw Error(ErrorCode::invalid_argument, "naive Bayes variance floor must be >= 0");
    const std::size_t d = X.front().size(), k = std::size_t(classes), n = X.size();
    if (d == 0) throw Error(ErrorCode::invalid_argument, "naive Bayes samples have no features");
    GaussianNaiveBayes m;
    m.k_ = classes;
    m.d_ = int(d);
    m.mean_.assign(k * d, 0.0);
    m.var_.assign(k * d, 0.0);
    std::vector<double> count(k, 0.0), all_mean(d, 0.0), all_var(d, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
        if (X[i].size() != d) throw Error(ErrorCode::invalid_argument, "naive Bayes samples differ in length");
        if (y[i] < 0 || y[i] >= classes)
            throw Error(ErrorCode::invalid_argument, "naive Bayes label " + std::to_string(y[i]) + " outside 0.." +
                                                         std::to_string(classes - 1));
        const std::size_t c = std::size_t(y[i]);
        count[c] += 1.0;
        for (std::size_t j = 0; j < d; ++j) {
            if (!std::isfinite(X[i][j])) throw Error(ErrorCode::invalid_argument, "naive Bayes sample has a non-finite value");
            m.mean_[c * d + j] += X[i][j];
            all_mean[j] += X[i][j] / double(n);
        }
    }
    for (std::size_t c = 0; c < k; ++c)
        for (std::size_t j = 0; j < d; ++j)
            if (count[c] > 0) m.mean_[c * d + j] /= count[c];
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t c = std::size_t(y[i]);
        for (std::size_t j = 0; j < d; ++j) {
            const double e = X[i][j] - m.mean_[c * d + j], a = X[i][j] - all_mean[j];
            m.var_[c * d + j] += e * e / count[c];
            all_var[j] += a * a / double(n);
        }
    }
    int present = 0;
    m.log_prior_.assign(k, -std::numeric_limits<double>::infinity());
    for (std::size_t c = 0; c < k; ++c)
        if (count[c] > 0) ++present;
    for (std::size_t c = 0; c < k; ++c) {
        if (count[c] > 0) m.log_prior_[c] = options.uniform_priors ? -std::log(double(present)) : std::log(count[c] / double(n));
        for (std::size_t j = 0; j < d; ++j)
            m.var_[c * d + j] = std::max({m.var_[c * d + j], options.variance_floor * all_var[j], 1e-12});
    }
    return m;
}

std::vector<double> GaussianNaiveBayes::posterior(const std::vector<double>& x) const {
    if (int(x.size()) != d_)
        throw Error(ErrorCode::invalid_argument,
                    "naive Bayes input has " + std::to_string(x.size()) + " features, expected " + std::to_string(d_));
    const std::size_t d = std::size_t(d_);
    std::vector<double> logp(static_cast<std::size_t>(k_));
    double best = -std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < logp.size(); ++c) {
        double l = log_prior_[c];
        if (std::isfinite(l))
            for (std::size_t j = 0; j < d; ++j) {
                const double v = var_[c * d + j], e = x[j] - mean_[c * d + j];
                l -= 0.5 * (log_two_pi + std::log(v) + e * e / v);
            }
        logp[c] = l;
        if (l > best) best = l;
    }
    std::vector<double> p(logp.size(), 0.0);
    if (!std::isfinite(best)) return p;  // non-finite input
    double sum = 0.0;
    for (std::size_t c = 0; c < p.size(); ++c) sum += (p[c] = std::isfinite(logp[c]) ? std::exp(logp[c] - best) : 0.0);
    for (double& v : p) v /= sum;
    return p;
}

StatePrediction GaussianNaiveBayes::predict(const std::vector<double>& x) const {
    const auto p = posterior(x);
    StatePrediction out;
    for (std::size_t c = 0; c < p.size(); ++c)
        if (p[c] > out.confidence) out = {int(c), p[c]};
    return out;
}

int GaussianNaiveBayes::classes() const { return k_; }
int GaussianNaiveBayes::dimensions() const { return d_; }

void GaussianNaiveBayes::save(std::ostream& out) const {
    const auto old = out.precision(17);
    out << "naive_bayes v1 " << k_ << " " << d_ << "\n";
    for (int c = 0; c < k_; ++c) {
        const double lp = log_prior_[std::size_t(c)];
        out << "class " << c << " ";
        if (std::isfinite(lp)) out << lp;
        else out << "absent";
        out << "\nmean";
        for (int j = 0; j < d_; ++j) out << " " << mean_[std::size_t(c * d_ + j)];
        out << "\nvar";
        for (int j = 0; j < d_; ++j) out << " " << var_[std::size_t(c * d_ + j)];
        out << "\n";
    }
    out << "end naive_bayes\n";
    out.precision(old);
}

GaussianNaiveBayes GaussianNaiveBayes::load(std::istream& in) {
    auto fail = [](const std::string& what) { return Error(ErrorCode::model, "naive Bayes model: " + what); };
    std::string word, version;
    GaussianNaiveBayes m;
    if (!(in >> word >> version) || word != "naive_bayes") throw fail("expected 'naive_bayes v1'");
    if (version != "v1") throw fail("version " + version + " is not supported (this library reads v1)");
    if (!(in >> m.k_ >> m.d_) || m.k_ < 1 || m.k_ > 1000 || m.d_ < 1 || m.d_ > 100000) throw fail("bad class or feature count");
    const std::size_t d = std::size_t(m.d_);
    m.log_prior_.resize(std::size_t(m.k_));
    m.mean_.resize(std::size_t(m.k_) * d);
    m.var_.resize(std::size_t(m.k_) * d);
    for (int c = 0; c < m.k_; ++c) {
        int index = -1;
        std::string prior;
        if (!(in >> word >> index >> prior) || word != "class" || index != c) throw fail("expected 'class " + std::to_string(c) + "'");
        if (prior == "absent") m.log_prior_[std::size_t(c)] = -std::numeric_limits<double>::infinity();
        else {
            try {
                m.log_prior_[std::size_t(c)] = std::stod(prior);
            } catch (...) {
                throw fail("bad prior '" + prior + "'");
            }
        }
        for (const char* name : {"mean", "var"}) {
            if (!(in >> word) || word != name) throw fail(std::string("expected '") + name + "'");
            double* v = (std::string(name) == "mean" ? m.mean_.data() : m.var_.data()) + std::size_t(c) * d;
            for (std::size_t j = 0; j < d; ++j)
                if (!(in >> v[j]) || !std::isfinite(v[j])) throw fail(std::string("short or bad '") + name + "' line");
        }
    }
    for (double v : m.var_)
        if (!(v > 0)) throw fail("variances must be positive");
    if (!(in >> word >> version) || word != "end" || version != "naive_bayes") throw fail("expected 'end naive_bayes'");
    return m;
}

}  // namespace v1
}  // namespace slface
