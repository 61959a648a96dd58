// The provenance line of every report: version, date, command line, manifest.
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>

#include "html.h"
#include "orthocal/report/calibration_report.h"

namespace orthocal::report {

void SetCommandLine(const std::string& command_line) { CommandLine() = command_line; }

std::string ProvenanceHtml(const std::string& report_dir, const std::string& manifest) {
  std::time_t t = std::time(nullptr);
  if (const char* epoch = std::getenv("SOURCE_DATE_EPOCH")) {
    char* end = nullptr;
    const long long v = std::strtoll(epoch, &end, 10);
    if (end && *end == '\0' && v >= 0) t = static_cast<std::time_t>(v);
  }
  std::tm utc{};
  gmtime_r(&t, &utc);
  char date[32];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", &utc);
  std::error_code ec;
  std::string shown = manifest;
  if (!manifest.empty() && std::filesystem::exists(manifest, ec)) {
    const std::filesystem::path rel = std::filesystem::relative(
        std::filesystem::absolute(manifest, ec), std::filesystem::absolute(report_dir, ec), ec);
    if (!ec && !rel.empty()) shown = rel.string();
  }
  std::string h = "<p class=\"prov\">orthocal " ORTHOCAL_VERSION ", " + std::string(date);
  if (!CommandLine().empty()) h += ", <code>" + Html(CommandLine()) + "</code>";
  if (!manifest.empty())
    h += "; input <a href=\"" + Html(shown) + "\"><code>" + Html(shown) +
         "</code></a> (from this report's folder)";
  return h + ".</p>\n";
}

}  // namespace orthocal::report
