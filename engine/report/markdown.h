#pragma once
// A report in Markdown (report.md and the like): headings, paragraphs, tables and lists as blocks
// separated by one blank line, written once at the end. The wording is the caller's; the layout
// is the same in every report.
#include <string>
#include <vector>

namespace tg::report {

class Markdown {
 public:
  void heading(int level, const std::string& text);  // level 1..6; tg::Error otherwise; one line
  // Lines kept as given (a sentence a line reads well in a diff).
  void paragraph(const std::vector<std::string>& lines);
  void bullets(const std::vector<std::string>& items);
  // A table; every row has the header's number of cells (tg::Error otherwise). A cell's '|' is
  // escaped and its line breaks written as <br>, so that it stays one cell.
  void table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows);
  const std::string& text() const { return text_; }
  // Writes the document, replacing the file; tg::Error naming the path on failure.
  void write(const std::string& path) const;

 private:
  void begin_block();
  std::string text_;
};

}  // namespace tg::report
