#include "orthocal/interop/camera_export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/core.hpp>

#include "crosscheck/solver_options.h"
#include "export_text.h"
#include "orthocal/core/error.h"

namespace orthocal::interop {
namespace {

constexpr int kCoefficients[] = {4, 5, 8, 12, 4};  // by ClassicalModel, in its order

int CoefficientCount(ClassicalModel m) { return kCoefficients[static_cast<int>(m)]; }

// The classical pixel of a camera-frame point p (z > 0): intrinsics k = (fx, fy, cx, cy) and
// coefficients d in OpenCV's order and formulas (calib3d's projectPoints and
// fisheye::projectPoints). N is the number of coefficients d holds (4, 5 or 8).
template <int N, typename T>
void ProjectPoint(ClassicalModel model, const T* p, const T* k, const T* d, T* u, T* v) {
  using std::atan;
  using std::sqrt;
  const T x = p[0] / p[2], y = p[1] / p[2];
  const T r2 = x * x + y * y;
  T xd, yd;
  if (model == ClassicalModel::kFisheye4) {
    // θ_d / r → 1 on the axis (and sqrt's derivative is not finite at 0).
    T scale(1.0);
    if (r2 > T(1e-24)) {
      const T r = sqrt(r2);
      const T theta = atan(r);
      const T th2 = theta * theta;
      scale = theta * (1.0 + th2 * (d[0] + th2 * (d[1] + th2 * (d[2] + th2 * d[3])))) / r;
    }
    xd = scale * x;
    yd = scale * y;
  } else {
    const T r4 = r2 * r2, r6 = r4 * r2;
    T radial = 1.0 + d[0] * r2 + d[1] * r4;
    if constexpr (N >= 5) radial += d[4] * r6;
    if constexpr (N >= 8) radial /= 1.0 + d[5] * r2 + d[6] * r4 + d[7] * r6;
    xd = x * radial + 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x);
    yd = y * radial + d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y;
  }
  *u = k[0] * xd + k[2];
  *v = k[1] * yd + k[3];
}

// ProjectPoint of R(w)·ray.
template <int N, typename T>
void ProjectRotated(ClassicalModel model, const T* w, const Eigen::Vector3d& ray, const T* k,
                    const T* d, T* u, T* v) {
  const T in[3] = {T(ray.x()), T(ray.y()), T(ray.z())};
  T p[3];
  ceres::AngleAxisRotatePoint(w, in, p);
  ProjectPoint<N>(model, p, k, d, u, v);
}

// The same in doubles, with the coefficient count of the model.
void ProjectRotatedAny(ClassicalModel model, const double* w, const Eigen::Vector3d& ray,
                       const double* k, const double* d, double* u, double* v) {
  switch (CoefficientCount(model)) {
    case 5:
      ProjectRotated<5>(model, w, ray, k, d, u, v);
      break;
    case 8:
      ProjectRotated<8>(model, w, ray, k, d, u, v);
      break;
    default:
      ProjectRotated<4>(model, w, ray, k, d, u, v);
      break;
  }
}

// Rays within 89.99994° of the axis (1e-6 of the length in z): beyond, x/z is not worth holding.
bool InFront(const Eigen::Vector3d& p) { return p.z() > 1e-6 * p.norm(); }

template <int N>
struct PixelResidual {
  ClassicalModel model;
  Eigen::Vector3d ray;
  Eigen::Vector2d pixel;
  template <typename T>
  bool operator()(const T* k, const T* d, const T* w, T* r) const {
    T u, v;
    ProjectRotated<N>(model, w, ray, k, d, &u, &v);
    r[0] = u - pixel.x();
    r[1] = v - pixel.y();
    return true;
  }
};

using Sample = ClassicalGrid::Sample;

// The covered pixels of a grid `step` px apart starting at `offset`, with their rays; counts the
// grid's pixels, the covered ones, and the covered ones whose ray no classical model holds.
std::vector<Sample> GridSamples(const model::CameraModel& m, double level, double step,
                                double offset, int* total, int* covered, int* unrepresentable) {
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  std::vector<Sample> out;
  *total = *covered = *unrepresentable = 0;
  for (double y = offset; y <= m.height - 1; y += step) {
    for (double x = offset; x <= m.width - 1; x += step) {
      ++*total;
      const Eigen::Vector2d pixel(x, y);
      if (!coverage.Inside(pixel)) continue;
      ++*covered;
      const auto ray = m.Unproject(pixel, level);
      if (!ray || !InFront(*ray)) {
        ++*unrepresentable;
        continue;
      }
      out.push_back({*ray, pixel});
    }
  }
  return out;
}

template <int N>
void Solve(const std::vector<Sample>& samples, ClassicalModel model, double* k, double* d,
           double* w) {
  ceres::Problem problem;
  for (const Sample& s : samples) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PixelResidual<N>, 2, 4, N, 3>(
                                 new PixelResidual<N>{model, s.ray, s.pixel}),
                             nullptr, k, d, w);
  }
  const ceres::Solver::Options options = QuietSolverOptions(ceres::DENSE_QR, 300, 1e-15, 1e-15);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
}

std::string Number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  std::string s = buf;
  // A number a YAML or Python reader takes as a float, not an int.
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

}  // namespace

std::string List(const std::vector<double>& values) {
  std::string s = "[";
  for (size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + Number(values[i]);
  return s + "]";
}

std::string Provenance(const ClassicalFit& f, const std::string& source, const char* comment) {
  char buf[1024];
  const Eigen::Vector3d& w = f.rotation;
  std::snprintf(buf, sizeof buf,
                "%s Exported by orthocal from %s: %s fitted to orthocal's projection at level %g.\n"
                "%s Over %d pixels of the covered frame (%.0f %% of it): %.4f px RMS, %.4f px max "
                "from orthocal's map.\n"
                "%s Its camera frame is orthocal's rotated by %.4f deg (Rodrigues %.9g %.9g %.9g): "
                "rotate poses "
                "from orthocal's calib.json by it.\n",
                comment, source.c_str(), model::ClassicalModelName(f.model).c_str(), f.level,
                comment, f.points, 100 * f.covered_fraction, f.rms, f.max, comment,
                w.norm() * 180 / M_PI, w.x(), w.y(), w.z());
  return buf;
}

std::vector<double> CameraMatrixRowMajor(const ClassicalFit& f) {
  return {f.fx, 0, f.cx, 0, f.fy, f.cy, 0, 0, 1};
}

void Require(const ClassicalFit& f, std::initializer_list<ClassicalModel> allowed,
             const char* format) {
  for (ClassicalModel m : allowed) {
    if (f.model == m) return;
  }
  std::string names;
  for (ClassicalModel m : allowed)
    names += (names.empty() ? "" : ", ") + model::ClassicalModelName(m);
  throw InputError(std::string("--model ") + model::ClassicalModelName(f.model) +
                   " cannot be written as " + format + ": give one of " + names);
}

std::optional<ClassicalModel> ExportModelFromName(const std::string& name) {
  const std::optional<ClassicalModel> m = model::ClassicalModelFromName(name);
  if (m == ClassicalModel::kThinPrism12) return std::nullopt;
  return m;
}

ClassicalGrid SampleClassicalGrid(const model::CameraModel& m, double level) {
  ClassicalGrid g;
  g.source = m.source;
  g.width = m.width;
  g.height = m.height;
  g.level = level;
  // About 96 grid steps along the longer side: 7000 samples on a 4:3 frame.
  const double step = std::max(2.0, std::round(std::max(m.width, m.height) / 96.0));
  int total = 0, covered = 0, unrepresentable = 0;
  g.fit = GridSamples(m, level, step, 0.25 * step, &total, &covered, &unrepresentable);
  g.check = GridSamples(m, level, step, 0.75 * step, &g.check_total, &g.check_covered,
                        &g.check_unrepresentable);
  // The start: K of orthocal's model at the axis (every core is u ≈ (x/z, y/z) there).
  Eigen::Matrix2d j;
  m.Forward(Eigen::Vector2d::Zero(), level, &j);
  g.start[0] = j(0, 0);
  g.start[1] = j(1, 1);
  g.start[2] = m.principal_point.x();
  g.start[3] = m.principal_point.y();
  return g;
}

ClassicalFit FitClassical(const model::CameraModel& m, ClassicalModel kind, double level) {
  return FitClassical(SampleClassicalGrid(m, level), kind);
}

ClassicalFit FitClassical(const ClassicalGrid& g, ClassicalModel kind) {
  if (g.fit.size() < 50) {
    throw InputError(
        g.source + ": only " + std::to_string(g.fit.size()) +
        " grid pixels of the covered frame have rays in front of the camera, too few to fit " +
        model::ClassicalModelName(kind) + "; export --format maps instead");
  }
  ClassicalFit f;
  f.model = kind;
  f.width = g.width;
  f.height = g.height;
  f.level = g.level;
  double k[4] = {g.start[0], g.start[1], g.start[2], g.start[3]};
  std::vector<double> d(static_cast<size_t>(CoefficientCount(kind)),
                        0.0);  // no distortion to start
  double w[3] = {0, 0, 0};     // the classical camera frame's rotation from orthocal's
  switch (kind) {
    case ClassicalModel::kRadtan4:
    case ClassicalModel::kFisheye4:
      Solve<4>(g.fit, kind, k, d.data(), w);
      break;
    case ClassicalModel::kBrown5:
      Solve<5>(g.fit, kind, k, d.data(), w);
      break;
    case ClassicalModel::kRational8:
      // From the 5-coefficient fit: the rational model's denominator starts at 1.
      Solve<5>(g.fit, ClassicalModel::kBrown5, k, d.data(), w);
      Solve<8>(g.fit, kind, k, d.data(), w);
      break;
    case ClassicalModel::kThinPrism12:
      throw InputError(
          "opencv-thinprism-12 is not an export model: give opencv-radtan-4, "
          "opencv-5, opencv-rational-8 or opencv-fisheye-4");
  }
  f.rotation = Eigen::Vector3d(w[0], w[1], w[2]);
  f.fx = k[0];
  f.fy = k[1];
  f.cx = k[2];
  f.cy = k[3];
  f.dist = d;

  double sum = 0;
  for (const Sample& s : g.check) {
    double u = 0, v = 0;
    ProjectRotatedAny(kind, w, s.ray, k, d.data(), &u, &v);
    const double e = std::hypot(u - s.pixel.x(), v - s.pixel.y());
    sum += e * e;
    f.max = std::max(f.max, std::isfinite(e) ? e : INFINITY);
  }
  f.points = static_cast<int>(g.check.size());
  f.rms = g.check.empty() ? INFINITY : std::sqrt(sum / static_cast<double>(g.check.size()));
  f.unrepresentable = g.check_unrepresentable;
  f.covered_fraction =
      g.check_total > 0 ? static_cast<double>(g.check_covered) / g.check_total : 0.0;
  return f;
}

std::optional<Eigen::Vector2d> ProjectClassical(const ClassicalFit& f,
                                                const Eigen::Vector3d& point) {
  const Eigen::Vector3d p = f.RotationMatrix() * point;
  if (!InFront(p)) return std::nullopt;
  const double k[4] = {f.fx, f.fy, f.cx, f.cy};
  const double zero[3] = {0, 0, 0};
  double u = 0, v = 0;
  ProjectRotatedAny(f.model, zero, p, k, f.dist.data(), &u, &v);
  return Eigen::Vector2d(u, v);
}

Eigen::Matrix3d ClassicalFit::RotationMatrix() const {
  double r[9];
  const double w[3] = {rotation.x(), rotation.y(), rotation.z()};
  ceres::AngleAxisToRotationMatrix(w, r);  // column-major
  return Eigen::Map<const Eigen::Matrix3d>(r);
}

std::string OpenCvYaml(const ClassicalFit& f, const std::string& source) {
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs.writeComment(Provenance(f, source, "").substr(1));
  fs << "calibration_source" << source;
  fs << "distortion_model" << model::ClassicalModelName(f.model);
  fs << "image_width" << f.width << "image_height" << f.height;
  const cv::Mat k = (cv::Mat_<double>(3, 3) << f.fx, 0, f.cx, 0, f.fy, f.cy, 0, 0, 1);
  fs << "camera_matrix" << k;
  // cv::fisheye takes D as 4×1; calibrateCamera's coefficients are 1×N.
  cv::Mat d(f.dist, true);
  if (f.model != ClassicalModel::kFisheye4) d = d.reshape(1, 1);
  fs << "distortion_coefficients" << d;
  fs << "level" << f.level;
  fs << "rotation_from_orthocal"
     << cv::Mat(cv::Vec3d(f.rotation.x(), f.rotation.y(), f.rotation.z()));
  fs << "approximation_rms_px" << f.rms << "approximation_max_px" << f.max;
  fs << "approximation_points" << f.points;
  return fs.releaseAndGetString();
}

std::string KalibrCamchainEntry(const ClassicalFit& f, int index, const std::string& overlaps,
                                const Eigen::Matrix4d* cn_from_cnm1) {
  Require(f, {ClassicalModel::kRadtan4, ClassicalModel::kFisheye4}, "a Kalibr camchain");
  const std::string cam = "cam" + std::to_string(index);
  std::string s = cam + ":\n";
  if (cn_from_cnm1) {
    s += "  T_cn_cnm1:\n";
    for (int r = 0; r < 4; ++r) {
      const Eigen::Vector4d row = cn_from_cnm1->row(r).transpose();
      s += "  - " + List({row[0], row[1], row[2], row[3]}) + "\n";
    }
  }
  s += "  camera_model: pinhole\n";
  s += "  intrinsics: " + List({f.fx, f.fy, f.cx, f.cy}) + "\n";
  s += std::string("  distortion_model: ") +
       (f.model == ClassicalModel::kFisheye4 ? "equidistant" : "radtan") + "\n";
  s += "  distortion_coeffs: " + List(f.dist) + "\n";
  s += "  resolution: [" + std::to_string(f.width) + ", " + std::to_string(f.height) + "]\n";
  s += "  cam_overlaps: [" + overlaps + "]\n";
  s += "  rostopic: /" + cam + "/image_raw\n";
  return s;
}

std::string KalibrCamchain(const ClassicalFit& f, const std::string& source) {
  Require(f, {ClassicalModel::kRadtan4, ClassicalModel::kFisheye4}, "a Kalibr camchain");
  return Provenance(f, source, "#") + KalibrCamchainEntry(f, 0, "", nullptr);
}

std::string MrcalCameraModel(const ClassicalFit& f, const std::string& source) {
  return MrcalCameraModel(f, source,
                          {f.rotation.x(), f.rotation.y(), f.rotation.z(), 0.0, 0.0, 0.0},
                          "the reference is orthocal's camera frame, this camera at its origin, "
                          "rotated by\n    # the fit's rotation (Rodrigues), no translation");
}

std::string MrcalCameraModel(const ClassicalFit& f, const std::string& source,
                             const std::array<double, 6>& rt_cam_ref,
                             const std::string& reference) {
  Require(f, {ClassicalModel::kRational8, ClassicalModel::kBrown5}, "an mrcal .cameramodel");
  std::vector<double> intrinsics = {f.fx, f.fy, f.cx, f.cy};
  intrinsics.insert(intrinsics.end(), f.dist.begin(), f.dist.end());
  std::string s = Provenance(f, source, "#");
  s += "{\n";
  s += std::string("    'lensmodel':  '") +
       (f.model == ClassicalModel::kRational8 ? "LENSMODEL_OPENCV8" : "LENSMODEL_OPENCV5") + "',\n";
  s += "    # fx, fy, cx, cy, then the distortion coefficients in OpenCV's order\n";
  s += "    'intrinsics': " + List(intrinsics) + ",\n";
  s += "    # rt_cam_ref: " + reference + "\n";
  s += "    'extrinsics': " + List(std::vector<double>(rt_cam_ref.begin(), rt_cam_ref.end())) +
       ",\n";
  s += "    'imagersize': [" + std::to_string(f.width) + ", " + std::to_string(f.height) + "],\n";
  s += "}\n";
  return s;
}

std::string RosCameraInfo(const ClassicalFit& f, const std::string& source) {
  return RosCameraInfo(f, source, "orthocal", {1, 0, 0, 0, 1, 0, 0, 0, 1},
                       {f.fx, 0, f.cx, 0, 0, f.fy, f.cy, 0, 0, 0, 1, 0});
}

std::string RosCameraInfo(const ClassicalFit& f, const std::string& source, const std::string& name,
                          const std::array<double, 9>& rectification,
                          const std::array<double, 12>& projection) {
  Require(f, {ClassicalModel::kBrown5, ClassicalModel::kRational8, ClassicalModel::kFisheye4},
          "a ROS camera_info");
  const char* model = f.model == ClassicalModel::kBrown5      ? "plumb_bob"
                      : f.model == ClassicalModel::kRational8 ? "rational_polynomial"
                                                              : "equidistant";
  auto matrix = [](const char* name, int rows, int cols, const std::vector<double>& data) {
    return std::string(name) + ":\n  rows: " + std::to_string(rows) +
           "\n  cols: " + std::to_string(cols) + "\n  data: " + List(data) + "\n";
  };
  std::string s = Provenance(f, source, "#");
  s += "image_width: " + std::to_string(f.width) + "\n";
  s += "image_height: " + std::to_string(f.height) + "\n";
  s += "camera_name: " + name + "\n";
  s += matrix("camera_matrix", 3, 3, CameraMatrixRowMajor(f));
  s += std::string("distortion_model: ") + model + "\n";
  s += matrix("distortion_coefficients", 1, static_cast<int>(f.dist.size()), f.dist);
  s += matrix("rectification_matrix", 3, 3,
              std::vector<double>(rectification.begin(), rectification.end()));
  s += matrix("projection_matrix", 3, 4, std::vector<double>(projection.begin(), projection.end()));
  return s;
}

std::string NpyMaps(const RemapMaps& maps) {
  cv::Mat xy;
  cv::merge(std::vector<cv::Mat>{maps.map_x, maps.map_y}, xy);
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" +
                       std::to_string(xy.rows) + ", " + std::to_string(xy.cols) + ", 2), }";
  // Magic (6), version (2), header length (2), then the header padded with spaces to a multiple of
  // 64 bytes in all, ending in a newline.
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  std::string s("\x93NUMPY\x01\x00", 8);
  s += static_cast<char>(header.size() & 0xff);
  s += static_cast<char>((header.size() >> 8) & 0xff);
  s += header;
  const size_t bytes = xy.total() * xy.elemSize();
  const size_t at = s.size();
  s.resize(at + bytes);
  // float32 little-endian: the machine's own order on every platform orthocal builds for.
  for (int r = 0; r < xy.rows; ++r) {
    std::memcpy(&s[at + static_cast<size_t>(r) * xy.cols * xy.elemSize()], xy.ptr(r),
                xy.cols * xy.elemSize());
  }
  return s;
}

std::string OpenCvMapsYaml(const RemapMaps& maps, const std::string& source) {
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs.writeComment(" Exported by orthocal from " + source +
                  ": for every output pixel, the source pixel (cv::remap(image, out, mapx, mapy, "
                  "INTER_LINEAR)).");
  fs << "calibration_source" << source;
  fs << "image_width" << maps.map_x.cols << "image_height" << maps.map_x.rows;
  if (maps.has_camera_matrix) {
    cv::Mat k(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) k.at<double>(r, c) = maps.camera_matrix(r, c);
    }
    fs << "camera_matrix" << k;
  }
  fs << "interpolation_max_px" << maps.interpolation_max;
  fs << "mapx" << maps.map_x << "mapy" << maps.map_y;
  return fs.releaseAndGetString();
}

std::vector<ClassicalModel> ExportCandidates(const std::string& format, const std::string& flag) {
  if (format == "kalibr") return {ClassicalModel::kRadtan4, ClassicalModel::kFisheye4};
  if (format == "mrcal") return {ClassicalModel::kRational8};
  if (format == "opencv" || format == "ros")
    return {ClassicalModel::kBrown5, ClassicalModel::kFisheye4, ClassicalModel::kRational8};
  throw InputError(flag + " '" + format + "': give opencv, kalibr, mrcal or ros");
}

ClassicalChoice ChooseClassical(const model::CameraModel& model, double level,
                                const std::vector<ClassicalModel>& candidates) {
  const ClassicalGrid grid = SampleClassicalGrid(model, level);
  ClassicalChoice out;
  for (ClassicalModel c : candidates) out.fits.push_back(FitClassical(grid, c));
  size_t best = 0;
  for (size_t i = 1; i < out.fits.size(); ++i) {
    if (out.fits[i].rms < out.fits[best].rms) best = i;
  }
  out.chosen = best;
  for (size_t i = 0; i < out.fits.size(); ++i) {
    if (out.fits[i].rms <= std::max(1.1 * out.fits[best].rms, out.fits[best].rms + 0.005)) {
      out.chosen = i;
      break;
    }
  }
  return out;
}

std::string ExportText(const std::string& format, const ClassicalFit& fit,
                       const std::string& source) {
  if (format == "opencv") return OpenCvYaml(fit, source);
  if (format == "kalibr") return KalibrCamchain(fit, source);
  if (format == "mrcal") return MrcalCameraModel(fit, source);
  if (format == "ros") return RosCameraInfo(fit, source);
  throw InputError("format '" + format + "': give opencv, kalibr, mrcal or ros");
}

}  // namespace orthocal::interop
