#include "slface/core/types.hpp"

#include <algorithm>

#include "slface/core/version.hpp"

namespace slface {
inline namespace v1 {

double iou(const Box& a, const Box& b) {
    const double x0 = std::max(a.x, b.x), y0 = std::max(a.y, b.y);
    const double x1 = std::min(a.x + a.width, b.x + b.width);
    const double y1 = std::min(a.y + a.height, b.y + b.height);
    const double inter = std::max(0.0, x1 - x0) * std::max(0.0, y1 - y0);
    const double uni = double(a.area()) + double(b.area()) - inter;
    return uni > 0.0 ? inter / uni : 0.0;
}

std::string version() { return SLFACE_VERSION_STRING; }

}  // namespace v1
}  // namespace slface
