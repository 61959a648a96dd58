#pragma once
// The simulator scene of the calibration and correction tests: no test tunes against it.

#include <string>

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
    )") + (noise ? R"("noise": {"read": 1.5, "electrons_per_dn": 6, "seed": 4711},)" : "") + R"(
    "flats": )" + (flats ? "true" : "false") + R"(, "dark_frame": )" + (flats ? "true" : "false") + R"(,
    "blur_sigma": 0.7, "supersample": 4})";
}

}  // namespace orthocal
