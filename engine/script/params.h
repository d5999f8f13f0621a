#pragma once
// Scene parameters: a scene declares each one (name, default, bounds, doc); `--set name=value`
// overrides it after a type and range check. Independent of Lua so it can be tested alone.
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/error.h"

namespace tg::script {

enum class ParamType { Number, Integer, Boolean, String };
const char* param_type_name(ParamType t);

using ParamValue = std::variant<double, long long, bool, std::string>;

struct ParamDecl {
  std::string name;
  ParamType type = ParamType::Number;
  ParamValue default_value;
  std::optional<double> min, max;    // numbers and integers
  std::vector<std::string> choices;  // strings; empty = any
  std::string doc;
  std::string where;  // file:line of the declaration
  bool tune = false;  // a gene for `twinguard optimize`
  // Controller task parameters ("task.kp") the value sets; twinguard serve changes them in a
  // running episode instead of restarting it.
  std::vector<std::string> live;
};

struct ResolvedParam {
  ParamDecl decl;
  ParamValue value;
  bool overridden = false;
};

std::string param_value_text(const ParamValue& v);

// A --set value that does not fit its declaration (type, range, choices): a bad command line,
// where the declaration's own errors are the scene's.
struct ParamOverrideError : Error {
  using Error::Error;
};

class ParamSet {
 public:
  // Parses "name=value" from the command line; tg::Error when malformed or repeated.
  void add_override(const std::string& assignment);
  // Declares a parameter and returns its value (the override when one was given). tg::Error
  // when the default has the wrong type or is out of range, or the name is declared twice;
  // ParamOverrideError when the override is.
  ParamValue declare(const ParamDecl& decl);
  // tg::Error naming the first --set that no declaration used, with the declared names;
  // `when` says at which point of the scene the check ran ("" or " before tg.compile()").
  void check_all_overrides_used(const std::string& when = "") const;
  const std::vector<ResolvedParam>& resolved() const { return resolved_; }
  const ResolvedParam* find(const std::string& name) const;

 private:
  std::map<std::string, std::string> overrides_;
  std::vector<std::string> override_order_;
  std::vector<ResolvedParam> resolved_;
};

}  // namespace tg::script
