#include "core/folds.hpp"

#include <algorithm>
#include <map>
#include <numeric>
#include <random>
#include <string>

#include "slface/core/types.hpp"

namespace slface {
namespace detail {

std::vector<int> assign_folds(std::size_t rows, int folds, const std::vector<int>& groups, unsigned seed) {
    if (folds == 1 || folds < 0)
        throw Error(ErrorCode::invalid_argument, "cross-validation needs 0 (one fold per group) or at least 2 folds, got " +
                                                     std::to_string(folds));
    if (!groups.empty() && groups.size() != rows)
        throw Error(ErrorCode::invalid_argument, "cross-validation groups: " + std::to_string(groups.size()) + " for " +
                                                     std::to_string(rows) + " rows");
    std::vector<int> fold(rows);
    if (groups.empty() && folds == 0) {
        std::iota(fold.begin(), fold.end(), 0);
        return fold;
    }
    std::vector<int> distinct(groups);
    std::sort(distinct.begin(), distinct.end());
    distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
    const int k = folds == 0 ? int(distinct.size()) : folds;
    if (!groups.empty() && int(distinct.size()) >= k) {
        std::map<int, int> group_fold;
        for (std::size_t i = 0; i < distinct.size(); ++i) group_fold[distinct[i]] = int(i) % k;
        for (std::size_t i = 0; i < rows; ++i) fold[i] = group_fold[groups[i]];
        return fold;
    }
    std::vector<std::size_t> order(rows);
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), std::mt19937(seed));
    for (std::size_t i = 0; i < order.size(); ++i) fold[order[i]] = int(i) % k;
    return fold;
}

}  // namespace detail
}  // namespace slface
