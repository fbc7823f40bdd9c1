#pragma once
/// \file
/// report: percentiles, log-scale histograms and the SVG plots of the end-to-end benchmark.
/// Pure: values in, strings out (the caller writes the files).

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "daemon_process.hpp"

namespace knotstream::bench {

/// Order statistics of a sample (nearest rank). All zero when empty.
struct distribution {
  std::uint64_t count = 0;
  double p50 = 0, p99 = 0, p999 = 0, max = 0, mean = 0;
};
[[nodiscard]] distribution summarize(std::vector<double> values);
[[nodiscard]] nlohmann::json to_json(const distribution& d);

/// Counts in logarithmic bins: bin i covers [lo × 10^(i/per_decade), lo × 10^((i+1)/per_decade)).
/// Values below lo go to bin 0, above the top to the last bin.
struct log_histogram {
  double lo = 1;
  int per_decade = 10;
  std::vector<std::uint64_t> counts;
  [[nodiscard]] double edge(std::size_t i) const;
};
[[nodiscard]] log_histogram make_log_histogram(const std::vector<double>& values, double lo,
                                               double hi, int per_decade);
[[nodiscard]] nlohmann::json to_json(const log_histogram& h);

/// One named histogram to draw.
struct histogram_series {
  std::string name;
  const log_histogram* histogram = nullptr;
};
/// SVG: fraction of observations per bin against a log x axis (`unit` on it), one step line per
/// series, a marker line at each x in `marks` (e.g. a 1 ms goal) with its label.
[[nodiscard]] std::string histogram_svg(const std::string& title, const std::string& unit,
                                        const std::vector<histogram_series>& series,
                                        const std::vector<std::pair<double, std::string>>& marks);
/// SVG: two panels over time, resident memory (MiB) and CPU (% of one core per interval), with
/// the measurement window shaded.
[[nodiscard]] std::string resources_svg(const std::string& title,
                                        const std::vector<proc_sample>& samples,
                                        double window_begin_s, double window_end_s);

}  // namespace knotstream::bench
