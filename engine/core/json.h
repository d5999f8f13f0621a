#pragma once
// A small JSON writer for run outputs (metrics.json, params.json). Non-finite numbers are
// written as null, since JSON has no NaN.
#include <string>
#include <string_view>
#include <vector>

namespace tg {

class JsonWriter {
 public:
  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  JsonWriter& key(std::string_view k);
  JsonWriter& value(double v);
  JsonWriter& value(long long v);
  JsonWriter& value(bool v);
  JsonWriter& value(std::string_view v);
  JsonWriter& value(const char* v) { return value(std::string_view(v)); }
  JsonWriter& null();
  const std::string& str() const { return out_; }

 private:
  void separate();
  void indent();
  std::string out_;
  std::vector<bool> first_;  // per open container: no element yet
  bool after_key_ = false;
};

std::string json_escape(std::string_view s);

// Writes `text` to `path`, replacing the file; tg::Error naming the path on failure.
void write_text_file(const std::string& path, const std::string& text);

}  // namespace tg
