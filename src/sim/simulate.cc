#include "orthocal/sim/simulate.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/sim/gaussian_noise.h"
#include "orthocal/sim/paper_sensor.h"

namespace orthocal::sim {
namespace {

using Json = nlohmann::ordered_json;

std::string LevelName(double level) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.4g", level);
  return b;
}

// A distinct, reproducible seed per image.
std::uint64_t ImageSeed(std::uint64_t scene_seed, int index) {
  std::uint64_t z = scene_seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(index) + 1;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

SimulationOutput SimulatePaperSensor(const Scene& scene, const std::string& directory) {
  const Eigen::MatrixXd x = PaperLattice();
  GaussianNoise noise(scene.seed);
  std::string csv = "board_x,board_y,level,pixel_x,pixel_y,intensity\n";
  Json points = Json::array();
  for (int r = 0; r < scene.paper_cycles; ++r) {
    for (Eigen::Index n = 0; n < x.rows(); ++n) {
      const Eigen::Vector3d y = PaperSensorRegularPart(x.row(n).transpose());
      Eigen::Vector3d z = y;
      for (int k = 0; k < 3; ++k) z[k] += noise.Normal(0.0, scene.paper_sigma);
      char line[256];
      std::snprintf(line, sizeof(line), "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", x(n, 0), x(n, 1),
                    x(n, 2), z[0], z[1], z[2]);
      csv += line;
      if (r == 0) {
        points.push_back({{"x", {x(n, 0), x(n, 1), x(n, 2)}}, {"y", {y[0], y[1], y[2]}}});
      }
    }
  }
  namespace fs = std::filesystem;
  SimulationOutput out;
  const std::string csv_path = (fs::path(directory) / "observations.csv").string();
  io::WriteFileAtomically(csv_path, csv);
  Json truth = {{"format", "orthocal-truth"},
                {"version", 1},
                {"type", "paper_sensor"},
                {"model",
                 "y1=(x1+0.36*x1*x2^2)*(1+0.1*x3); y2=(x2+0.36*x1^2*x2)*(1+0.1*x3); "
                 "y3=x3*(1-0.18*(x1^2+x2^2))"},
                {"sigma", scene.paper_sigma},
                {"cycles", scene.paper_cycles},
                {"seed", scene.seed},
                {"points", points}};
  out.truth = (fs::path(directory) / "truth.json").string();
  io::WriteFileAtomically(out.truth, truth.dump(1) + "\n");
  out.files = {csv_path, out.truth};
  out.points = static_cast<int>(x.rows());
  return out;
}

// A deterministic value in [0, 1) per (pixel, sample): stratified jitter, so that the area
// integral has no systematic quantisation (a regular n × n grid would place every axis-aligned
// edge to the nearest 1/n px).
double Jitter(int u, int v, int s, int axis) {
  std::uint64_t z = (static_cast<std::uint64_t>(u) << 40) ^ (static_cast<std::uint64_t>(v) << 16) ^
                    (static_cast<std::uint64_t>(s) << 2) ^ static_cast<std::uint64_t>(axis);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
}

}  // namespace

cv::Mat RenderReflectance(const CameraTruth& truth, const target::BoardGeometry& board,
                          double level, bool flat) {
  const Scene& s = truth.scene();
  cv::Mat out(s.camera.height, s.camera.width, CV_64F);
  const int n = s.supersample;
  const double black = s.black_reflectance;
  cv::parallel_for_(cv::Range(0, out.rows), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      double* row = out.ptr<double>(v);
      for (int u = 0; u < out.cols; ++u) {
        double sum = 0.0;
        for (int sy = 0; sy < n; ++sy) {
          for (int sx = 0; sx < n; ++sx) {
            const int k = sy * n + sx;
            const Eigen::Vector2d pixel(u - 0.5 + (sx + Jitter(u, v, k, 0)) / n,
                                        v - 0.5 + (sy + Jitter(u, v, k, 1)) / n);
            const auto b = truth.BoardOfPixel(pixel, level);
            if (!b) continue;  // past the plane or the lens model: no light
            const double r = flat ? 1.0 : board.Reflectance(b->x(), b->y());
            sum += black + (1.0 - black) * r;
          }
        }
        row[u] = sum / (n * n);
      }
    }
  });
  return out;
}

cv::Mat ExposeImage(const CameraTruth& truth, const cv::Mat& reflectance, double level,
                    std::uint64_t noise_seed) {
  const Scene& s = truth.scene();
  cv::Mat radiance = reflectance * level;
  if (s.blur_sigma > 0) {
    cv::GaussianBlur(radiance, radiance, cv::Size(0, 0), s.blur_sigma, s.blur_sigma,
                     cv::BORDER_REPLICATE);
  }
  const double full = s.bit_depth == 8 ? 255.0 : 65535.0;
  cv::Mat image(radiance.rows, radiance.cols, s.bit_depth == 8 ? CV_8U : CV_16U);
  GaussianNoise noise(noise_seed);
  for (int v = 0; v < radiance.rows; ++v) {
    const double* e = radiance.ptr<double>(v);
    for (int u = 0; u < radiance.cols; ++u) {
      const double vignetted = e[u] * truth.Vignetting(Eigen::Vector2d(u, v));
      double dn = truth.Response(vignetted);
      double variance = s.read_noise * s.read_noise;
      if (s.electrons_per_dn > 0) variance += std::max(dn - s.dark, 0.0) / s.electrons_per_dn;
      if (variance > 0) dn += std::sqrt(variance) * noise.Normal();
      const double q = std::clamp(std::round(dn), 0.0, full);
      if (s.bit_depth == 8) {
        image.ptr<uchar>(v)[u] = static_cast<uchar>(q);
      } else {
        image.ptr<std::uint16_t>(v)[u] = static_cast<std::uint16_t>(q);
      }
    }
  }
  return image;
}

namespace {

Json CameraJson(const CameraModel& c) {
  return {{"width", c.width},
          {"height", c.height},
          {"fx", c.fx},
          {"fy", c.fy},
          {"cx", c.cx},
          {"cy", c.cy},
          {"model", c.distortion == CameraModel::Distortion::kNone           ? "pinhole"
                    : c.distortion == CameraModel::Distortion::kBrownConrady ? "brown_conrady"
                                                                             : "kannala_brandt"},
          {"k1", c.k1},
          {"k2", c.k2},
          {"k3", c.k3},
          {"k4", c.k4},
          {"p1", c.p1},
          {"p2", c.p2}};
}

// Every board corner the camera sees at `level`, with its exact pixel and expected intensity,
// appended to `points` (truth.json's rows); returns how many.
int AddTruthPoints(const CameraTruth& truth, const target::BoardGeometry& board, double level,
                   Json* points) {
  const CameraModel& c = truth.scene().camera;
  int added = 0;
  for (const target::BoardCorner& corner : board.corners()) {
    const auto z = truth.Forward(Eigen::Vector3d(corner.x, corner.y, level));
    if (!z) continue;
    const bool inside =
        z->x() >= -0.5 && z->y() >= -0.5 && z->x() <= c.width - 0.5 && z->y() <= c.height - 0.5;
    points->push_back({{"tag_id", corner.tag_id},
                       {"corner", corner.corner},
                       {"board_x", corner.x},
                       {"board_y", corner.y},
                       {"level", level},
                       {"pixel_x", z->x()},
                       {"pixel_y", z->y()},
                       {"intensity", z->z()},
                       {"in_image", inside}});
    ++added;
  }
  return added;
}

Json PoseJson(const CameraTruth& truth) {
  const Eigen::Matrix3d& R = truth.rotation();
  const Eigen::Vector3d& t = truth.translation();
  return {{"rotation",
           {{R(0, 0), R(0, 1), R(0, 2)}, {R(1, 0), R(1, 1), R(1, 2)}, {R(2, 0), R(2, 1), R(2, 2)}}},
          {"translation", {t.x(), t.y(), t.z()}}};
}

// Writes the simulated images under a folder, listing each in the output's files and reporting
// the progress.
class ImageWriter {
 public:
  ImageWriter(const std::string& directory, int total,
              const std::function<void(int, int)>& progress, SimulationOutput* out)
      : directory_(directory), total_(total), progress_(progress), out_(out) {}
  void operator()(const std::string& relative, const cv::Mat& image) {
    const std::string path = (std::filesystem::path(directory_) / relative).string();
    io::WriteImageAtomically(path, image);
    out_->files.push_back(path);
    ++count_;
    if (progress_) progress_(count_, total_);
  }
  // How many images were written (each image's noise seed).
  int count() const { return count_; }

 private:
  std::string directory_;
  int total_ = 0, count_ = 0;
  const std::function<void(int, int)>& progress_;
  SimulationOutput* out_;
};

// The dark frame (when the scene has one, from `truth`'s view), then manifest.json listing the
// captures and flats.
void WriteDarkAndManifest(const Scene& scene, const CameraTruth& truth,
                          const std::string& directory, const Json& captures, Json& flats,
                          ImageWriter& write, SimulationOutput* out) {
  if (scene.dark_frame) {
    const cv::Mat black = cv::Mat::zeros(scene.camera.height, scene.camera.width, CV_64F);
    write("flats/dark.png", ExposeImage(truth, black, 0.0, ImageSeed(scene.seed, write.count())));
    flats.push_back({{"image", "flats/dark.png"}, {"level", 0.0}});
  }
  out->captures = static_cast<int>(captures.size());
  out->flats = static_cast<int>(flats.size());
  Json manifest = {{"target", Json::parse(target::ToJson(scene.target))}, {"captures", captures}};
  if (!flats.empty()) manifest["flats"] = flats;
  out->manifest = (std::filesystem::path(directory) / "manifest.json").string();
  io::WriteFileAtomically(out->manifest, manifest.dump(2) + "\n");
  out->files.push_back(out->manifest);
}

// Many views: every level (and repeat) captured from each view, flats per view and level, one
// dark frame; the manifest gives each capture its view as "pose".
SimulationOutput SimulateViews(const Scene& scene, const std::string& directory,
                               const std::function<void(int, int)>& progress) {
  namespace fs = std::filesystem;
  const target::BoardGeometry board(scene.target);
  SimulationOutput out;
  Json captures = Json::array(), flats = Json::array(), views = Json::array();
  const int per_view =
      static_cast<int>(scene.levels.size()) * (scene.repeats + (scene.flats ? 1 : 0));
  const int total = static_cast<int>(scene.views.size()) * per_view + (scene.dark_frame ? 1 : 0);
  ImageWriter write(directory, total, progress, &out);
  const bool shifts = scene.shift_per_level.squaredNorm() > 0;
  const CameraModel& c = scene.camera;
  for (size_t v = 0; v < scene.views.size(); ++v) {
    const Scene view_scene = SceneForView(scene, static_cast<int>(v));
    const CameraTruth truth(view_scene);
    char prefix[32];
    std::snprintf(prefix, sizeof prefix, "view_%02zu", v);
    cv::Mat shared_target, shared_flat;
    Json points = Json::array();
    for (double level : scene.levels) {
      cv::Mat target = shifts || shared_target.empty()
                           ? RenderReflectance(truth, board, level, false)
                           : shared_target;
      if (!shifts) shared_target = target;
      for (int r = 0; r < scene.repeats; ++r) {
        const std::string name = std::string("captures/") + prefix + "_level_" + LevelName(level) +
                                 "_" + std::to_string(r + 1) + ".png";
        write(name, ExposeImage(truth, target, level, ImageSeed(scene.seed, write.count())));
        captures.push_back({{"image", name}, {"level", level}, {"pose", static_cast<int>(v)}});
      }
      if (scene.flats) {
        cv::Mat flat = shifts || shared_flat.empty() ? RenderReflectance(truth, board, level, true)
                                                     : shared_flat;
        if (!shifts) shared_flat = flat;
        const std::string name =
            std::string("flats/") + prefix + "_flat_" + LevelName(level) + ".png";
        write(name, ExposeImage(truth, flat, level, ImageSeed(scene.seed, write.count())));
        flats.push_back({{"image", name}, {"level", level}, {"pose", static_cast<int>(v)}});
      }
      out.points += AddTruthPoints(truth, board, level, &points);
    }
    const ScenePose& p = scene.views[v];
    views.push_back({{"pose", static_cast<int>(v)},
                     {"distance", p.distance},
                     {"rotation_deg", {p.rotation_deg.x(), p.rotation_deg.y(), p.rotation_deg.z()}},
                     {"offset", {p.offset.x(), p.offset.y()}},
                     {"camera_from_board", PoseJson(truth)},
                     {"points", points}});
  }
  WriteDarkAndManifest(scene, CameraTruth(SceneForView(scene, 0)), directory, captures, flats,
                       write, &out);
  Json truth_json = {
      {"format", "orthocal-truth"},
      {"version", 1},
      {"type", "camera"},
      {"pixel_convention", "OpenCV: (0,0) is the centre of the top-left pixel"},
      {"camera", CameraJson(c)},
      {"intensity",
       "expected DN of a white board point: dark + gain * f(level * V(pixel)), before "
       "noise and quantisation"},
      {"views", views}};
  out.truth = (fs::path(directory) / "truth.json").string();
  io::WriteFileAtomically(out.truth, truth_json.dump(1) + "\n");
  out.files.push_back(out.truth);
  return out;
}

}  // namespace

std::string SimulateCorners(const Scene& scene, const std::string& directory, double sigma) {
  namespace fs = std::filesystem;
  if (scene.type != "camera") throw InputError("corners: only a camera scene has corners");
  if (!(sigma >= 0) || !std::isfinite(sigma))
    throw InputError("corner noise must be a finite number >= 0 px");
  const target::BoardGeometry board(scene.target);
  const CameraModel& c = scene.camera;
  GaussianNoise noise(ImageSeed(scene.seed, 1 << 20));
  std::string csv = "image,pose,level,tag_id,corner,board_x,board_y,board_z,pixel_x,pixel_y\n";
  const int views = scene.views.empty() ? 1 : static_cast<int>(scene.views.size());
  for (int v = 0; v < views; ++v) {
    const CameraTruth truth(SceneForView(scene, v));
    char prefix[32];
    std::snprintf(prefix, sizeof prefix, "view_%02d_", v);
    for (double level : scene.levels) {
      for (int r = 0; r < scene.repeats; ++r) {
        const std::string image = "captures/" + std::string(scene.views.empty() ? "" : prefix) +
                                  "level_" + LevelName(level) + "_" + std::to_string(r + 1) +
                                  ".png";
        for (int id = scene.target.first_id; id < scene.target.first_id + scene.target.tag_count();
             ++id) {
          std::array<Eigen::Vector2d, 4> pixel;
          bool inside = true;
          for (int k = 0; k < 4 && inside; ++k) {
            const target::BoardCorner b = board.Corner(id, k);
            const auto z = truth.PixelOfBoard(Eigen::Vector2d(b.x, b.y), level);
            inside =
                z && z->x() >= 2 && z->y() >= 2 && z->x() <= c.width - 3 && z->y() <= c.height - 3;
            if (inside) pixel[static_cast<size_t>(k)] = *z;
          }
          if (!inside) continue;
          for (int k = 0; k < 4; ++k) {
            const target::BoardCorner b = board.Corner(id, k);
            const double px = pixel[static_cast<size_t>(k)].x() + noise.Normal(0.0, sigma);
            const double py = pixel[static_cast<size_t>(k)].y() + noise.Normal(0.0, sigma);
            char line[320];
            std::snprintf(line, sizeof line, "%s,%d,%.17g,%d,%d,%.17g,%.17g,0,%.17g,%.17g\n",
                          image.c_str(), v, level, id, k, b.x, b.y, px, py);
            csv += line;
          }
        }
      }
    }
  }
  const std::string path = (fs::path(directory) / "corners.csv").string();
  io::WriteFileAtomically(path, csv);
  return path;
}

SimulationOutput Simulate(const Scene& scene, const std::string& directory,
                          const std::function<void(int, int)>& progress) {
  if (scene.type == "paper_sensor") return SimulatePaperSensor(scene, directory);
  if (!scene.views.empty()) return SimulateViews(scene, directory, progress);
  namespace fs = std::filesystem;
  const target::BoardGeometry board(scene.target);
  const CameraTruth truth(scene);
  SimulationOutput out;
  Json captures = Json::array(), flats = Json::array();
  const int total =
      static_cast<int>(scene.levels.size()) * (scene.repeats + (scene.flats ? 1 : 0)) +
      (scene.dark_frame ? 1 : 0);
  ImageWriter write(directory, total, progress, &out);
  const bool shifts = scene.shift_per_level.squaredNorm() > 0;
  cv::Mat shared_target, shared_flat;
  for (double level : scene.levels) {
    // Without a brightness-dependent shift, one geometry serves every level.
    cv::Mat target = shifts || shared_target.empty() ? RenderReflectance(truth, board, level, false)
                                                     : shared_target;
    if (!shifts) shared_target = target;
    for (int r = 0; r < scene.repeats; ++r) {
      const std::string name =
          "captures/level_" + LevelName(level) + "_" + std::to_string(r + 1) + ".png";
      write(name, ExposeImage(truth, target, level, ImageSeed(scene.seed, write.count())));
      captures.push_back({{"image", name}, {"level", level}});
    }
    if (scene.flats) {
      cv::Mat flat = shifts || shared_flat.empty() ? RenderReflectance(truth, board, level, true)
                                                   : shared_flat;
      if (!shifts) shared_flat = flat;
      const std::string name = "flats/flat_" + LevelName(level) + ".png";
      write(name, ExposeImage(truth, flat, level, ImageSeed(scene.seed, write.count())));
      flats.push_back({{"image", name}, {"level", level}});
    }
  }
  WriteDarkAndManifest(scene, truth, directory, captures, flats, write, &out);

  // Truth: every corner at every level, with its exact pixel and expected intensity.
  Json points = Json::array();
  for (double level : scene.levels) AddTruthPoints(truth, board, level, &points);
  out.points = static_cast<int>(points.size());
  Json truth_json = {
      {"format", "orthocal-truth"},
      {"version", 1},
      {"type", "camera"},
      {"pixel_convention", "OpenCV: (0,0) is the centre of the top-left pixel"},
      {"camera", CameraJson(scene.camera)},
      {"camera_from_board", PoseJson(truth)},
      {"intensity",
       "expected DN of a white board point: dark + gain * f(level * V(pixel)), before "
       "noise and quantisation"},
      {"points", points}};
  out.truth = (fs::path(directory) / "truth.json").string();
  io::WriteFileAtomically(out.truth, truth_json.dump(1) + "\n");
  out.files.push_back(out.truth);
  return out;
}

}  // namespace orthocal::sim
