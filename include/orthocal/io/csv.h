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

// A table of text cells, for the formats with names or '-' in their cells (corner files).
struct TextTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> lines;  // the file's line number of each row, for messages
  int Column(const std::string& name) const;
};

// Reads a table whose first line names the columns: comma-separated (separator ','), or
// whitespace-separated (separator ' '), where the header is the first line and may start with
// '#' as vnlog's does, and later lines starting with '#' are comments. Throws InputError naming
// the file and line for a missing header or a row of the wrong length.
TextTable ReadTextTable(const std::string& path, char separator);

// The number in a cell; throws InputError naming the file, line and column for a cell that is not
// a finite number.
double CellNumber(const TextTable& table, size_t row, int column, const std::string& path);

// Reads a comma-separated file whose first line names the columns (surrounding spaces and
// quotes are ignored). Throws InputError naming the file, line and column for a missing header,
// a row of the wrong length, or a cell that is not a finite number.
CsvTable ReadCsv(const std::string& path);

// The table as CSV text, numbers with 17 significant digits (exact round trip).
std::string CsvText(const CsvTable& table);

}  // namespace orthocal::io
