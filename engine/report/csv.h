#pragma once
// CSV as RFC 4180 has it: fields separated by commas, records by line breaks (CRLF or LF), a
// field that holds a comma, a double quote or a line break enclosed in double quotes with its
// quotes doubled. csv_field writes one field so; read_csv reads numeric tables (a header row,
// then numbers) for plots of run and benchmark data, strictly.
#include <string>
#include <string_view>
#include <vector>

namespace tg::report {

// The field as it goes into a CSV record: as it is, or quoted when it must be.
std::string csv_field(std::string_view text);

// Records of CSV text, each a list of fields (quotes removed). tg::Error naming `where` and the
// line for a quote inside an unquoted field, text after a closing quote, or an unclosed quote.
// `lines` (when given) gets the line each record begins on.
std::vector<std::vector<std::string>> parse_csv(std::string_view text, const std::string& where,
                                                std::vector<int>* lines = nullptr);

struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;  // NaN for empty or non-numeric cells
  int column(const std::string& name) const;  // -1 when absent
  std::vector<double> values(int column) const;
};

// tg::Error naming the file (and line) when it is missing, empty, malformed or has ragged rows.
Table read_csv(const std::string& path);

}  // namespace tg::report
