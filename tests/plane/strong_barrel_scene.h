#pragma once
// The simulator scene of the calibration and correction tests: no test tunes against it.

#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>

#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"

namespace orthocal {

// Strong barrel distortion, 8-bit, read noise 1.5 DN with shot noise, blur 0.7 px, gamma 2.2,
// strong vignetting, four levels with flats and a dark frame.
inline std::string StrongBarrelScene(bool flats, bool noise) {
  return std::string(R"({
    "target": {"type": "aprilgrid", "rows": 6, "cols": 7, "tag_size": 0.05, "tag_spacing": 0.3,
               "border_bits": 2, "corner_squares": true},
    "camera": {"width": 960, "height": 720, "fx": 540, "fy": 541, "cx": 478.6, "cy": 362.1,
               "model": "brown_conrady", "k1": -0.36, "k2": 0.13, "p1": -0.0004, "p2": 0.0003},
    "pose": {"distance": 0.52, "rotation_deg": [-11, 15, -4]},
    "levels": [0.3, 0.55, 0.8, 1.0],
    "vignetting": {"v2": -0.42, "v4": 0.05},
    "response": {"model": "gamma", "gamma": 2.2, "gain": 220, "dark": 8},
    )") + (noise ? R"("noise": {"read": 1.5, "electrons_per_dn": 6, "seed": 4711},)" : "") +
         R"(
    "flats": )" +
         (flats ? "true" : "false") + R"(, "dark_frame": )" + (flats ? "true" : "false") + R"(,
    "blur_sigma": 0.7, "supersample": 4})";
}

// Renders `scene_text` once per test binary build and returns the manifest's path. ctest runs
// every test in a process of its own, and rendering is the slow part (minutes under the
// sanitizers), so the capture set is kept in the temporary folder under a name from the scene
// and this binary's modification time (a rebuilt simulator renders afresh). Rendering is
// deterministic, so every process would render the same files; the first to finish renames its
// folder into place, the others use it.
inline std::string CachedSimulation(const std::string& scene_text, const std::string& name) {
  namespace fs = std::filesystem;
  struct stat self {};
  ::stat("/proc/self/exe", &self);
  const std::string key =
      std::to_string(std::hash<std::string>{}(scene_text)) + "_" + std::to_string(self.st_mtime);
  const fs::path cache = fs::temp_directory_path() / ("orthocal_simcache_" + name + "_" + key);
  if (!fs::exists(cache / "manifest.json")) {
    const fs::path scratch = cache.string() + ".tmp" + std::to_string(::getpid());
    sim::Simulate(sim::ParseScene(scene_text, name, "."), scratch.string());
    std::error_code ec;
    fs::rename(scratch, cache, ec);  // fails if another process got there first
    fs::remove_all(scratch, ec);
  }
  return (cache / "manifest.json").string();
}

}  // namespace orthocal
