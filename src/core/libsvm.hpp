// The library's one wrapper of libsvm (internal; not installed). Every libsvm call of
// libslface goes through here: silencing its printing, building a problem, checking the
// parameters and training, reading and writing libsvm's model text (whose setlocale calls are
// serialised), and prediction. SvmModel (slface/core/svm.hpp, the head pose SVRs) and the
// state classifiers' C-SVC (src/states/element_model.cpp) are its two users.
//
// A trained model is kept as plain numbers (support vectors dense, coefficients, rho, Platt
// parameters) with a libsvm svm_model pointed at them, so it can be copied out of libsvm,
// saved in any text format and shared between threads without temporary files.
#pragma once

#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include <libsvm/svm.h>

namespace slface {
namespace detail {

/// Makes libsvm print nothing (it prints training progress to stdout). Idempotent, thread-safe.
void quiet_libsvm();

enum class LibsvmType { c_svc, epsilon_svr };

/// What one svm_train call is given (RBF kernel always).
struct LibsvmTrainParams {
    LibsvmType type = LibsvmType::c_svc;
    double C = 1.0;
    double gamma = 1.0;
    double epsilon = 0.1;       ///< epsilon-SVR's insensitive zone (unused by C-SVC)
    bool probability = false;   ///< libsvm's Platt scaling (C-SVC)
    std::vector<int> weight_label;  ///< C-SVC class weights: C of class weight_label[i] is C x weight[i]
    std::vector<double> weight;
};

/// A trained RBF model as plain numbers. Immutable once built (held by shared_ptr<const>);
/// the predict functions are safe from several threads at once.
class LibsvmModel {
public:
    /// Trains on rows X (equal lengths >= 1) and targets y (class numbers for C-SVC). Throws
    /// Error(invalid_argument) "libsvm: ..." for parameters libsvm refuses, Error(internal)
    /// when training fails.
    static std::shared_ptr<const LibsvmModel> train(const std::vector<std::vector<double>>& X, const std::vector<double>& y,
                                                    const LibsvmTrainParams& params);
    /// Parses libsvm's own model-file text (svm_load_model, through a private temporary
    /// file). Throws Error(model) "SVM model: ..." when libsvm cannot read it or it is not an
    /// RBF C-SVC or epsilon-SVR; Error(io) when no temporary file can be made.
    static std::shared_ptr<const LibsvmModel> parse_libsvm_text(const std::string& text);
    /// libsvm's own model-file text (svm_save_model). Throws Error(io) on failure.
    std::string libsvm_text() const;

    /// The C-SVC as "svc v1 K L D C .. gamma .. probability 0|1" ... "end svc" (17 digits
    /// when the stream's precision is 17). Requires: type() == c_svc.
    void save_svc(std::ostream& out) const;
    /// Reads what save_svc wrote. Throws Error(model) "state model: ..." naming what is wrong.
    static std::shared_ptr<const LibsvmModel> load_svc(std::istream& in);

    /// svm_predict: the regression value, or the one-against-one vote's class.
    double predict(const std::vector<double>& x) const;
    /// The k (k - 1) / 2 pairwise decision values (svm_predict_values), pairs in libsvm's order.
    std::vector<double> decision_values(const std::vector<double>& x) const;
    /// The class probabilities in labels() order (svm_predict_probability). Requires:
    /// probability().
    std::vector<double> probabilities(const std::vector<double>& x) const;

    LibsvmType type() const { return type_; }
    int classes() const { return k_; }       ///< 2 for regression
    int dimensions() const { return d_; }
    int support_vectors() const { return l_; }
    double C() const { return C_; }
    double gamma() const { return gamma_; }
    bool probability() const { return probability_; }
    const std::vector<int>& labels() const { return label_; }  ///< C-SVC: the class of each output

    LibsvmModel() = default;
    LibsvmModel(const LibsvmModel&) = delete;  // `model_` points into this object
    LibsvmModel& operator=(const LibsvmModel&) = delete;

private:
    static std::shared_ptr<LibsvmModel> copy_of(const svm_model& m, int dims);
    void build();

    LibsvmType type_ = LibsvmType::c_svc;
    int d_ = 0, k_ = 0, l_ = 0;
    double C_ = 1.0, gamma_ = 1.0, epsilon_ = 0.1;
    bool probability_ = false;
    std::vector<int> label_, nsv_;  // empty for regression
    std::vector<double> rho_, prob_a_, prob_b_, coef_, sv_;  // coef: (k-1) rows of l; sv: l rows of d

    std::vector<svm_node> nodes_;
    std::vector<svm_node*> sv_ptr_;
    std::vector<double*> coef_ptr_;
    svm_model model_{};
};

}  // namespace detail
}  // namespace slface
