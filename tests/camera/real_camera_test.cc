// Camera calibration on real multi-view sets of ../shared/realdata (ORTHOCAL_REALDATA), against
// the reference figures of ../shared/docs/users.md, measured there with the same protocol.

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/detect/corner_files.h"
#include "orthocal/io/csv.h"
#include "support/yac_corners.h"

namespace orthocal::camera {
namespace {

namespace fs = std::filesystem;

TEST(RealCamera, EurocCam0BeatsTheBestReferenceOnHeldOutViews) {
  const char* root = std::getenv("ORTHOCAL_REALDATA");
  if (!root)
    GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; it names the folder of real third-party data";
  const fs::path dir = fs::path(root) / "yac/cam_april/cam0";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " does not exist";
  detect::CornerFileOptions files;
  files.width = 752, files.height = 480;
  const detect::ManifestDetection d =
      detect::LoadCornerFile(CornersCsvOfYac(dir, "euroc_cam0"), files);
  CameraCalibrationOptions o;
  o.crosscheck = true;
  const CameraCalibration c = CalibrateCamera(d, o);
  const model::CameraSummary& s = c.model.summary;
  std::printf(
      "EuRoC cam0: %s core, degree %d + r%d; RMS %.4f px, held-out views %.4f px, coverage %.1f "
      "%%\n",
      model::CoreName(c.model.core).c_str(), c.degree, c.radial, s.rms, s.view_cv_rms,
      100 * s.coverage);
  EXPECT_EQ(c.model.views.size(), 30u);
  for (const model::CameraView& v : c.model.views)
    EXPECT_FALSE(v.excluded) << v.id << ": " << v.note;
  // users.md, held-out views on these corners: mrcal's splined model 0.076 px, OpenCV's best
  // (thin prism) 0.080.
  EXPECT_LT(s.view_cv_rms, 0.076);
  EXPECT_LT(s.rms, s.view_cv_rms);
  // The joint Ceres refinement lands on the same projection.
  ASSERT_TRUE(s.crosscheck_max.has_value());
  EXPECT_LT(*s.crosscheck_max, 1e-3);
  // Unprojection is exact over the covered frame.
  EXPECT_LT(s.newton_max, 1e-6);
}

}  // namespace
}  // namespace orthocal::camera
