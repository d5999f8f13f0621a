#include "core/json.h"

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <utility>

#include "core/error.h"

namespace tg {
namespace {

using Json = nlohmann::ordered_json;  // objects keep their keys in the order written or read

// Invalid UTF-8 (a Lua string, a file name) becomes U+FFFD rather than an exception.
std::string dump(const Json& j, int indent) { return j.dump(indent, ' ', false, Json::error_handler_t::replace); }

}  // namespace

std::string json_escape(std::string_view s) { return dump(Json(std::string(s)), -1); }

struct JsonWriter::Document {
  Json root;
  std::vector<Json*> open;  // the containers not closed yet, outermost first
  std::optional<std::string> key;  // the key waiting for its value
  bool done = false;

  Json* add(Json v) {
    TG_ASSERT(!done, "JsonWriter: a value after the end of the document");
    if (open.empty()) {
      root = std::move(v);
      return &root;
    }
    Json& parent = *open.back();
    if (parent.is_object()) {
      TG_ASSERT(key.has_value(), "JsonWriter: a value in an object needs a key first");
      // Appended as written, as the streaming writer did: operator[] would search the keys
      // first, quadratic in an object's size (ordered_map is a vector of pairs).
      auto& members = parent.get_ref<Json::object_t&>();
      members.emplace_back(std::move(*key), std::move(v));
      key.reset();
      return &members.back().second;
    }
    parent.push_back(std::move(v));
    return &parent.back();
  }

  // A value that is not a container; the text is made once the document is complete.
  void scalar(Json v, std::string& out) {
    add(std::move(v));
    if (open.empty()) finish(out);
  }

  void close(bool object, std::string& out) {
    TG_ASSERT(!open.empty() && open.back()->is_object() == object && !key, "JsonWriter: end without a matching begin");
    open.pop_back();
    if (open.empty()) finish(out);
  }

  // Two-space indents, a newline after an outermost object.
  void finish(std::string& out) {
    done = true;
    out = dump(root, 2);
    if (root.is_object()) out += '\n';
  }
};

JsonWriter::JsonWriter() : doc_(std::make_unique<Document>()) {}
JsonWriter::~JsonWriter() = default;
JsonWriter::JsonWriter(JsonWriter&&) noexcept = default;
JsonWriter& JsonWriter::operator=(JsonWriter&&) noexcept = default;

JsonWriter& JsonWriter::begin_object() {
  doc_->open.push_back(doc_->add(Json::object()));
  return *this;
}

JsonWriter& JsonWriter::end_object() {
  doc_->close(true, out_);
  return *this;
}

JsonWriter& JsonWriter::begin_array() {
  doc_->open.push_back(doc_->add(Json::array()));
  return *this;
}

JsonWriter& JsonWriter::end_array() {
  doc_->close(false, out_);
  return *this;
}

JsonWriter& JsonWriter::key(std::string_view k) {
  TG_ASSERT(!doc_->open.empty() && doc_->open.back()->is_object() && !doc_->key, "JsonWriter: a key outside an object");
  doc_->key.emplace(k);
  return *this;
}

JsonWriter& JsonWriter::value(double v) {
  if (!std::isfinite(v)) return null();
  // Whole numbers as integers ("3", not "3.0"); the rest in the shortest text that reads back
  // as the same double.
  if (v == std::trunc(v) && std::fabs(v) < 1e15 && !(v == 0.0 && std::signbit(v)))
    return value(static_cast<long long>(v));
  doc_->scalar(Json(v), out_);
  return *this;
}

JsonWriter& JsonWriter::value(long long v) {
  doc_->scalar(Json(static_cast<std::int64_t>(v)), out_);
  return *this;
}

JsonWriter& JsonWriter::value(bool v) {
  doc_->scalar(Json(v), out_);
  return *this;
}

JsonWriter& JsonWriter::value(std::string_view v) {
  doc_->scalar(Json(std::string(v)), out_);
  return *this;
}

JsonWriter& JsonWriter::null() {
  doc_->scalar(Json(nullptr), out_);
  return *this;
}

namespace {

void write_in_place(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(path + ": cannot open for writing");
  out << text;
  if (!out) throw Error(path + ": write failed");
}

}  // namespace

void write_text_file(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  // A device or a pipe is written as it is; a regular file is replaced whole (written beside it,
  // then renamed over it), so that a process killed mid-write leaves the old file or the new
  // one, never half of one: checkpoints stay readable for --resume.
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::exists(st) && !fs::is_regular_file(st)) return write_in_place(path, text);
  static std::atomic<unsigned> counter{0};
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return write_in_place(path, text);  // the folder takes no new files: in place
    out << text;
    out.flush();
    if (!out) {
      out.close();
      fs::remove(tmp, ec);
      throw Error(path + ": write failed");
    }
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw Error(path + ": cannot replace the file (" + ec.message() + ")");
  }
}

const JsonValue* JsonValue::find(std::string_view key) const {
  for (const auto& [k, v] : members_)
    if (k == key) return &v;
  return nullptr;
}

namespace {

constexpr std::size_t kMaxDepth = 200;

// Byte offset of the bracket that opens nesting level `level` (1 = the outermost), outside
// strings; the text before it is known to be valid JSON.
std::size_t opening_of_level(std::string_view s, std::size_t level) {
  std::size_t depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth == level) return i;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return s.size();
}

bool starts_with(std::string_view s, std::string_view prefix) { return s.substr(0, prefix.size()) == prefix; }

}  // namespace

// Builds a JsonValue from nlohmann's SAX events, and turns its parse errors into ours:
// "<source>:<line>:<column>: what".
class JsonParser final : public nlohmann::json_sax<Json> {
 public:
  JsonParser(std::string_view text, const std::string& source) : s_(text), source_(source) {}

  JsonValue document() {
    if (Json::sax_parse(s_.data(), s_.data() + s_.size(), this)) return std::move(root_);
    if (too_deep_) fail(opening_of_level(s_, kMaxDepth + 1), "nested too deeply (more than 200 levels)");
    fail(error_at_, error_);
  }

  bool null() override { return add(JsonValue{}); }
  bool boolean(bool b) override {
    JsonValue v;
    v.type_ = JsonValue::Type::Bool;
    v.bool_ = b;
    return add(std::move(v));
  }
  bool number_integer(number_integer_t n) override { return number(static_cast<double>(n)); }
  bool number_unsigned(number_unsigned_t n) override { return number(static_cast<double>(n)); }
  bool number_float(number_float_t x, const string_t&) override { return number(x); }
  bool string(string_t& s) override {
    JsonValue v;
    v.type_ = JsonValue::Type::String;
    v.string_ = std::move(s);
    return add(std::move(v));
  }
  bool binary(binary_t&) override { return false; }  // not in JSON text
  bool start_object(std::size_t) override { return open(JsonValue::Type::Object); }
  bool key(string_t& k) override {
    key_ = std::move(k);
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(JsonValue::Type::Array); }
  bool end_array() override { return close(); }

  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& ex) override {
    // nlohmann's position counts the bytes read, the offending one included.
    error_at_ = position > 0 ? position - 1 : 0;
    error_ = describe(ex);
    return false;
  }

 private:
  [[noreturn]] void fail(std::size_t at, const std::string& what) const {
    int line = 1, column = 1;
    for (std::size_t k = 0; k < at && k < s_.size(); ++k) {
      if (s_[k] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    throw Error(source_ + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + what);
  }

  // nlohmann's message ("syntax error while parsing object separator - unexpected number
  // literal; expected ':'") in the words of this project's reader.
  std::string describe(const nlohmann::detail::exception& ex) const {
    if (ex.id == 406) return "bad number (out of range for a double)";
    if (root_done_) return "unexpected text after the document";
    const std::string_view m = ex.what();
    const std::size_t ctx = m.find("while parsing ");
    const std::string_view context = ctx == std::string_view::npos ? m : m.substr(ctx + 14);
    const std::size_t lexer = m.find("; last read: ");
    if (lexer != std::string_view::npos) {
      const std::size_t dash = m.find(" - ");
      const std::string_view what = dash == std::string_view::npos || dash > lexer ? m : m.substr(dash + 3, lexer - dash - 3);
      if (starts_with(what, "invalid string: missing closing quote")) return "unterminated string";
      if (starts_with(what, "invalid string: control character")) return "control character in a string";
      if (starts_with(what, "invalid string: '\\u'")) return "bad \\u escape";
      if (starts_with(what, "invalid string: surrogate")) return "bad \\u escape (unpaired surrogate)";
      if (starts_with(what, "invalid string: forbidden character after backslash"))
        return std::string("unknown escape \\") + (error_at_ < s_.size() ? s_[error_at_] : '?');
      if (starts_with(what, "invalid string: ill-formed UTF-8")) return "ill-formed UTF-8 in a string";
      if (starts_with(what, "invalid number")) return "bad number";
      if (starts_with(what, "invalid literal")) return "unexpected text (not true, false, null, a number, a string, an array or an object)";
      return std::string(what);
    }
    if (starts_with(context, "object separator")) return "expected ':' after the key \"" + key_ + "\"";
    if (starts_with(context, "object key")) return "expected a key in quotes";
    if (starts_with(context, "object -")) return "expected ',' or '}' in an object";
    if (starts_with(context, "array -")) return "expected ',' or ']' in an array";
    if (error_at_ >= s_.size()) return "unexpected end of the document";
    return std::string("unexpected character '") + s_[error_at_] + "'";
  }

  bool number(double x) {
    JsonValue v;
    v.type_ = JsonValue::Type::Number;
    v.number_ = x;
    return add(std::move(v));
  }

  // Places a value in the open container (or as the document) and returns where it went.
  JsonValue* place(JsonValue v) {
    if (open_.empty()) {
      root_ = std::move(v);
      if (root_.type_ != JsonValue::Type::Object && root_.type_ != JsonValue::Type::Array) root_done_ = true;
      return &root_;
    }
    JsonValue& parent = *open_.back();
    if (parent.type_ == JsonValue::Type::Object) {
      parent.members_.emplace_back(std::move(key_), std::move(v));
      return &parent.members_.back().second;
    }
    parent.items_.push_back(std::move(v));
    return &parent.items_.back();
  }
  bool add(JsonValue v) {
    place(std::move(v));
    return true;
  }
  bool open(JsonValue::Type type) {
    if (open_.size() == kMaxDepth) {
      too_deep_ = true;
      return false;
    }
    JsonValue v;
    v.type_ = type;
    open_.push_back(place(std::move(v)));
    return true;
  }
  bool close() {
    open_.pop_back();
    if (open_.empty()) root_done_ = true;
    return true;
  }

  std::string_view s_;
  const std::string& source_;
  JsonValue root_;
  std::vector<JsonValue*> open_;  // the containers being filled, outermost first
  std::string key_;
  bool root_done_ = false, too_deep_ = false;
  std::size_t error_at_ = 0;
  std::string error_;
};

JsonValue parse_json(std::string_view text, const std::string& source) { return JsonParser(text, source).document(); }

std::string read_text_file(const std::string& path, const std::string& what, std::uintmax_t max_bytes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw Error(path + ": cannot open (missing file?)");
  if (!fs::is_regular_file(st))
    throw Error(path + ": not a regular file (" + (fs::is_directory(st) ? "a folder" : "a device, pipe or socket") +
                "), so it is not read as " + what);
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw Error(path + ": cannot read its size (" + ec.message() + ")");
  if (size > max_bytes)
    throw Error(path + ": " + std::to_string(size) + " bytes; " + what + " is read up to " +
                std::to_string(max_bytes >> 20) + " MiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open");
  std::string text(static_cast<std::size_t>(size), '\0');
  in.read(text.data(), static_cast<std::streamsize>(size));
  if (in.bad() || static_cast<std::uintmax_t>(in.gcount()) != size) throw Error(path + ": read error");
  return text;
}

JsonValue read_json_file(const std::string& path) {
  return parse_json(read_text_file(path, "JSON", std::uintmax_t{512} << 20), path);
}

}  // namespace tg
