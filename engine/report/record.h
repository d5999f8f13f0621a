#pragma once
// What a run records: a trace of named signals per simulation time (trace.csv) and summary
// metrics (metrics.json). Rows are stamped with the time at which their first value arrived.
#include <string>
#include <variant>
#include <vector>

namespace tg::report {

class Trace {
 public:
  // Sets column `name` in the row for `time`; a new time commits the previous row.
  void log(double time, const std::string& name, double value);
  void finish();  // commits the open row
  bool empty() const { return rows_.empty() && !open_; }
  std::size_t rows() const { return rows_.size() + (open_ ? 1 : 0); }
  const std::vector<std::string>& columns() const { return columns_; }
  // Header "time,<columns>", one line per row; missing values are empty cells.
  std::string csv() const;

 private:
  int column(const std::string& name);
  std::vector<std::string> columns_;
  struct Row {
    double time;
    std::vector<double> values;
    std::vector<bool> set;
  };
  std::vector<Row> rows_;
  Row pending_{};
  bool open_ = false;
};

using MetricValue = std::variant<double, bool, std::string, std::vector<double>>;

class Metrics {
 public:
  void set(const std::string& name, MetricValue value);  // replaces an earlier value
  const std::vector<std::pair<std::string, MetricValue>>& items() const { return items_; }

 private:
  std::vector<std::pair<std::string, MetricValue>> items_;
};

}  // namespace tg::report
