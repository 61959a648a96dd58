// compare's result as JSON and as text.
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "orthocal/compare/comparison.h"
#include "orthocal/core/fixed_text.h"

namespace orthocal::compare {
namespace {

std::string Pad(const std::string& s, size_t width) {
  return s.size() >= width ? s : std::string(width - s.size(), ' ') + s;
}

}  // namespace

const ComparisonRow* Comparison::Row(const std::string& method) const {
  for (const ComparisonRow& r : rows) {
    if (r.method == method) return &r;
  }
  return nullptr;
}

std::string ToJson(const Comparison& c) {
  using Json = nlohmann::ordered_json;
  auto figure = [](const ComparisonRow& r, double v) {
    return r.error.empty() && std::isfinite(v) ? Json(v) : Json(nullptr);
  };
  Json rows = Json::array();
  for (const ComparisonRow& r : c.rows) {
    Json j = {{"method", r.method},
              {"kind", r.kind},
              {"unit", r.unit},
              {"params", r.params},
              {"fit_rms", figure(r, r.fit_rms)},
              {"heldout_rms", figure(r, r.heldout_points ? r.heldout_rms : NAN)},
              {"heldout_max", figure(r, r.heldout_points ? r.heldout_max : NAN)},
              {"fit_ms", figure(r, r.fit_ms)},
              {"fit_points", r.fit_points},
              {"heldout_points", r.heldout_points}};
    if (r.kind == "geometry") {
      j["outside_rms"] = figure(r, r.outside_points ? r.outside_rms : NAN);
      j["outside_max"] = figure(r, r.outside_points ? r.outside_max : NAN);
      j["outside_points"] = r.outside_points;
    }
    if (r.search_ms) j["search_ms"] = *r.search_ms;
    if (r.intrinsics && r.error.empty()) {
      j["intrinsics"] = {{"fx", (*r.intrinsics)[0]},
                         {"fy", (*r.intrinsics)[1]},
                         {"cx", (*r.intrinsics)[2]},
                         {"cy", (*r.intrinsics)[3]}};
      j["dist"] = r.dist;
    }
    if (!r.note.empty()) j["note"] = r.note;
    if (!r.error.empty()) j["error"] = r.error;
    rows.push_back(j);
  }
  Json j = {{"format", "orthocal-comparison"},
            {"version", 1},
            {"manifest", c.manifest},
            {"poses", c.multi_pose ? "multi" : "single"},
            {"width", c.width},
            {"height", c.height},
            {"captures", c.captures},
            {"tags", c.tags},
            {"views", c.views},
            {"rig", c.rig},
            {"cameras", c.cameras},
            {"observations", c.observations},
            {"folds", c.folds},
            {"heldout_levels", c.heldout_levels},
            {"geometry_unit", "px: Euclidean distance from the observed corner"},
            {"photometry_unit", "%: 100·(recovered level − true level)/true level"},
            {"rows", rows},
            {"notes", c.notes}};
  return j.dump(1) + "\n";
}

std::string ToText(const Comparison& c) {
  std::string s =
      c.manifest + ": " + std::to_string(c.captures) + " capture(s), " + std::to_string(c.tags) +
      " tags or corners, " + std::to_string(c.observations) + " corner observations, " +
      (c.rig ? std::to_string(c.views) + " moments of " + std::to_string(c.cameras) + " cameras"
       : c.multi_pose ? std::to_string(c.views) + " views"
                      : "one pose") +
      "\n";
  auto table = [&](const std::string& kind, const std::string& title) {
    bool any = false;
    for (const ComparisonRow& r : c.rows) any = any || r.kind == kind;
    if (!any) return;
    const bool geometry = kind == "geometry";
    char line[1024];
    std::snprintf(line, sizeof line, "\n%s\n  %-20s %8s %9s %12s %12s %s%9s\n", title.c_str(),
                  "method", "params", "fit RMS", "held-out RMS", "held-out max",
                  geometry ? " outside RMS" : "", "fit ms");
    s += line;
    for (const ComparisonRow& r : c.rows) {
      if (r.kind != kind) continue;
      if (!r.error.empty()) {
        std::snprintf(line, sizeof line, "  %-20s failed: ", r.method.c_str());
        s += line + r.error + "\n";
        continue;
      }
      const int digits = geometry ? 4 : 3;
      const std::string outside = !geometry          ? ""
                                  : r.outside_points ? " " + Pad(Fixed(r.outside_rms, digits), 11)
                                                     : " " + Pad("-", 11);
      const std::string held = r.heldout_points ? Fixed(r.heldout_rms, digits) : "-";
      const std::string held_max = r.heldout_points ? Fixed(r.heldout_max, digits) : "-";
      std::snprintf(line, sizeof line, "  %-20s %8d %9s %12s %12s %s%9s\n", r.method.c_str(),
                    r.params, Fixed(r.fit_rms, digits).c_str(), held.c_str(), held_max.c_str(),
                    outside.c_str(), Fixed(r.fit_ms, 1).c_str());
      s += line;
    }
  };
  table("geometry", c.rig
                        ? "geometry, px (" + std::to_string(c.folds) + "-fold by moment over " +
                              std::to_string(c.views) + " moments of " + std::to_string(c.cameras) +
                              " cameras; at a held-out moment each camera's pose of the board, "
                              "from its own corners, carried by the extrinsics into the other "
                              "cameras and scored on their corners)"
                    : c.multi_pose ? "geometry, px (" + std::to_string(c.folds) +
                                         "-fold by view over " + std::to_string(c.views) +
                                         " views; a held-out view's pose from half its corners, "
                                         "scored on the other half, and back)"
                                   : "geometry, px (" + std::to_string(c.folds) +
                                         "-fold by tag; held-out: corners inside the training "
                                         "corners' hull; outside: beyond it)");
  std::string levels;
  for (double l : c.heldout_levels) levels += (levels.empty() ? "" : ", ") + Fixed(l, 3);
  table("photometry", "photometry, % of the true level (leave-one-level-out over " + levels + ")");
  // The best held-out figure per kind, against the others.
  for (const std::string kind : {"geometry", "photometry"}) {
    const ComparisonRow* best = nullptr;
    for (const ComparisonRow& r : c.rows) {
      if (r.kind == kind && r.error.empty() && r.heldout_points > 0 &&
          (!best || r.heldout_rms < best->heldout_rms * (1 - 1e-9))) {
        best = &r;
      }
    }
    if (best)
      s += "\nbest held-out " + kind + ": " + best->method + " (" + Fixed(best->heldout_rms, 4) +
           " " + best->unit + ")";
  }
  s += "\n";
  for (const std::string& n : c.notes) s += "note: " + n + "\n";
  return s;
}

}  // namespace orthocal::compare
