#include "orthocal/target/target_render.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

#include "orthocal/core/error.h"

namespace orthocal::target {
namespace {

constexpr int kSamples = 4;  // per pixel and axis

// Averages reflectance over each pixel of an image whose pixel (0,0) has its top-left corner at
// board (x0, y0) and whose pixels are `size` board units wide, board y pointing up.
cv::Mat Rasterize(const BoardGeometry& board, int width, int height, double x0, double y0,
                  double size, double black, double white) {
  cv::Mat image(height, width, CV_8UC1);
  for (int row = 0; row < height; ++row) {
    uchar* out = image.ptr<uchar>(row);
    for (int col = 0; col < width; ++col) {
      double sum = 0.0;
      for (int sy = 0; sy < kSamples; ++sy) {
        const double y = y0 - (row + (sy + 0.5) / kSamples) * size;
        for (int sx = 0; sx < kSamples; ++sx) {
          sum += board.Reflectance(x0 + (col + (sx + 0.5) / kSamples) * size, y);
        }
      }
      const double r = sum / (kSamples * kSamples);
      out[col] = static_cast<uchar>(std::lround(black + r * (white - black)));
    }
  }
  return image;
}

// One page of vector output, in millimetres with y up from the page's bottom-left corner.
struct Page {
  double width_mm = 0, height_mm = 0;
  std::vector<BlackRectangle> rectangles;
  struct Text {
    double x, y, size;
    std::string text;
  };
  std::vector<Text> texts;
};

std::string Format(double v, int decimals = 1) {
  char b[64];
  std::snprintf(b, sizeof(b), "%.*f", decimals, v);
  return b;
}

Page Layout(const BoardGeometry& board, const std::string& paper) {
  const TargetSpec& spec = board.spec();
  const double mm = MillimetresPerUnit(spec.units);
  const double margin = board.quiet_zone() * mm;
  const double label_height = 16.0;  // mm below the board for the size check
  const double board_w = (board.max_x() - board.min_x()) * mm;
  const double board_h = (board.max_y() - board.min_y()) * mm;
  Page page;
  page.width_mm = std::max(board_w + 2 * margin, 120.0);
  page.height_mm = board_h + 2 * margin + label_height;
  if (paper != "none") {
    double w = 0, h = 0;
    if (paper == "A4")
      w = 210, h = 297;
    else if (paper == "A3")
      w = 297, h = 420;
    else if (paper == "letter")
      w = 215.9, h = 279.4;
    else
      throw InputError("paper size '" + paper + "' unknown; use none, A4, A3 or letter");
    if (page.width_mm > w || page.height_mm > h) {
      throw InputError("the target needs " + Format(page.width_mm) + " x " +
                       Format(page.height_mm) + " mm with its margins and does not fit " + paper +
                       " (" + Format(w) + " x " + Format(h) +
                       " mm); use --paper none, a larger paper, or a smaller " +
                       (board.spec().is_checkered() ? "square" : "tag_size"));
    }
    page.width_mm = w;
    page.height_mm = h;
  }
  // Board origin on the page: centred horizontally, the label strip below.
  const double ox = 0.5 * (page.width_mm - board_w) - board.min_x() * mm;
  const double oy =
      label_height + 0.5 * (page.height_mm - label_height - board_h) - board.min_y() * mm;
  for (const BlackRectangle& r : board.BlackRectangles()) {
    page.rectangles.push_back({ox + r.x0 * mm, oy + r.y0 * mm, ox + r.x1 * mm, oy + r.y1 * mm});
  }
  // The size check: a scale bar of a round length and the sizes the print must have.
  double bar = 100.0;
  while (bar > 0.45 * page.width_mm) bar /= 2.0;
  const double bx = 0.5 * (page.width_mm - bar);
  page.rectangles.push_back({bx, 4.0, bx + bar, 5.5});
  page.rectangles.push_back({bx, 3.0, bx + 0.4, 6.5});
  page.rectangles.push_back({bx + bar - 0.4, 3.0, bx + bar, 6.5});
  page.texts.push_back({bx, 8.0, 3.0,
                        "Print at 100 % (no fit-to-page): this bar must measure " + Format(bar) +
                            " mm, each tag's black square " + Format(spec.tag_size * mm, 2) +
                            " mm."});
  page.texts.push_back(
      {bx, 12.0, 3.0,
       "orthocal target: " + spec.family + " " + std::to_string(spec.rows) + " x " +
           std::to_string(spec.cols) + ", gap " + Format(spec.gap() * mm, 2) + " mm (spacing " +
           Format(spec.tag_spacing, 3) + "), border " + std::to_string(spec.border_bits) + " bit" +
           (spec.corner_squares ? ", corner squares" : "") + ", first id " +
           std::to_string(spec.first_id)});
  return page;
}

std::string EscapeXml(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else
      out += c;
  }
  return out;
}

std::string EscapePdf(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '(' || c == ')' || c == '\\') out += '\\';
    out += c;
  }
  return out;
}

}  // namespace

double MillimetresPerUnit(const std::string& units) {
  if (units == "m") return 1000.0;
  if (units == "cm") return 10.0;
  if (units == "mm") return 1.0;
  if (units == "in") return 25.4;
  throw InputError("units '" + units +
                   "' have no physical size, so the target cannot be printed to "
                   "scale; give tag_size in m, cm, mm or in, or render a PNG with --px-per-unit");
}

cv::Mat RenderTargetImage(const BoardGeometry& board, double px_per_unit, double margin) {
  if (!(std::isfinite(px_per_unit) && px_per_unit > 0)) {
    throw InputError("px per unit must be positive, got " + std::to_string(px_per_unit));
  }
  if (margin < 0) margin = board.quiet_zone();
  const double w = board.max_x() - board.min_x() + 2 * margin;
  const double h = board.max_y() - board.min_y() + 2 * margin;
  const long width = std::lround(w * px_per_unit), height = std::lround(h * px_per_unit);
  if (width < 8 || height < 8 || width * height > 400000000L) {
    throw InputError("the target would be " + std::to_string(width) + " x " +
                     std::to_string(height) +
                     " px; choose a resolution that gives between 8 px and 20000 px per side");
  }
  return Rasterize(board, static_cast<int>(width), static_cast<int>(height), board.min_x() - margin,
                   board.max_y() + margin, 1.0 / px_per_unit, 0.0, 255.0);
}

cv::Mat RenderDisplayImage(const BoardGeometry& board, int width, int height, int white_level) {
  if (width < 16 || height < 16 || width > 16384 || height > 16384) {
    throw InputError("display size " + std::to_string(width) + "x" + std::to_string(height) +
                     ": it must be between 16x16 and 16384x16384 pixels");
  }
  if (white_level < 1 || white_level > 255) {
    throw InputError("white level must be an 8-bit code value 1..255, got " +
                     std::to_string(white_level));
  }
  const double margin = board.quiet_zone();
  const double w = board.max_x() - board.min_x() + 2 * margin;
  const double h = board.max_y() - board.min_y() + 2 * margin;
  const double size = std::max(w / width, h / height);  // board units per pixel
  const double x0 = 0.5 * (board.min_x() + board.max_x()) - 0.5 * width * size;
  const double y0 = 0.5 * (board.min_y() + board.max_y()) + 0.5 * height * size;
  return Rasterize(board, width, height, x0, y0, size, 0.0, white_level);
}

std::string RenderTargetSvg(const BoardGeometry& board, const std::string& paper) {
  const Page page = Layout(board, paper);
  std::ostringstream svg;
  svg << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << Format(page.width_mm, 3)
      << "mm\" height=\"" << Format(page.height_mm, 3) << "mm\" viewBox=\"0 0 "
      << Format(page.width_mm, 4) << " " << Format(page.height_mm, 4) << "\">\n"
      << "<rect x=\"0\" y=\"0\" width=\"" << Format(page.width_mm, 4) << "\" height=\""
      << Format(page.height_mm, 4) << "\" fill=\"#fff\"/>\n<g fill=\"#000\">\n";
  for (const BlackRectangle& r : page.rectangles) {
    svg << "<rect x=\"" << Format(r.x0, 4) << "\" y=\"" << Format(page.height_mm - r.y1, 4)
        << "\" width=\"" << Format(r.x1 - r.x0, 4) << "\" height=\"" << Format(r.y1 - r.y0, 4)
        << "\"/>\n";
  }
  svg << "</g>\n";
  for (const Page::Text& t : page.texts) {
    svg << "<text x=\"" << Format(t.x, 3) << "\" y=\"" << Format(page.height_mm - t.y, 3)
        << "\" font-family=\"Helvetica, Arial, sans-serif\" font-size=\"" << Format(t.size, 2)
        << "\">" << EscapeXml(t.text) << "</text>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

std::string RenderTargetPdf(const BoardGeometry& board, const std::string& paper) {
  const Page page = Layout(board, paper);
  const double pt = 72.0 / 25.4;
  std::ostringstream content;
  content << "0 g\n";
  for (const BlackRectangle& r : page.rectangles) {
    content << Format(r.x0 * pt, 4) << " " << Format(r.y0 * pt, 4) << " "
            << Format((r.x1 - r.x0) * pt, 4) << " " << Format((r.y1 - r.y0) * pt, 4) << " re\n";
  }
  content << "f\n";
  for (const Page::Text& t : page.texts) {
    content << "BT /F1 " << Format(t.size * pt, 2) << " Tf " << Format(t.x * pt, 3) << " "
            << Format(t.y * pt, 3) << " Td (" << EscapePdf(t.text) << ") Tj ET\n";
  }
  const std::string stream = content.str();
  std::vector<std::string> objects = {
      "<< /Type /Catalog /Pages 2 0 R >>", "<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
      "<< /Type /Page /Parent 2 0 R /MediaBox [0 0 " + Format(page.width_mm * pt, 3) + " " +
          Format(page.height_mm * pt, 3) +
          "] /Contents 4 0 R /Resources << /Font << /F1 5 0 R >> >> >>",
      "<< /Length " + std::to_string(stream.size()) + " >>\nstream\n" + stream + "endstream",
      "<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica >>"};
  std::string pdf = "%PDF-1.4\n";
  std::vector<size_t> offsets;
  for (size_t i = 0; i < objects.size(); ++i) {
    offsets.push_back(pdf.size());
    pdf += std::to_string(i + 1) + " 0 obj\n" + objects[i] + "\nendobj\n";
  }
  const size_t xref = pdf.size();
  pdf += "xref\n0 " + std::to_string(objects.size() + 1) + "\n0000000000 65535 f \n";
  for (size_t offset : offsets) {
    char line[32];
    std::snprintf(line, sizeof(line), "%010zu 00000 n \n", offset);
    pdf += line;
  }
  pdf += "trailer\n<< /Size " + std::to_string(objects.size() + 1) +
         " /Root 1 0 R >>\nstartxref\n" + std::to_string(xref) + "\n%%EOF\n";
  return pdf;
}

}  // namespace orthocal::target
