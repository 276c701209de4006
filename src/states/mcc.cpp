// Label sets of Table 4, the median filter over state sequences and the multiclass MCC.
// Contracts in slface/states.hpp.
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "slface/states/states.hpp"

namespace slface {
inline namespace v1 {

namespace {

const std::vector<const char*>& names(FacialElement element, LabelSet labels) {
    static const std::vector<const char*> p_brow = {"down", "neutral", "raised"};
    static const std::vector<const char*> p_eye = {"closed", "squint", "open", "wide"};
    static const std::vector<const char*> p_vm = {"closed", "open", "wide"};
    static const std::vector<const char*> p_hm = {"relaxed", "narrow", "wide"};
    static const std::vector<const char*> a_brow = {"neutral", "shifted"};
    static const std::vector<const char*> a_eye = {"closed", "open"};
    static const std::vector<const char*> a_vm = {"closed", "open"};
    static const std::vector<const char*> a_hm = {"neutral", "shifted"};
    static const std::vector<const char*> none;
    const bool prog = labels == LabelSet::progressive;
    switch (element) {
        case FacialElement::eyebrow: return prog ? p_brow : a_brow;
        case FacialElement::eye: return prog ? p_eye : a_eye;
        case FacialElement::vertical_mouth: return prog ? p_vm : a_vm;
        case FacialElement::horizontal_mouth: return prog ? p_hm : a_hm;
    }
    return none;
}

}  // namespace

const char* label_set_name(LabelSet labels) { return labels == LabelSet::progressive ? "progressive" : "absolute"; }

std::optional<LabelSet> parse_label_set(const std::string& name) {
    if (name == "progressive") return LabelSet::progressive;
    if (name == "absolute") return LabelSet::absolute;
    return std::nullopt;
}

int state_count(FacialElement element, LabelSet labels) { return int(names(element, labels).size()); }

const char* state_name(FacialElement element, LabelSet labels, int state) {
    if (state == unknown_state) return "unknown";
    const auto& n = names(element, labels);
    return state >= 0 && state < int(n.size()) ? n[std::size_t(state)] : "?";
}

std::optional<int> parse_state(FacialElement element, LabelSet labels, const std::string& name) {
    if (name == "unknown") return unknown_state;
    const auto& n = names(element, labels);
    for (std::size_t i = 0; i < n.size(); ++i)
        if (name == n[i]) return int(i);
    return std::nullopt;
}

int absolute_state(FacialElement element, int progressive) {
    if (progressive == unknown_state) return unknown_state;
    if (progressive < 0 || progressive >= state_count(element, LabelSet::progressive))
        throw Error(ErrorCode::invalid_argument, std::string("no progressive ") + element_name(element) + " state " +
                                                     std::to_string(progressive));
    switch (element) {
        case FacialElement::eyebrow: return progressive == 1 ? 0 : 1;
        case FacialElement::eye: return progressive == 0 ? 0 : 1;
        case FacialElement::vertical_mouth: return progressive == 0 ? 0 : 1;
        case FacialElement::horizontal_mouth: return progressive == 0 ? 0 : 1;
    }
    return unknown_state;
}

std::vector<StatePrediction> median_filter_states(const std::vector<StatePrediction>& states, int window) {
    if (window < 0 || (window > 1 && window % 2 == 0))
        throw Error(ErrorCode::invalid_argument, "median filter window must be 0 or odd, got " + std::to_string(window));
    if (window <= 1) return states;
    const int half = window / 2, n = int(states.size());
    std::vector<StatePrediction> out(states.size());
    std::vector<int> known;
    for (int t = 0; t < n; ++t) {
        const StatePrediction& self = states[std::size_t(t)];
        if (!self.known()) continue;  // stays unknown
        known.clear();
        for (int i = std::max(0, t - half); i <= std::min(n - 1, t + half); ++i)
            if (states[std::size_t(i)].known()) known.push_back(states[std::size_t(i)].state);
        std::sort(known.begin(), known.end());
        int m = known[known.size() / 2];
        if (known.size() % 2 == 0) {
            const int lo = known[known.size() / 2 - 1], hi = known[known.size() / 2];
            if (self.state == lo || self.state == hi) m = self.state;
            else m = std::abs(self.state - hi) < std::abs(self.state - lo) ? hi : lo;
        }
        double conf = 0.0;
        int count = 0;
        for (int i = std::max(0, t - half); i <= std::min(n - 1, t + half); ++i)
            if (states[std::size_t(i)].state == m) {
                conf += states[std::size_t(i)].confidence;
                ++count;
            }
        out[std::size_t(t)] = {m, count ? conf / count : 0.0};
    }
    return out;
}

std::vector<int> median_filter_states(const std::vector<int>& states, int window) {
    std::vector<StatePrediction> p(states.size());
    for (std::size_t i = 0; i < states.size(); ++i) p[i] = {states[i] < 0 ? unknown_state : states[i], 1.0};
    const auto f = median_filter_states(p, window);
    std::vector<int> out(f.size());
    for (std::size_t i = 0; i < f.size(); ++i) out[i] = f[i].state;
    return out;
}

ConfusionMatrix::ConfusionMatrix(int classes) : k_(classes) {
    if (classes < 1) throw Error(ErrorCode::invalid_argument, "a confusion matrix needs at least one class");
    counts_.assign(std::size_t(classes * classes), 0);
}

void ConfusionMatrix::add(int truth, int predicted) {
    if (truth < 0 || predicted < 0) {
        ++ignored_;
        return;
    }
    if (truth >= k_ || predicted >= k_)
        throw Error(ErrorCode::invalid_argument, "state " + std::to_string(std::max(truth, predicted)) +
                                                     " is outside a confusion matrix of " + std::to_string(k_) + " classes");
    ++counts_[std::size_t(truth * k_ + predicted)];
}

void ConfusionMatrix::add(const ConfusionMatrix& other) {
    if (other.k_ != k_) throw Error(ErrorCode::invalid_argument, "confusion matrices of different sizes");
    for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
    ignored_ += other.ignored_;
}

int ConfusionMatrix::classes() const { return k_; }
long ConfusionMatrix::count(int truth, int predicted) const {
    if (truth < 0 || predicted < 0 || truth >= k_ || predicted >= k_) return 0;
    return counts_[std::size_t(truth * k_ + predicted)];
}
long ConfusionMatrix::total() const {
    long s = 0;
    for (long c : counts_) s += c;
    return s;
}
long ConfusionMatrix::ignored() const { return ignored_; }

double ConfusionMatrix::accuracy() const {
    const long s = total();
    if (s == 0) return 0.0;
    long c = 0;
    for (int i = 0; i < k_; ++i) c += count(i, i);
    return double(c) / double(s);
}

double ConfusionMatrix::mcc() const {
    double s = 0, c = 0, pt = 0, pp = 0, tt = 0;
    for (int i = 0; i < k_; ++i) {
        double p = 0, t = 0;
        for (int j = 0; j < k_; ++j) {
            p += double(count(j, i));
            t += double(count(i, j));
        }
        c += double(count(i, i));
        s += t;
        pt += p * t;
        pp += p * p;
        tt += t * t;
    }
    const double den = (s * s - pp) * (s * s - tt);
    if (!(den > 0)) return 0.0;
    return (c * s - pt) / std::sqrt(den);
}

double mcc(const std::vector<int>& truth, const std::vector<int>& predicted, int classes) {
    if (truth.size() != predicted.size()) throw Error(ErrorCode::invalid_argument, "MCC of sequences of different lengths");
    ConfusionMatrix m(classes);
    for (std::size_t i = 0; i < truth.size(); ++i) m.add(truth[i], predicted[i]);
    return m.mcc();
}

}  // namespace v1
}  // namespace slface
