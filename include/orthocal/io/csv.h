#pragma once
// Numeric CSV tables with a header row, as `orthocal map` reads and writes them.

#include <string>
#include <vector>

namespace orthocal::io {

struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  // The index of the column named `name`, or -1.
  int Column(const std::string& name) const;
};

// Reads a comma-separated file whose first line names the columns (surrounding spaces and
// quotes are ignored). Throws InputError naming the file, line and column for a missing header,
// a row of the wrong length, or a cell that is not a finite number.
CsvTable ReadCsv(const std::string& path);

// The table as CSV text, numbers with 17 significant digits (exact round trip).
std::string CsvText(const CsvTable& table);

}  // namespace orthocal::io
