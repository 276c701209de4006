// The library's one cross-validation fold assignment (internal; not installed). Used by the
// SVR grid search (src/core/svm_model.cpp), the state classifiers' grid search and
// leave-one-group-out (src/states/element_model.cpp) and the pose evaluation's
// leave-one-identity-out (src/research/pose_training.cpp, another library: hence SLFACE_API).
#pragma once

#include <cstddef>
#include <vector>

#include "slface/core/export.hpp"

namespace slface {
namespace detail {

/// The fold of each of `rows` rows, in [0, fold count):
///  - folds >= 2 and `groups` (one per row) has at least `folds` distinct values: whole groups,
///    the i-th distinct group in ascending order in fold i % folds;
///  - folds >= 2 otherwise (fewer groups, or `groups` empty): the rows shuffled with
///    std::mt19937(seed), the i-th of the shuffled order in fold i % folds;
///  - folds == 0: one fold per distinct group, the i-th in ascending order in fold i
///    (leave-one-group-out; every row its own fold when `groups` is empty).
/// Throws Error(invalid_argument) when folds is 1 or negative, or `groups` is neither empty
/// nor of `rows` values. Deterministic; thread-safe.
SLFACE_API std::vector<int> assign_folds(std::size_t rows, int folds, const std::vector<int>& groups = {}, unsigned seed = 1);

}  // namespace detail
}  // namespace slface
