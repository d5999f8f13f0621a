#pragma once
// A JSON writer for run outputs (metrics.json, params.json; non-finite numbers are written as
// null, since JSON has no NaN), and a reader for inputs such as camera intrinsics. Both are
// nlohmann-json underneath (json.cpp); its headers stay out of the callers.
#include <memory>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace tg {

class JsonWriter {
 public:
  JsonWriter();
  ~JsonWriter();
  JsonWriter(JsonWriter&&) noexcept;
  JsonWriter& operator=(JsonWriter&&) noexcept;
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
  // The document, indented by two spaces, once its outermost value is complete ("" before).
  const std::string& str() const { return out_; }

 private:
  struct Document;  // the tree being built
  std::unique_ptr<Document> doc_;
  std::string out_;
};

std::string json_escape(std::string_view s);

// Writes `text` to `path`, replacing the file; tg::Error naming the path on failure.
void write_text_file(const std::string& path, const std::string& text);

// The whole of a regular file of at most `max_bytes` (checked before anything is read: a
// device, a pipe or an oversized file is a tg::Error naming the path and `what` it was to be).
std::string read_text_file(const std::string& path, const std::string& what, std::uintmax_t max_bytes);

}  // namespace tg

namespace tg {

// A parsed JSON document (for reading camera intrinsics and the like). Numbers are doubles;
// objects keep their keys in file order.
class JsonValue {
 public:
  enum class Type { Null, Bool, Number, String, Array, Object };
  Type type() const { return type_; }
  bool is_number() const { return type_ == Type::Number; }
  bool is_array() const { return type_ == Type::Array; }
  bool is_object() const { return type_ == Type::Object; }
  double number() const { return number_; }
  bool boolean() const { return bool_; }
  const std::string& string() const { return string_; }
  const std::vector<JsonValue>& array() const { return items_; }
  // Object member or nullptr.
  const JsonValue* find(std::string_view key) const;
  const std::vector<std::pair<std::string, JsonValue>>& members() const { return members_; }

 private:
  friend class JsonParser;
  Type type_ = Type::Null;
  double number_ = 0.0;
  bool bool_ = false;
  std::string string_;
  std::vector<JsonValue> items_;
  std::vector<std::pair<std::string, JsonValue>> members_;
};

// Parses a whole document; tg::Error "<source>:<line>:<column>: what" on malformed text.
JsonValue parse_json(std::string_view text, const std::string& source);
// Reads and parses a file; tg::Error naming the file when it is missing or malformed.
JsonValue read_json_file(const std::string& path);

}  // namespace tg
