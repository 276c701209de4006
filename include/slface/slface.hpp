// The C++ API of libslface, every layer but the advanced LEM stages (slface/ensemble/sys/) and
// the research harnesses (slface/research/): link slface::slface (or the layers you use:
// slface::core, slface::io, slface::views). The layers and their rules: docs/ARCHITECTURE.md.
#pragma once

// core: types, errors, version, video decoding, the SVM wrapper, smoothing
#include "slface/core/smoothing.hpp"
#include "slface/core/svm.hpp"
#include "slface/core/types.hpp"
#include "slface/core/version.hpp"
#include "slface/core/video_reader.hpp"
// face: detection, tracking, dlib's 68 points
#include "slface/face/face_tracker.hpp"
#include "slface/face/landmarks.hpp"
// the four components
#include "slface/headpose/head_pose.hpp"
#include "slface/headpose/pose_features.hpp"
#include "slface/headpose/profile_yaw.hpp"
#include "slface/ensemble/landmark_ensemble.hpp"
#include "slface/features/features.hpp"
#include "slface/states/states.hpp"
// pipeline: the analyzer, frame streams, the Track and the analysis over it
#include "slface/pipeline/analyzer.hpp"
#include "slface/pipeline/events.hpp"
#include "slface/pipeline/segments.hpp"
// io: EAF, CSV, time series (slface::io)
#include "slface/io/csv.hpp"
#include "slface/io/eaf.hpp"
#include "slface/io/track_eaf.hpp"
// views: timeline, box plots, overlay video (slface::views)
#include "slface/views/plot.hpp"
#include "slface/views/track_views.hpp"
