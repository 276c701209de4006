// One model per facial element (PCA + standardisation + naive Bayes or libsvm C-SVC), its
// training and evaluation. Contracts in slface/states/states.hpp.
//
// The C-SVC is src/core/libsvm.hpp's plain-number model, saved as its "svc v1" block: no
// temporary files and no svm_save_model / svm_load_model.
#include <algorithm>
#include <cmath>
#include <istream>
#include <map>
#include <memory>
#include <numeric>
#include <ostream>
#include <set>

#include "core/folds.hpp"
#include "core/libsvm.hpp"
#include "slface/states/states.hpp"

namespace slface {
inline namespace v1 {

namespace {

using detail::LibsvmModel;

Error model_error(const std::string& what) { return Error(ErrorCode::model, "state model: " + what); }

// A C-SVC on standardised PCA outputs; balance: each present class's C weighted by
// n / (present classes x n_class).
std::shared_ptr<const LibsvmModel> train_svc(const std::vector<std::vector<double>>& X, const std::vector<int>& y, int classes,
                                             double C, double gamma, bool probability, bool balance) {
    detail::LibsvmTrainParams p;
    p.type = detail::LibsvmType::c_svc;
    p.C = C;
    p.gamma = gamma;
    p.probability = probability;
    if (balance) {
        std::vector<double> count(std::size_t(classes), 0.0);
        for (int v : y) count[std::size_t(v)] += 1.0;
        int present = 0;
        for (double c : count) present += c > 0;
        for (int c = 0; c < classes; ++c)
            if (count[std::size_t(c)] > 0) {
                p.weight_label.push_back(c);
                p.weight.push_back(double(X.size()) / (double(present) * count[std::size_t(c)]));
            }
    }
    return LibsvmModel::train(X, std::vector<double>(y.begin(), y.end()), p);
}

// With probabilities: the most probable state and its probability. Without: libsvm's
// one-against-one vote, confidence 1 / (1 + exp(-m)), m the winner's smallest decision value
// against another class.
StatePrediction svc_predict(const LibsvmModel& svc, const std::vector<double>& x) {
    const int k = svc.classes();
    const auto& label = svc.labels();
    if (k == 1) return {label[0], 1.0};
    if (svc.probability()) {
        const std::vector<double> p = svc.probabilities(x);
        std::size_t best = 0;
        for (std::size_t i = 1; i < p.size(); ++i)
            if (p[i] > p[best]) best = i;
        return {label[best], std::clamp(p[best], 0.0, 1.0)};
    }
    const std::vector<double> dec = svc.decision_values(x);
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
    std::shared_ptr<const LibsvmModel> svc;  // immutable, shared by moved-from copies

    std::vector<double> project(const std::vector<double>& raw) const {
        auto z = pca.transform(raw);
        for (std::size_t i = 0; i < z.size(); ++i) z[i] = (z[i] - mean[i]) / scale[i];
        return z;
    }
    StatePrediction classify(const std::vector<double>& z) const {
        return kind == ClassifierKind::svm ? svc_predict(*svc, z) : nb.predict(z);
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
    if (impl_->kind == ClassifierKind::svm) impl_->svc->save_svc(out);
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
        impl->svc = LibsvmModel::load_svc(in);
        if (impl->svc->dimensions() != int(k)) throw model_error("SVM input size differs from the PCA size");
        for (int lab : impl->svc->labels())
            if (lab < 0 || lab >= states) throw model_error("SVM label outside the label set");
        impl->svm_options.C = impl->svc->C();
        impl->svm_options.gamma = impl->svc->gamma();
        impl->svm_options.probability = impl->svc->probability();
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
        impl->svc = train_svc(Z, p.y, states, C, gamma, probability, options.svm.balance_classes);
    } else {
        impl->nb = GaussianNaiveBayes::fit(Z, p.y, states, options.naive_bayes);
    }
    return impl;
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
        const auto fold = detail::assign_folds(p.group.size(), folds, p.group, 1);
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
    std::vector<int> group(samples.size());
    for (std::size_t i = 0; i < samples.size(); ++i) group[i] = samples[i].group;
    const std::vector<int> fold = detail::assign_folds(samples.size(), 0, group);  // one per group, ascending
    const int folds = fold.empty() ? 0 : *std::max_element(fold.begin(), fold.end()) + 1;
    std::vector<GroupEvaluation> out;
    const int states = state_count(element, options.labels);
    for (int f = 0; f < folds; ++f) {
        std::vector<StateSample> train, test;
        for (std::size_t i = 0; i < samples.size(); ++i) (fold[i] == f ? test : train).push_back(samples[i]);
        const int g = test.front().group;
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

}  // namespace v1
}  // namespace slface
