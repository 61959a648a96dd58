#include "bench_ratios.h"

#include <cstdio>
#include <map>

#include <benchmark/benchmark.h>

namespace orthocal::bench {
namespace {

// The console table as usual, and every run's real time per iteration kept by name.
class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      if (run.run_type == Run::RT_Iteration && run.iterations > 0) {
        seconds_[run.benchmark_name()] =
            run.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(run.time_unit);
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  const std::map<std::string, double>& seconds() const { return seconds_; }

 private:
  std::map<std::string, double> seconds_;
};

}  // namespace

int RunWithRatios(int argc, char** argv, const std::vector<Ratio>& ratios) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  std::printf("\nRatios (same process; > 1 means the first is slower)\n");
  for (const Ratio& r : ratios) {
    const auto a = reporter.seconds().find(r.numerator);
    const auto b = reporter.seconds().find(r.denominator);
    if (a == reporter.seconds().end() || b == reporter.seconds().end()) continue;
    std::printf("  %-58s %10.3f\n", r.label.c_str(), a->second / b->second);
  }
  return 0;
}

}  // namespace orthocal::bench
