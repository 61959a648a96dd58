#include "orthocal/interop/rig_export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "export_text.h"
#include "orthocal/core/error.h"

namespace orthocal::interop {
namespace {

cv::Mat CameraMatrix(const ClassicalFit& f) {
  return (cv::Mat_<double>(3, 3) << f.fx, 0, f.cx, 0, f.fy, f.cy, 0, 0, 1);
}

// D as OpenCV takes it: 4 × 1 for cv::fisheye, 1 × N for calib3d.
cv::Mat Distortion(const ClassicalFit& f) {
  cv::Mat d(f.dist, true);
  return f.model == ClassicalModel::kFisheye4 ? d : d.reshape(1, 1);
}

template <int R, int C>
cv::Mat ToCv(const Eigen::Matrix<double, R, C>& m) {
  cv::Mat out;
  cv::eigen2cv(m, out);
  return out;
}

template <int R, int C>
Eigen::Matrix<double, R, C> ToEigen(const cv::Mat& m) {
  Eigen::Matrix<double, R, C> out;
  cv::cv2eigen(m, out);
  return out;
}

void CheckPair(const RigClassical& rig, size_t a, size_t b) {
  if (a >= rig.ids.size() || b >= rig.ids.size() || a == b)
    throw InputError("a stereo pair needs two different cameras of the rig");
}

}  // namespace

Eigen::Matrix3d RigClassical::R(size_t a, size_t b) const {
  return rotation[b] * rotation[a].transpose();
}

Eigen::Vector3d RigClassical::T(size_t a, size_t b) const {
  return translation[b] - R(a, b) * translation[a];
}

RigClassical FitRigClassical(const model::RigModel& rig, double level,
                             const std::vector<ClassicalModel>& candidates) {
  RigClassical out;
  out.reference = rig.reference;
  const model::RigModel::Camera& ref = rig.cameras[static_cast<size_t>(rig.reference)];
  out.units = ref.model.board_units.empty() ? "board units" : ref.model.board_units;
  for (const model::RigModel::Camera& c : rig.cameras) {
    out.ids.push_back(c.id);
    out.choices.push_back(
        ChooseClassical(c.model, std::isnan(level) ? c.model.DefaultLevel() : level, candidates));
  }
  // One kind for all: the simplest whose worst camera is near the best worst.
  std::vector<double> worst(candidates.size(), 0.0);
  for (size_t k = 0; k < candidates.size(); ++k) {
    for (const ClassicalChoice& c : out.choices) worst[k] = std::max(worst[k], c.fits[k].rms);
  }
  const double best = *std::min_element(worst.begin(), worst.end());
  size_t chosen = 0;
  while (chosen + 1 < worst.size() && !(worst[chosen] <= std::max(1.1 * best, best + 0.005)))
    ++chosen;
  for (ClassicalChoice& c : out.choices) c.chosen = chosen;
  const Eigen::Matrix3d c_ref =
      out.choices[static_cast<size_t>(rig.reference)].fit().RotationMatrix();
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const Eigen::Matrix3d c = out.choices[i].fit().RotationMatrix();
    const model::ViewPose& e = rig.cameras[i].camera_from_reference;
    out.rotation.push_back(c * e.RotationMatrix() * c_ref.transpose());
    out.translation.push_back(c * e.translation);
  }
  return out;
}

StereoRectification RectifyStereo(const RigClassical& rig, size_t a, size_t b, double alpha) {
  CheckPair(rig, a, b);
  const ClassicalFit& fa = rig.fit(a);
  const ClassicalFit& fb = rig.fit(b);
  const cv::Size size(fa.width, fa.height);
  const cv::Mat r = ToCv<3, 3>(rig.R(a, b));
  const cv::Mat t = ToCv<3, 1>(rig.T(a, b));
  cv::Mat r1, r2, p1, p2, q;
  if (fa.model == ClassicalModel::kFisheye4) {
    cv::fisheye::stereoRectify(CameraMatrix(fa), Distortion(fa), CameraMatrix(fb), Distortion(fb),
                               size, r, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, size, alpha,
                               1.0);
  } else {
    cv::stereoRectify(CameraMatrix(fa), Distortion(fa), CameraMatrix(fb), Distortion(fb), size, r,
                      t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, alpha, size);
  }
  StereoRectification s;
  s.alpha = alpha;
  s.R1 = ToEigen<3, 3>(r1);
  s.R2 = ToEigen<3, 3>(r2);
  s.P1 = ToEigen<3, 4>(p1);
  s.P2 = ToEigen<3, 4>(p2);
  s.Q = ToEigen<4, 4>(q);
  const Eigen::Vector3d tv = rig.T(a, b);
  Eigen::Matrix3d tx;
  tx << 0, -tv.z(), tv.y(), tv.z(), 0, -tv.x(), -tv.y(), tv.x(), 0;
  s.E = tx * rig.R(a, b);
  const Eigen::Matrix3d ka = ToEigen<3, 3>(CameraMatrix(fa)), kb = ToEigen<3, 3>(CameraMatrix(fb));
  s.F = kb.inverse().transpose() * s.E * ka.inverse();
  return s;
}

std::string OpenCvStereoYaml(const RigClassical& rig, size_t a, size_t b,
                             const StereoRectification& s, const std::string& source) {
  CheckPair(rig, a, b);
  const ClassicalFit& fa = rig.fit(a);
  const ClassicalFit& fb = rig.fit(b);
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs.writeComment(" The stereo pair " + rig.ids[a] + " (1, left) and " + rig.ids[b] +
                  " (2, right); R, T: camera 2 from camera 1 (p2 = R p1 + T, as "
                  "cv::stereoRectify takes them), T in " +
                  rig.units + ".");
  fs.writeComment(Provenance(fa, source + " (camera " + rig.ids[a] + ")", "").substr(1));
  fs.writeComment(Provenance(fb, source + " (camera " + rig.ids[b] + ")", "").substr(1));
  fs << "calibration_source" << source;
  fs << "camera_1" << rig.ids[a] << "camera_2" << rig.ids[b];
  fs << "distortion_model" << model::ClassicalModelName(fa.model);
  fs << "image_width" << fa.width << "image_height" << fa.height;
  fs << "image_width_2" << fb.width << "image_height_2" << fb.height;
  fs << "K1" << CameraMatrix(fa) << "D1" << Distortion(fa);
  fs << "K2" << CameraMatrix(fb) << "D2" << Distortion(fb);
  fs << "R" << ToCv<3, 3>(rig.R(a, b)) << "T" << ToCv<3, 1>(rig.T(a, b));
  fs << "units" << rig.units;
  fs << "E" << ToCv<3, 3>(s.E) << "F" << ToCv<3, 3>(s.F);
  fs << "rectify_flags"
     << "CALIB_ZERO_DISPARITY"
     << "rectify_alpha" << s.alpha;
  fs << "R1" << ToCv<3, 3>(s.R1) << "R2" << ToCv<3, 3>(s.R2);
  fs << "P1" << ToCv<3, 4>(s.P1) << "P2" << ToCv<3, 4>(s.P2) << "Q" << ToCv<4, 4>(s.Q);
  for (const auto& [name, f] : {std::make_pair("rotation_from_orthocal_1", &fa),
                                std::make_pair("rotation_from_orthocal_2", &fb)}) {
    fs << name << cv::Mat(cv::Vec3d(f->rotation.x(), f->rotation.y(), f->rotation.z()));
  }
  fs << "approximation_rms_px_1" << fa.rms << "approximation_rms_px_2" << fb.rms;
  return fs.releaseAndGetString();
}

std::string KalibrRigCamchain(const RigClassical& rig, const std::string& source) {
  std::string s;
  for (size_t c = 0; c < rig.ids.size(); ++c)
    s += Provenance(rig.fit(c),
                    source + " (camera " + rig.ids[c] + " as cam" + std::to_string(c) + ")", "#");
  s += "# T_cn_cnm1: camera n from camera n - 1 (p_n = T p_n-1), translations in " + rig.units +
       "\n";
  for (size_t c = 0; c < rig.ids.size(); ++c) {
    std::string overlaps;
    for (size_t o = 0; o < rig.ids.size(); ++o) {
      if (o != c) overlaps += (overlaps.empty() ? "" : ", ") + std::to_string(o);
    }
    Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
    if (c > 0) {
      t.topLeftCorner<3, 3>() = rig.R(c - 1, c);
      t.topRightCorner<3, 1>() = rig.T(c - 1, c);
    }
    s += KalibrCamchainEntry(rig.fit(c), static_cast<int>(c), overlaps, c > 0 ? &t : nullptr);
  }
  return s;
}

std::string MrcalRigCameraModel(const RigClassical& rig, size_t c, const std::string& source) {
  const Eigen::AngleAxisd r(rig.rotation[c]);
  const Eigen::Vector3d w = r.angle() * r.axis();
  const Eigen::Vector3d& t = rig.translation[c];
  return MrcalCameraModel(rig.fit(c), source + " (camera " + rig.ids[c] + ")",
                          {w.x(), w.y(), w.z(), t.x(), t.y(), t.z()},
                          "the reference is the camera frame of the rig's reference camera " +
                              rig.ids[static_cast<size_t>(rig.reference)] +
                              " (its classical model's), in " + rig.units);
}

std::string RosRigCameraInfo(const RigClassical& rig, size_t a, size_t b, int side,
                             const StereoRectification& s, const std::string& source) {
  CheckPair(rig, a, b);
  const size_t c = side == 0 ? a : b;
  const Eigen::Matrix3d& r = side == 0 ? s.R1 : s.R2;
  const Eigen::Matrix<double, 3, 4>& p = side == 0 ? s.P1 : s.P2;
  std::array<double, 9> rect;
  std::array<double, 12> proj;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) rect[static_cast<size_t>(3 * i + j)] = r(i, j);
    for (int j = 0; j < 4; ++j) proj[static_cast<size_t>(4 * i + j)] = p(i, j);
  }
  return RosCameraInfo(rig.fit(c), source + " (camera " + rig.ids[c] + ")", rig.ids[c], rect, proj);
}

}  // namespace orthocal::interop
