#include "report/record.h"

#include <charconv>
#include <cmath>

#include "report/csv.h"

namespace tg::report {
namespace {

void append_number(std::string& out, double v) {
  if (std::isnan(v)) {
    out += "nan";
    return;
  }
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace

int Trace::column(const std::string& name) {
  for (std::size_t i = 0; i < columns_.size(); ++i)
    if (columns_[i] == name) return static_cast<int>(i);
  columns_.push_back(name);
  return static_cast<int>(columns_.size() - 1);
}

void Trace::log(double time, const std::string& name, double value) {
  if (open_ && time != pending_.time) finish();
  if (!open_) {
    pending_ = Row{time, {}, {}};
    open_ = true;
  }
  const std::size_t c = static_cast<std::size_t>(column(name));
  if (pending_.values.size() <= c) {
    pending_.values.resize(c + 1, 0.0);
    pending_.set.resize(c + 1, false);
  }
  pending_.values[c] = value;
  pending_.set[c] = true;
}

void Trace::finish() {
  if (!open_) return;
  rows_.push_back(std::move(pending_));
  open_ = false;
}

std::string Trace::csv() const {
  std::string out = "time";
  for (const auto& c : columns_) out += "," + csv_field(c);
  out += '\n';
  auto write_row = [&](const Row& r) {
    append_number(out, r.time);
    for (std::size_t c = 0; c < columns_.size(); ++c) {
      out += ',';
      if (c < r.set.size() && r.set[c]) append_number(out, r.values[c]);
    }
    out += '\n';
  };
  for (const Row& r : rows_) write_row(r);
  if (open_) write_row(pending_);
  return out;
}

void Metrics::set(const std::string& name, MetricValue value) {
  for (auto& [k, v] : items_)
    if (k == name) {
      v = std::move(value);
      return;
    }
  items_.emplace_back(name, std::move(value));
}

}  // namespace tg::report
