#include "orthocal/io/csv.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <sstream>

#include "orthocal/core/error.h"
#include "orthocal/core/text_file.h"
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

std::vector<std::string> Split(const std::string& line, char separator) {
  std::vector<std::string> cells;
  if (separator == ' ') {
    std::stringstream ss(line);
    std::string cell;
    while (ss >> cell) cells.push_back(Trim(cell));
    return cells;
  }
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, separator)) cells.push_back(Trim(cell));
  if (!line.empty() && line.back() == separator) cells.push_back("");
  return cells;
}

bool IsNumber(const std::string& c) { return ParseDecimal(c).has_value(); }

}  // namespace

int CsvTable::Column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int TextTable::Column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return -1;
}

TextTable ReadTextTable(const std::string& path, char separator) {
  std::stringstream in(ReadFile(path));
  TextTable t;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    std::string trimmed = Trim(line);
    if (trimmed.empty()) continue;
    if (separator == ' ' && trimmed[0] == '#') {
      if (!t.header.empty()) continue;  // a comment
      trimmed = trimmed.substr(1);
    }
    const std::vector<std::string> cells = Split(trimmed, separator);
    if (t.header.empty()) {
      for (const std::string& c : cells) {
        if (c.empty())
          throw InputError(path + ":" + std::to_string(number) +
                           ": an empty column name in the header");
        if (IsNumber(c)) {
          throw InputError(path + ":" + std::to_string(number) +
                           ": the first line must be a header naming the columns, not '" + c + "'");
        }
      }
      t.header = cells;
      continue;
    }
    if (cells.size() != t.header.size()) {
      throw InputError(path + ":" + std::to_string(number) + ": " + std::to_string(cells.size()) +
                       " values, but the header has " + std::to_string(t.header.size()) +
                       " columns");
    }
    t.rows.push_back(cells);
    t.lines.push_back(number);
  }
  if (t.header.empty())
    throw InputError(path + ": empty; a header row naming the columns is required");
  return t;
}

double CellNumber(const TextTable& t, size_t row, int column, const std::string& path) {
  const std::string& cell = t.rows[row][static_cast<size_t>(column)];
  const std::string where = path + ":" + std::to_string(t.lines[row]) + ": column " +
                            t.header[static_cast<size_t>(column)];
  const std::optional<double> v = ParseDecimal(cell);
  if (v) return *v;
  const std::string lower = [&] {
    std::string l;
    for (char ch : cell) l += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return l;
  }();
  if (lower.find("inf") != std::string::npos || lower.find("nan") != std::string::npos ||
      std::strtod(cell.c_str(), nullptr) != 0.0) {
    // A number, but not a finite decimal one (inf, nan, 1e400, 0x10).
    throw InputError(where + " holds '" + cell + "', not a finite decimal number");
  }
  throw InputError(where + " holds '" + cell + "', not a number");
}

CsvTable ReadCsv(const std::string& path) {
  const TextTable text = ReadTextTable(path, ',');
  CsvTable t;
  t.header = text.header;
  for (size_t r = 0; r < text.rows.size(); ++r) {
    std::vector<double> row;
    for (size_t i = 0; i < text.header.size(); ++i)
      row.push_back(CellNumber(text, r, static_cast<int>(i), path));
    t.rows.push_back(row);
  }
  return t;
}

std::string CsvText(const CsvTable& t) {
  std::string out;
  for (size_t i = 0; i < t.header.size(); ++i) out += (i ? "," : "") + t.header[i];
  out += "\n";
  char buf[64];
  for (const auto& row : t.rows) {
    for (size_t i = 0; i < row.size(); ++i) {
      // A value that could not be computed is an empty field, never "nan".
      if (std::isnan(row[i]))
        buf[0] = '\0';
      else
        std::snprintf(buf, sizeof buf, "%.17g", row[i]);
      out += (i ? "," : "") + std::string(buf);
    }
    out += "\n";
  }
  return out;
}

}  // namespace orthocal::io
