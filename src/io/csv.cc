#include "orthocal/io/csv.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"

namespace orthocal::io {
namespace {

std::string Trim(std::string s) {
  const auto not_space = [](char c) { return c != ' ' && c != '\t' && c != '\r' && c != '"'; };
  while (!s.empty() && !not_space(s.back())) s.pop_back();
  size_t i = 0;
  while (i < s.size() && !not_space(s[i])) ++i;
  return s.substr(i);
}

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) cells.push_back(Trim(cell));
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

}  // namespace

int CsvTable::Column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return -1;
}

CsvTable ReadCsv(const std::string& path) {
  std::stringstream in(ReadFile(path));
  CsvTable t;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (Trim(line).empty()) continue;
    const std::vector<std::string> cells = Split(line);
    if (t.header.empty()) {
      for (const std::string& c : cells) {
        if (c.empty()) throw InputError(path + ":" + std::to_string(number) + ": an empty column name in the header");
        bool numeric = true;
        try {
          size_t used = 0;
          std::stod(c, &used);
          numeric = used == c.size();
        } catch (const std::exception&) {
          numeric = false;
        }
        if (numeric) {
          throw InputError(path + ":" + std::to_string(number) + ": the first line must be a header naming the columns, not '" + c + "'");
        }
      }
      t.header = cells;
      continue;
    }
    if (cells.size() != t.header.size()) {
      throw InputError(path + ":" + std::to_string(number) + ": " + std::to_string(cells.size()) + " values, but the header has " +
                       std::to_string(t.header.size()) + " columns");
    }
    std::vector<double> row;
    for (size_t i = 0; i < cells.size(); ++i) {
      double v = 0;
      try {
        size_t used = 0;
        v = std::stod(cells[i], &used);
        if (used != cells[i].size()) throw std::invalid_argument(cells[i]);
      } catch (const std::exception&) {
        throw InputError(path + ":" + std::to_string(number) + ": column " + t.header[i] + " holds '" + cells[i] + "', not a number");
      }
      if (!std::isfinite(v)) {
        throw InputError(path + ":" + std::to_string(number) + ": column " + t.header[i] + " is not finite");
      }
      row.push_back(v);
    }
    t.rows.push_back(row);
  }
  if (t.header.empty()) throw InputError(path + ": empty; a header row naming the columns is required");
  return t;
}

std::string CsvText(const CsvTable& t) {
  std::string out;
  for (size_t i = 0; i < t.header.size(); ++i) out += (i ? "," : "") + t.header[i];
  out += "\n";
  char buf[64];
  for (const auto& row : t.rows) {
    for (size_t i = 0; i < row.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%.17g", row[i]);
      out += (i ? "," : "") + std::string(buf);
    }
    out += "\n";
  }
  return out;
}

}  // namespace orthocal::io
