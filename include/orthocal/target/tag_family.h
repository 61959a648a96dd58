#pragma once
// The AprilTag families libapriltag ships, and the cell pattern of each tag drawn from the
// family's own codes.

#include <memory>
#include <string>
#include <vector>

struct apriltag_family;  // libapriltag's, declared here so that no apriltag header is needed

namespace orthocal::target {

struct TagFamilyInfo {
  std::string name;
  int codes = 0;            // number of tags
  int width_at_border = 0;  // cells across the black border square
  int total_width = 0;      // cells across the whole tag image, including what lies outside
  bool reversed_border = false;
  // Classic families (tag16h5, tag25h9, tag36h10, tag36h11): a black border one cell wide with
  // all data inside, and one white cell outside. Only these can have a 2-bit border.
  bool classic() const { return !reversed_border && total_width == width_at_border + 2; }
};

// The names libapriltag 3.3 knows, in a fixed order.
const std::vector<std::string>& TagFamilyNames();
// Throws InputError listing the known names when `name` is not one of them.
TagFamilyInfo GetTagFamily(const std::string& name);

// The cells of tag `id` as a square of `cells` × `cells` values, row-major with row 0 at the top
// of the upright tag: 1 black, 0 white, -1 transparent (outside the tag, leave as background).
// The tag's black border square is cells [offset, offset + border_cells) on both axes.
struct TagCells {
  int cells = 0;
  int offset = 0;
  int border_cells = 0;
  std::vector<int> values;
  int at(int row, int col) const { return values[row * cells + col]; }
};
// border_bits 2 widens a classic family's black border to two cells (Kalibr's grids): the tag's
// black square then holds width_at_border + 2 cells.
TagCells GetTagCells(const std::string& family, int id, int border_bits);

// libapriltag's family for detecting `family` with `border_bits`: the family itself, or for a
// 2-bit border a widened copy of it (width_at_border and total_width two cells larger, every bit
// one cell further in), which is how libapriltag 3.3 reads Kalibr's grids.
std::shared_ptr<apriltag_family> CreateDetectionFamily(const std::string& family, int border_bits);

}  // namespace orthocal::target
