// The whole C++ API of libslface.
#pragma once

#include "slface/csv.hpp"
#include "slface/elan.hpp"
#include "slface/ensemble.hpp"
#include "slface/ensemble_mouth.hpp"
#include "slface/face_tracker.hpp"
#include "slface/head_pose.hpp"
#include "slface/landmarks.hpp"
#include "slface/segments.hpp"
#include "slface/smoothing.hpp"
#include "slface/types.hpp"
#include "slface/version.hpp"
#include "slface/video.hpp"
