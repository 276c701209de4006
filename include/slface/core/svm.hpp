// Support vector machines (libsvm) behind a small value-like class: regression (epsilon-SVR,
// the head pose SVRs) and classification (C-SVC); RBF kernel; features standardised inside
// the model; saved and loaded as versioned text ("svm v1", with libsvm's own model text).
// No libsvm type appears here.
#pragma once

#include <iosfwd>
#include <memory>
#include <vector>

#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

enum class SvmKind { epsilon_svr, c_svc };

struct SvmParams {
    double C = 10.0;
    double gamma = 0.1;    ///< RBF kernel width, on standardised features
    double epsilon = 1.0;  ///< SVR's insensitive zone (in the target's units)
};

/// A trained libsvm model. Immutable after training or loading; predict() is safe from several
/// threads at once.
class SLFACE_API SvmModel {
public:
    /// Trains on rows X (all of one length) with targets y. Throws Error(invalid_argument) for
    /// empty or ragged data or parameters libsvm refuses.
    static SvmModel train(SvmKind kind, const std::vector<std::vector<double>>& X, const std::vector<double>& y,
                          const SvmParams& params);
    /// Reads what save() wrote. Throws Error(model) naming what is wrong.
    static SvmModel load(std::istream& in);

    SvmModel(SvmModel&&) noexcept;
    SvmModel& operator=(SvmModel&&) noexcept;
    ~SvmModel();

    double predict(const std::vector<double>& x) const;
    void save(std::ostream& out) const;

    SvmKind kind() const;
    const SvmParams& params() const;
    std::size_t dimensions() const;
    int support_vectors() const;

private:
    SvmModel();
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

struct SvrGrid {
    std::vector<double> C{1, 10, 100};
    std::vector<double> gamma_times_dims{0.25, 1.0, 4.0};  ///< gamma = value / feature count
    std::vector<double> epsilon{1.0, 3.0};
    int folds = 3;  ///< k-fold cross-validation inside the training data
};

struct GridSearchResult {
    SvmParams best;
    double mean_absolute_error = 0.0;  ///< cross-validated, of the best
};

/// Chooses C, gamma and epsilon of an epsilon-SVR by k-fold cross-validated mean absolute
/// error. `groups` (optional, one per row): folds are made of whole groups (e.g. identities)
/// when there are at least `folds` of them, so that a person is never on both sides; else the
/// rows are shuffled with `seed` into folds. Throws Error(invalid_argument) for fewer than 4
/// rows or a non-empty `groups` of another length than X. Thread-safe (no shared state).
SLFACE_API GridSearchResult grid_search_svr(const std::vector<std::vector<double>>& X, const std::vector<double>& y,
                                            const SvrGrid& grid, const std::vector<int>& groups = {},
                                            unsigned seed = 1);

}  // namespace v1
}  // namespace slface
