#pragma once
// yac's corner files of ../shared/realdata (one CSV per image) as one orthocal corners CSV.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "orthocal/io/csv.h"

namespace orthocal {

// yac's corner files (one per image, columns "#ts, tag_rows, tag_cols, tag_size, tag_spacing,
// kp_x, kp_y, p_x, p_y, p_z, tag_id, corner_idx") as one corners CSV, each image a view.
inline std::string CornersCsvOfYac(const std::filesystem::path& dir, const std::string& name) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".csv") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  const std::string out = ::testing::TempDir() + "/" + name + ".csv";
  std::ofstream csv(out);
  csv << "image,board_x,board_y,board_z,pixel_x,pixel_y,tag_id,corner\n";
  for (const std::filesystem::path& f : files) {
    const io::TextTable t = io::ReadTextTable(f.string(), ',');
    std::vector<int> columns;
    for (const char* c : {"p_x", "p_y", "p_z", "kp_x", "kp_y", "tag_id", "corner_idx"})
      columns.push_back(t.Column(c));
    for (const std::vector<std::string>& row : t.rows) {
      csv << f.stem().string();
      for (int c : columns) csv << ',' << row.at(static_cast<size_t>(c));
      csv << '\n';
    }
  }
  return out;
}

}  // namespace orthocal
