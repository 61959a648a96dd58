// The CSV tables of `orthocal map`, and the text tables under the corner files. A table it
// accepts must survive its own round trip through CsvText exactly.
#include "fuzz_support.h"
#include "orthocal/io/csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace orthocal;
  const std::string path = fuzz::WriteScratch("points.csv", data, size);
  fuzz::ExpectValueOrInputError([&] { io::ReadTextTable(path, ' '); });
  fuzz::ExpectValueOrInputError([&] {
    const io::CsvTable table = io::ReadCsv(path);
    const std::string text = io::CsvText(table);
    const std::string again_path =
        fuzz::WriteScratch("again.csv", reinterpret_cast<const uint8_t*>(text.data()), text.size());
    io::CsvTable again;
    try {
      again = io::ReadCsv(again_path);
    } catch (const InputError&) {
      fuzz::Require(false, "CsvText of an accepted table is refused");
    }
    fuzz::Require(again.header == table.header && again.rows == table.rows,
                  "a table's CSV round trip changes it");
  });
  return 0;
}
