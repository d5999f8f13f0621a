#include "script/params.h"

#include <charconv>
#include <cmath>

#include "core/error.h"

namespace tg::script {
namespace {

std::string range_text(const ParamDecl& d) {
  auto num = [](const std::optional<double>& v, const char* none) {
    return v ? param_value_text(ParamValue(*v)) : std::string(none);
  };
  std::string out = "[";
  out += num(d.min, "-inf");
  out += ", ";
  out += num(d.max, "inf");
  out += "]";
  return out;
}

void check_value(const ParamDecl& d, const ParamValue& v, const std::string& origin) {
  auto fail = [&](const std::string& why) {
    throw Error(origin + ": parameter '" + d.name + "' (declared at " + d.where + "): " + why);
  };
  double x = 0.0;
  if (const double* p = std::get_if<double>(&v)) x = *p;
  else if (const long long* p = std::get_if<long long>(&v)) x = static_cast<double>(*p);
  else if (const std::string* s = std::get_if<std::string>(&v)) {
    if (!d.choices.empty()) {
      for (const auto& c : d.choices)
        if (c == *s) return;
      std::string list;
      for (const auto& c : d.choices) list += (list.empty() ? "" : ", ") + c;
      fail("'" + *s + "' is not one of: " + list);
    }
    return;
  } else {
    return;
  }
  if (!std::isfinite(x)) fail("value must be finite");
  if ((d.min && x < *d.min) || (d.max && x > *d.max))
    fail("value " + param_value_text(v) + " is out of range " + range_text(d));
}

ParamValue parse_as(const ParamDecl& d, const std::string& text, const std::string& origin) {
  auto fail = [&](const char* expected) -> ParamValue {
    throw Error(origin + ": parameter '" + d.name + "' expects " + expected + ", got '" + text + "'");
  };
  const char* b = text.data();
  const char* e = text.data() + text.size();
  switch (d.type) {
    case ParamType::Number: {
      double v = 0.0;
      const auto r = std::from_chars(b, e, v);
      if (!text.empty() && r.ec == std::errc::result_out_of_range && r.ptr == e)
        throw Error(origin + ": parameter '" + d.name + "': " + text +
                    " is beyond what a double holds (magnitudes from about 2.2e-308 to 1.8e308, or 0)");
      if (text.empty() || r.ec != std::errc() || r.ptr != e) return fail("a number");
      return v;
    }
    case ParamType::Integer: {
      long long v = 0;
      const auto r = std::from_chars(b, e, v);
      if (!text.empty() && r.ec == std::errc() && r.ptr == e) return v;
      // A whole number written otherwise (1e6, 200.0) is still one.
      double x = 0.0;
      const auto rd = std::from_chars(b, e, x);
      if (text.empty() || rd.ptr != e || rd.ec != std::errc() || !std::isfinite(x)) return fail("an integer");
      if (!(std::fabs(x) <= 9007199254740992.0))
        throw Error(origin + ": parameter '" + d.name + "': " + text + " is beyond the integers it can take (+-2^53)");
      if (x != std::floor(x)) return fail("an integer");
      return static_cast<long long>(x);
    }
    case ParamType::Boolean:
      if (text == "true" || text == "1" || text == "yes" || text == "on") return true;
      if (text == "false" || text == "0" || text == "no" || text == "off") return false;
      return fail("true or false");
    case ParamType::String: return text;
  }
  return fail("a value");
}

}  // namespace

const char* param_type_name(ParamType t) {
  switch (t) {
    case ParamType::Number: return "number";
    case ParamType::Integer: return "integer";
    case ParamType::Boolean: return "boolean";
    case ParamType::String: return "string";
  }
  return "?";
}

std::string param_value_text(const ParamValue& v) {
  if (const double* p = std::get_if<double>(&v)) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, *p);
    return std::string(buf, r.ptr);
  }
  if (const long long* p = std::get_if<long long>(&v)) return std::to_string(*p);
  if (const bool* p = std::get_if<bool>(&v)) return *p ? "true" : "false";
  return std::get<std::string>(v);
}

void ParamSet::add_override(const std::string& assignment) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw Error("--set " + assignment + ": expected name=value");
  const std::string name = assignment.substr(0, eq);
  if (overrides_.count(name)) throw Error("--set " + name + ": given twice");
  overrides_[name] = assignment.substr(eq + 1);
  override_order_.push_back(name);
}

ParamValue ParamSet::declare(const ParamDecl& decl) {
  // A name is what --set NAME=VALUE, --grid NAME=... and the Lua tables use: an identifier.
  const auto ident = [](char c, bool first) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || (!first && c >= '0' && c <= '9');
  };
  bool valid = !decl.name.empty() && decl.name.size() <= 64;
  for (std::size_t i = 0; valid && i < decl.name.size(); ++i) valid = ident(decl.name[i], i == 0);
  if (!valid)
    throw Error(decl.where + ": parameter name '" + decl.name +
                "' must be 1 to 64 letters, digits or underscores, not starting with a digit (it is what --set NAME=VALUE names)");
  if (const ResolvedParam* r = find(decl.name))
    throw Error(decl.where + ": parameter '" + decl.name + "' is already declared at " + r->decl.where);
  if (decl.min && decl.max && *decl.min > *decl.max)
    throw Error(decl.where + ": parameter '" + decl.name + "': min is greater than max");
  check_value(decl, decl.default_value, decl.where);
  ResolvedParam r{decl, decl.default_value, false};
  if (auto it = overrides_.find(decl.name); it != overrides_.end()) {
    const std::string origin = "--set " + decl.name + "=" + it->second;
    try {
      r.value = parse_as(decl, it->second, origin);
      check_value(decl, r.value, origin);
    } catch (const Error& e) {
      throw ParamOverrideError(e.what());
    }
    r.overridden = true;
  }
  resolved_.push_back(std::move(r));
  return resolved_.back().value;
}

void ParamSet::check_all_overrides_used(const std::string& when) const {
  for (const std::string& name : override_order_) {
    if (find(name)) continue;
    std::string known;
    for (const auto& r : resolved_) known += (known.empty() ? "" : ", ") + r.decl.name;
    throw Error("--set " + name + "=" + overrides_.at(name) + ": the scene declares no parameter '" + name +
                "'" + when + "; it declares: " + (known.empty() ? std::string("none") : known));
  }
}

const ResolvedParam* ParamSet::find(const std::string& name) const {
  for (const auto& r : resolved_)
    if (r.decl.name == name) return &r;
  return nullptr;
}

}  // namespace tg::script
