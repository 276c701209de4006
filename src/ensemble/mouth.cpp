// placeholder until the mouth pipeline lands: measures nothing.
#include "slface/ensemble_mouth.hpp"
namespace slface { inline namespace v1 {
std::optional<MouthPoints> lem_mouth(const cv::Mat&, const Box&) { return std::nullopt; }
}}
