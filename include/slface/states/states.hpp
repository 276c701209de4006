// The parts of the facial states (Luzardo et al. section 4, Table 4): the label sets, per-frame
// predictions with a confidence or "unknown", the median filter, the multiclass MCC, the
// classifiers (Gaussian naive Bayes; libsvm RBF C-SVC), one model per element (PCA +
// classifier), its training and leave-one-video-out evaluation. The whole-face component that
// uses them is StateClassifier (state_classifier.hpp); the algorithms are in docs/STATES.md.
// No Eigen or libsvm type appears here.
#pragma once

#include <array>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "slface/features/features.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

/// Table 4's two kinds of label. Values are pinned.
enum class LabelSet : int { progressive = 0, absolute = 1 };

SLFACE_API const char* label_set_name(LabelSet labels);  ///< "progressive", "absolute"
SLFACE_API std::optional<LabelSet> parse_label_set(const std::string& name);

/// The state of a frame whose face was lost or whose element was not measured.
constexpr int unknown_state = -1;

/// The states, numbered from 0 in this order (Table 4; the paper numbers absolute H mouth 1, 2:
/// here it is 0, 1 like the others):
///  progressive  eyebrow down, neutral, raised | eye closed, squint, open, wide |
///               v_mouth closed, open, wide    | h_mouth relaxed, narrow, wide
///  absolute     eyebrow neutral, shifted      | eye closed, open |
///               v_mouth closed, open          | h_mouth neutral, shifted
SLFACE_API int state_count(FacialElement element, LabelSet labels);
/// The name of a state ("raised", ...); "unknown" for unknown_state, "?" out of range.
SLFACE_API const char* state_name(FacialElement element, LabelSet labels, int state);
/// The inverse of state_name ("unknown" gives unknown_state); std::nullopt for other text.
SLFACE_API std::optional<int> parse_state(FacialElement element, LabelSet labels, const std::string& name);

/// The absolute state of a progressive one:
///  eyebrow  down -> shifted, neutral -> neutral, raised -> shifted;
///  eye      closed -> closed, squint | open | wide -> open;
///  v_mouth  closed -> closed, open | wide -> open;
///  h_mouth  relaxed -> neutral, narrow | wide -> shifted.
/// unknown_state stays unknown_state. Requires: `progressive` is unknown_state or in
/// [0, state_count(element, progressive)) (otherwise Error(invalid_argument)).
SLFACE_API int absolute_state(FacialElement element, int progressive);

/// One frame's estimate for one element. A plain value.
struct StatePrediction {
    int state = unknown_state;  ///< a state of the model's label set, or unknown_state
    double confidence = 0.0;    ///< in [0, 1]; 0 when unknown (see ElementModel::predict)
    bool known() const { return state != unknown_state; }
};

/// The paper's median filter over a sequence of consecutive frames (docs/STATES.md). An
/// unknown frame stays unknown; a known frame takes the median of the known states of the
/// window of `window` frames centred on it (truncated at the ends; of two middle states the
/// one nearer the frame's own); its confidence is the mean confidence of the window's frames
/// with the output state. Never throws for valid windows; thread-safe.
///
/// Requires: window >= 0 and odd, or 0 (0 and 1 return the input unchanged; otherwise
/// Error(invalid_argument)).
SLFACE_API std::vector<StatePrediction> median_filter_states(const std::vector<StatePrediction>& states, int window = 5);
/// The same on bare states (confidences ignored).
SLFACE_API std::vector<int> median_filter_states(const std::vector<int>& states, int window = 5);

/// Counts of (true state, predicted state) over `classes` states. A plain value.
class SLFACE_API ConfusionMatrix {
public:
    /// Requires: classes >= 1 (otherwise Error(invalid_argument)).
    explicit ConfusionMatrix(int classes = 2);

    /// Counts one frame. A frame whose truth or prediction is unknown_state (any negative
    /// value) is not counted: MCC is over the frames that both sides label; such frames are
    /// tallied in ignored(). Requires: a known state is < classes() (otherwise
    /// Error(invalid_argument)).
    void add(int truth, int predicted);
    void add(const ConfusionMatrix& other);  ///< Requires: the same classes()

    int classes() const;
    long count(int truth, int predicted) const;
    long total() const;    ///< counted frames
    long ignored() const;  ///< frames left out for being unknown on either side
    double accuracy() const;  ///< 0 when nothing is counted

    /// Gorodkin's multiclass correlation R_K (docs/STATES.md; for 2 classes the classical
    /// MCC). In [-1, 1]; 1 for a perfect diagonal; 0 when undefined (nothing counted, or all
    /// truth or all predictions in one class).
    double mcc() const;

private:
    int k_;
    std::vector<long> counts_;
    long ignored_ = 0;
};

/// MCC of two equally long label sequences (unknowns ignored as in ConfusionMatrix::add).
/// Requires: equal lengths (otherwise Error(invalid_argument)).
SLFACE_API double mcc(const std::vector<int>& truth, const std::vector<int>& predicted, int classes);

struct NaiveBayesOptions {
    /// Each class's variance of a feature is at least this fraction of the feature's variance
    /// over all training samples (and at least 1e-12), so that a class seen with a constant
    /// feature does not get an infinitely narrow Gaussian.
    double variance_floor = 1e-2;
    bool uniform_priors = false;  ///< false: the training frequencies (the classical rule)
};

/// Gaussian naive Bayes: a normal density per class and feature, independent features. A plain
/// value, immutable after fit or load, safe to use from several threads.
class SLFACE_API GaussianNaiveBayes {
public:
    GaussianNaiveBayes();
    /// Requires: X non-empty, rows of equal length >= 1, finite; y.size() == X.size(), each in
    /// [0, classes); at least one class present. Otherwise Error(invalid_argument). A class
    /// absent from y has probability 0 (never predicted).
    static GaussianNaiveBayes fit(const std::vector<std::vector<double>>& X, const std::vector<int>& y, int classes,
                                  const NaiveBayesOptions& options = {});
    /// Posterior probability of each class (sums to 1). Requires: x.size() == dimensions().
    std::vector<double> posterior(const std::vector<double>& x) const;
    /// The most probable class and its posterior.
    StatePrediction predict(const std::vector<double>& x) const;

    int classes() const;
    int dimensions() const;
    void save(std::ostream& out) const;       ///< "naive_bayes v1 ..." text, 17 digits
    static GaussianNaiveBayes load(std::istream& in);  ///< Error(model) naming what is wrong

private:
    int k_ = 0, d_ = 0;
    std::vector<double> log_prior_;  ///< -inf for absent classes
    std::vector<double> mean_, var_;  ///< k rows of d
};

enum class ClassifierKind : int { naive_bayes = 0, svm = 1 };
SLFACE_API const char* classifier_name(ClassifierKind kind);  ///< "nb", "svm"
SLFACE_API std::optional<ClassifierKind> parse_classifier(const std::string& name);  ///< also "naive_bayes"

struct SvmClassifierOptions {
    double C = 10.0;
    double gamma = 0.0;       ///< RBF width on standardised inputs; 0 means 1 / dimensions
    /// libsvm's Platt-scaled probabilities (5-fold internal cross-validation at training, so
    /// slower): the state is the most probable one and the confidence its probability.
    /// Without (the default, the shipped recipe): the state is libsvm's one-against-one vote
    /// and the confidence is 1 / (1 + exp(-m)), m the smallest decision value of the winner
    /// against another class.
    bool probability = false;
    /// Weight each present class's C by n / (present classes x n_class) (the default, the
    /// shipped recipe: the states are far from balanced).
    bool balance_classes = true;
    /// Choose C and gamma by cross-validation over groups (folds of whole videos when there are
    /// at least grid_folds groups, else of shuffled samples), by pooled MCC.
    bool grid_search = false;
    std::vector<double> grid_C{1.0, 10.0, 100.0};
    std::vector<double> grid_gamma_times_dims{0.25, 1.0, 4.0};
    int grid_folds = 3;
};

/// How one element's model is trained.
struct ElementModelOptions {
    ClassifierKind classifier = ClassifierKind::naive_bayes;
    LabelSet labels = LabelSet::progressive;
    int pca_components = 0;      ///< 0: default_pca_components(element); capped at the feature count
    bool pca_standardise = true;  ///< z-score the raw features before PCA (their units differ)
    bool pca_whiten = false;
    NaiveBayesOptions naive_bayes;
    SvmClassifierOptions svm;
};

/// One training frame: the element's raw features (element_features of the baselined
/// FacialFeatures; training_samples in state_classifier.hpp makes them from labelled videos),
/// its true state in the label set being trained, its video, and its frame number in that
/// video (for the median filter in evaluation; -1: the samples of a group are consecutive
/// frames in their order). A plain value.
struct StateSample {
    std::vector<double> features;
    int state = unknown_state;
    int group = 0;
    int frame = -1;
};

/// PCA + standardisation + classifier for one element. Immutable after training or loading;
/// predict() is safe from several threads at once. Move-only.
class SLFACE_API ElementModel {
public:
    ElementModel(ElementModel&&) noexcept;
    ElementModel& operator=(ElementModel&&) noexcept;
    ~ElementModel();

    FacialElement element() const;
    LabelSet labels() const;
    ClassifierKind classifier() const;
    int pca_components() const;
    const SvmClassifierOptions& svm_options() const;  ///< with the C and gamma used (after a grid search)

    /// The state of one frame from the element's raw features.
    /// Requires: raw.size() == element_feature_indices(element()).size() (otherwise
    /// Error(invalid_argument)). Non-finite input gives unknown.
    StatePrediction predict(const std::vector<double>& raw) const;
    /// From a frame's (baselined) features: unknown when the element is not measured.
    StatePrediction predict(const FacialFeatures& features) const;

    /// Versioned text ("element_model v1 ..."), with the feature names it was trained on.
    void save(std::ostream& out) const;
    /// Reads what save() wrote. Throws Error(model) naming what is wrong (including a feature
    /// list that differs from this library's).
    static ElementModel load(std::istream& in);

    struct Impl;
    /// Internal (used by train_element_model and load): takes a built model.
    explicit ElementModel(std::unique_ptr<Impl> impl);

private:
    std::unique_ptr<Impl> impl_;
};

/// Trains an element's model. Samples whose state is unknown_state are left out.
/// Requires: at least 2 known samples, with at least 2 different states, all in
/// [0, state_count(element, options.labels)), features of the element's length and finite.
/// Otherwise Error(invalid_argument) saying which.
SLFACE_API ElementModel train_element_model(const std::vector<StateSample>& samples, FacialElement element,
                                            const ElementModelOptions& options);

/// The confusion of `model` on `samples` (its label set), after the median filter of
/// `median_window` frames (0 or 1: none) over each group's frames in frame order (a missing
/// frame number inside a group's range counts as an unknown frame).
SLFACE_API ConfusionMatrix evaluate_element_model(const ElementModel& model, const std::vector<StateSample>& samples,
                                                  int median_window = 5);

/// One group (video) held out.
struct GroupEvaluation {
    int group = 0;
    long frames = 0;            ///< held-out samples with a known state
    ConfusionMatrix confusion;  ///< of the held-out group
    std::optional<double> mcc;  ///< std::nullopt when the fold could not be trained
    std::string note;           ///< why not, when mcc is std::nullopt
};

/// Leave-one-group-out: for each group, trains on the others and evaluates on it
/// (evaluate_element_model). A fold whose training part does not satisfy
/// train_element_model's requirements gets mcc = std::nullopt and a note, not an exception.
/// Results are in ascending group order. Requires: nothing (an empty input gives an empty
/// result).
SLFACE_API std::vector<GroupEvaluation> leave_one_group_out(const std::vector<StateSample>& samples, FacialElement element,
                                                            const ElementModelOptions& options, int median_window = 5);

}  // namespace v1
}  // namespace slface
