// The orthocal Python module: a calibration (calib.json) evaluated on numpy arrays.
//
//   import orthocal, numpy as np
//   cal = orthocal.load("calib.json")
//   pixels = cal.project(np.array([[0.1, -0.05, 0.3]]))     # camera model: N×3 points -> N×2
//   rays = cal.unproject(pixels)                             # N×2 pixels -> N×3 unit rays
//   out = cal.correct(image)                                 # undistorted (and photometric) image
//
// Every function takes a whole array and loops in C++, without the GIL. A point that cannot be
// mapped gives NaN in its row, and InputError (bad level, wrong shape, wrong image size) is raised
// as ValueError with orthocal's one-line message. docs/python.md describes it all.
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "orthocal/core/error.h"
#include "orthocal/core/parallel_for.h"
#include "orthocal/correct/camera_undistort.h"
#include "orthocal/correct/undistort.h"
#include "orthocal/interop/camera_export.h"
#include "orthocal/model/calibration_file.h"

namespace py = pybind11;

namespace orthocal::python {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;

// Below this many points one thread does the work: a second would not pay for itself.
constexpr size_t kMinPointsToSplit = 20000;

// Rows of an N×k array (a single point of k values is one row).
size_t Rows(const Doubles& a, const std::vector<int>& widths, const char* what) {
  const bool single = a.ndim() == 1;
  const py::ssize_t w = single ? a.shape(0) : (a.ndim() == 2 ? a.shape(1) : -1);
  for (int k : widths) {
    if (w == k) return single ? 1 : static_cast<size_t>(a.shape(0));
  }
  std::string want;
  for (int k : widths) want += (want.empty() ? "" : " or ") + std::string("N×") + std::to_string(k);
  throw InputError(std::string(what) + ": give an array of shape " + want + " (got " +
                   std::to_string(a.ndim()) + " dimensions, last " + std::to_string(w) + ")");
}

int Width(const Doubles& a) { return static_cast<int>(a.ndim() == 1 ? a.shape(0) : a.shape(1)); }

Doubles Output(size_t rows, int cols) {
  return Doubles({static_cast<py::ssize_t>(rows), static_cast<py::ssize_t>(cols)});
}

// out row k = f(in row k) for every row, on up to two threads without the GIL.
template <class F>
Doubles MapRows(const Doubles& in, size_t n, int in_width, int out_width, const F& f) {
  Doubles out = Output(n, out_width);
  const double* i = in.data();
  double* o = out.mutable_data();
  py::gil_scoped_release release;
  ParallelForRange(n, kMinPointsToSplit, [&](size_t begin, size_t end) {
    for (size_t k = begin; k < end; ++k) f(i + in_width * k, o + out_width * k);
  });
  return out;
}

cv::Mat MatOf(const py::array& image, const char* what) {
  const py::buffer_info b = image.request();
  if (b.ndim != 2 && b.ndim != 3)
    throw InputError(std::string(what) + ": give an H×W or H×W×C image array");
  const int channels = b.ndim == 3 ? static_cast<int>(b.shape[2]) : 1;
  int depth = -1;
  if (image.dtype().is(py::dtype::of<uint8_t>())) depth = CV_8U;
  if (image.dtype().is(py::dtype::of<uint16_t>())) depth = CV_16U;
  if (image.dtype().is(py::dtype::of<float>())) depth = CV_32F;
  if (depth < 0)
    throw InputError(std::string(what) + ": the image must be uint8, uint16 or float32");
  if (channels < 1 || channels > 4) throw InputError(std::string(what) + ": 1 to 4 channels");
  py::array c = py::array::ensure(image, py::array::c_style);
  const py::buffer_info cb = c.request();
  return cv::Mat(static_cast<int>(cb.shape[0]), static_cast<int>(cb.shape[1]),
                 CV_MAKETYPE(depth, channels), cb.ptr)
      .clone();
}

py::array ArrayOf(const cv::Mat& m) {
  std::vector<py::ssize_t> shape = {m.rows, m.cols};
  if (m.channels() > 1) shape.push_back(m.channels());
  py::array out;
  switch (m.depth()) {
    case CV_8U:
      out = py::array_t<uint8_t>(shape);
      break;
    case CV_16U:
      out = py::array_t<uint16_t>(shape);
      break;
    default:
      out = py::array_t<float>(shape);
      break;
  }
  const size_t row = static_cast<size_t>(m.cols) * m.elemSize();
  for (int r = 0; r < m.rows; ++r)
    std::memcpy(static_cast<char*>(out.mutable_data()) + r * row, m.ptr(r), row);
  return out;
}

class Calibration {
 public:
  explicit Calibration(const std::string& path, const std::string& camera = "")
      : path_(path), file_(model::LoadCalibration(path, camera, "camera")) {
    if (file_.kind() == model::ModelKind::kRig) {
      throw InputError(path + " is a rig of the cameras " + file_.rig().Ids() +
                       ": open one with camera='" + file_.rig().cameras.front().id +
                       "', or the rig with orthocal.Rig()");
    }
  }

  std::string kind() const { return camera() ? "camera" : "plane"; }
  int width() const { return camera() ? file_.camera().width : file_.plane().width; }
  int height() const { return camera() ? file_.camera().height : file_.plane().height; }
  std::vector<double> levels() const {
    return camera() ? file_.camera().levels : file_.plane().levels;
  }
  std::string path() const { return path_; }

  Doubles Project(const Doubles& points, std::optional<double> level) const {
    const model::CameraModel& m = Camera("project");
    const size_t n = Rows(points, {3}, "project(points)");
    const double l = Level(level);
    return MapRows(points, n, 3, 2, [&](const double* in, double* o) {
      const auto p = m.Project(Eigen::Vector3d(in[0], in[1], in[2]), l);
      o[0] = p ? p->x() : kNaN;
      o[1] = p ? p->y() : kNaN;
    });
  }

  Doubles Unproject(const Doubles& pixels, std::optional<double> level) const {
    const model::CameraModel& m = Camera("unproject");
    const size_t n = Rows(pixels, {2}, "unproject(pixels)");
    const double l = Level(level);
    return MapRows(pixels, n, 2, 3, [&](const double* in, double* o) {
      const auto r = m.Unproject(Eigen::Vector2d(in[0], in[1]), l);
      for (int k = 0; k < 3; ++k) o[k] = r ? (*r)[k] : kNaN;
    });
  }

  py::array_t<bool> Covered(const Doubles& pixels) const {
    const model::CameraModel& m = Camera("covered");
    const size_t n = Rows(pixels, {2}, "covered(pixels)");
    const model::CoverageIndex index = model::CoverageIndex::OfViews(m.views);
    py::array_t<bool> out(static_cast<py::ssize_t>(n));
    const double* in = pixels.data();
    bool* o = out.mutable_data();
    for (size_t i = 0; i < n; ++i) o[i] = index.Inside(Eigen::Vector2d(in[2 * i], in[2 * i + 1]));
    return out;
  }

  // Plane model: (board_x, board_y[, level]) -> (pixel_x, pixel_y, intensity).
  Doubles Forward(const Doubles& x) const {
    const model::PlaneModel& m = Plane("forward");
    const size_t n = Rows(x, {2, 3}, "forward(x)");
    const int w = Width(x);
    const double top = m.levels.empty() ? 1.0 : m.levels.back();
    return MapRows(x, n, w, 3, [&](const double* in, double* o) {
      const Eigen::Vector3d z = m.Forward(Eigen::Vector3d(in[0], in[1], w == 3 ? in[2] : top));
      o[0] = z.x();
      o[1] = z.y();
      o[2] = m.has_intensity() ? z.z() : kNaN;
    });
  }

  // Plane model: (pixel_x, pixel_y[, intensity]) -> (board_x, board_y, level).
  Doubles Inverse(const Doubles& y) const {
    const model::PlaneModel& m = Plane("inverse");
    const size_t n = Rows(y, {2, 3}, "inverse(y)");
    const int w = Width(y);
    if (m.inverse_inputs.size() == 3 && w != 3) {
      throw InputError(path_ +
                       ": this calibration's inverse takes pixel_x, pixel_y, intensity: give N×3");
    }
    return MapRows(y, n, w, 3, [&](const double* in, double* o) {
      const Eigen::Vector3d b = m.Inverse(Eigen::Vector3d(in[0], in[1], w == 3 ? in[2] : 0.0));
      for (int k = 0; k < 3; ++k) o[k] = b[k];
    });
  }

  // The remap maps of correct()'s geometry (float32 H×W each).
  py::tuple UndistortMaps(double alpha, std::optional<double> level) const {
    cv::Mat x, y;
    if (camera()) {
      const correct::CameraUndistorter u(file_.camera(), CameraOptions(alpha, level, false));
      x = u.map_x();
      y = u.map_y();
    } else {
      const correct::Undistorter u(file_.plane(), PlaneOptions(level, false));
      x = u.map_x();
      y = u.map_y();
    }
    return py::make_tuple(ArrayOf(x), ArrayOf(y));
  }

  // The image undistorted (geometry), and with photometric=True in level units (float32).
  py::array Correct(const py::array& image, bool photometric, double alpha,
                    std::optional<double> level) const {
    const cv::Mat in = MatOf(image, "correct(image)");
    cv::Mat out;
    if (camera()) {
      const correct::CameraUndistorter u(file_.camera(), CameraOptions(alpha, level, photometric));
      py::gil_scoped_release release;
      out = u.Apply(in);
    } else {
      const correct::Undistorter u(file_.plane(), PlaneOptions(level, photometric));
      py::gil_scoped_release release;
      out = u.Apply(in);
    }
    return ArrayOf(out);
  }

  // The classical model an export would write (orthocal export's choice, interop::ChooseClassical):
  // its name, distance from orthocal's projection, intrinsics and coefficients, every model tried,
  // and the file's text.
  py::dict Export(const std::string& format, const std::string& model_name,
                  std::optional<double> level) const {
    const model::CameraModel& m = Camera("export");
    std::vector<interop::ClassicalModel> candidates = interop::ExportCandidates(format, "format");
    if (model_name != "auto") {
      const auto chosen = interop::ExportModelFromName(model_name);
      if (!chosen) {
        throw InputError("model '" + model_name +
                         "': give auto, opencv-radtan-4, opencv-5, opencv-rational-8 or "
                         "opencv-fisheye-4");
      }
      candidates = {*chosen};
    }
    interop::ClassicalChoice choice;
    std::string text;
    {
      py::gil_scoped_release release;
      choice = interop::ChooseClassical(m, Level(level), candidates);
      text = interop::ExportText(format, choice.fit(), path_);
    }
    const interop::ClassicalFit& f = choice.fit();
    py::dict tried;
    for (const interop::ClassicalFit& t : choice.fits)
      tried[py::str(model::ClassicalModelName(t.model))] = py::make_tuple(t.rms, t.max);
    py::dict out;
    out["model"] = model::ClassicalModelName(f.model);
    out["rms"] = f.rms;
    out["max"] = f.max;
    out["fx"] = f.fx, out["fy"] = f.fy, out["cx"] = f.cx, out["cy"] = f.cy;
    out["dist"] = f.dist;
    out["tried"] = tried;
    out["text"] = text;
    return out;
  }

 private:
  bool camera() const { return file_.kind() == model::ModelKind::kCamera; }
  const model::CameraModel& Camera(const char* what) const {
    if (!camera()) {
      throw InputError(std::string(what) + "() needs a camera model (many views); " + path_ +
                       " is the plane model of one board pose: use forward() and inverse()");
    }
    return file_.camera();
  }
  const model::PlaneModel& Plane(const char* what) const {
    if (camera()) {
      throw InputError(std::string(what) + "() is for the plane model of one board pose; " + path_ +
                       " is a camera model: use project() and unproject()");
    }
    return file_.plane();
  }
  double Level(std::optional<double> level) const {
    const std::vector<double> l = levels();
    if (!level) return l.empty() ? 1.0 : l.back();
    if (!std::isfinite(*level) || l.empty() || *level < l.front() - 1e-9 ||
        *level > l.back() + 1e-9) {
      throw InputError("level " + std::to_string(*level) + " is outside the calibrated levels of " +
                       path_);
    }
    return *level;
  }
  correct::CameraUndistortOptions CameraOptions(double alpha, std::optional<double> level,
                                                bool photometric) const {
    correct::CameraUndistortOptions o;
    o.alpha = alpha;
    o.level = level;
    o.float_maps = true;
    o.photometric = photometric;
    return o;
  }
  correct::UndistortOptions PlaneOptions(std::optional<double> level, bool photometric) const {
    correct::UndistortOptions o;
    o.geometry = correct::Geometry::kCamera;
    o.level = level;
    o.float_maps = true;
    o.photometric = photometric;
    return o;
  }

  std::string path_;
  model::CalibrationFile file_;
};

// A rig's calib.json: its cameras (each a Calibration) and its extrinsics.
class Rig {
 public:
  explicit Rig(const std::string& path) : path_(path), rig_(model::LoadRigCalibration(path)) {}
  std::vector<std::string> cameras() const {
    std::vector<std::string> ids;
    for (const model::RigModel::Camera& c : rig_.cameras) ids.push_back(c.id);
    return ids;
  }
  std::string reference() const { return rig_.cameras[static_cast<size_t>(rig_.reference)].id; }
  Calibration Camera(const std::string& id) const {
    rig_.Find(id, "camera");
    return Calibration(path_, id);
  }
  // Camera b's frame from camera a's (default: the reference's): {"rotation": 3×3 R,
  // "rotation_vector", "translation", and "covariance" (6×6, of camera b from the reference)}.
  py::dict Extrinsics(const std::string& b, const std::string& a) const {
    const size_t ib = Index(b), ia = a.empty() ? static_cast<size_t>(rig_.reference) : Index(a);
    const model::ViewPose p = rig_.Between(ia, ib);
    const Eigen::Matrix3d r = p.RotationMatrix();
    Doubles rotation = Output(3, 3), covariance = Output(6, 6);
    Doubles vector({static_cast<py::ssize_t>(3)}), translation({static_cast<py::ssize_t>(3)});
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) rotation.mutable_at(i, j) = r(i, j);
      vector.mutable_at(i) = p.rotation[i];
      translation.mutable_at(i) = p.translation[i];
    }
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 6; ++j) covariance.mutable_at(i, j) = rig_.cameras[ib].covariance(i, j);
    }
    py::dict out;
    out["rotation"] = rotation;
    out["rotation_vector"] = vector;
    out["translation"] = translation;
    out["covariance"] = covariance;
    out["units"] = rig_.cameras[ib].model.board_units;
    return out;
  }

 private:
  size_t Index(const std::string& id) const {
    return static_cast<size_t>(&rig_.Find(id, "camera") - rig_.cameras.data());
  }
  std::string path_;
  model::RigModel rig_;
};

}  // namespace
}  // namespace orthocal::python

PYBIND11_MODULE(orthocal, m) {
  using orthocal::python::Calibration;
  m.doc() = "orthocal: a calibration (calib.json) evaluated on numpy arrays. See docs/python.md.";
  py::register_exception<orthocal::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<orthocal::NumericalFailure>(m, "NumericalFailure", PyExc_RuntimeError);
  py::class_<Calibration>(m, "Calibration")
      .def(py::init<const std::string&, const std::string&>(), py::arg("path"),
           py::arg("camera") = "", "Read calib.json; camera='ID' takes one camera of a rig's")
      .def_property_readonly("kind", &Calibration::kind,
                             "'camera' (many views) or 'plane' (one board pose)")
      .def_property_readonly("width", &Calibration::width)
      .def_property_readonly("height", &Calibration::height)
      .def_property_readonly("levels", &Calibration::levels)
      .def_property_readonly("path", &Calibration::path)
      .def("project", &Calibration::Project, py::arg("points"), py::arg("level") = py::none(),
           "Camera model: N×3 camera-frame points -> N×2 pixels (NaN where a point has no pixel)")
      .def("unproject", &Calibration::Unproject, py::arg("pixels"), py::arg("level") = py::none(),
           "Camera model: N×2 pixels -> N×3 unit rays (NaN where no ray leads to the pixel)")
      .def("covered", &Calibration::Covered, py::arg("pixels"),
           "Camera model: N booleans, True inside some view's corners (where the model was fitted)")
      .def("forward", &Calibration::Forward, py::arg("x"),
           "Plane model: N×3 (board_x, board_y, level) or N×2 (top level) -> N×3 (pixel_x, "
           "pixel_y, intensity)")
      .def("inverse", &Calibration::Inverse, py::arg("y"),
           "Plane model: N×3 (pixel_x, pixel_y, intensity) or N×2 -> N×3 (board_x, board_y, level)")
      .def("undistort_maps", &Calibration::UndistortMaps, py::arg("alpha") = 0.0,
           py::arg("level") = py::none(),
           "(mapx, mapy), float32 H×W: cv2.remap(image, mapx, mapy, cv2.INTER_LINEAR) undistorts")
      .def("export", &Calibration::Export, py::arg("format") = "opencv", py::arg("model") = "auto",
           py::arg("level") = py::none(),
           "Camera model: the classical model orthocal export would write for format 'opencv', "
           "'kalibr', 'mrcal' or 'ros' (model 'auto': the simplest within 10 % of the best), "
           "as a dict: model, rms, max (px from orthocal's projection), fx, fy, cx, cy, dist, "
           "tried, text")
      .def("correct", &Calibration::Correct, py::arg("image"), py::arg("photometric") = false,
           py::arg("alpha") = 0.0, py::arg("level") = py::none(),
           "The image undistorted; photometric=True also maps intensities to levels (float32)");
  m.def(
      "load",
      [](const std::string& path, const std::string& camera) { return Calibration(path, camera); },
      py::arg("path"), py::arg("camera") = "",
      "Read calib.json (a plane or camera model; camera='ID' takes one camera of a rig's)");
  using orthocal::python::Rig;
  py::class_<Rig>(m, "Rig")
      .def(py::init<const std::string&>(), py::arg("path"), "Read a rig's calib.json")
      .def_property_readonly("cameras", &Rig::cameras, "the cameras' ids, in the rig's order")
      .def_property_readonly("reference", &Rig::reference, "the camera whose frame is the rig's")
      .def("camera", &Rig::Camera, py::arg("id"),
           "One camera's model as a Calibration (project, unproject, correct, export, ...)")
      .def("extrinsics", &Rig::Extrinsics, py::arg("camera"), py::arg("from_camera") = "",
           "Camera's frame from from_camera's (default the reference): p = R p_from + t, as a "
           "dict: rotation (3×3), rotation_vector, translation (board units), covariance (6×6 "
           "of (rotation vector, translation) from the reference), units");
}
