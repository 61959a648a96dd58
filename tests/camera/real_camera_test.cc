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

namespace orthocal::camera {
namespace {

namespace fs = std::filesystem;

// yac's corner files (one per image: "# ts,tag_rows,tag_cols,tag_size,tag_spacing,kp_x,kp_y,
// p_x,p_y,p_z,tag_id,corner_idx") as one corners CSV, each image a view.
std::string CornersCsvOfYac(const fs::path& dir, const std::string& name) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".csv") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  const std::string out = ::testing::TempDir() + "/" + name + ".csv";
  std::ofstream csv(out);
  csv << "image,board_x,board_y,board_z,pixel_x,pixel_y,tag_id,corner\n";
  for (const fs::path& f : files) {
    std::ifstream in(f);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::vector<std::string> c;
      size_t start = 0;
      for (size_t comma; (comma = line.find(',', start)) != std::string::npos; start = comma + 1) c.push_back(line.substr(start, comma - start));
      c.push_back(line.substr(start));
      if (c.size() < 12) continue;
      csv << f.stem().string() << ',' << c[7] << ',' << c[8] << ',' << c[9] << ',' << c[5] << ',' << c[6] << ',' << c[10] << ','
          << c[11] << '\n';
    }
  }
  return out;
}

TEST(RealCamera, EurocCam0BeatsTheBestReferenceOnHeldOutViews) {
  const char* root = std::getenv("ORTHOCAL_REALDATA");
  if (!root) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; it names the folder of real third-party data";
  const fs::path dir = fs::path(root) / "yac/cam_april/cam0";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " does not exist";
  detect::CornerFileOptions files;
  files.width = 752, files.height = 480;
  const detect::ManifestDetection d = detect::LoadCornerFile(CornersCsvOfYac(dir, "euroc_cam0"), files);
  CameraCalibrationOptions o;
  o.crosscheck = true;
  const CameraCalibration c = CalibrateCamera(d, o);
  const model::CameraSummary& s = c.model.summary;
  std::printf("EuRoC cam0: %s core, degree %d + r%d; RMS %.4f px, held-out views %.4f px, coverage %.1f %%\n",
              model::CoreName(c.model.core).c_str(), c.degree, c.radial, s.rms, s.view_cv_rms, 100 * s.coverage);
  EXPECT_EQ(c.model.views.size(), 30u);
  for (const model::CameraView& v : c.model.views) EXPECT_FALSE(v.excluded) << v.id << ": " << v.note;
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
