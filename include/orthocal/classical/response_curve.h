#pragma once
// The classical photometric baseline's response curve: OpenCV's CalibrateDebevec or
// CalibrateRobertson on an exposure stack, the exposure times being the known levels.
//
// OpenCV's curves are tables over the 256 values of 8-bit images: R(Z) ∝ the exposure (radiance
// × time) that gives value Z. 16-bit images are reduced to 8 bits (÷ 257) for the fit, and
// evaluated at DN / 257; between table entries R is interpolated linearly. The fit sees every
// second pixel of every second row (the curve is one function of the value for the whole frame).

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace orthocal::classical {

enum class ResponseMethod { kDebevec, kRobertson };

// "opencv-debevec", "opencv-robertson".
std::string ResponseName(ResponseMethod method);

struct ResponseCurve {
  std::vector<double> table;  // 256 entries, R(0) … R(255)
  // R at an 8-bit value (any real in [0, 255]; clamped outside).
  double Evaluate(double value8) const;
};

// `images`: one-channel, 8- or 16-bit, all the same size; `times`: one positive exposure (level)
// per image. Debevec runs with OpenCV's defaults (70 samples on a grid, λ = 10, not random);
// Robertson with its defaults (30 iterations, threshold 0.01). Throws InputError for fewer than
// two images, a non-positive time, or a failing solver.
ResponseCurve FitResponse(ResponseMethod method, const std::vector<cv::Mat>& images,
                          const std::vector<double>& times);

}  // namespace orthocal::classical
