#include "report/markdown.h"

#include "core/error.h"
#include "core/json.h"

namespace tg::report {
namespace {

// A table cell on one line: '|' escaped (it would end the cell), line breaks as <br>.
std::string cell_text(const std::string& c) {
  std::string out;
  out.reserve(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c[i] == '|') out += "\\|";
    else if (c[i] == '\r') continue;
    else if (c[i] == '\n') out += "<br>";
    else out += c[i];
  }
  return out;
}

}  // namespace

void Markdown::begin_block() {
  if (!text_.empty()) text_ += "\n";
}

void Markdown::heading(int level, const std::string& text) {
  if (level < 1 || level > 6) throw Error("report: heading level must be 1..6, got " + std::to_string(level));
  begin_block();
  // One line: a line break would end the heading there.
  std::string line = text;
  for (char& c : line)
    if (c == '\n' || c == '\r') c = ' ';
  text_ += std::string(static_cast<std::size_t>(level), '#') + " " + line + "\n";
}

void Markdown::paragraph(const std::vector<std::string>& lines) {
  if (lines.empty()) return;
  begin_block();
  for (const auto& l : lines) text_ += l + "\n";
}

void Markdown::bullets(const std::vector<std::string>& items) {
  if (items.empty()) return;
  begin_block();
  for (const auto& i : items) text_ += "- " + i + "\n";
}

void Markdown::table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows) {
  if (header.empty()) throw Error("report: a table needs a header");
  begin_block();
  auto row = [&](const std::vector<std::string>& cells) {
    for (const auto& c : cells) text_ += "| " + cell_text(c) + " ";
    text_ += "|\n";
  };
  row(header);
  for (std::size_t i = 0; i < header.size(); ++i) text_ += "|---";
  text_ += "|\n";
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (rows[r].size() != header.size())
      throw Error("report: table row " + std::to_string(r + 1) + " has " + std::to_string(rows[r].size()) +
                  " cells, the header " + std::to_string(header.size()));
    row(rows[r]);
  }
}

void Markdown::write(const std::string& path) const { write_text_file(path, text_); }

}  // namespace tg::report
