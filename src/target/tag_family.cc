#include "orthocal/target/tag_family.h"

#include <algorithm>
#include <memory>

#include <apriltag/apriltag.h>
extern "C" {  // this header of libapriltag 3.3 lacks its own extern "C"
#include <apriltag/common/image_u8.h>
}
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>

#include "orthocal/core/error.h"

namespace orthocal::target {
namespace {

struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

const FamilyEntry kFamilies[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag36h10", tag36h10_create, tag36h10_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
    {"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
    {"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
    {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
    {"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
};

const FamilyEntry& Find(const std::string& name) {
  for (const FamilyEntry& f : kFamilies) {
    if (name == f.name) return f;
  }
  std::string known;
  for (const FamilyEntry& f : kFamilies) known += (known.empty() ? "" : ", ") + std::string(f.name);
  throw InputError("unknown tag family '" + name + "'; use one of " + known);
}

using FamilyPtr = std::unique_ptr<apriltag_family_t, void (*)(apriltag_family_t*)>;

FamilyPtr Create(const std::string& name) {
  const FamilyEntry& f = Find(name);
  return FamilyPtr(f.create(), f.destroy);
}

}  // namespace

const std::vector<std::string>& TagFamilyNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const FamilyEntry& f : kFamilies) v.push_back(f.name);
    return v;
  }();
  return names;
}

TagFamilyInfo GetTagFamily(const std::string& name) {
  const FamilyPtr f = Create(name);
  TagFamilyInfo info;
  info.name = name;
  info.codes = static_cast<int>(f->ncodes);
  info.width_at_border = f->width_at_border;
  info.total_width = f->total_width;
  info.reversed_border = f->reversed_border;
  return info;
}

TagCells GetTagCells(const std::string& family, int id, int border_bits) {
  const FamilyPtr f = Create(family);
  if (id < 0 || id >= static_cast<int>(f->ncodes)) {
    throw InputError("tag id " + std::to_string(id) + " is outside family " + family + " (0.." +
                     std::to_string(f->ncodes - 1) + ")");
  }
  const int total = f->total_width;
  const int wab = f->width_at_border;
  const int border_start = (total - wab) / 2;
  // The family's own drawing: 255 white, 0 black, row 0 at the top.
  std::unique_ptr<image_u8_t, void (*)(image_u8_t*)> image(apriltag_to_image(f.get(), id),
                                                           image_u8_destroy);
  const int white_ring = wab + (f->reversed_border ? 0 : 2);
  const int white_start = (total - white_ring) / 2;
  std::vector<bool> is_bit(static_cast<size_t>(total) * total, false);
  for (uint32_t i = 0; i < f->nbits; ++i) {
    is_bit[(f->bit_y[i] + border_start) * total + f->bit_x[i] + border_start] = true;
  }
  auto family_cell = [&](int row, int col) {
    const bool inside_ring = row >= white_start && row < white_start + white_ring &&
                             col >= white_start && col < white_start + white_ring;
    if (!inside_ring && !is_bit[row * total + col]) return -1;  // outside the tag's shape
    return image->buf[row * image->stride + col] == 0 ? 1 : 0;
  };

  TagCells cells;
  const bool classic = !f->reversed_border && total == wab + 2;
  if (classic) {
    // Only the black square: the white ring outside it is the target's background anyway.
    const int extra = border_bits == 2 ? 1 : 0;
    cells.cells = wab + 2 * extra;
    cells.offset = 0;
    cells.border_cells = cells.cells;
    cells.values.assign(static_cast<size_t>(cells.cells) * cells.cells, 1);
    for (int r = 0; r < wab; ++r) {
      for (int c = 0; c < wab; ++c) {
        cells.values[(r + extra) * cells.cells + c + extra] =
            family_cell(r + border_start, c + border_start);
      }
    }
  } else {
    cells.cells = total;
    cells.offset = border_start;
    cells.border_cells = wab;
    cells.values.resize(static_cast<size_t>(total) * total);
    for (int r = 0; r < total; ++r) {
      for (int c = 0; c < total; ++c) cells.values[r * total + c] = family_cell(r, c);
    }
  }
  return cells;
}

std::shared_ptr<apriltag_family> CreateDetectionFamily(const std::string& family, int border_bits) {
  const FamilyEntry& entry = Find(family);
  apriltag_family_t* base = entry.create();
  if (border_bits != 2) {
    return std::shared_ptr<apriltag_family>(base, entry.destroy);
  }
  // A widened copy that shares the codes with `base`, which it keeps alive.
  struct Widened {
    apriltag_family_t family;
    std::vector<uint32_t> bit_x, bit_y;
    std::string name;
  };
  auto widened = std::make_shared<Widened>();
  widened->family = *base;
  widened->bit_x.assign(base->bit_x, base->bit_x + base->nbits);
  widened->bit_y.assign(base->bit_y, base->bit_y + base->nbits);
  for (auto& v : widened->bit_x) ++v;
  for (auto& v : widened->bit_y) ++v;
  widened->name = family + "_2bit";
  widened->family.bit_x = widened->bit_x.data();
  widened->family.bit_y = widened->bit_y.data();
  widened->family.width_at_border = base->width_at_border + 2;
  widened->family.total_width = base->total_width + 2;
  widened->family.name = widened->name.data();
  std::shared_ptr<apriltag_family_t> keep_base(base, entry.destroy);
  return std::shared_ptr<apriltag_family>(&widened->family,
                                          [widened, keep_base](apriltag_family_t*) {});
}

}  // namespace orthocal::target
