// The three reports (calibrate for one pose, calibrate for many views, compare) as a browser shows
// them: Debian's headless Chromium loads each page, runs no failing script and decodes every image
// it names. Screenshots are left in the test's folder for people to look at. Skips without
// /usr/bin/chromium.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
// GCC 12 at -O1 (the sanitizer build) warns that std::regex's own std::function members "may be
// used uninitialized", a known false positive inside <regex>; the whole file, as the templates are
// instantiated at its end.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <regex>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli/cli_runner.h"

namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::ReadWholeFile;
using ::orthocal::testing::RunOrthocal;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr const char* kChromium = "/usr/bin/chromium";
const std::string kDemo = std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo";

// A page beside the report that loads it in a frame and writes, once every image has loaded or
// failed, how many there are and which did not decode.
constexpr const char* kCheckPage =
    R"(<html><body><iframe id="f" src="index.html" style="width:1200px;height:900px"></iframe>
<pre id="out">pending</pre>
<script>
document.getElementById('f').onload = function() {
  const d = this.contentDocument;
  if (!d) { document.getElementById('out').textContent = 'blocked'; return; }
  const imgs = Array.from(d.images);
  Promise.all(imgs.map(i => i.complete ? Promise.resolve() : new Promise(r => { i.onload = i.onerror = r; }))).then(() => {
    document.getElementById('out').textContent = 'images ' + imgs.length + ' broken [' +
      imgs.filter(i => !(i.naturalWidth > 0)).map(i => i.getAttribute('src')).join(',') + ']';
  });
};
</script></body></html>)";

struct PageCheck {
  std::string result;   // "images N broken [...]"
  std::string console;  // the page's console errors
};

PageCheck Load(const fs::path& report) {
  std::ofstream(report / "check.html") << kCheckPage;
  const std::string dom = (report / "check.dom").string(), log = (report / "page.log").string();
  const std::string flags =
      " --headless --no-sandbox --disable-gpu --allow-file-access-from-files "
      "--virtual-time-budget=8000 ";
  std::system(("timeout 120 " + std::string(kChromium) + flags + "--dump-dom file://" +
               (report / "check.html").string() + " > " + dom + " 2>/dev/null")
                  .c_str());
  // The report alone, with the console logged, and a screenshot of it.
  std::system(("timeout 120 " + std::string(kChromium) + flags +
               "--enable-logging=stderr --v=0 --hide-scrollbars " +
               "--window-size=1100,6000 --screenshot=" + (report / "screenshot.png").string() +
               " file://" + (report / "index.html").string() + " > /dev/null 2> " + log)
                  .c_str());
  PageCheck c;
  const std::string d = ReadWholeFile(dom);
  const size_t at = d.find("<pre id=\"out\">");
  c.result =
      at == std::string::npos ? "no result" : d.substr(at + 14, d.find("</pre>", at) - at - 14);
  std::ifstream l(log);
  for (std::string line; std::getline(l, line);) {
    if (line.find("CONSOLE") != std::string::npos) c.console += line + "\n";
  }
  return c;
}

int ImgTags(const std::string& html) {
  int n = 0;
  for (size_t at = html.find("<img "); at != std::string::npos; at = html.find("<img ", at + 1))
    ++n;
  return n;
}

class ReportPages : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kChromium))
      GTEST_SKIP() << "chromium is not installed (apt install chromium): the pages were not loaded";
    dir_ = fs::path(::testing::TempDir()) / ("report_pages_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void Expect(const fs::path& report, int at_least_images) {
    const std::string html = ReadWholeFile((report / "index.html").string());
    const int images = ImgTags(html);
    EXPECT_GE(images, at_least_images) << report;
    const PageCheck c = Load(report);
    EXPECT_EQ(c.result, "images " + std::to_string(images) + " broken []") << report;
    EXPECT_EQ(c.console, "") << report;
    EXPECT_TRUE(fs::exists(report / "screenshot.png"));
    std::printf("%s: %s; screenshot %s\n", report.filename().c_str(), c.result.c_str(),
                (report / "screenshot.png").c_str());
  }
  fs::path dir_;
};

// The check itself fails where it should: a missing image and a failing script are caught.
TEST_F(ReportPages, TheCheckSeesABrokenImageAndAScriptError) {
  const fs::path bad = dir_ / "bad";
  fs::create_directories(bad);
  std::ofstream(bad / "index.html")
      << "<html><body><img src=\"missing.png\"><script>undefined_function()</script></body></html>";
  const PageCheck c = Load(bad);
  EXPECT_EQ(c.result, "images 1 broken [missing.png]");
  EXPECT_THAT(c.console, HasSubstr("undefined_function"));
}

TEST_F(ReportPages, TheCalibrationReportLoadsWithEveryImageAndReadableUnits) {
  const fs::path report = dir_ / "calibrate";
  const auto r = RunOrthocal("calibrate " + kDemo + "/manifest.json -o " +
                             (dir_ / "calib.json").string() + " --report " + report.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Expect(report, 6 + 6);  // six figures and the six captures' overlays
  const std::string html = ReadWholeFile((report / "index.html").string());
  EXPECT_THAT(html, HasSubstr("Verdict: <span class=\"warn\">warn</span>"));
  EXPECT_THAT(html, HasSubstr("<td>&micro;m</td>"));  // the inverse's board units, not 0.00000 m
  EXPECT_THAT(html, Not(HasSubstr("0.00000")));
  EXPECT_THAT(html, HasSubstr("orthocal 0.1.0, "));
  EXPECT_THAT(html, HasSubstr("<code>orthocal calibrate "));
  EXPECT_THAT(html, HasSubstr("response.png"));
  EXPECT_THAT(html, HasSubstr("coverage.png"));
}

TEST_F(ReportPages, TheCameraReportLoadsWithEveryImage) {
  const fs::path sim = dir_ / "wide";
  ASSERT_EQ(RunOrthocal("simulate " + std::string(ORTHOCAL_SOURCE_DIR) +
                        "/testdata/scenes/wide_brown_30.json -o " + sim.string() +
                        " --corners 0.03 --no-images")
                .exit_code,
            0);
  const fs::path report = dir_ / "camera";
  const auto r =
      RunOrthocal("calibrate " + (sim / "corners.csv").string() + " --image-size 960x720 -o " +
                  (dir_ / "camera.json").string() + " --report " + report.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Expect(report, 5);
  EXPECT_THAT(ReadWholeFile((report / "index.html").string()),
              HasSubstr("Verdict: <span class=\"pass\">pass</span>"));
}

TEST_F(ReportPages, TheComparisonReportHasEveryColumnAndReadableNotes) {
  const fs::path report = dir_ / "compare";
  const auto r = RunOrthocal("compare " + kDemo + "/manifest.json --report " + report.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Expect(report, 0);
  const std::string html = ReadWholeFile((report / "index.html").string());
  EXPECT_THAT(r.out, HasSubstr("outside RMS"));
  EXPECT_THAT(html, HasSubstr("<th>outside RMS (px)</th>"));
  EXPECT_THAT(html, HasSubstr("bar: 200 px = "));
  EXPECT_THAT(html, HasSubstr("principal point fixed"));
  // OpenCV's flag names only in the tooltips, not in the text shown.
  const std::string shown = std::regex_replace(html, std::regex("title=\"[^\"]*\""), "");
  EXPECT_THAT(shown, Not(HasSubstr("CALIB_")));
}

}  // namespace
