// orthocal detect: finds the target in every capture of a manifest.
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <opencv2/imgproc.hpp>

#include "cli_support.h"
#include "orthocal/core/error.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/io/image_io.h"
#include "orthocal/plane/lattice_assembly.h"

namespace orthocal::cli {
namespace {

namespace fs = std::filesystem;

struct DetectArgs {
  std::string manifest;
  std::string output;
  std::string overlay;
  bool json = false;
  bool no_refine = false;
  bool no_second_pass = false;
};

// The capture with its corners (green: refined, yellow: not) and ids drawn.
void WriteOverlay(const std::string& dir, const detect::ManifestDetection& all, size_t index,
                  const std::string& image_path) {
  const detect::CaptureDetection& c = all.captures[index];
  cv::Mat gray = io::ReadGrayImage(image_path), view;
  if (gray.depth() == CV_16U) gray.convertTo(gray, CV_8U, 1.0 / 257.0);
  cv::cvtColor(gray, view, cv::COLOR_GRAY2BGR);
  const int scale = std::max(1, view.cols / 800);
  // By tag: a tag whose corners were dropped has fewer than four, and its outline skips them.
  std::map<int, std::array<const detect::DetectedCorner*, 4>> by_tag;
  for (const detect::DetectedCorner& d : c.detection.corners) {
    by_tag[d.tag_id][d.corner] = &d;  // value-initialised: absent corners are null
  }
  for (const auto& [id, corners] : by_tag) {
    cv::Point2d centre(0, 0);
    int n = 0;
    for (int k = 0; k < 4; ++k) {
      const detect::DetectedCorner* d = corners[k];
      if (!d) continue;
      const cv::Point2d p(d->pixel_x, d->pixel_y);
      centre += p;
      ++n;
      if (const detect::DetectedCorner* e = corners[(k + 1) % 4]) {
        cv::line(view, p, cv::Point2d(e->pixel_x, e->pixel_y), cv::Scalar(255, 160, 0), 1,
                 cv::LINE_AA);
      }
      cv::circle(view, p, 3 * scale, d->refined ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 220, 255),
                 1, cv::LINE_AA);
    }
    centre /= n;
    cv::putText(view, std::to_string(id), centre - cv::Point2d(6 * scale, -4 * scale),
                cv::FONT_HERSHEY_SIMPLEX, 0.4 * scale, cv::Scalar(0, 0, 255), scale, cv::LINE_AA);
  }
  // Mirror the manifest's relative layout inside DIR; an absolute or upward path keeps its name
  // only, so that nothing is ever written outside DIR.
  const fs::path image(c.image);
  fs::path sub = image.parent_path();
  if (image.is_absolute() || image.lexically_normal().string().rfind("..", 0) == 0) sub.clear();
  const std::string name = image.stem().string() + "_overlay.png";
  io::WriteImageAtomically((fs::path(dir) / sub / name).string(), view);
}

int RunDetect(const DetectArgs& a) {
  const detect::CaptureManifest manifest = detect::LoadManifest(a.manifest);
  if (!a.output.empty()) io::CheckNotAnInput(a.output, a.manifest);
  if (!a.output.empty()) io::CheckOutputFile(a.output, "-o");
  if (!a.overlay.empty()) io::CheckOutputFolder(a.overlay, "--overlay");
  detect::DetectorOptions options;
  options.refine = !a.no_refine;
  options.second_pass = !a.no_second_pass;
  const bool tty = isatty(fileno(stderr));
  const detect::ManifestDetection d =
      detect::DetectManifest(manifest, options, [&](int done, int total) {
        if (tty) std::fprintf(stderr, "\rorthocal detect: image %d of %d", done, total);
      });
  if (tty) std::fprintf(stderr, "\n");
  const std::string json = detect::ToJson(d);
  if (!a.output.empty()) io::WriteFileAtomically(a.output, json);
  if (!a.overlay.empty()) {
    for (size_t i = 0; i < d.captures.size(); ++i)
      WriteOverlay(a.overlay, d, i, manifest.captures[i].path);
  }
  if (a.json) {
    std::fputs(json.c_str(), stdout);
    return kExitOk;
  }
  const int tags = manifest.target.tag_count();
  if (manifest.target.is_chessboard()) {
    std::printf(
        "orthocal detect: %zu captures of a %d x %d chessboard (%d inner corners, each "
        "counted as a tag below)\n",
        d.captures.size(), manifest.target.cols, manifest.target.rows, tags);
  } else if (manifest.target.is_charuco()) {
    std::printf(
        "orthocal detect: %zu captures of a %d x %d ChArUco board (%s, %d inner corners, each "
        "counted as a tag below)\n",
        d.captures.size(), manifest.target.cols + 1, manifest.target.rows + 1,
        manifest.target.dictionary.c_str(), tags);
  } else {
    std::printf("orthocal detect: %zu captures of a %d x %d %s grid (%d tags)\n", d.captures.size(),
                manifest.target.rows, manifest.target.cols, manifest.target.family.c_str(), tags);
  }
  std::printf("  %-36s %7s %7s %9s %8s %8s %8s %7s  %s\n", "image", "level", "tags", "recovered",
              "rejected", "corners", "refined", "dropped", "intensity");
  int all_tags = 0, all_recovered = 0, all_rejected = 0, all_corners = 0, all_refined = 0,
      all_repaired = 0, all_dropped = 0, weak = 0;
  for (const detect::CaptureDetection& c : d.captures) {
    const detect::ImageDetection& e = c.detection;
    std::string intensity = c.intensity_source == "flat"   ? "flat"
                            : c.intensity_source == "none" ? "none"
                                                           : "white gaps";
    if (c.intensity_excluded)
      intensity += " (" + std::to_string(c.intensity_excluded) + " clipped px left out)";
    std::printf("  %-36s %7.4g %3d/%-3d %9d %8d %8zu %8d %7d  %s\n", c.image.c_str(), c.level,
                e.tags_detected, tags, e.tags_recovered, e.tags_rejected, e.corners.size(),
                e.corners_refined, e.corners_dropped, intensity.c_str());
    if (e.tags_detected == 0) {
      std::printf(
          "    no target found in %s: check that the whole board is in view and the spec matches "
          "it\n",
          c.image.c_str());
    } else if (!e.pose_warning.empty()) {
      std::printf("    warning: %s: %s\n", c.image.c_str(), e.pose_warning.c_str());
    }
    if (e.corners_repaired) {
      std::printf("    %d corners refined again from where their neighbours put them\n",
                  e.corners_repaired);
    }
    all_tags += e.tags_detected;
    all_recovered += e.tags_recovered;
    all_rejected += e.tags_rejected;
    all_corners += static_cast<int>(e.corners.size());
    all_refined += e.corners_refined;
    all_repaired += e.corners_repaired;
    all_dropped += e.corners_dropped;
    weak += !e.pose_warning.empty();
  }
  std::printf(
      "set: %d tags in %zu images (%d recovered from their neighbours, %d rejected); %d corners, "
      "%d refined "
      "(%d of them again from their neighbours), %d dropped off their neighbours' grid",
      all_tags, d.captures.size(), all_recovered, all_rejected, all_corners, all_refined,
      all_repaired, all_dropped);
  if (weak) std::printf("; %d images too weak for a pose", weak);
  std::printf("\n");
  try {
    const plane::LatticeObservations lattice = plane::AssembleLattice(d, false);
    std::printf("lattice: %ld observations at %zu levels, %s\n",
                static_cast<long>(lattice.x.rows()), lattice.levels.size(),
                lattice.complete ? "complete (tensor basis)" : "incomplete (general basis)");
    for (const plane::LevelCompleteness& l : lattice.levels) {
      if (l.missing_tags.empty()) continue;
      std::string ids;
      for (int id : l.missing_tags) ids += (ids.empty() ? "" : " ") + std::to_string(id);
      std::printf("  level %g: tags missing in some capture: %s\n", l.level, ids.c_str());
    }
  } catch (const InputError&) {
    std::printf("lattice: empty, no tags were detected\n");
  }
  if (!a.output.empty()) std::printf("wrote %s\n", io::Shown(a.output).c_str());
  if (!a.overlay.empty()) std::printf("wrote overlays into %s\n", a.overlay.c_str());
  return kExitOk;
}

}  // namespace

Command AddDetectCommand(CLI::App& app) {
  auto a = std::make_shared<DetectArgs>();
  CLI::App* sub = app.add_subcommand(
      "detect",
      "Detect the target in every capture of a manifest: tags, subpixel corners, the intensity of "
      "every corner (from flats) or of the white gaps, and the lattice's completeness.");
  sub->add_option("manifest", a->manifest, "Capture manifest (.json)")->required();
  sub->add_option("-o,--output", a->output, "Write the detections (contract JSON) here");
  sub->add_option("--overlay", a->overlay,
                  "Write each capture with its corners and ids drawn into this folder");
  sub->add_flag("--json", a->json, "Print the detections JSON on stdout instead of the table");
  sub->add_flag("--no-refine", a->no_refine, "Keep libapriltag's corners (no subpixel refinement)");
  sub->add_flag("--no-second-pass", a->no_second_pass,
                "Do not recover tags predicted from their neighbours");
  sub->footer(
      "Example:\n"
      "  orthocal detect testdata/demo/manifest.json -o detections.json --overlay overlays/");
  return {sub, [a]() { return RunDetect(*a); }};
}

}  // namespace orthocal::cli
