#include "report/csv.h"

#include <cmath>
#include <cstdlib>

#include "core/error.h"
#include "core/json.h"

namespace tg::report {

std::string csv_field(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
  return out;
}

std::vector<std::vector<std::string>> parse_csv(std::string_view text, const std::string& where, std::vector<int>* lines) {
  std::vector<std::vector<std::string>> records;
  std::vector<std::string> record;
  std::string field;
  int line = 1, field_line = 1, record_line = 1;
  bool quoted = false;      // inside a quoted field
  bool was_quoted = false;  // the current field was quoted and its closing quote seen
  auto fail = [&](const std::string& why) { throw Error(where + ":" + std::to_string(line) + ": " + why); };
  auto end_field = [&] {
    record.push_back(std::move(field));
    field.clear();
    was_quoted = false;
  };
  auto end_record = [&] {
    end_field();
    // A blank line is no record.
    if (!(record.size() == 1 && record[0].empty())) {
      records.push_back(std::move(record));
      if (lines) lines->push_back(record_line);
    }
    record.clear();
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
          was_quoted = true;
        }
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == ',') {
      end_field();
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      end_record();
      ++line;
      record_line = line;
    } else if (c == '"') {
      if (!field.empty() || was_quoted) fail("a double quote inside a field that does not begin with one (RFC 4180: quote the field, double the quote)");
      quoted = true;
      field_line = line;
    } else {
      if (was_quoted) fail("text after the closing quote of a field");
      field += c;
    }
  }
  if (quoted) throw Error(where + ":" + std::to_string(field_line) + ": a quoted field is never closed");
  if (!field.empty() || !record.empty() || was_quoted) end_record();
  return records;
}

int Table::column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

std::vector<double> Table::values(int c) const {
  std::vector<double> v;
  v.reserve(rows.size());
  for (const auto& r : rows) v.push_back(r[static_cast<std::size_t>(c)]);
  return v;
}

Table read_csv(const std::string& path) {
  // A regular file of at most 1 GiB: a device or a pipe (/dev/zero, a FIFO) is refused before
  // anything is read, instead of filling memory or blocking.
  const std::string text = read_text_file(path, "a CSV table", std::uintmax_t{1} << 30);
  std::vector<int> lines;
  auto records = parse_csv(text, path, &lines);
  if (records.empty()) throw Error(path + ": empty CSV file (expected a header row)");
  Table t;
  t.columns = std::move(records[0]);
  for (std::size_t r = 1; r < records.size(); ++r) {
    const auto& cells = records[r];
    if (cells.size() != t.columns.size())
      throw Error(path + ":" + std::to_string(lines[r]) + ": " + std::to_string(cells.size()) + " cells, the header has " +
                  std::to_string(t.columns.size()));
    std::vector<double> row;
    row.reserve(cells.size());
    for (const auto& c : cells) {
      char* end = nullptr;
      const double v = std::strtod(c.c_str(), &end);
      row.push_back(!c.empty() && end && *end == '\0' ? v : std::nan(""));
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

}  // namespace tg::report
