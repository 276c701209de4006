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

#include <libsvm/svm.h>

#include "core/libsvm_quiet.hpp"

namespace slface {
inline namespace v1 {

namespace {

using detail::quiet_libsvm;

// libsvm reads and writes models only through file names: a private temporary file bridges it
// to streams.
struct TempFile {
    std::string path;
    TempFile() {
        std::string tmpl = (std::filesystem::temp_directory_path() / "slface-svm-XXXXXX").string();
        const int fd = ::mkstemp(tmpl.data());
        if (fd < 0) throw Error(ErrorCode::io, "cannot create a temporary file for libsvm");
        ::close(fd);
        path = tmpl;
    }
    ~TempFile() { std::remove(path.c_str()); }
};

// libsvm's model reading and writing switch the process's locale (setlocale) and back, which
// is not thread-safe: one at a time.
std::mutex& libsvm_io_mutex() {
    static std::mutex m;
    return m;
}

svm_model* load_model_file(const std::string& path) {
    std::lock_guard<std::mutex> lock(libsvm_io_mutex());
    return svm_load_model(path.c_str());
}

bool save_model_file(const std::string& path, const svm_model* model) {
    std::lock_guard<std::mutex> lock(libsvm_io_mutex());
    return svm_save_model(path.c_str(), model) == 0;
}

std::string read_all(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

std::vector<svm_node> to_nodes(const std::vector<double>& x) {
    std::vector<svm_node> nodes(x.size() + 1);
    for (std::size_t i = 0; i < x.size(); ++i) nodes[i] = {int(i + 1), x[i]};
    nodes.back() = {-1, 0.0};
    return nodes;
}

}  // namespace

struct SvmModel::Impl {
    SvmKind kind = SvmKind::epsilon_svr;
    SvmParams params;
    std::vector<double> mean, scale;
    svm_model* model = nullptr;
    ~Impl() {
        if (model) svm_free_and_destroy_model(&model);
    }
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
    quiet_libsvm();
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

    std::vector<std::vector<svm_node>> rows;
    rows.reserve(X.size());
    std::vector<svm_node*> pointers;
    for (const auto& row : X) rows.push_back(to_nodes(m.impl_->standardise(row)));
    for (auto& r : rows) pointers.push_back(r.data());
    std::vector<double> targets = y;
    svm_problem problem{int(X.size()), targets.data(), pointers.data()};
    svm_parameter p{};
    p.svm_type = kind == SvmKind::epsilon_svr ? EPSILON_SVR : C_SVC;
    p.kernel_type = RBF;
    p.gamma = params.gamma;
    p.C = params.C;
    p.p = params.epsilon;
    p.eps = 1e-3;
    p.cache_size = 100;
    p.shrinking = 1;
    if (const char* err = svm_check_parameter(&problem, &p)) throw Error(ErrorCode::invalid_argument, std::string("libsvm: ") + err);
    svm_model* trained = svm_train(&problem, &p);
    // The trained model points into `rows`; a save and load gives it its own copy.
    TempFile tmp;
    const bool saved = save_model_file(tmp.path, trained);
    svm_free_and_destroy_model(&trained);
    if (!saved) throw Error(ErrorCode::io, "libsvm could not write its model");
    m.impl_->model = load_model_file(tmp.path);
    if (!m.impl_->model) throw Error(ErrorCode::internal, "libsvm could not read back its model");
    return m;
}

double SvmModel::predict(const std::vector<double>& x) const {
    const auto nodes = to_nodes(impl_->standardise(x));
    return svm_predict(impl_->model, nodes.data());
}

void SvmModel::save(std::ostream& out) const {
    TempFile tmp;
    if (!save_model_file(tmp.path, impl_->model)) throw Error(ErrorCode::io, "libsvm could not write its model");
    const std::string text = read_all(tmp.path);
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
    quiet_libsvm();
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
    TempFile tmp;
    std::ofstream(tmp.path, std::ios::binary) << text;
    m.impl_->model = load_model_file(tmp.path);
    if (!m.impl_->model) throw fail("libsvm could not parse its part");
    return m;
}

SvmKind SvmModel::kind() const { return impl_->kind; }
const SvmParams& SvmModel::params() const { return impl_->params; }
std::size_t SvmModel::dimensions() const { return impl_->mean.size(); }
int SvmModel::support_vectors() const { return svm_get_nr_sv(impl_->model); }

GridSearchResult grid_search_svr(const std::vector<std::vector<double>>& X, const std::vector<double>& y,
                                 const SvrGrid& grid, const std::vector<int>& groups, unsigned seed) {
    if (X.size() < 4) throw Error(ErrorCode::invalid_argument, "grid search needs at least 4 samples");
    const int k = std::max(2, grid.folds);
    // Fold of each row: by group when there are enough groups, else shuffled rows.
    std::vector<int> fold(X.size());
    std::map<int, int> group_fold;
    if (groups.size() == X.size()) {
        std::vector<int> distinct(groups);
        std::sort(distinct.begin(), distinct.end());
        distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
        if (int(distinct.size()) >= k)
            for (std::size_t i = 0; i < distinct.size(); ++i) group_fold[distinct[i]] = int(i) % k;
    }
    if (!group_fold.empty()) {
        for (std::size_t i = 0; i < X.size(); ++i) fold[i] = group_fold[groups[i]];
    } else {
        std::vector<std::size_t> order(X.size());
        std::iota(order.begin(), order.end(), 0);
        std::shuffle(order.begin(), order.end(), std::mt19937(seed));
        for (std::size_t i = 0; i < order.size(); ++i) fold[order[i]] = int(i) % k;
    }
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
