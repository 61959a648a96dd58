#include "orthocal/plane/plane_file.h"

#include "orthocal/model/calibration_file.h"

namespace orthocal::plane {
namespace {

model::ModelComponent ComponentOf(const FittedComponent& c) {
  model::ModelComponent m;
  m.name = c.name;
  m.unit = c.unit;
  m.map = c.fit.map();
  m.loo_rms = c.loo_rms;
  m.degrees = c.degrees;
  m.board_total = c.board_total;
  m.basis = c.fit.basis().is_tensor() ? "tensor" : "general";
  const ComponentDiagnostics& d = c.fit.diagnostics()[0];
  m.stats.observations = c.fit.observations();
  m.stats.rms = d.rms;
  m.stats.max = d.max_abs;
  m.stats.loo_rms = c.loo_rms;
  m.stats.loo_max = c.loo_max;
  m.stats.noise_sigma = d.noise_sigma;
  m.stats.outliers_excluded = c.outliers;
  return m;
}

}  // namespace

std::string ToJson(const Calibration& cal) { return model::ToJson(ModelOf(cal)); }

model::PlaneModel ModelOf(const Calibration& cal) {
  model::PlaneModel m;
  m.source = cal.manifest;
  m.manifest = cal.manifest;
  m.width = cal.width, m.height = cal.height, m.bit_depth = cal.bit_depth;
  m.levels = cal.levels;
  m.target_json = target::ToJson(cal.target);
  m.intensity_source = cal.intensity_source;
  m.dark_used = cal.dark_used;
  m.q = cal.q;
  m.cycles = cal.cycles;
  m.corner_points = cal.corner_points;
  m.observations = cal.observations;
  m.complete = cal.complete;
  m.board_to_pixel = cal.board_to_pixel;
  m.inverse_inputs = cal.inverse_inputs;
  m.board_units = cal.target.units;
  m.outliers = cal.outliers;
  for (const FittedComponent& c : cal.forward) m.forward.push_back(ComponentOf(c));
  for (const FittedComponent& c : cal.inverse) m.inverse.push_back(ComponentOf(c));
  // The domain: the geometric forward's input box (the corners), the capture levels, and the
  // intensities the inverse was fitted on.
  const AxisScaling& s = cal.forward[0].fit.map().scaling();
  m.board_min = (s.center() - s.half_range()).head(2);
  m.board_max = (s.center() + s.half_range()).head(2);
  m.level_min = cal.levels.front();
  m.level_max = cal.levels.back();
  if (cal.dark_used) m.level_min = 0.0;
  if (cal.inverse_inputs.size() == 3) {
    const AxisScaling& si = cal.inverse[0].fit.map().scaling();
    const AxisScaling& sl = cal.inverse.size() > 2 ? cal.inverse[2].fit.map().scaling() : si;
    m.intensity_min = sl.center()[2] - sl.half_range()[2];
    m.intensity_max = sl.center()[2] + sl.half_range()[2];
  }
  return m;
}

}  // namespace orthocal::plane
