// StateClassifier: everything between one video's per-frame raw FacialFeatures and its final
// per-frame facial states (paper 4.2-4.3): the per-video baseline, each element's PCA + naive
// Bayes / SVM model, the median filter, and unknown. It trains from labelled feature sequences
// and saves and loads its versioned file ("slface-states v2"; v1 files still load). The
// recipe, the file format and the algorithms are in docs/STATES.md.
#pragma once

#include <array>
#include <cstddef>
#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "slface/core/types.hpp"
#include "slface/features/features.hpp"
#include "slface/states/states.hpp"

namespace slface {
inline namespace v1 {

/// One frame's states, indexed by FacialElement.
using FrameStates = std::array<StatePrediction, facial_element_count>;

/// One video's frames with their true states, for training and evaluation.
struct LabelledSequence {
    /// Per frame, consecutive frames of one video in order: the raw features (before any
    /// baseline, as compute_facial_features gives them); std::nullopt where no face was found.
    std::vector<std::optional<FacialFeatures>> features;
    /// Per FacialElement, per frame: the true state in `truth_labels`, or unknown_state (not
    /// annotated). A vector shorter than `features` leaves the remaining frames unknown; an
    /// empty one means the element is not annotated in this video.
    std::array<std::vector<int>, facial_element_count> truth;
    /// The label set of `truth`. Progressive truth can train absolute models (absolute_state);
    /// absolute truth trains only absolute models.
    LabelSet truth_labels = LabelSet::progressive;
};

/// The options of the shipped models (models/states.txt) for one element: eyebrow
/// progressive NB (PCA 4), eye absolute NB (PCA 2), vertical mouth progressive NB (PCA 4),
/// horizontal mouth progressive SVM (PCA 3); the SVM without probabilities, classes balanced
/// (SvmClassifierOptions' defaults). docs/STATES.md says why.
SLFACE_API ElementModelOptions default_element_options(FacialElement element);
/// The shipped baseline: the median over the whole video, lip heights and mouth aspect scaled
/// too (BaselineOptions{median, 0, scale_eyes = false, scale_mouth = true}).
SLFACE_API BaselineOptions default_state_baseline();

/// How StateClassifier::train works. The defaults are the shipped recipe.
struct StateTrainingOptions {
    BaselineOptions baseline = default_state_baseline();
    int median_window = 5;  ///< frames of the median filter (0 or 1: none; otherwise odd)
    /// Per FacialElement; std::nullopt: the element gets no model (always unknown).
    std::array<std::optional<ElementModelOptions>, facial_element_count> elements{
        {default_element_options(FacialElement::eyebrow), default_element_options(FacialElement::eye),
         default_element_options(FacialElement::vertical_mouth), default_element_options(FacialElement::horizontal_mouth)}};
    /// An element whose training frames show fewer than two states is left without a model
    /// (and reported); false: that is Error(invalid_argument).
    bool skip_untrainable = true;
};

/// What training did with one element.
struct ElementTrainingReport {
    bool trained = false;
    std::optional<LabelSet> labels;  ///< the label set trained (std::nullopt: not asked for)
    long frames = 0;                 ///< training frames (labelled, element measured)
    std::vector<long> state_frames;  ///< of those, per state of `labels`
    std::string note;                ///< why it was not trained
};
using StateTrainingReport = std::array<ElementTrainingReport, facial_element_count>;

/// The training samples of one element: for each video (group = its index in `videos`), the
/// frames with a known truth whose element is measured, features = element_features of the
/// frame after the video's baseline (FeatureBaseline over its frames with a face, in order),
/// state in `labels`, frame = the frame index. Throws Error(invalid_argument) for a truth
/// state outside truth_labels, or absolute truth asked for progressive `labels`.
SLFACE_API std::vector<StateSample> training_samples(const std::vector<LabelledSequence>& videos, FacialElement element,
                                                     LabelSet labels, const BaselineOptions& baseline);

/// The facial-state classifier of a whole face.
///
/// Contract of classify(): its input is one video (one signer): consecutive frames in order,
/// std::nullopt where there is no face. The baseline is taken over all of the input's frames
/// with a face, so one call per video (or per independent part of one, when its parts should
/// not share a baseline). A gap in the video (frames not analysed) must be filled with
/// std::nullopt frames, one per missing frame, so that the median filter's window is in frames.
/// Separate videos, or parts that must not be filtered across, are separate calls.
///
/// Thread safety: immutable once trained or loaded (the set_ functions excepted, which must not
/// run concurrently with anything else on the object); classify() and the accessors are safe
/// from several threads at once. Move-only.
class SLFACE_API StateClassifier {
public:
    /// No models: classify() gives unknown everywhere. Baseline default_state_baseline(),
    /// median window 5.
    StateClassifier();
    StateClassifier(StateClassifier&&) noexcept;
    StateClassifier& operator=(StateClassifier&&) noexcept;
    ~StateClassifier();

    /// Trains each element of options.elements from `videos` (training_samples with the
    /// element's label set; train_element_model). `report`, when given, receives what happened
    /// per element. Throws Error(invalid_argument) for bad truth (see training_samples), bad
    /// options (median window even or negative; baseline frames < 0, or < 1 for
    /// first_frames_mean), or, without skip_untrainable, an element with fewer than two states.
    static StateClassifier train(const std::vector<LabelledSequence>& videos, const StateTrainingOptions& options = {},
                                 StateTrainingReport* report = nullptr);

    /// Per frame of `frames` (see the class contract), the states after the baseline, the
    /// element models and the median filter of `median_window` frames (std::nullopt: this
    /// classifier's median_window()). A frame without features, an element not measured in a
    /// frame, and an element without a model are unknown (confidence 0); the filter never
    /// makes an unknown frame known. Throws Error(invalid_argument) for an even or negative
    /// median_window.
    std::vector<FrameStates> classify(const std::vector<std::optional<FacialFeatures>>& frames,
                                      std::optional<int> median_window = std::nullopt) const;
    /// classify() of a video given frame by frame, in memory that does not grow with its
    /// length (for hours of video): frame(i), i in [0, n), is frame i's features (nullptr:
    /// none), read in order, once per scaled feature for the baseline and then once or twice
    /// more (the median filter's edges of each slice of frames); out(i, states) receives the
    /// states of every frame once, in order. The same states as classify().
    void classify(std::size_t n, const std::function<const FacialFeatures*(std::size_t)>& frame,
                  const std::function<void(std::size_t, const FrameStates&)>& out,
                  std::optional<int> median_window = std::nullopt) const;

    /// The label set of each element's states, indexed by FacialElement; std::nullopt for an
    /// element without a model (its states are always unknown).
    std::array<std::optional<LabelSet>, facial_element_count> labels() const;
    const BaselineOptions& baseline() const;
    int median_window() const;
    /// The element's model, or nullptr.
    const ElementModel* get(FacialElement element) const;

    /// Assembling by hand. set_baseline and set_median_window throw Error(invalid_argument)
    /// for the values train() refuses. set() adds or replaces the model of its element.
    void set_baseline(const BaselineOptions& options);
    void set_median_window(int window);
    void set(ElementModel model);

    /// "slface-states v2" (see docs/STATES.md): the baseline, the median window, the models.
    void save(std::ostream& out) const;
    /// Error(io) when it cannot be written; the file is replaced atomically.
    void save(const std::string& path) const;
    /// Reads v2 and v1 (v1 has no median line: window 5). Throws Error(model) naming the
    /// problem (e.g. "state model: version v9 is not supported (this library reads v1, v2)").
    static StateClassifier load(std::istream& in);
    /// As load(istream), the message prefixed with the path; Error(io) when it cannot be read.
    static StateClassifier load(const std::string& path);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The former name of StateClassifier (the models of a whole face). Kept for source
/// compatibility; new code uses StateClassifier.
using StateModelSet = StateClassifier;

}  // namespace v1
}  // namespace slface
