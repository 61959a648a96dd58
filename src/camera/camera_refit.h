#pragma once
// A camera's model made again at poses found elsewhere (a rig's joint refinement). Private to the
// camera module.

#include <map>
#include <string>

#include <Eigen/Core>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/model/camera_model.h"

namespace orthocal::camera {

// `alone` (CalibrateCamera's result on `detections`) with its views at `poses` (by view id; a
// view not in it keeps its pose) and its principal point at `principal_point`: P fitted in closed
// form at those poses (its core, degrees, outliers and excluded views as they were), then the
// inverse, the views, the uncertainty and the summary as CalibrateCamera makes them. At the poses
// of a joint least-squares solution this is that solution's P (P given the poses is linear).
CameraCalibration RefitAtPoses(const detect::ManifestDetection& detections,
                               const CameraCalibration& alone,
                               const std::map<std::string, model::ViewPose>& poses,
                               const Eigen::Vector2d& principal_point,
                               const std::function<void(const std::string&)>& progress = {});

}  // namespace orthocal::camera
