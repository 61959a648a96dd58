#pragma once
// The wide Brown–Conrady camera that many tests simulate (800 × 600, k1 −0.28), viewing a 5 × 5
// aprilgrid from `views` generated poses: one scene text, with the view count, seed and largest
// tilt each test chooses.
#include <string>

namespace orthocal {

inline std::string BrownSceneJson(int views, int seed, double max_tilt_deg = 45) {
  return R"({"type": "camera",
    "target": {"type": "aprilgrid", "family": "tag36h11", "rows": 5, "cols": 5, "tag_size": 0.04,
               "tag_spacing": 0.3, "border_bits": 2, "corner_squares": true},
    "camera": {"width": 800, "height": 600, "fx": 380.0, "fy": 381.5, "cx": 402.3, "cy": 297.1,
               "model": "brown_conrady", "k1": -0.28, "k2": 0.07, "p1": 0.0005, "p2": -0.0004},
    "pose_generator": {"count": )" +
         std::to_string(views) + R"(, "distance": [0.22, 0.4], "max_tilt_deg": )" +
         std::to_string(max_tilt_deg) +
         R"(, "max_roll_deg": 12, "margin_px": 8, "in_view": 0.8, "seed": )" +
         std::to_string(seed) + R"(},
    "levels": [1.0]})";
}

}  // namespace orthocal
