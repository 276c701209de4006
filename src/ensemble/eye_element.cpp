// placeholder until the eye pipeline lands: measures nothing.
#include "slface/ensemble.hpp"
namespace slface { inline namespace v1 {
EyeElement lem_eye_element(const cv::Mat&, const Box&, bool) { return {}; }
}}
