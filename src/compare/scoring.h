#pragma once
// How compare pools a method's errors into its row. Private to the classical module.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include "orthocal/classical/opencv_camera.h"
#include "orthocal/classical/response_curve.h"
#include "orthocal/compare/comparison.h"
#include "orthocal/core/fixed_text.h"

namespace orthocal::compare {

using classical::AllCameraModels;
using classical::CameraFit;
using classical::FitCamera;
using classical::FitCameraOptions;
using classical::FitResponse;
using classical::Normalise;
using classical::Project;
using classical::ProjectWithPose;
using classical::ResponseCurve;
using classical::ResponseMethod;
using classical::ResponseName;
using classical::View;
using model::ClassicalModel;

using Clock = std::chrono::steady_clock;

inline double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Errors of one method, pooled.
struct Errors {
  double sum2 = 0, max = 0;
  int n = 0;
  void Add(double e) {
    sum2 += e * e;
    max = std::max(max, std::abs(e));
    ++n;
  }
  double Rms() const { return n ? std::sqrt(sum2 / n) : 0.0; }
};

struct Accumulator {
  ComparisonRow row;
  Errors fit, held, outside;
  void Fail(const std::string& message) {
    if (row.error.empty()) row.error = message;
  }
  ComparisonRow Finish() {
    row.fit_rms = fit.Rms();
    row.heldout_rms = held.Rms();
    row.heldout_max = held.max;
    row.fit_points = fit.n;
    row.heldout_points = held.n;
    row.outside_rms = outside.Rms();
    row.outside_max = outside.max;
    row.outside_points = outside.n;
    return row;
  }
};

}  // namespace orthocal::compare
