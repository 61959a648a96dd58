// orthocal map: maps points through a calibration, forward or inverse, CSV in and out.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "cli_support.h"
#include "orthocal/calib/calibration_file.h"
#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/io/csv.h"

namespace orthocal::cli {
namespace {

struct MapArgs {
  std::string calibration;
  bool forward = false;
  bool inverse = false;
  std::string input;
  std::string output;
};

int RunMap(const MapArgs& a) {
  if (a.forward == a.inverse) throw InputError("give exactly one of --forward and --inverse");
  io::CheckNotAnInput(a.output, a.input);
  io::CheckNotAnInput(a.output, a.calibration);
  const calib::CalibrationModel m = calib::LoadCalibration(a.calibration);
  const io::CsvTable in = io::ReadCsv(a.input);
  auto column = [&](const std::string& name, bool required) {
    const int c = in.Column(name);
    if (c < 0 && required) {
      std::string have;
      for (const std::string& h : in.header) have += (have.empty() ? "" : ", ") + h;
      throw InputError(a.input + ": no column named " + name + " (the header has " + have + ")");
    }
    return c;
  };
  io::CsvTable out;
  int outside = 0;
  if (a.forward) {
    const int bx = column("board_x", true), by = column("board_y", true);
    const int lv = column("level", m.levels.size() > 1);
    out.header = {"pixel_x", "pixel_y"};
    if (m.has_intensity()) out.header.push_back("intensity");
    for (const auto& row : in.rows) {
      const double level = lv >= 0 ? row[lv] : m.levels.back();
      const Eigen::Vector3d z = m.Forward(Eigen::Vector3d(row[bx], row[by], level));
      outside += !m.InBoardDomain(row[bx], row[by]) || level < m.level_min - 1e-12 || level > m.level_max + 1e-12;
      std::vector<double> r = {z.x(), z.y()};
      if (m.has_intensity()) r.push_back(z.z());
      out.rows.push_back(r);
    }
  } else {
    const bool needs_intensity = m.inverse_inputs.size() == 3;
    const int px = column("pixel_x", true), py = column("pixel_y", true);
    const int in_col = column("intensity", needs_intensity);
    out.header = {"board_x", "board_y"};
    if (m.has_level_inverse()) out.header.push_back("level");
    for (const auto& row : in.rows) {
      const double intensity = in_col >= 0 ? row[in_col] : 0.0;
      const Eigen::Vector3d x = m.Inverse(Eigen::Vector3d(row[px], row[py], intensity));
      // Outside: off the board box, at an intensity outside the calibrated range, or where the
      // forward map does not lead back to the pixel (the inverse extrapolated and folded back).
      const double level = m.has_level_inverse() ? x.z() : m.levels.back();
      const Eigen::Vector3d back = m.Forward(Eigen::Vector3d(x.x(), x.y(), level));
      outside += !m.InBoardDomain(x.x(), x.y()) ||
                 (needs_intensity && (intensity < m.intensity_min || intensity > m.intensity_max)) ||
                 std::hypot(back.x() - row[px], back.y() - row[py]) > 1.0;
      std::vector<double> r = {x.x(), x.y()};
      if (m.has_level_inverse()) r.push_back(x.z());
      out.rows.push_back(r);
    }
  }
  io::WriteFileAtomically(a.output, io::CsvText(out));
  std::printf("orthocal map: %zu points %s; wrote %s\n", out.rows.size(),
              a.forward ? "board -> pixel" : "pixel -> board", a.output.c_str());
  if (a.inverse && !m.has_level_inverse()) {
    std::printf("  no level column: this calibration has no level inverse (one level, no dark frame)\n");
  }
  if (outside > 0) {
    std::printf("  warning: %d points lie outside the calibrated domain; their values are extrapolated\n", outside);
  }
  return kExitOk;
}

}  // namespace

Command AddMapCommand(CLI::App& app) {
  auto a = std::make_shared<MapArgs>();
  CLI::App* sub = app.add_subcommand(
      "map",
      "Map points through a calibration. --inverse reads pixel_x,pixel_y,intensity and writes "
      "board_x,board_y,level; --forward reads board_x,board_y,level and writes pixel_x,pixel_y,intensity "
      "(intensity in the images' native DN). Columns are found by their header names.");
  sub->add_option("calibration", a->calibration, "calib.json from orthocal calibrate")->required();
  sub->add_flag("--forward", a->forward, "board -> pixel");
  sub->add_flag("--inverse", a->inverse, "pixel -> board");
  sub->add_option("input", a->input, "CSV with a header row")->required();
  sub->add_option("-o,--output", a->output, "Output CSV")->required();
  return {sub, [a]() { return RunMap(*a); }};
}

}  // namespace orthocal::cli
