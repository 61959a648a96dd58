#pragma once
// A rig's calibration (calib.json version 2, "model": "rig"; docs/formats.md): several cameras,
// each with its own camera model, and the rig's extrinsics, each camera's frame from the
// reference camera's:
//
//   p_camera = R(rotation) p_reference + translation   (angle-axis radians, board units)
//
//   model::RigModel rig = model::LoadRigCalibration("rig.json");
//   const model::RigModel::Camera& right = rig.Camera("cam1", "--camera");

#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/model/camera_model.h"

namespace orthocal::model {

struct RigModel {
  struct Camera {
    std::string id;
    CameraModel model;               // its views at the rig's poses of their moments
    ViewPose camera_from_reference;  // identity for the reference camera
    // Of (rotation vector, translation): rad² and board units²; zero for the reference.
    Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
    int moments_shared = 0;  // moments it and the reference camera both used
    int corners = 0;         // its corners in the joint refinement
    double rms = 0;          // their RMS there, px
    double alone_rms = 0;    // its own calibration's RMS, before the joint refinement, px
  };
  std::string source;  // the file it was read from, for messages
  std::string manifest;
  int reference = 0;
  std::vector<Camera> cameras;
  std::vector<std::string> moments;            // every moment some camera used
  std::vector<ViewPose> reference_from_board;  // per moment, in the reference frame
  double rms = 0, sigma = 0;                   // px over every camera's corners
  int iterations = 0;
  std::vector<std::string> notes;

  // The camera of that id; throws InputError naming `flag` and the rig's cameras for another.
  const Camera& Find(const std::string& id, const std::string& flag) const;
  // camera b's frame from camera a's: p_b = R p_a + t.
  ViewPose Between(size_t a, size_t b) const;
  // "cam0, cam1": the cameras' ids, for messages.
  std::string Ids() const;
};

}  // namespace orthocal::model
