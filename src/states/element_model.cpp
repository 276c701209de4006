// One model per facial element (PCA + standardisation + naive Bayes or libsvm C-SVC), its
// training and evaluation, and the saved set of them. Contracts in slface/states.hpp.
//
// The SVM is libsvm's, but its model is kept and saved here as plain numbers (support vectors,
// coefficients, rho, Platt parameters) and an svm_model struct is pointed at them for
// prediction: no temporary files and no svm_save_model / svm_load_model (whose setlocale
// calls are not thread-safe, see src/core/svm_model.cpp) are needed.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <istream>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <ostream>
#include <random>
#include <set>
#include <sstream>

#include <libsvm/svm.h>

#include "core/libsvm_quiet.hpp"

#include "core/atomic_file.hpp"
#include "slface/states/states.hpp"

namespace slface {
inline namespace v1 {

namespace {

using detail::quiet_libsvm;

Error model_error(const std::string& what) { return Error(ErrorCode::model, "state model: " + what); }

// A trained C-SVC as plain numbers, with a libsvm svm_model pointed at them.
struct Svc {
    int d = 0, k = 0, l = 0;
    double C = 1.0, gamma = 1.0;
    bool probability = false;
    std::vector<int> label, nsv;
    std::vector<double> rho, prob_a, prob_b, coef, sv;  // coef: (k-1) rows of l; sv: l rows of d

    std::vector<svm_node> nodes;
    std::vector<svm_node*> sv_ptr;
    std::vector<double*> coef_ptr;
    svm_model model{};

    void build() {
        nodes.assign(std::size_t(l) * std::size_t(d + 1), svm_node{-1, 0.0});
        sv_ptr.resize(std::size_t(l));
        for (int i = 0; i < l; ++i) {
            svm_node* row = nodes.data() + std::size_t(i) * std::size_t(d + 1);
            for (int j = 0; j < d; ++j) row[j] = {j + 1, sv[std::size_t(i * d + j)]};
            row[d] = {-1, 0.0};
            sv_ptr[std::size_t(i)] = row;
        }
        coef_ptr.resize(std::size_t(std::max(k - 1, 0)));
        for (int r = 0; r + 1 < k; ++r) coef_ptr[std::size_t(r)] = coef.data() + std::size_t(r) * std::size_t(l);
        model = svm_model{};
        model.param.svm_type = C_SVC;
        model.param.kernel_type = RBF;
        model.param.gamma = gamma;
        model.param.C = C;
        model.param.probability = probability ? 1 : 0;
        model.nr_class = k;
        model.l = l;
        model.SV = sv_ptr.data();
        model.sv_coef = coef_ptr.data();
        model.rho = rho.data();
        model.probA = probability ? prob_a.data() : nullptr;
        model.probB = probability ? prob_b.data() : nullptr;
        model.sv_indices = nullptr;
        model.label = label.data();
        model.nSV = nsv.data();
        model.free_sv = 0;  // never handed to libsvm's free functions
    }

    Svc() = default;
    Svc(const Svc&) = delete;  // `model` points into this object
    Svc& operator=(const Svc&) = delete;

    static std::shared_ptr<const Svc> train(const std::vector<std::vector<double>>& X, const std::vector<int>& y, int classes, double C, double gamma,
                     bool probability, bool balance) {
        quiet_libsvm();
        auto owner = std::make_shared<Svc>();
        Svc& s = *owner;
        s.d = int(X.front().size());
        s.C = C;
        s.gamma = gamma;
        std::vector<std::vector<svm_node>> rows;
        rows.reserve(X.size());
        for (const auto& x : X) {
            std::vector<svm_node> r(x.size() + 1);
            for (std::size_t j = 0; j < x.size(); ++j) r[j] = {int(j + 1), x[j]};
            r.back() = {-1, 0.0};
            rows.push_back(std::move(r));
        }
        std::vector<svm_node*> ptr;
        for (auto& r : rows) ptr.push_back(r.data());
        std::vector<double> targets(y.begin(), y.end());
        svm_problem problem{int(X.size()), targets.data(), ptr.data()};
        std::vector<int> weight_label;
        std::vector<double> weight;
        if (balance) {
            std::vector<double> count(std::size_t(classes), 0.0);
            for (int v : y) count[std::size_t(v)] += 1.0;
            int present = 0;
            for (double c : count) present += c > 0;
            for (int c = 0; c < classes; ++c)
                if (count[std::size_t(c)] > 0) {
                    weight_label.push_back(c);
                    weight.push_back(double(X.size()) / (double(present) * count[std::size_t(c)]));
                }
        }
        svm_parameter p{};
        p.svm_type = C_SVC;
        p.kernel_type = RBF;
        p.gamma = gamma;
        p.C = C;
        p.eps = 1e-3;
        p.cache_size = 100;
        p.shrinking = 1;
        p.probability = probability ? 1 : 0;
        p.nr_weight = int(weight.size());
        p.weight_label = weight_label.empty() ? nullptr : weight_label.data();
        p.weight = weight.empty() ? nullptr : weight.data();
        if (const char* err = svm_check_parameter(&problem, &p)) throw Error(ErrorCode::invalid_argument, std::string("libsvm: ") + err);
        svm_model* m = svm_train(&problem, &p);
        if (!m) throw Error(ErrorCode::internal, "libsvm training failed");
        s.k = m->nr_class;
        s.l = m->l;
        s.label.assign(m->label, m->label + s.k);
        s.nsv.assign(m->nSV, m->nSV + s.k);
        const int pairs = s.k * (s.k - 1) / 2;
        s.rho.assign(m->rho, m->rho + pairs);
        s.probability = probability && m->probA && m->probB;
        if (s.probability) {
            s.prob_a.assign(m->probA, m->probA + pairs);
            s.prob_b.assign(m->probB, m->probB + pairs);
        }
        s.coef.assign(std::size_t(std::max(s.k - 1, 0)) * std::size_t(s.l), 0.0);
        for (int r = 0; r + 1 < s.k; ++r)
            for (int i = 0; i < s.l; ++i) s.coef[std::size_t(r * s.l + i)] = m->sv_coef[r][i];
        s.sv.assign(std::size_t(s.l) * std::size_t(s.d), 0.0);
        for (int i = 0; i < s.l; ++i)
            for (const svm_node* n = m->SV[i]; n->index != -1; ++n)
                if (n->index >= 1 && n->index <= s.d) s.sv[std::size_t(i * s.d + n->index - 1)] = n->value;
        svm_free_and_destroy_model(&m);  // free_sv == 0: the support vectors (in `rows`) are not freed
        s.build();
        return owner;
    }

    StatePrediction predict(const std::vector<double>& x) const {
        std::vector<svm_node> nodes_x(x.size() + 1);
        for (std::size_t j = 0; j < x.size(); ++j) nodes_x[j] = {int(j + 1), x[j]};
        nodes_x.back() = {-1, 0.0};
        if (k == 1) return {label[0], 1.0};
        if (probability) {
            std::vector<double> p(std::size_t(k), 0.0);
            svm_predict_probability(&model, nodes_x.data(), p.data());
            std::size_t best = 0;
            for (std::size_t i = 1; i < p.size(); ++i)
                if (p[i] > p[best]) best = i;
            return {label[best], std::clamp(p[best], 0.0, 1.0)};
        }
        std::vector<double> dec(std::size_t(k * (k - 1) / 2), 0.0);
        svm_predict_values(&model, nodes_x.data(), dec.data());
        std::vector<int> votes(std::size_t(k), 0);
        std::size_t p = 0;
        for (int i = 0; i < k; ++i)
            for (int j = i + 1; j < k; ++j, ++p) ++votes[std::size_t(dec[p] > 0 ? i : j)];
        int win = 0;
        for (int i = 1; i < k; ++i)
            if (votes[std::size_t(i)] > votes[std::size_t(win)]) win = i;
        double margin = std::numeric_limits<double>::infinity();
        p = 0;
        for (int i = 0; i < k; ++i)
            for (int j = i + 1; j < k; ++j, ++p) {
                if (i == win) margin = std::min(margin, dec[p]);
                else if (j == win) margin = std::min(margin, -dec[p]);
            }
        return {label[std::size_t(win)], 1.0 / (1.0 + std::exp(-margin))};
    }

    void save(std::ostream& out) const {
        out << "svc v1 " << k << " " << l << " " << d << " C " << C << " gamma " << gamma << " probability " << int(probability)
            << "\nlabel";
        for (int v : label) out << " " << v;
        out << "\nnsv";
        for (int v : nsv) out << " " << v;
        auto put = [&](const char* name, const std::vector<double>& v) {
            out << "\n" << name;
            for (double x : v) out << " " << x;
        };
        put("rho", rho);
        if (probability) {
            put("prob_a", prob_a);
            put("prob_b", prob_b);
        }
        put("coef", coef);
        put("sv", sv);
        out << "\nend svc\n";
    }

    static std::shared_ptr<const Svc> load(std::istream& in) {
        std::string w, v, wc, wg, wp;
        auto owner = std::make_shared<Svc>();
        Svc& s = *owner;
        int prob = 0;
        if (!(in >> w >> v) || w != "svc") throw model_error("expected 'svc v1'");
        if (v != "v1") throw model_error("svc version " + v + " is not supported");
        if (!(in >> s.k >> s.l >> s.d >> wc >> s.C >> wg >> s.gamma >> wp >> prob) || wc != "C" || wg != "gamma" ||
            wp != "probability")
            throw model_error("expected 'svc v1 K L D C .. gamma .. probability 0|1'");
        if (s.k < 1 || s.k > 100 || s.l < 1 || s.l > 10000000 || s.d < 1 || s.d > 10000 || !(s.gamma > 0))
            throw model_error("bad svc sizes");
        s.probability = prob != 0;
        const std::size_t pairs = std::size_t(s.k * (s.k - 1) / 2);
        auto get_i = [&](const char* name, std::vector<int>& out_v, std::size_t n) {
            if (!(in >> w) || w != name) throw model_error(std::string("expected '") + name + "'");
            out_v.resize(n);
            for (int& x : out_v)
                if (!(in >> x)) throw model_error(std::string("short '") + name + "'");
        };
        auto get_d = [&](const char* name, std::vector<double>& out_v, std::size_t n) {
            if (!(in >> w) || w != name) throw model_error(std::string("expected '") + name + "'");
            out_v.resize(n);
            for (double& x : out_v)
                if (!(in >> x) || !std::isfinite(x)) throw model_error(std::string("short or bad '") + name + "'");
        };
        get_i("label", s.label, std::size_t(s.k));
        get_i("nsv", s.nsv, std::size_t(s.k));
        if (std::accumulate(s.nsv.begin(), s.nsv.end(), 0) != s.l) throw model_error("svc nsv does not add up to l");
        get_d("rho", s.rho, pairs);
        if (s.probability) {
            get_d("prob_a", s.prob_a, pairs);
            get_d("prob_b", s.prob_b, pairs);
        }
        get_d("coef", s.coef, std::size_t(s.k - 1) * std::size_t(s.l));
        get_d("sv", s.sv, std::size_t(s.l) * std::size_t(s.d));
        if (!(in >> w >> v) || w != "end" || v != "svc") throw model_error("expected 'end svc'");
        s.build();
        return owner;
    }
};

const char* baseline_method_name(BaselineMethod m) {
    switch (m) {
        case BaselineMethod::none: return "none";
        case BaselineMethod::first_frames_mean: return "first_frames_mean";
        case BaselineMethod::median: return "median";
    }
    return "none";
}

}  // namespace

const char* classifier_name(ClassifierKind kind) { return kind == ClassifierKind::svm ? "svm" : "nb"; }

std::optional<ClassifierKind> parse_classifier(const std::string& name) {
    if (name == "nb" || name == "naive_bayes") return ClassifierKind::naive_bayes;
    if (name == "svm") return ClassifierKind::svm;
    return std::nullopt;
}

struct ElementModel::Impl {
    FacialElement element = FacialElement::eyebrow;
    LabelSet labels = LabelSet::progressive;
    ClassifierKind kind = ClassifierKind::naive_bayes;
    SvmClassifierOptions svm_options;
    Pca pca;
    std::vector<double> mean, scale;  // standardisation of the PCA outputs
    GaussianNaiveBayes nb;
    std::shared_ptr<const Svc> svc;  // immutable, shared by moved-from copies

    std::vector<double> project(const std::vector<double>& raw) const {
        auto z = pca.transform(raw);
        for (std::size_t i = 0; i < z.size(); ++i) z[i] = (z[i] - mean[i]) / scale[i];
        return z;
    }
    StatePrediction classify(const std::vector<double>& z) const {
        return kind == ClassifierKind::svm ? svc->predict(z) : nb.predict(z);
    }
};

ElementModel::ElementModel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ElementModel::ElementModel(ElementModel&&) noexcept = default;
ElementModel& ElementModel::operator=(ElementModel&&) noexcept = default;
ElementModel::~ElementModel() = default;

FacialElement ElementModel::element() const { return impl_->element; }
LabelSet ElementModel::labels() const { return impl_->labels; }
ClassifierKind ElementModel::classifier() const { return impl_->kind; }
int ElementModel::pca_components() const { return impl_->pca.components(); }
const SvmClassifierOptions& ElementModel::svm_options() const { return impl_->svm_options; }

StatePrediction ElementModel::predict(const std::vector<double>& raw) const {
    const std::size_t want = element_feature_indices(impl_->element).size();
    if (raw.size() != want)
        throw Error(ErrorCode::invalid_argument, std::string(element_name(impl_->element)) + " model expects " +
                                                     std::to_string(want) + " features, got " + std::to_string(raw.size()));
    for (double v : raw)
        if (!std::isfinite(v)) return {};
    return impl_->classify(impl_->project(raw));
}

StatePrediction ElementModel::predict(const FacialFeatures& features) const {
    const auto raw = element_features(features, impl_->element);
    if (!raw) return {};
    return predict(*raw);
}

void ElementModel::save(std::ostream& out) const {
    const auto old = out.precision(17);
    const auto& idx = element_feature_indices(impl_->element);
    out << "element_model v1 " << element_name(impl_->element) << " " << label_set_name(impl_->labels) << " "
        << classifier_name(impl_->kind) << "\nfeatures " << idx.size();
    for (int f : idx) out << " " << feature_name(f);
    out << "\n";
    impl_->pca.save(out);
    out << "standardise";
    for (double v : impl_->mean) out << " " << v;
    out << " scale";
    for (double v : impl_->scale) out << " " << v;
    out << "\n";
    if (impl_->kind == ClassifierKind::svm) impl_->svc->save(out);
    else impl_->nb.save(out);
    out << "end element_model\n";
    out.precision(old);
}

ElementModel ElementModel::load(std::istream& in) {
    auto impl = std::make_unique<Impl>();
    std::string w, v, element, labels, kind;
    if (!(in >> w >> v) || w != "element_model") throw model_error("expected 'element_model v1'");
    if (v != "v1") throw model_error("element_model version " + v + " is not supported (this library reads v1)");
    if (!(in >> element >> labels >> kind)) throw model_error("expected 'element_model v1 ELEMENT LABELS CLASSIFIER'");
    const auto e = parse_element(element);
    const auto l = parse_label_set(labels);
    const auto c = parse_classifier(kind);
    if (!e || !l || !c) throw model_error("unknown element, label set or classifier in '" + element + " " + labels + " " + kind + "'");
    impl->element = *e;
    impl->labels = *l;
    impl->kind = *c;
    std::size_t n = 0;
    if (!(in >> w >> n) || w != "features") throw model_error("expected 'features N ...'");
    const auto& idx = element_feature_indices(*e);
    if (n != idx.size()) throw model_error("the model was trained on " + std::to_string(n) + " features, this library uses " +
                                           std::to_string(idx.size()));
    for (std::size_t i = 0; i < n; ++i)
        if (!(in >> w) || w != feature_name(idx[i]))
            throw model_error("feature " + std::to_string(i) + " is '" + w + "', this library uses '" + feature_name(idx[i]) + "'");
    impl->pca = Pca::load(in);
    if (impl->pca.input_dims() != int(n)) throw model_error("PCA input size differs from the feature count");
    const std::size_t k = std::size_t(impl->pca.components());
    if (!(in >> w) || w != "standardise") throw model_error("expected 'standardise'");
    impl->mean.resize(k);
    impl->scale.resize(k);
    for (double& x : impl->mean)
        if (!(in >> x)) throw model_error("short 'standardise'");
    if (!(in >> w) || w != "scale") throw model_error("expected 'scale'");
    for (double& x : impl->scale)
        if (!(in >> x) || !(x > 0)) throw model_error("short or bad 'scale'");
    const int states = state_count(*e, *l);
    if (*c == ClassifierKind::svm) {
        impl->svc = Svc::load(in);
        if (impl->svc->d != int(k)) throw model_error("SVM input size differs from the PCA size");
        for (int lab : impl->svc->label)
            if (lab < 0 || lab >= states) throw model_error("SVM label outside the label set");
        impl->svm_options.C = impl->svc->C;
        impl->svm_options.gamma = impl->svc->gamma;
        impl->svm_options.probability = impl->svc->probability;
    } else {
        impl->nb = GaussianNaiveBayes::load(in);
        if (impl->nb.dimensions() != int(k) || impl->nb.classes() != states)
            throw model_error("naive Bayes sizes differ from the PCA size or the label set");
    }
    if (!(in >> w >> v) || w != "end" || v != "element_model") throw model_error("expected 'end element_model'");
    return ElementModel(std::move(impl));
}

namespace {

struct Prepared {
    std::vector<std::vector<double>> X;
    std::vector<int> y, group;
};

// Checks and keeps the known samples; throws Error(invalid_argument) saying what is wrong.
Prepared prepare(const std::vector<StateSample>& samples, FacialElement element, LabelSet labels) {
    const std::size_t d = element_feature_indices(element).size();
    const int states = state_count(element, labels);
    Prepared p;
    std::set<int> distinct;
    for (const auto& s : samples) {
        if (s.state == unknown_state) continue;
        if (s.state < 0 || s.state >= states)
            throw Error(ErrorCode::invalid_argument, "state " + std::to_string(s.state) + " is not a " + label_set_name(labels) +
                                                         " " + element_name(element) + " state");
        if (s.features.size() != d)
            throw Error(ErrorCode::invalid_argument, std::string(element_name(element)) + " samples need " + std::to_string(d) +
                                                         " features, one has " + std::to_string(s.features.size()));
        for (double v : s.features)
            if (!std::isfinite(v)) throw Error(ErrorCode::invalid_argument, "a training sample has a non-finite feature");
        p.X.push_back(s.features);
        p.y.push_back(s.state);
        p.group.push_back(s.group);
        distinct.insert(s.state);
    }
    if (p.X.size() < 2)
        throw Error(ErrorCode::invalid_argument, std::string("training the ") + element_name(element) +
                                                     " model needs at least 2 samples with a known state, got " +
                                                     std::to_string(p.X.size()));
    if (distinct.size() < 2)
        throw Error(ErrorCode::invalid_argument, std::string("training the ") + element_name(element) +
                                                     " model needs at least 2 different states, all samples are '" +
                                                     state_name(element, labels, *distinct.begin()) + "'");
    return p;
}

std::unique_ptr<ElementModel::Impl> fit_impl(const Prepared& p, FacialElement element, const ElementModelOptions& options,
                                             double C, double gamma, bool probability) {
    auto impl = std::make_unique<ElementModel::Impl>();
    impl->element = element;
    impl->labels = options.labels;
    impl->kind = options.classifier;
    const int d = int(p.X.front().size());
    int k = options.pca_components > 0 ? options.pca_components : default_pca_components(element);
    k = std::min(k, d);
    impl->pca = Pca::fit(p.X, k, options.pca_standardise, options.pca_whiten);
    std::vector<std::vector<double>> Z;
    Z.reserve(p.X.size());
    for (const auto& x : p.X) Z.push_back(impl->pca.transform(x));
    impl->mean.assign(std::size_t(k), 0.0);
    impl->scale.assign(std::size_t(k), 0.0);
    for (const auto& z : Z)
        for (int j = 0; j < k; ++j) impl->mean[std::size_t(j)] += z[std::size_t(j)] / double(Z.size());
    for (const auto& z : Z)
        for (int j = 0; j < k; ++j) {
            const double e = z[std::size_t(j)] - impl->mean[std::size_t(j)];
            impl->scale[std::size_t(j)] += e * e / double(Z.size());
        }
    for (double& s : impl->scale) s = s > 1e-24 ? std::sqrt(s) : 1.0;
    for (auto& z : Z)
        for (int j = 0; j < k; ++j) z[std::size_t(j)] = (z[std::size_t(j)] - impl->mean[std::size_t(j)]) / impl->scale[std::size_t(j)];
    const int states = state_count(element, options.labels);
    if (options.classifier == ClassifierKind::svm) {
        impl->svm_options = options.svm;
        impl->svm_options.C = C;
        impl->svm_options.gamma = gamma;
        impl->svm_options.probability = probability;
        impl->svm_options.grid_search = false;
        impl->svc = Svc::train(Z, p.y, states, C, gamma, probability, options.svm.balance_classes);
    } else {
        impl->nb = GaussianNaiveBayes::fit(Z, p.y, states, options.naive_bayes);
    }
    return impl;
}

// Fold of each row: by group when there are at least `k` groups, else shuffled rows.
std::vector<int> make_folds(const std::vector<int>& groups, int k, unsigned seed) {
    std::vector<int> distinct(groups);
    std::sort(distinct.begin(), distinct.end());
    distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
    std::vector<int> fold(groups.size());
    if (int(distinct.size()) >= k) {
        std::map<int, int> gf;
        for (std::size_t i = 0; i < distinct.size(); ++i) gf[distinct[i]] = int(i) % k;
        for (std::size_t i = 0; i < groups.size(); ++i) fold[i] = gf[groups[i]];
    } else {
        std::vector<std::size_t> order(groups.size());
        std::iota(order.begin(), order.end(), 0);
        std::shuffle(order.begin(), order.end(), std::mt19937(seed));
        for (std::size_t i = 0; i < order.size(); ++i) fold[order[i]] = int(i) % k;
    }
    return fold;
}

}  // namespace

ElementModel train_element_model(const std::vector<StateSample>& samples, FacialElement element, const ElementModelOptions& options) {
    const Prepared p = prepare(samples, element, options.labels);
    const int d = int(p.X.front().size());
    const int k = std::min(options.pca_components > 0 ? options.pca_components : default_pca_components(element), d);
    double C = options.svm.C;
    double gamma = options.svm.gamma > 0 ? options.svm.gamma : 1.0 / double(k);
    if (options.classifier == ClassifierKind::svm && options.svm.grid_search) {
        const int folds = std::max(2, options.svm.grid_folds);
        const auto fold = make_folds(p.group, folds, 1);
        double best = -2.0;
        for (double c : options.svm.grid_C)
            for (double g : options.svm.grid_gamma_times_dims) {
                ConfusionMatrix pooled(state_count(element, options.labels));
                for (int f = 0; f < folds; ++f) {
                    Prepared tr, te;
                    for (std::size_t i = 0; i < p.X.size(); ++i) {
                        Prepared& dst = fold[i] == f ? te : tr;
                        dst.X.push_back(p.X[i]);
                        dst.y.push_back(p.y[i]);
                        dst.group.push_back(p.group[i]);
                    }
                    if (te.X.empty() || tr.X.size() < 2 ||
                        std::set<int>(tr.y.begin(), tr.y.end()).size() < 2)
                        continue;
                    const ElementModel m(fit_impl(tr, element, options, c, g / double(k), false));
                    for (std::size_t i = 0; i < te.X.size(); ++i) pooled.add(te.y[i], m.predict(te.X[i]).state);
                }
                const double score = pooled.mcc();
                if (score > best) {
                    best = score;
                    C = c;
                    gamma = g / double(k);
                }
            }
    }
    return ElementModel(fit_impl(p, element, options, C, gamma, options.svm.probability));
}

ConfusionMatrix evaluate_element_model(const ElementModel& model, const std::vector<StateSample>& samples, int median_window) {
    ConfusionMatrix cm(state_count(model.element(), model.labels()));
    std::map<int, std::vector<const StateSample*>> by_group;
    for (const auto& s : samples) by_group[s.group].push_back(&s);
    for (auto& [group, list] : by_group) {
        (void)group;
        const bool numbered = std::all_of(list.begin(), list.end(), [](const StateSample* s) { return s->frame >= 0; });
        if (numbered)
            std::stable_sort(list.begin(), list.end(), [](const StateSample* a, const StateSample* b) { return a->frame < b->frame; });
        // The group's sequence of frames, with unknown frames where a frame number is missing.
        std::vector<StatePrediction> pred;
        std::vector<int> truth;
        int next = numbered && !list.empty() ? list.front()->frame : 0;
        for (const StateSample* s : list) {
            if (numbered) {
                if (s->frame < next) continue;  // a repeated frame number: the first is kept
                for (; next < s->frame; ++next) {
                    pred.push_back({});
                    truth.push_back(unknown_state);
                }
                next = s->frame + 1;
            }
            bool finite = s->features.size() == element_feature_indices(model.element()).size();
            for (double v : s->features) finite = finite && std::isfinite(v);
            pred.push_back(finite ? model.predict(s->features) : StatePrediction{});
            truth.push_back(s->state);
        }
        const auto filtered = median_filter_states(pred, median_window);
        for (std::size_t i = 0; i < filtered.size(); ++i)
            if (truth[i] != unknown_state || filtered[i].known()) cm.add(truth[i], filtered[i].state);
    }
    return cm;
}

std::vector<GroupEvaluation> leave_one_group_out(const std::vector<StateSample>& samples, FacialElement element,
                                                 const ElementModelOptions& options, int median_window) {
    std::set<int> groups;
    for (const auto& s : samples) groups.insert(s.group);
    std::vector<GroupEvaluation> out;
    const int states = state_count(element, options.labels);
    for (int g : groups) {
        std::vector<StateSample> train, test;
        for (const auto& s : samples) (s.group == g ? test : train).push_back(s);
        GroupEvaluation e;
        e.group = g;
        e.confusion = ConfusionMatrix(states);
        for (const auto& s : test) e.frames += s.state != unknown_state;
        try {
            const ElementModel m = train_element_model(train, element, options);
            e.confusion = evaluate_element_model(m, test, median_window);
            e.mcc = e.confusion.mcc();
        } catch (const Error& err) {
            if (err.code() != ErrorCode::invalid_argument) throw;
            e.note = err.what();
        }
        out.push_back(std::move(e));
    }
    return out;
}

StateModelSet::StateModelSet() = default;
StateModelSet::StateModelSet(StateModelSet&&) noexcept = default;
StateModelSet& StateModelSet::operator=(StateModelSet&&) noexcept = default;
StateModelSet::~StateModelSet() = default;

const BaselineOptions& StateModelSet::baseline() const { return baseline_; }
void StateModelSet::set_baseline(const BaselineOptions& options) { baseline_ = options; }
void StateModelSet::set(ElementModel model) {
    const int e = int(model.element());
    models_[std::size_t(e)] = std::make_unique<ElementModel>(std::move(model));
}
const ElementModel* StateModelSet::get(FacialElement element) const {
    const int e = int(element);
    return e >= 0 && e < facial_element_count ? models_[std::size_t(e)].get() : nullptr;
}

std::array<StatePrediction, facial_element_count> StateModelSet::predict(const FacialFeatures& features) const {
    std::array<StatePrediction, facial_element_count> out{};
    for (int e = 0; e < facial_element_count; ++e)
        if (models_[std::size_t(e)]) out[std::size_t(e)] = models_[std::size_t(e)]->predict(features);
    return out;
}

void StateModelSet::save(std::ostream& out) const {
    int n = 0;
    for (const auto& m : models_) n += m != nullptr;
    out << "slface-states v1\nbaseline " << baseline_method_name(baseline_.method) << " " << baseline_.frames;
    if (baseline_.scale_eyes) out << " scale_eyes";
    if (baseline_.scale_mouth) out << " scale_mouth";
    out << "\nelements " << n << "\n";
    for (const auto& m : models_)
        if (m) m->save(out);
    out << "end slface-states\n";
}

StateModelSet StateModelSet::load(std::istream& in) {
    std::string w, v, method;
    StateModelSet set;
    if (!(in >> w >> v) || w != "slface-states") throw model_error("expected 'slface-states v1' (not a state model file)");
    if (v != "v1") throw model_error("version " + v + " is not supported (this library reads v1)");
    int frames = 0, n = 0;
    if (!(in >> w >> method >> frames) || w != "baseline") throw model_error("expected 'baseline METHOD FRAMES'");
    if (method == "none") set.baseline_.method = BaselineMethod::none;
    else if (method == "first_frames_mean") set.baseline_.method = BaselineMethod::first_frames_mean;
    else if (method == "median") set.baseline_.method = BaselineMethod::median;
    else throw model_error("unknown baseline method '" + method + "'");
    if (frames < 0 || (set.baseline_.method == BaselineMethod::first_frames_mean && frames < 1))
        throw model_error("bad baseline frame count");
    set.baseline_.frames = frames;
    if (!(in >> w)) throw model_error("expected 'elements N' (0..4)");
    for (int k = 0; k < 2 && (w == "scale_eyes" || w == "scale_mouth"); ++k) {
        (w == "scale_eyes" ? set.baseline_.scale_eyes : set.baseline_.scale_mouth) = true;
        if (!(in >> w)) throw model_error("expected 'elements N' (0..4)");
    }
    if (!(in >> n) || w != "elements" || n < 0 || n > facial_element_count) throw model_error("expected 'elements N' (0..4)");
    for (int i = 0; i < n; ++i) {
        ElementModel m = ElementModel::load(in);
        if (set.get(m.element())) throw model_error(std::string("two models for ") + element_name(m.element()));
        set.set(std::move(m));
    }
    if (!(in >> w >> v) || w != "end" || v != "slface-states") throw model_error("expected 'end slface-states'");
    return set;
}

void StateModelSet::save(const std::string& path) const {
    std::ostringstream text;
    save(text);
    detail::AtomicFileWriter out(path, /*overwrite=*/true);
    out.write(text.str());
    out.commit();
}

StateModelSet StateModelSet::load(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(ErrorCode::io, "cannot read " + path);
    try {
        return load(in);
    } catch (const Error& e) {
        if (e.code() == ErrorCode::model) throw Error(ErrorCode::model, path + ": " + e.what());
        throw;
    }
}

}  // namespace v1
}  // namespace slface
