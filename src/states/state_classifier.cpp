// StateClassifier: baseline, element models, median filter, unknown; training from labelled
// sequences; the "slface-states" file. Contracts in slface/states/state_classifier.hpp, the
// recipe and the format in docs/STATES.md.
#include "slface/states/state_classifier.hpp"

#include <fstream>
#include <istream>
#include <ostream>
#include <sstream>

#include "core/atomic_file.hpp"

namespace slface {
inline namespace v1 {

namespace {

Error model_error(const std::string& what) { return Error(ErrorCode::model, "state model: " + what); }

const char* baseline_method_name(BaselineMethod m) {
    switch (m) {
        case BaselineMethod::none: return "none";
        case BaselineMethod::first_frames_mean: return "first_frames_mean";
        case BaselineMethod::median: return "median";
    }
    return "none";
}

void check_baseline(const BaselineOptions& o) {
    if (o.frames < 0 || (o.method == BaselineMethod::first_frames_mean && o.frames < 1))
        throw Error(ErrorCode::invalid_argument, "baseline: " + std::to_string(o.frames) +
                                                     " frames (needs >= 0, and >= 1 for first_frames_mean)");
}

void check_median_window(int window) {
    if (window < 0 || (window > 1 && window % 2 == 0))
        throw Error(ErrorCode::invalid_argument,
                    "median window " + std::to_string(window) + ": must be 0 or 1 (no filter) or odd");
}

// The video's baseline: over its frames with a face, in order.
FeatureBaseline baseline_of(const std::vector<std::optional<FacialFeatures>>& frames, const BaselineOptions& options) {
    std::vector<FacialFeatures> measured;
    measured.reserve(frames.size());
    for (const auto& f : frames)
        if (f) measured.push_back(*f);
    return FeatureBaseline::compute(measured, options);
}

// The truth of a frame in `labels`, from truth given in `given`.
int truth_in(FacialElement element, LabelSet given, LabelSet labels, int state) {
    const int n = state_count(element, given);
    if (state != unknown_state && (state < 0 || state >= n))
        throw Error(ErrorCode::invalid_argument, "truth state " + std::to_string(state) + " is not a " + label_set_name(given) +
                                                     " " + element_name(element) + " state");
    if (given == labels || state == unknown_state) return state;
    if (given == LabelSet::absolute)
        throw Error(ErrorCode::invalid_argument, std::string("progressive ") + element_name(element) +
                                                     " states cannot be trained from absolute truth");
    return absolute_state(element, state);
}

}  // namespace

ElementModelOptions default_element_options(FacialElement element) {
    ElementModelOptions o;
    o.classifier = element == FacialElement::horizontal_mouth ? ClassifierKind::svm : ClassifierKind::naive_bayes;
    o.labels = element == FacialElement::eye ? LabelSet::absolute : LabelSet::progressive;
    o.pca_components = element == FacialElement::vertical_mouth ? 4 : 0;  // 0: default_pca_components
    return o;
}

BaselineOptions default_state_baseline() {
    BaselineOptions o;
    o.method = BaselineMethod::median;
    o.frames = 0;
    o.scale_mouth = true;
    return o;
}

std::vector<StateSample> training_samples(const std::vector<LabelledSequence>& videos, FacialElement element, LabelSet labels,
                                          const BaselineOptions& baseline_options) {
    std::vector<StateSample> samples;
    for (std::size_t v = 0; v < videos.size(); ++v) {
        const LabelledSequence& video = videos[v];
        const auto& truth = video.truth[std::size_t(element)];
        if (truth.empty()) continue;
        const FeatureBaseline baseline = baseline_of(video.features, baseline_options);
        for (std::size_t i = 0; i < video.features.size() && i < truth.size(); ++i) {
            const int state = truth_in(element, video.truth_labels, labels, truth[i]);
            if (state == unknown_state || !video.features[i]) continue;
            // A labelled frame whose element is not measured is no sample: nothing to learn
            // from, and in evaluation an unknown prediction, which the MCC leaves out anyway.
            const auto x = element_features(baseline.apply(*video.features[i]), element);
            if (!x) continue;
            samples.push_back({*x, state, int(v), int(i)});
        }
    }
    return samples;
}

struct StateClassifier::Impl {
    BaselineOptions baseline = default_state_baseline();
    int median_window = 5;
    std::array<std::unique_ptr<ElementModel>, facial_element_count> models;
};

StateClassifier::StateClassifier() : impl_(std::make_unique<Impl>()) {}
StateClassifier::StateClassifier(StateClassifier&&) noexcept = default;
StateClassifier& StateClassifier::operator=(StateClassifier&&) noexcept = default;
StateClassifier::~StateClassifier() = default;

const BaselineOptions& StateClassifier::baseline() const { return impl_->baseline; }
int StateClassifier::median_window() const { return impl_->median_window; }

void StateClassifier::set_baseline(const BaselineOptions& options) {
    check_baseline(options);
    impl_->baseline = options;
}

void StateClassifier::set_median_window(int window) {
    check_median_window(window);
    impl_->median_window = window;
}

void StateClassifier::set(ElementModel model) {
    const auto e = std::size_t(model.element());
    impl_->models[e] = std::make_unique<ElementModel>(std::move(model));
}

const ElementModel* StateClassifier::get(FacialElement element) const {
    const int e = int(element);
    return e >= 0 && e < facial_element_count ? impl_->models[std::size_t(e)].get() : nullptr;
}

std::array<std::optional<LabelSet>, facial_element_count> StateClassifier::labels() const {
    std::array<std::optional<LabelSet>, facial_element_count> out{};
    for (int e = 0; e < facial_element_count; ++e)
        if (const ElementModel* m = impl_->models[std::size_t(e)].get()) out[std::size_t(e)] = m->labels();
    return out;
}

std::vector<FrameStates> StateClassifier::classify(const std::vector<std::optional<FacialFeatures>>& frames,
                                                   std::optional<int> median_window) const {
    std::vector<FrameStates> out(frames.size());
    classify(
        frames.size(), [&frames](std::size_t i) { return frames[i] ? &*frames[i] : nullptr; },
        [&out](std::size_t i, const FrameStates& states) { out[i] = states; }, median_window);
    return out;
}

void StateClassifier::classify(std::size_t n, const std::function<const FacialFeatures*(std::size_t)>& frame,
                               const std::function<void(std::size_t, const FrameStates&)>& out,
                               std::optional<int> median_window) const {
    const int window = median_window.value_or(impl_->median_window);
    check_median_window(window);
    const FeatureBaseline baseline = FeatureBaseline::compute(n, frame, impl_->baseline);
    // In slices of `slice` frames, each with the median filter's half window of frames on
    // either side (the filter looks no further), so a slice's states are the whole video's.
    const std::size_t half = window > 1 ? std::size_t(window / 2) : 0, slice = 4096;
    std::vector<FacialFeatures> baselined;
    std::vector<char> has;
    std::vector<StatePrediction> raw;
    std::vector<FrameStates> states;
    for (std::size_t start = 0; start < n; start += slice) {
        const std::size_t end = std::min(n, start + slice);
        const std::size_t from = start >= half ? start - half : 0, to = std::min(n, end + half);
        baselined.assign(to - from, FacialFeatures{});
        has.assign(to - from, 0);
        for (std::size_t i = from; i < to; ++i)
            if (const FacialFeatures* f = frame(i)) {
                baselined[i - from] = baseline.apply(*f);
                has[i - from] = 1;
            }
        states.assign(end - start, FrameStates{});
        for (int e = 0; e < facial_element_count; ++e) {
            const ElementModel* model = impl_->models[std::size_t(e)].get();
            if (!model) continue;
            raw.assign(to - from, StatePrediction{});
            for (std::size_t k = 0; k < raw.size(); ++k)
                if (has[k]) raw[k] = model->predict(baselined[k]);
            const std::vector<StatePrediction> filtered = median_filter_states(raw, window);
            for (std::size_t i = start; i < end; ++i) states[i - start][std::size_t(e)] = filtered[i - from];
        }
        for (std::size_t i = start; i < end; ++i) out(i, states[i - start]);
    }
}

StateClassifier StateClassifier::train(const std::vector<LabelledSequence>& videos, const StateTrainingOptions& options,
                                       StateTrainingReport* report) {
    check_baseline(options.baseline);
    check_median_window(options.median_window);
    StateClassifier out;
    out.impl_->baseline = options.baseline;
    out.impl_->median_window = options.median_window;
    StateTrainingReport local;
    for (int e = 0; e < facial_element_count; ++e) {
        const auto element = FacialElement(e);
        const auto& element_options = options.elements[std::size_t(e)];
        ElementTrainingReport& r = local[std::size_t(e)];
        if (!element_options) {
            r.note = "not asked for";
            continue;
        }
        r.labels = element_options->labels;
        const std::vector<StateSample> samples = training_samples(videos, element, element_options->labels, options.baseline);
        r.frames = long(samples.size());
        r.state_frames.assign(std::size_t(state_count(element, element_options->labels)), 0);
        int distinct = 0;
        for (const auto& s : samples) distinct += r.state_frames[std::size_t(s.state)]++ == 0;
        if (distinct < 2 && options.skip_untrainable) {
            r.note = std::to_string(samples.size()) + " labelled frames; needs at least two states";
            continue;
        }
        out.set(train_element_model(samples, element, *element_options));
        r.trained = true;
    }
    if (report) *report = std::move(local);
    return out;
}

void StateClassifier::save(std::ostream& out) const {
    int n = 0;
    for (const auto& m : impl_->models) n += m != nullptr;
    const BaselineOptions& b = impl_->baseline;
    out << "slface-states v2\nbaseline " << baseline_method_name(b.method) << " " << b.frames;
    if (b.scale_eyes) out << " scale_eyes";
    if (b.scale_mouth) out << " scale_mouth";
    out << "\nmedian " << impl_->median_window << "\nelements " << n << "\n";
    for (const auto& m : impl_->models)
        if (m) m->save(out);
    out << "end slface-states\n";
}

namespace {

BaselineOptions read_baseline(std::istream& in, std::string& next) {
    std::string w, method;
    int frames = 0;
    BaselineOptions b;
    if (!(in >> w >> method >> frames) || w != "baseline") throw model_error("expected 'baseline METHOD FRAMES'");
    if (method == "none") b.method = BaselineMethod::none;
    else if (method == "first_frames_mean") b.method = BaselineMethod::first_frames_mean;
    else if (method == "median") b.method = BaselineMethod::median;
    else throw model_error("unknown baseline method '" + method + "'");
    if (frames < 0 || (b.method == BaselineMethod::first_frames_mean && frames < 1)) throw model_error("bad baseline frame count");
    b.frames = frames;
    b.scale_eyes = b.scale_mouth = false;
    if (!(in >> next)) throw model_error("cut short after the baseline line");
    for (int k = 0; k < 2 && (next == "scale_eyes" || next == "scale_mouth"); ++k) {
        (next == "scale_eyes" ? b.scale_eyes : b.scale_mouth) = true;
        if (!(in >> next)) throw model_error("cut short after the baseline line");
    }
    return b;
}

}  // namespace

StateClassifier StateClassifier::load(std::istream& in) {
    std::string w, v;
    if (!(in >> w >> v) || w != "slface-states") throw model_error("expected 'slface-states v2' (not a state model file)");
    if (v != "v1" && v != "v2") throw model_error("version " + v + " is not supported (this library reads v1, v2)");
    StateClassifier set;
    set.impl_->baseline = read_baseline(in, w);
    set.impl_->median_window = 5;  // v1: the window every v1 file was evaluated with
    if (v == "v2") {
        int window = -1;
        if (w != "median" || !(in >> window)) throw model_error("expected 'median WINDOW'");
        if (window < 0 || window > 999 || (window > 1 && window % 2 == 0))
            throw model_error("median window " + std::to_string(window) + " is not 0, 1 or odd (up to 999)");
        set.impl_->median_window = window;
        if (!(in >> w)) throw model_error("expected 'elements N' (0..4)");
    }
    int n = 0;
    if (w != "elements" || !(in >> n) || n < 0 || n > facial_element_count) throw model_error("expected 'elements N' (0..4)");
    for (int i = 0; i < n; ++i) {
        ElementModel m = ElementModel::load(in);
        if (set.get(m.element())) throw model_error(std::string("two models for ") + element_name(m.element()));
        set.set(std::move(m));
    }
    if (!(in >> w >> v) || w != "end" || v != "slface-states") throw model_error("expected 'end slface-states'");
    return set;
}

void StateClassifier::save(const std::string& path) const {
    std::ostringstream text;
    save(text);
    detail::AtomicFileWriter out(path, /*overwrite=*/true);
    out.write(text.str());
    out.commit();
}

StateClassifier StateClassifier::load(const std::string& path) {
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
