#pragma once
// Drawing a target: raster images for screens and quick prints, and true-scale vector files
// (SVG, PDF) with the intended size printed in the margin, so that a print can be checked with a
// ruler before it is used (a print scaled "to fit" changes every board coordinate).

#include <string>

#include <opencv2/core/mat.hpp>

#include "orthocal/target/board_geometry.h"

namespace orthocal::target {

// 8-bit gray, white 255, black 0, `px_per_unit` pixels per board unit, with `margin` board
// units of white around the black extent (negative: the quiet zone). Each pixel is the exact
// average over its area (4 × 4 samples, exact whenever a cell spans whole pixels). Pixel (0, 0)'s
// centre is at board (min_x − margin + 0.5/ppu, max_y + margin − 0.5/ppu): board y points up.
cv::Mat RenderTargetImage(const BoardGeometry& board, double px_per_unit, double margin = -1.0);

// A full-screen image for a monitor: width × height, the board as large as fits with its quiet
// zone, white drawn as 8-bit code value `white_level` (0..255) and black as 0. The code value is
// not radiance: a display turns code values into luminance through its own response (about
// (L/255)^2.2 for sRGB), so the level declared in a manifest must be the relative radiance the
// screen actually emits.
cv::Mat RenderDisplayImage(const BoardGeometry& board, int width, int height, int white_level);

// Millimetres per board unit: m 1000, cm 10, mm 1, in 25.4. Throws InputError for units with no
// physical size (px, unit), which cannot be printed to scale.
double MillimetresPerUnit(const std::string& units);

// Paper sizes for vector output: "none" (the board plus its margins), "A4", "A3", "letter".
// Throws InputError for an unknown name, or when the board does not fit the paper.
std::string RenderTargetSvg(const BoardGeometry& board, const std::string& paper = "none");
std::string RenderTargetPdf(const BoardGeometry& board, const std::string& paper = "none");

}  // namespace orthocal::target
