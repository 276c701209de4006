#include "core/libsvm.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <istream>
#include <limits>
#include <mutex>
#include <numeric>
#include <ostream>
#include <sstream>
#include <unistd.h>

#include "slface/core/types.hpp"

namespace slface {
namespace detail {

namespace {

// libsvm reads and writes models only through file names: a private temporary file bridges it
// to strings.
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

std::vector<svm_node> to_nodes(const std::vector<double>& x) {
    std::vector<svm_node> nodes(x.size() + 1);
    for (std::size_t i = 0; i < x.size(); ++i) nodes[i] = {int(i + 1), x[i]};
    nodes.back() = {-1, 0.0};
    return nodes;
}

Error svc_error(const std::string& what) { return Error(ErrorCode::model, "state model: " + what); }

}  // namespace

void quiet_libsvm() {
    static std::once_flag once;
    std::call_once(once, [] { svm_set_print_string_function([](const char*) {}); });
}

void LibsvmModel::build() {
    nodes_.assign(std::size_t(l_) * std::size_t(d_ + 1), svm_node{-1, 0.0});
    sv_ptr_.resize(std::size_t(l_));
    for (int i = 0; i < l_; ++i) {
        svm_node* row = nodes_.data() + std::size_t(i) * std::size_t(d_ + 1);
        for (int j = 0; j < d_; ++j) row[j] = {j + 1, sv_[std::size_t(i) * std::size_t(d_) + std::size_t(j)]};
        row[d_] = {-1, 0.0};
        sv_ptr_[std::size_t(i)] = row;
    }
    coef_ptr_.resize(std::size_t(std::max(k_ - 1, 0)));
    for (int r = 0; r + 1 < k_; ++r) coef_ptr_[std::size_t(r)] = coef_.data() + std::size_t(r) * std::size_t(l_);
    model_ = svm_model{};
    model_.param.svm_type = type_ == LibsvmType::c_svc ? C_SVC : EPSILON_SVR;
    model_.param.kernel_type = RBF;
    model_.param.gamma = gamma_;
    model_.param.C = C_;
    model_.param.p = epsilon_;
    model_.param.probability = probability_ ? 1 : 0;
    model_.nr_class = k_;
    model_.l = l_;
    model_.SV = sv_ptr_.data();
    model_.sv_coef = coef_ptr_.data();
    model_.rho = rho_.data();
    model_.probA = prob_a_.empty() ? nullptr : prob_a_.data();
    model_.probB = prob_b_.empty() ? nullptr : prob_b_.data();
    model_.sv_indices = nullptr;
    model_.label = label_.empty() ? nullptr : label_.data();
    model_.nSV = nsv_.empty() ? nullptr : nsv_.data();
    model_.free_sv = 0;  // never handed to libsvm's free functions
}

// The numbers of a libsvm model (trained or loaded), support vectors made dense over `dims`.
std::shared_ptr<LibsvmModel> LibsvmModel::copy_of(const svm_model& m, int dims) {
    auto owner = std::make_shared<LibsvmModel>();
    LibsvmModel& s = *owner;
    s.type_ = m.param.svm_type == EPSILON_SVR ? LibsvmType::epsilon_svr : LibsvmType::c_svc;
    s.d_ = dims;
    s.k_ = m.nr_class;
    s.l_ = m.l;
    s.C_ = m.param.C;
    s.gamma_ = m.param.gamma;
    s.epsilon_ = m.param.p;
    const std::size_t pairs = std::size_t(s.k_ * (s.k_ - 1) / 2);
    if (m.label) s.label_.assign(m.label, m.label + s.k_);
    if (m.nSV) s.nsv_.assign(m.nSV, m.nSV + s.k_);
    s.rho_.assign(m.rho, m.rho + pairs);
    s.probability_ = m.probA != nullptr && (s.type_ == LibsvmType::epsilon_svr || m.probB != nullptr);
    if (m.probA) s.prob_a_.assign(m.probA, m.probA + (s.type_ == LibsvmType::epsilon_svr ? 1 : pairs));
    if (m.probB && s.type_ == LibsvmType::c_svc) s.prob_b_.assign(m.probB, m.probB + pairs);
    s.coef_.assign(std::size_t(std::max(s.k_ - 1, 0)) * std::size_t(s.l_), 0.0);
    for (int r = 0; r + 1 < s.k_; ++r)
        for (int i = 0; i < s.l_; ++i) s.coef_[std::size_t(r) * std::size_t(s.l_) + std::size_t(i)] = m.sv_coef[r][i];
    s.sv_.assign(std::size_t(s.l_) * std::size_t(s.d_), 0.0);
    for (int i = 0; i < s.l_; ++i)
        for (const svm_node* n = m.SV[i]; n->index != -1; ++n)
            if (n->index >= 1 && n->index <= s.d_) s.sv_[std::size_t(i) * std::size_t(s.d_) + std::size_t(n->index - 1)] = n->value;
    return owner;
}

std::shared_ptr<const LibsvmModel> LibsvmModel::train(const std::vector<std::vector<double>>& X, const std::vector<double>& y,
                                                      const LibsvmTrainParams& params) {
    quiet_libsvm();
    if (X.empty() || X.size() != y.size() || X.front().empty())
        throw Error(ErrorCode::invalid_argument, "SVM training needs as many targets as rows, and some rows");
    std::vector<std::vector<svm_node>> rows;
    rows.reserve(X.size());
    for (const auto& x : X) {
        if (x.size() != X.front().size()) throw Error(ErrorCode::invalid_argument, "SVM training rows differ in length");
        rows.push_back(to_nodes(x));
    }
    std::vector<svm_node*> pointers;
    for (auto& r : rows) pointers.push_back(r.data());
    std::vector<double> targets = y;
    svm_problem problem{int(X.size()), targets.data(), pointers.data()};
    std::vector<int> weight_label = params.weight_label;
    std::vector<double> weight = params.weight;
    svm_parameter p{};
    p.svm_type = params.type == LibsvmType::c_svc ? C_SVC : EPSILON_SVR;
    p.kernel_type = RBF;
    p.gamma = params.gamma;
    p.C = params.C;
    p.p = params.epsilon;
    p.eps = 1e-3;
    p.cache_size = 100;
    p.shrinking = 1;
    p.probability = params.probability ? 1 : 0;
    p.nr_weight = int(std::min(weight.size(), weight_label.size()));
    p.weight_label = weight_label.empty() ? nullptr : weight_label.data();
    p.weight = weight.empty() ? nullptr : weight.data();
    if (const char* err = svm_check_parameter(&problem, &p)) throw Error(ErrorCode::invalid_argument, std::string("libsvm: ") + err);
    svm_model* m = svm_train(&problem, &p);
    if (!m) throw Error(ErrorCode::internal, "libsvm training failed");
    auto out = copy_of(*m, int(X.front().size()));
    out->probability_ = out->probability_ && params.probability;
    svm_free_and_destroy_model(&m);  // free_sv == 0: the support vectors (in `rows`) are not freed
    out->build();
    return out;
}

std::shared_ptr<const LibsvmModel> LibsvmModel::parse_libsvm_text(const std::string& text) {
    quiet_libsvm();
    TempFile tmp;
    {
        std::ofstream file(tmp.path, std::ios::binary);
        file << text;
        if (!file) throw Error(ErrorCode::io, "cannot write a temporary file for libsvm");
    }
    svm_model* m = nullptr;
    {
        std::lock_guard<std::mutex> lock(libsvm_io_mutex());
        m = svm_load_model(tmp.path.c_str());
    }
    if (!m) throw Error(ErrorCode::model, "SVM model: libsvm could not parse its part");
    if (m->param.kernel_type != RBF || (m->param.svm_type != C_SVC && m->param.svm_type != EPSILON_SVR) || m->l < 1) {
        svm_free_and_destroy_model(&m);
        throw Error(ErrorCode::model, "SVM model: not an RBF C-SVC or epsilon-SVR");
    }
    int dims = 0;
    for (int i = 0; i < m->l; ++i)
        for (const svm_node* n = m->SV[i]; n->index != -1; ++n) dims = std::max(dims, n->index);
    std::shared_ptr<LibsvmModel> out;
    try {
        out = copy_of(*m, dims);
    } catch (...) {
        svm_free_and_destroy_model(&m);
        throw;
    }
    svm_free_and_destroy_model(&m);
    out->build();
    return out;
}

std::string LibsvmModel::libsvm_text() const {
    TempFile tmp;
    bool saved = false;
    {
        std::lock_guard<std::mutex> lock(libsvm_io_mutex());
        saved = svm_save_model(tmp.path.c_str(), &model_) == 0;
    }
    if (!saved) throw Error(ErrorCode::io, "libsvm could not write its model");
    std::ifstream in(tmp.path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

double LibsvmModel::predict(const std::vector<double>& x) const {
    const auto nodes = to_nodes(x);
    return svm_predict(&model_, nodes.data());
}

std::vector<double> LibsvmModel::decision_values(const std::vector<double>& x) const {
    const auto nodes = to_nodes(x);
    std::vector<double> dec(std::size_t(std::max(k_ * (k_ - 1) / 2, 1)), 0.0);
    svm_predict_values(&model_, nodes.data(), dec.data());
    return dec;
}

std::vector<double> LibsvmModel::probabilities(const std::vector<double>& x) const {
    const auto nodes = to_nodes(x);
    std::vector<double> p(std::size_t(k_), 0.0);
    svm_predict_probability(&model_, nodes.data(), p.data());
    return p;
}

void LibsvmModel::save_svc(std::ostream& out) const {
    out << "svc v1 " << k_ << " " << l_ << " " << d_ << " C " << C_ << " gamma " << gamma_ << " probability " << int(probability_)
        << "\nlabel";
    for (int v : label_) out << " " << v;
    out << "\nnsv";
    for (int v : nsv_) out << " " << v;
    auto put = [&](const char* name, const std::vector<double>& v) {
        out << "\n" << name;
        for (double x : v) out << " " << x;
    };
    put("rho", rho_);
    if (probability_) {
        put("prob_a", prob_a_);
        put("prob_b", prob_b_);
    }
    put("coef", coef_);
    put("sv", sv_);
    out << "\nend svc\n";
}

std::shared_ptr<const LibsvmModel> LibsvmModel::load_svc(std::istream& in) {
    std::string w, v, wc, wg, wp;
    auto owner = std::make_shared<LibsvmModel>();
    LibsvmModel& s = *owner;
    int prob = 0;
    if (!(in >> w >> v) || w != "svc") throw svc_error("expected 'svc v1'");
    if (v != "v1") throw svc_error("svc version " + v + " is not supported");
    if (!(in >> s.k_ >> s.l_ >> s.d_ >> wc >> s.C_ >> wg >> s.gamma_ >> wp >> prob) || wc != "C" || wg != "gamma" || wp != "probability")
        throw svc_error("expected 'svc v1 K L D C .. gamma .. probability 0|1'");
    if (s.k_ < 1 || s.k_ > 100 || s.l_ < 1 || s.l_ > 10000000 || s.d_ < 1 || s.d_ > 10000 || !(s.gamma_ > 0))
        throw svc_error("bad svc sizes");
    s.probability_ = prob != 0;
    const std::size_t pairs = std::size_t(s.k_ * (s.k_ - 1) / 2);
    auto get_i = [&](const char* name, std::vector<int>& out_v, std::size_t n) {
        if (!(in >> w) || w != name) throw svc_error(std::string("expected '") + name + "'");
        out_v.resize(n);
        for (int& x : out_v)
            if (!(in >> x)) throw svc_error(std::string("short '") + name + "'");
    };
    auto get_d = [&](const char* name, std::vector<double>& out_v, std::size_t n) {
        if (!(in >> w) || w != name) throw svc_error(std::string("expected '") + name + "'");
        out_v.resize(n);
        for (double& x : out_v)
            if (!(in >> x) || !std::isfinite(x)) throw svc_error(std::string("short or bad '") + name + "'");
    };
    get_i("label", s.label_, std::size_t(s.k_));
    get_i("nsv", s.nsv_, std::size_t(s.k_));
    if (std::accumulate(s.nsv_.begin(), s.nsv_.end(), 0L) != long(s.l_)) throw svc_error("svc nsv does not add up to l");
    get_d("rho", s.rho_, pairs);
    if (s.probability_) {
        get_d("prob_a", s.prob_a_, pairs);
        get_d("prob_b", s.prob_b_, pairs);
    }
    get_d("coef", s.coef_, std::size_t(s.k_ - 1) * std::size_t(s.l_));
    get_d("sv", s.sv_, std::size_t(s.l_) * std::size_t(s.d_));
    if (!(in >> w >> v) || w != "end" || v != "svc") throw svc_error("expected 'end svc'");
    s.build();
    return owner;
}

}  // namespace detail
}  // namespace slface
