// orthocal target: draws a target spec for print (PNG, SVG, PDF) or for a monitor (--display).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli_support.h"
#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/target/board_geometry.h"
#include "orthocal/target/target_render.h"

namespace orthocal::cli {
namespace {

struct TargetArgs {
  std::string spec;
  std::string output;
  double px_per_unit = 0.0;
  double dpi = 0.0;
  std::string paper = "none";
  std::string display;
  int level = 255;
  double margin = -1.0;
};

std::string Extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

int RunTarget(const TargetArgs& a) {
  const target::BoardGeometry board(target::LoadTargetSpec(a.spec));
  io::CheckNotAnInput(a.output, a.spec);
  io::CheckOutputFile(a.output, "-o");
  const std::string ext = Extension(a.output);
  const target::TargetSpec& spec = board.spec();
  if (!a.display.empty()) {
    int w = 0, h = 0;
    char extra = 0;
    if (std::sscanf(a.display.c_str(), "%dx%d%c", &w, &h, &extra) != 2) {
      throw InputError("--display '" + a.display + "' must be WIDTHxHEIGHT, e.g. 1920x1080");
    }
    if (ext != ".png") throw InputError("-o " + a.output + ": --display writes a .png");
    if (w < 16 || h < 16 || w > 16384 || h > 16384) {
      throw InputError("--display '" + a.display +
                       "': the display size must be between 16x16 and 16384x16384 pixels");
    }
    const cv::Mat image = target::RenderDisplayImage(board, w, h, a.level);
    io::WriteImageAtomically(a.output, image);
    std::printf(
        "orthocal target: wrote %s (%d x %d px, 8-bit gray, white = code value %d, "
        "black = 0) for full-screen display\n",
        a.output.c_str(), w, h, a.level);
    return kExitOk;
  }
  if (ext == ".svg" || ext == ".pdf") {
    const std::string text = ext == ".svg" ? target::RenderTargetSvg(board, a.paper)
                                           : target::RenderTargetPdf(board, a.paper);
    io::WriteFileAtomically(a.output, text);
    const double mm = target::MillimetresPerUnit(spec.units);
    std::printf(
        "orthocal target: wrote %s at true scale (%s paper): tag %.2f mm, gap %.2f mm; "
        "print at 100 %% and check the scale bar\n",
        a.output.c_str(), a.paper.c_str(), spec.tag_size * mm, spec.gap() * mm);
    return kExitOk;
  }
  if (ext != ".png") {
    throw InputError("-o " + a.output + ": unknown format; use .png, .svg or .pdf");
  }
  if (a.px_per_unit > 0 && a.dpi > 0) throw InputError("give --px-per-unit or --dpi, not both");
  double ppu = a.px_per_unit;
  if (a.dpi > 0) ppu = a.dpi / 25.4 * target::MillimetresPerUnit(spec.units);
  // Ten pixels per tag cell (a ChArUco board's: its markers'); a chessboard's cell is its
  // square, a hundred pixels each.
  if (ppu <= 0) ppu = (spec.is_chessboard() ? 100.0 : 10.0) / board.cell_size();
  const cv::Mat image = target::RenderTargetImage(board, ppu, a.margin);
  io::WriteImageAtomically(a.output, image);
  std::printf(
      "orthocal target: wrote %s (%d x %d px, 8-bit gray; %.4g px per %s, %.2f px per %s)\n",
      a.output.c_str(), image.cols, image.rows, ppu, spec.units.c_str(), ppu * board.cell_size(),
      spec.is_chessboard() ? "square"
      : spec.is_charuco()  ? "marker cell"
                           : "cell");
  return kExitOk;
}

}  // namespace

Command AddTargetCommand(CLI::App& app) {
  auto a = std::make_shared<TargetArgs>();
  CLI::App* sub = app.add_subcommand(
      "target",
      "Draw a target spec (JSON or Kalibr aprilgrid yaml): PNG for screens and quick prints, SVG "
      "or PDF at true physical scale with a size check in the margin, or a full-screen display "
      "image. The format follows the extension of -o.");
  sub->add_option("spec", a->spec, "Target spec: .json, or Kalibr .yaml")->required();
  sub->add_option("-o,--output", a->output, "Output file: .png, .svg or .pdf")->required();
  sub->add_option("--px-per-unit", a->px_per_unit,
                  "PNG: pixels per board unit (default: 10 per tag or ChArUco marker cell, 100 per "
                  "chessboard square)")
      ->check(NumberIn(1e-9, 1e9));
  sub->add_option("--dpi", a->dpi, "PNG: dots per inch at true scale")->check(NumberIn(1, 100000));
  sub->add_option("--paper", a->paper, "SVG/PDF: none (board plus margins), A4, A3 or letter")
      ->capture_default_str();
  sub->add_option("--margin", a->margin,
                  "PNG: white margin in board units (default: the quiet zone)")
      ->check(NumberIn(0, 1e9));
  sub->add_option("--display", a->display,
                  "Full-screen monitor image WIDTHxHEIGHT, e.g. 1920x1080");
  sub->add_option("--level", a->level, "With --display: 8-bit code value of the target's white")
      ->capture_default_str()
      ->check(IntegerIn(1, 255));
  sub->footer(
      "Examples:\n"
      "  orthocal target target.json --paper A4 -o board.pdf          # print at true scale\n"
      "  orthocal target target.json --display 1920x1080 --level 128 -o level_128.png   # a "
      "monitor at one level\n"
      "  orthocal target charuco.json -o charuco.pdf   # {\"type\": \"charuco\", \"squares_x\": 8, "
      "\"squares_y\": 6, \"square\": 0.04, \"marker\": 0.03, \"dictionary\": \"DICT_4X4_50\"}");
  return {sub, [a]() { return RunTarget(*a); }};
}

}  // namespace orthocal::cli
