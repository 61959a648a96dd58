#pragma once
// calib.json (docs/formats.md, contract): writing and reading both models.
//
//  * version 1: the plane model of one board pose ("orthocal calibrate" on a single-pose
//    manifest writes this, unchanged since version 1 was defined);
//  * version 2, "model": "camera": the camera model of a multi-view set;
//  * version 2, "model": "rig": several cameras' models and the rig's extrinsics (rig_model.h).
//
// Readers accept both and say which they got:
//
//   model::CalibrationFile f = model::LoadCalibration("calib.json");
//   if (f.kind == model::ModelKind::kCamera) f.camera.Project(p, f.camera.DefaultLevel());

#include <string>
#include <variant>

#include "orthocal/model/camera_model.h"
#include "orthocal/model/plane_model.h"
#include "orthocal/model/rig_model.h"

namespace orthocal::model {

enum class ModelKind { kPlane, kCamera, kRig };

// What a calib.json holds: a plane model (version 1, or 2 with "model": "plane") or a camera
// model (version 2).
struct CalibrationFile {
  int version = 1;
  std::variant<PlaneModel, CameraModel, RigModel> model;
  ModelKind kind() const { return static_cast<ModelKind>(model.index()); }
  // The model held; each asserts the kind (check kind() first).
  const PlaneModel& plane() const { return std::get<PlaneModel>(model); }
  const CameraModel& camera() const { return std::get<CameraModel>(model); }
  const RigModel& rig() const { return std::get<RigModel>(model); }
};

// The file's text: version 1 for a plane model, version 2 for a camera model. Numbers carry full
// double precision, so identical models give byte-identical files.
std::string ToJson(const PlaneModel& model);
std::string ToJson(const CameraModel& model);
std::string ToJson(const RigModel& model);

// Throws InputError naming the file and field for a file that is not a valid calib.json.
CalibrationFile LoadCalibration(const std::string& path);
// The same, one camera of a rig taken out where `camera` is not empty: a rig's file then gives
// that camera's model (its id not in the rig, or `camera` given for a file that is not a rig, is
// an InputError naming `flag`).
CalibrationFile LoadCalibration(const std::string& path, const std::string& camera,
                                const std::string& flag);
// The same, for a caller that needs one kind: throws InputError, saying what the file is and
// what to do, for the other kind.
PlaneModel LoadPlaneCalibration(const std::string& path);
CameraModel LoadCameraCalibration(const std::string& path);
RigModel LoadRigCalibration(const std::string& path);

}  // namespace orthocal::model
