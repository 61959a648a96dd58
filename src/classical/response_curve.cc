#include "orthocal/classical/response_curve.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "orthocal/core/error.h"

namespace orthocal::classical {

std::string ResponseName(ResponseMethod method) {
  return method == ResponseMethod::kDebevec ? "opencv-debevec" : "opencv-robertson";
}

double ResponseCurve::Evaluate(double value8) const {
  const double v = std::clamp(value8, 0.0, 255.0);
  const int i = std::min(254, static_cast<int>(std::floor(v)));
  const double t = v - i;
  return (1 - t) * table[static_cast<size_t>(i)] + t * table[static_cast<size_t>(i) + 1];
}

ResponseCurve FitResponse(ResponseMethod method, const std::vector<cv::Mat>& images,
                          const std::vector<double>& times) {
  const std::string name = ResponseName(method);
  if (images.size() < 2 || images.size() != times.size()) {
    throw InputError(name + ": needs at least two images with one exposure (level) each");
  }
  std::vector<cv::Mat> eight;
  std::vector<float> t;
  for (size_t i = 0; i < images.size(); ++i) {
    if (!(times[i] > 0) || !std::isfinite(times[i])) {
      throw InputError(name + ": exposure " + std::to_string(times[i]) + " is not positive");
    }
    cv::Mat m = images[i];
    if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 257.0);
    // OpenCV 4.6's Debevec indexes its samples as three-channel pixels whatever the input is.
    // Every second pixel of every second row: the curve is one function of the value, and
    // Robertson's iterations over every pixel of a full frame take seconds.
    cv::Mat half;
    cv::resize(m, half, cv::Size((m.cols + 1) / 2, (m.rows + 1) / 2), 0, 0, cv::INTER_NEAREST);
    cv::Mat bgr;
    cv::cvtColor(half, bgr, cv::COLOR_GRAY2BGR);
    eight.push_back(bgr);
    t.push_back(static_cast<float>(times[i]));
  }
  cv::Mat response;
  try {
    if (method == ResponseMethod::kDebevec) {
      cv::createCalibrateDebevec()->process(eight, response, t);
    } else {
      cv::createCalibrateRobertson()->process(eight, response, t);
    }
  } catch (const cv::Exception& e) {
    throw InputError(name + ": OpenCV's response calibration failed (" + e.err + ")");
  }
  ResponseCurve curve;
  // One curve per channel, all the same for a gray stack: channel 0.
  response = response.reshape(1, static_cast<int>(response.total()));
  for (int i = 0; i < response.rows && i < 256; ++i)
    curve.table.push_back(response.at<float>(i, 0));
  if (curve.table.size() != 256)
    throw InputError(name + ": OpenCV returned a response of the wrong size");
  // Robertson leaves values that no pixel had undefined (0/0): they are interpolated linearly from
  // the nearest defined values on either side (held at the nearest one beyond the ends).
  std::vector<int> defined;
  for (int i = 0; i < 256; ++i) {
    if (std::isfinite(curve.table[static_cast<size_t>(i)])) defined.push_back(i);
  }
  if (defined.size() < 2)
    throw InputError(name + ": OpenCV returned a response defined at fewer than two values");
  for (int i = 0; i < 256; ++i) {
    if (std::isfinite(curve.table[static_cast<size_t>(i)])) continue;
    const auto hi = std::lower_bound(defined.begin(), defined.end(), i);
    if (hi == defined.begin())
      curve.table[static_cast<size_t>(i)] = curve.table[static_cast<size_t>(*hi)];
    else if (hi == defined.end())
      curve.table[static_cast<size_t>(i)] = curve.table[static_cast<size_t>(defined.back())];
    else {
      const int a = *(hi - 1), b = *hi;
      const double t = static_cast<double>(i - a) / (b - a);
      curve.table[static_cast<size_t>(i)] =
          (1 - t) * curve.table[static_cast<size_t>(a)] + t * curve.table[static_cast<size_t>(b)];
    }
  }
  return curve;
}

}  // namespace orthocal::classical
