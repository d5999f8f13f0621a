#pragma once
// Reading numeric CSV tables (a header row, then numbers), for plots of run and benchmark data.
#include <string>
#include <vector>

namespace tg::report {

struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;  // NaN for empty or non-numeric cells
  int column(const std::string& name) const;  // -1 when absent
  std::vector<double> values(int column) const;
};

// tg::Error naming the file (and line) when it is missing, empty or has ragged rows.
Table read_csv(const std::string& path);

}  // namespace tg::report
