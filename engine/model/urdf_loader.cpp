#include "model/urdf_loader.h"

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <span>
#include <sstream>

#include "core/error.h"
#include "model/mesh_loader.h"

namespace tg::model {
namespace {

namespace fs = std::filesystem;

// urdfdom reports through console_bridge; this handler keeps its messages for our error text.
class CaptureHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) messages.push_back(text);
  }
  std::vector<std::string> messages;
};

// console_bridge's handler is process-wide: parse one file at a time.
std::mutex g_parse_mutex;

// Line numbers of <link name=..> and <joint name=..> elements, from a tinyxml pass.
struct LineIndex {
  std::map<std::string, int> links, joints;
  int robot_line = 0;
};

struct Context {
  std::string xml;
  std::string source;
  std::string base_dir;
  LineIndex lines;
  UrdfOptions options;

  std::string at_link(const std::string& name) const { return where(lines.links, name) + "link '" + name + "'"; }
  std::string at_joint(const std::string& name) const {
    return where(lines.joints, name) + "joint '" + name + "'";
  }
  std::string where(const std::map<std::string, int>& m, const std::string& name) const {
    auto it = m.find(name);
    return source + ":" + (it != m.end() ? std::to_string(it->second) + ":" : std::string()) + " ";
  }
};

// ---- strict numbers: urdfdom drops a geometry whose numbers do not parse with a console
// warning only (a link then has no collision volume, and the avoidance ignores it). Every
// numeric attribute of the elements below must hold what it says, or the file is an error
// naming the file, the line, the link or joint, the element and the attribute.
struct NumberRule {
  const char* element;    // path below <link> or <joint>, e.g. "collision/geometry/cylinder"
  const char* attribute;
  int count;              // numbers expected
  enum Sign { Any, Positive, NonNegative, NonZero } sign;
  bool required;
  double max_abs;         // the largest magnitude a robot's value has (past it: a typo or a wrong unit)
  const char* unit;
};

// What each attribute must hold. Origins and axes may be any finite numbers; sizes positive;
// masses, efforts and speeds not negative. Lengths, angles, masses and inertias no larger than a
// robot's can be (1 km, 1000 rad, 1e6 kg and kg m^2), so that a value off by a unit or an
// exponent (an origin of 1e300 m) is an error, not a world no solver can step; joint limits,
// efforts, speeds and gains unbounded (URDFs write 'no limit' as 1e16 and the like).
constexpr double kNoBound = std::numeric_limits<double>::max();
constexpr NumberRule kLinkRules[] = {
    {"inertial/origin", "xyz", 3, NumberRule::Any, false, 1e3, "m"},
    {"inertial/origin", "rpy", 3, NumberRule::Any, false, 1e3, "rad"},
    {"inertial/mass", "value", 1, NumberRule::NonNegative, true, 1e6, "kg"},
    {"inertial/inertia", "ixx", 1, NumberRule::Any, true, 1e6, "kg m^2"},
    {"inertial/inertia", "ixy", 1, NumberRule::Any, true, 1e6, "kg m^2"},
    {"inertial/inertia", "ixz", 1, NumberRule::Any, true, 1e6, "kg m^2"},
    {"inertial/inertia", "iyy", 1, NumberRule::Any, true, 1e6, "kg m^2"},
    {"inertial/inertia", "iyz", 1, NumberRule::Any, true, 1e6, "kg m^2"},
    {"inertial/inertia", "izz", 1, NumberRule::Any, true, 1e6, "kg m^2"},
    {"*/origin", "xyz", 3, NumberRule::Any, false, 1e3, "m"},
    {"*/origin", "rpy", 3, NumberRule::Any, false, 1e3, "rad"},
    {"*/geometry/box", "size", 3, NumberRule::Positive, true, 1e3, "m"},
    {"*/geometry/cylinder", "radius", 1, NumberRule::Positive, true, 1e3, "m"},
    {"*/geometry/cylinder", "length", 1, NumberRule::Positive, true, 1e3, "m"},
    {"*/geometry/sphere", "radius", 1, NumberRule::Positive, true, 1e3, "m"},
    {"*/geometry/mesh", "scale", 3, NumberRule::NonZero, false, 1e3, ""},
};
constexpr NumberRule kJointRules[] = {
    {"origin", "xyz", 3, NumberRule::Any, false, 1e3, "m"},
    {"origin", "rpy", 3, NumberRule::Any, false, 1e3, "rad"},
    {"axis", "xyz", 3, NumberRule::Any, false, kNoBound, ""},
    {"limit", "lower", 1, NumberRule::Any, false, kNoBound, ""},
    {"limit", "upper", 1, NumberRule::Any, false, kNoBound, ""},
    {"limit", "effort", 1, NumberRule::NonNegative, true, kNoBound, ""},
    {"limit", "velocity", 1, NumberRule::NonNegative, true, kNoBound, ""},
    {"dynamics", "damping", 1, NumberRule::NonNegative, false, kNoBound, ""},
    {"dynamics", "friction", 1, NumberRule::NonNegative, false, kNoBound, ""},
    {"safety_controller", "soft_lower_limit", 1, NumberRule::Any, false, kNoBound, ""},
    {"safety_controller", "soft_upper_limit", 1, NumberRule::Any, false, kNoBound, ""},
    {"safety_controller", "k_position", 1, NumberRule::Any, false, kNoBound, ""},
    {"safety_controller", "k_velocity", 1, NumberRule::Any, false, kNoBound, ""},
    {"mimic", "multiplier", 1, NumberRule::Any, false, kNoBound, ""},
    {"mimic", "offset", 1, NumberRule::Any, false, kNoBound, ""},
};

// The numbers of `text`, exactly `count` finite ones separated by white space; false otherwise.
bool parse_numbers(const char* text, int count, double* out) {
  const char* p = text;
  for (int k = 0; k < count; ++k) {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
    if (!*p) return false;
    char* end = nullptr;
    const double v = std::strtod(p, &end);
    if (end == p || !std::isfinite(v)) return false;
    if (*end && *end != ' ' && *end != '\t' && *end != '\n' && *end != '\r') return false;
    out[k] = v;
    p = end;
  }
  while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
  return *p == '\0';
}

// Elements below `parent` along a path such as "*/geometry/box" ("*" matches any element).
void find_path(const TiXmlElement* parent, const std::string& path, std::vector<const TiXmlElement*>& out) {
  const std::size_t slash = path.find('/');
  const std::string head = path.substr(0, slash);
  for (const TiXmlElement* e = parent->FirstChildElement(); e; e = e->NextSiblingElement()) {
    if (head != "*" && e->ValueStr() != head) continue;
    if (head == "*" && e->ValueStr() != "visual" && e->ValueStr() != "collision") continue;
    if (slash == std::string::npos) out.push_back(e);
    else find_path(e, path.substr(slash + 1), out);
  }
}

void check_numbers(const TiXmlElement* owner, const std::function<std::string(int)>& at, std::span<const NumberRule> rules) {
  std::vector<const TiXmlElement*> found;
  for (const NumberRule& r : rules) {
    found.clear();
    find_path(owner, r.element, found);
    for (const TiXmlElement* e : found) {
      const char* text = e->Attribute(r.attribute);
      const std::string where = at(e->Row()) + "<" + e->ValueStr() + "> attribute '" + r.attribute + "'";
      if (!text) {
        if (r.required) throw Error(where + " is missing");
        continue;
      }
      double v[3] = {0, 0, 0};
      if (!parse_numbers(text, r.count, v))
        throw Error(where + " = \"" + text + "\": expected " + (r.count == 1 ? "a finite number" : "3 finite numbers"));
      for (int k = 0; k < r.count; ++k) {
        const bool bad = (r.sign == NumberRule::Positive && !(v[k] > 0)) || (r.sign == NumberRule::NonNegative && v[k] < 0) ||
                         (r.sign == NumberRule::NonZero && v[k] == 0);
        if (bad)
          throw Error(where + " = \"" + text + "\": must be " +
                      (r.sign == NumberRule::Positive ? "> 0" : r.sign == NumberRule::NonNegative ? ">= 0" : "non-zero"));
        if (std::fabs(v[k]) > r.max_abs)
          throw Error(where + " = \"" + text + "\": beyond +-" + number_text(r.max_abs) +
                      (*r.unit ? std::string(" ") + r.unit : std::string()) + ", more than a robot's can be (a wrong unit or exponent?)");
      }
    }
  }
}

// Each <collision> and <visual> holds one <geometry> with one shape URDF defines: urdfdom drops
// an unknown shape (a <capsule>, a typo), an empty <geometry> or a <mesh> without a file with a
// console warning, and the link is then left without that volume (for a collision element:
// invisible to the distances and the physics).
void check_geometry(const TiXmlElement* link, const std::function<std::string(int)>& at) {
  static const char* const kShapes = "box, cylinder, sphere or mesh";
  for (const TiXmlElement* e = link->FirstChildElement(); e; e = e->NextSiblingElement()) {
    if (e->ValueStr() != "collision" && e->ValueStr() != "visual") continue;
    const std::string where = at(e->Row()) + "<" + e->ValueStr() + ">";
    const TiXmlElement* g = e->FirstChildElement("geometry");
    if (!g) throw Error(where + " has no <geometry> (it needs one shape: " + kShapes + ")");
    if (const TiXmlElement* again = g->NextSiblingElement("geometry"))
      throw Error(at(again->Row()) + "<" + e->ValueStr() + "> has a second <geometry>: give each shape its own <" +
                  e->ValueStr() + ">");
    const TiXmlElement* shape = g->FirstChildElement();
    if (!shape) throw Error(at(g->Row()) + "<geometry> of a <" + e->ValueStr() + "> is empty (it needs one shape: " + kShapes + ")");
    const std::string kind = shape->ValueStr();
    if (kind != "box" && kind != "cylinder" && kind != "sphere" && kind != "mesh")
      throw Error(at(shape->Row()) + "<" + kind + "> is not a URDF shape (a <geometry> holds one " + kShapes + ")");
    if (const TiXmlElement* second = shape->NextSiblingElement())
      throw Error(at(second->Row()) + "<geometry> holds <" + kind + "> and <" + second->ValueStr() +
                  ">: one shape per <geometry>, so give each its own <" + e->ValueStr() + ">");
    if (kind == "mesh") {
      const char* file = shape->Attribute("filename");
      if (!file || !*file) throw Error(at(shape->Row()) + "<mesh> has no filename");
    }
  }
}

// An inertia that a body can have: symmetric positive definite (all leading minors > 0). A
// massless link with an all-zero inertia is a frame (a tool flange, an end-effector frame on a
// fixed joint, as Franka's and Kinova's URDFs have them) and passes.
void check_inertia(const TiXmlElement* link, const std::function<std::string(int)>& at) {
  const TiXmlElement* inertial = link->FirstChildElement("inertial");
  const TiXmlElement* I = inertial ? inertial->FirstChildElement("inertia") : nullptr;
  if (!I) return;
  double m[6];
  const char* names[6] = {"ixx", "ixy", "ixz", "iyy", "iyz", "izz"};
  for (int k = 0; k < 6; ++k) parse_numbers(I->Attribute(names[k]), 1, &m[k]);  // checked above
  const TiXmlElement* mass = inertial->FirstChildElement("mass");
  double mass_value = 0.0;
  if (mass) parse_numbers(mass->Attribute("value"), 1, &mass_value);  // checked above
  if (mass_value == 0.0 && std::all_of(m, m + 6, [](double v) { return v == 0.0; })) return;
  const double ixx = m[0], ixy = m[1], ixz = m[2], iyy = m[3], iyz = m[4], izz = m[5];
  const double d2 = ixx * iyy - ixy * ixy;
  const double d3 = ixx * (iyy * izz - iyz * iyz) - ixy * (ixy * izz - iyz * ixz) + ixz * (ixy * iyz - iyy * ixz);
  if (!(ixx > 0 && d2 > 0 && d3 > 0))
    throw Error(at(I->Row()) + "<inertia> is not positive definite (ixx " + std::to_string(ixx) + ", iyy " + std::to_string(iyy) +
                ", izz " + std::to_string(izz) + "): a body needs positive principal moments (only a massless frame may have all zeros)");
}

// TinyXML steps over a multi-byte UTF-8 character by its lead byte's length, past the end of
// the text when the file ends inside one (a heap overread, found by fuzzing): the text must be
// valid UTF-8 without NUL bytes before it is parsed.
void check_text(const std::string& xml, const std::string& source) {
  int line = 1, col = 1;
  for (std::size_t i = 0; i < xml.size();) {
    const auto c = static_cast<unsigned char>(xml[i]);
    auto bad = [&](const char* what) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", c);
      throw Error(source + ":" + std::to_string(line) + ":" + std::to_string(col) + ": " + what + " (byte " + hex +
                  "): a URDF is UTF-8 text");
    };
    if (c == 0) bad("a NUL byte");
    std::size_t n = 1;
    if (c >= 0x80) {
      if (c >= 0xC2 && c <= 0xDF) n = 2;
      else if (c >= 0xE0 && c <= 0xEF) n = 3;
      else if (c >= 0xF0 && c <= 0xF4) n = 4;
      else bad("not valid UTF-8");
      if (i + n > xml.size()) bad("the file ends inside a UTF-8 character");
      for (std::size_t k = 1; k < n; ++k)
        if ((static_cast<unsigned char>(xml[i + k]) & 0xC0) != 0x80) bad("not valid UTF-8");
    }
    if (c == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
    i += n;
  }
}

LineIndex index_lines(const std::string& xml, const std::string& source) {
  check_text(xml, source);
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  if (doc.Error()) {
    std::ostringstream msg;
    msg << source << ":" << doc.ErrorRow() << ":" << doc.ErrorCol() << ": malformed XML: " << doc.ErrorDesc();
    throw Error(msg.str());
  }
  const TiXmlElement* robot = doc.FirstChildElement("robot");
  if (!robot) throw Error(source + ": not a URDF file: no <robot> element");
  LineIndex out;
  out.robot_line = robot->Row();
  // Parent of each child link, to reject loops here: urdfdom leaks the cyclic graph it builds.
  std::map<std::string, std::pair<std::string, std::string>> parent_of;  // child -> (parent, joint)
  for (const TiXmlElement* e = robot->FirstChildElement(); e; e = e->NextSiblingElement()) {
    const bool link = e->ValueStr() == "link", joint = e->ValueStr() == "joint";
    const char* name = e->Attribute("name");
    if (!name || !*name) {
      if (link || joint) throw Error(source + ":" + std::to_string(e->Row()) + ": a <" + e->ValueStr() + "> without a name");
      continue;
    }
    const std::function<std::string(int)> at_row = [&](int row) {
      return source + ":" + std::to_string(row) + ": " + e->ValueStr() + " '" + name + "': ";
    };
    auto unique = [&](std::map<std::string, int>& seen) {
      const auto [it, fresh] = seen.emplace(name, e->Row());
      if (!fresh)
        throw Error(source + ":" + std::to_string(e->Row()) + ": a second " + e->ValueStr() + " named '" + name +
                    "' (the first is at line " + std::to_string(it->second) + ")");
    };
    if (link) {
      unique(out.links);
      check_numbers(e, at_row, kLinkRules);
      check_inertia(e, at_row);
      check_geometry(e, at_row);
    }
    if (!joint) continue;
    check_numbers(e, at_row, kJointRules);
    unique(out.joints);
    const TiXmlElement* parent = e->FirstChildElement("parent");
    const TiXmlElement* child = e->FirstChildElement("child");
    const char* p = parent ? parent->Attribute("link") : nullptr;
    const char* c = child ? child->Attribute("link") : nullptr;
    if (!p || !c) continue;  // urdfdom reports the missing element
    const std::string at = source + ":" + std::to_string(e->Row()) + ": joint '" + name + "': ";
    if (auto it = parent_of.find(c); it != parent_of.end())
      throw Error(at + "link '" + c + "' already has parent joint '" + it->second.second +
                  "' (kinematic loops are not supported)");
    parent_of[c] = {p, name};
  }
  for (const auto& [start, unused] : parent_of) {
    std::string link = start;
    for (std::size_t hops = 0; parent_of.count(link); ++hops) {
      link = parent_of.at(link).first;
      if (link == start || hops > parent_of.size()) {
        const std::string joint = parent_of.at(start).second;
        throw Error(source + ":" + std::to_string(out.joints.at(joint)) + ": joint '" + joint + "': link '" + start +
                    "' is its own ancestor (the joints form a loop; URDF needs a tree)");
      }
    }
  }
  return out;
}

// Prefixes urdfdom's message with the file and the line of the first element it names in [..].
std::string locate_message(const std::string& text, const Context& ctx) {
  std::size_t open = text.find('[');
  while (open != std::string::npos) {
    const std::size_t close = text.find(']', open);
    if (close == std::string::npos) break;
    const std::string name = text.substr(open + 1, close - open - 1);
    if (auto it = ctx.lines.joints.find(name); it != ctx.lines.joints.end())
      return ctx.source + ":" + std::to_string(it->second) + ": " + text;
    if (auto it = ctx.lines.links.find(name); it != ctx.lines.links.end())
      return ctx.source + ":" + std::to_string(it->second) + ": " + text;
    open = text.find('[', close);
  }
  // No element named: find the offending value in an attribute and name its element.
  if (const std::size_t o = text.find('['), c = text.find(']'); o != std::string::npos && c > o + 1) {
    const std::string token = text.substr(o + 1, c - o - 1);
    auto bounded = [](char ch) { return ch == '"' || ch == '\'' || ch == ' ' || ch == '\t'; };
    for (std::size_t at = ctx.xml.find(token); at != std::string::npos; at = ctx.xml.find(token, at + 1)) {
      const std::size_t end = at + token.size();
      if (at == 0 || end >= ctx.xml.size() || !bounded(ctx.xml[at - 1]) || !bounded(ctx.xml[end])) continue;
      const int line = 1 + static_cast<int>(std::count(ctx.xml.begin(), ctx.xml.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
      std::string owner;
      int owner_line = 0;
      for (const auto* m : {&ctx.lines.joints, &ctx.lines.links})
        for (const auto& [name, l] : *m)
          if (l <= line && l > owner_line) {
            owner_line = l;
            owner = (m == &ctx.lines.joints ? "joint '" : "link '") + name + "'";
          }
      return ctx.source + ":" + std::to_string(line) + ": " + (owner.empty() ? "" : owner + ": ") + text;
    }
  }
  return ctx.source + ": " + text;
}

Pose to_pose(const urdf::Pose& p) {
  const Quat q(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z);
  Pose X = Pose::Identity();
  X.translation() = Vec3(p.position.x, p.position.y, p.position.z);
  // A NaN quaternion must stay NaN so that validation sees it; normalized() would hide nothing.
  X.linear() = q.norm() > 0.0 ? q.normalized().toRotationMatrix() : Mat3::Constant(std::nan(""));
  return X;
}

// ---- mesh files. URDFs name them by path, file:// URI or package://PKG/PATH. A package is
// found as ROS finds it: a folder with a package.xml whose <name> is PKG, searched upward from
// the URDF's folder and then along ROS_PACKAGE_PATH. PyBullet-style files that write
// package://meshes/... for a folder beside the URDF resolve too (no package is named "meshes").

// The <name> of dir/package.xml; empty when there is none or it has no <name>.
std::string package_name(const fs::path& dir) {
  std::error_code ec;
  const fs::path xml = dir / "package.xml";
  if (!fs::is_regular_file(xml, ec) || fs::file_size(xml, ec) > (1u << 20)) return {};
  std::ifstream in(xml, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  const std::string t = text.str();
  const std::size_t a = t.find("<name>");
  const std::size_t b = a == std::string::npos ? a : t.find("</name>", a);
  if (b == std::string::npos) return dir.filename().string();  // a package.xml without <name>: the folder's
  std::string name = t.substr(a + 6, b - a - 6);
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  while (!name.empty() && space(name.back())) name.pop_back();
  std::size_t lead = 0;
  while (lead < name.size() && space(name[lead])) ++lead;
  return name.substr(lead);
}

bool is_package(const fs::path& dir, const std::string& pkg) { return package_name(dir) == pkg; }

// A package below `root` (ROS_PACKAGE_PATH entries are crawled; a package's own folders are not).
std::optional<fs::path> crawl_for_package(const fs::path& root, const std::string& pkg, int depth) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return std::nullopt;
  if (is_package(root, pkg)) return root;
  if (!package_name(root).empty() || depth == 0) return std::nullopt;
  std::vector<fs::path> dirs;
  for (fs::directory_iterator it(root, fs::directory_options::skip_permission_denied, ec), end; !ec && it != end;
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!name.empty() && name[0] != '.' && it->is_directory(ec)) dirs.push_back(it->path());
    if (dirs.size() > 4096) break;
  }
  std::sort(dirs.begin(), dirs.end());
  for (const fs::path& d : dirs)
    if (auto found = crawl_for_package(d, pkg, depth - 1)) return found;
  return std::nullopt;
}

// The file at `p`, or one in the same folder whose name differs only in the extension's case
// (a URDF naming link.stl for link.STL).
std::optional<fs::path> existing_file(const fs::path& p) {
  std::error_code ec;
  if (fs::is_regular_file(p, ec)) return p;
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(dir, ec)) return std::nullopt;
  const std::string stem = p.stem().string();
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  std::vector<fs::path> found;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& q = it->path();
    std::string e = q.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (q.stem().string() == stem && e == ext && it->is_regular_file(ec)) found.push_back(q);
  }
  if (found.empty()) return std::nullopt;
  std::sort(found.begin(), found.end());
  return found.front();
}

std::string ros_package_path() {
  const char* v = std::getenv("ROS_PACKAGE_PATH");
  return v ? v : "";
}

// The resolved path, or a tg::Error naming what was searched.
std::string resolve_mesh_path(const std::string& filename, const Context& ctx, const std::string& owner) {
  std::string f = filename;
  if (f.rfind("file://", 0) == 0) f = f.substr(7);
  const fs::path base = fs::absolute(fs::path(ctx.base_dir)).lexically_normal();
  if (f.rfind("package://", 0) == 0) {
    const std::string rest = f.substr(10);
    const std::size_t slash = rest.find('/');
    const std::string pkg = rest.substr(0, slash);
    const fs::path inside = slash == std::string::npos ? fs::path() : fs::path(rest.substr(slash + 1));
    if (pkg.empty() || inside.empty())
      throw Error(owner + ": mesh '" + filename + "': expected package://PACKAGE/PATH");
    std::optional<fs::path> root;
    std::string searched;
    for (fs::path d = base;; d = d.parent_path()) {
      if (is_package(d, pkg)) root = d;
      else if (is_package(d / pkg, pkg)) root = d / pkg;
      if (root || d == d.parent_path()) break;
    }
    const std::string rpp = ros_package_path();
    if (!root) {
      std::stringstream entries(rpp);
      for (std::string e; !root && std::getline(entries, e, ':');)
        if (!e.empty()) root = crawl_for_package(e, pkg, 6);
    }
    const std::string where = "the folders above " + base.string() + " and ROS_PACKAGE_PATH (" +
                              (rpp.empty() ? std::string("not set") : "'" + rpp + "'") + ")";
    if (root) {
      if (auto p = existing_file(*root / inside)) return p->lexically_normal().string();
      throw Error(owner + ": mesh '" + filename + "' not found: package '" + pkg + "' is " + root->string() +
                  ", which has no " + inside.string());
    }
    // No such package: a path written relative to the URDF's folder (or the one above it).
    std::vector<fs::path> tried;
    for (const fs::path& d : {base, base.parent_path()})
      for (const fs::path& r : {fs::path(rest), inside}) tried.push_back((d / r).lexically_normal());
    for (const fs::path& t : tried)
      if (auto p = existing_file(t)) return p->string();
    std::string list;
    for (const fs::path& t : tried) list += (list.empty() ? "" : ", ") + t.string();
    throw Error(owner + ": mesh '" + filename + "' not found: no package '" + pkg +
                "' (a folder with a package.xml naming it) in " + where + ", and none of " + list + " exists");
  }
  fs::path p(f);
  if (p.is_relative()) p = fs::path(ctx.base_dir) / p;
  p = p.lexically_normal();
  if (auto found = existing_file(p)) return found->string();
  throw Error(owner + ": mesh file '" + filename + "' not found (resolved to " + p.string() + ")");
}

// A collision mesh whose vertices lie in one point or on one line has no surface to collide
// with (an export gone wrong, a scale of 0 along two axes): an error naming the link and file.
// A flat mesh (a plate) is kept.
void check_not_degenerate(const std::vector<Vec3>& v, const std::string& owner, const std::string& file) {
  const Vec3 a = v.front();
  std::size_t far = 0;
  for (std::size_t i = 1; i < v.size(); ++i)
    if ((v[i] - a).squaredNorm() > (v[far] - a).squaredNorm()) far = i;
  const double length = (v[far] - a).norm();
  double off_line = 0.0;
  if (length > 0.0) {
    const Vec3 dir = (v[far] - a) / length;
    for (const Vec3& p : v) off_line = std::max(off_line, (p - a - dir * dir.dot(p - a)).norm());
  }
  const double tiny = 1e-9 * std::max(1.0, a.cwiseAbs().maxCoeff());
  if (length <= tiny)
    throw Error(owner + ": collision mesh '" + file + "' is degenerate: its vertices are all one point (no surface to collide with)");
  if (off_line <= tiny)
    throw Error(owner + ": collision mesh '" + file + "' is degenerate: its " + std::to_string(v.size()) +
                " vertices lie on one line, " + std::to_string(length) + " m long (no surface to collide with)");
}

// `missing_visual`: set to the reason when a visual mesh file is not found (the shape is then
// returned without triangles); a missing collision mesh is an error.
Shape convert_geometry(const urdf::GeometrySharedPtr& g, const urdf::Pose& origin, bool collision,
                       const Context& ctx, const std::string& owner, std::string* missing_visual = nullptr) {
  if (!g) throw Error(owner + ": " + (collision ? "collision" : "visual") + " element has no geometry");
  Shape s;
  s.X_LS = to_pose(origin);
  if (!all_finite(s.X_LS))
    throw Error(owner + ": " + (collision ? "collision" : "visual") + " origin has a non-finite value");
  auto positive = [&](double v, const char* what) {
    if (!(std::isfinite(v) && v > 0.0))
      throw Error(owner + ": " + what + " must be a positive finite number, got " + std::to_string(v));
  };
  switch (g->type) {
    case urdf::Geometry::BOX: {
      const auto& b = static_cast<const urdf::Box&>(*g);
      s.kind = ShapeKind::Box;
      s.box_size = Vec3(b.dim.x, b.dim.y, b.dim.z);
      positive(b.dim.x, "box size x");
      positive(b.dim.y, "box size y");
      positive(b.dim.z, "box size z");
      break;
    }
    case urdf::Geometry::CYLINDER: {
      const auto& c = static_cast<const urdf::Cylinder&>(*g);
      s.kind = ShapeKind::Cylinder;
      s.radius = c.radius;
      s.length = c.length;
      positive(c.radius, "cylinder radius");
      positive(c.length, "cylinder length");
      break;
    }
    case urdf::Geometry::SPHERE: {
      const auto& sp = static_cast<const urdf::Sphere&>(*g);
      s.kind = ShapeKind::Sphere;
      s.radius = sp.radius;
      positive(sp.radius, "sphere radius");
      break;
    }
    case urdf::Geometry::MESH: {
      const auto& m = static_cast<const urdf::Mesh&>(*g);
      s.kind = ShapeKind::Mesh;
      s.mesh_scale = Vec3(m.scale.x, m.scale.y, m.scale.z);
      if (!s.mesh_scale.allFinite()) throw Error(owner + ": mesh scale has a non-finite value");
      if (collision) {
        s.mesh_path = resolve_mesh_path(m.filename, ctx, owner);
      } else {
        // Visual meshes are optional: descriptions often ship collision meshes only.
        try {
          s.mesh_path = resolve_mesh_path(m.filename, ctx, owner);
        } catch (const Error& e) {
          s.mesh_path = m.filename;
          if (ctx.options.load_visual_meshes && missing_visual) *missing_visual = e.what();
          break;
        }
      }
      if (collision || ctx.options.load_visual_meshes) {
        TriangleMesh mesh;
        try {
          mesh = load_mesh(s.mesh_path, s.mesh_scale);
        } catch (const Error& e) {
          throw Error(owner + ": " + e.what());
        }
        if (collision) check_not_degenerate(mesh.vertices, owner, m.filename);
        // A collision mesh keeps its triangles until world::ModelBuilder keeps its exact hull's
        // vertices: they draw it where the visual mesh is missing.
        s.points = std::move(mesh.vertices);
        s.triangles = std::move(mesh.triangles);
      }
      break;
    }
  }
  return s;
}

JointType convert_joint_type(const urdf::Joint& j, const Context& ctx) {
  switch (j.type) {
    case urdf::Joint::REVOLUTE: return JointType::Revolute;
    case urdf::Joint::CONTINUOUS: return JointType::Continuous;
    case urdf::Joint::PRISMATIC: return JointType::Prismatic;
    case urdf::Joint::FIXED: return JointType::Fixed;
    case urdf::Joint::FLOATING: throw Error(ctx.at_joint(j.name) + ": joint type 'floating' is not supported (use revolute, continuous, prismatic or fixed)");
    case urdf::Joint::PLANAR: throw Error(ctx.at_joint(j.name) + ": joint type 'planar' is not supported (use revolute, continuous, prismatic or fixed)");
    default: throw Error(ctx.at_joint(j.name) + ": unknown joint type (expected revolute, continuous, prismatic or fixed)");
  }
}

// <mimic joint="J" multiplier="m" offset="o">: this joint's position is m * q_J + o. Chains
// (J mimicking another) are followed to the joint with a q of its own, composing m and o.
void resolve_mimics(const urdf::ModelInterface& in, const Context& ctx, const std::map<std::string, int>& joint_names,
                    RobotModel& out) {
  std::string names;
  for (const auto& [name, index] : joint_names) names += (names.empty() ? "'" : ", '") + name + "'";
  for (const auto& [name, index] : joint_names) {
    const urdf::Joint& j = *in.joints_.at(name);
    if (!j.mimic) continue;
    Joint& joint = out.joints[static_cast<std::size_t>(index)];
    if (!joint.moves())
      throw Error(ctx.at_joint(name) + ": a fixed joint cannot mimic another (<mimic joint='" + j.mimic->joint_name + "'>)");
    double multiplier = 1.0, offset = 0.0;
    std::vector<std::string> chain = {name};
    for (const urdf::Joint* cur = &j; cur->mimic;) {
      const std::string& target = cur->mimic->joint_name;
      const auto t = joint_names.find(target);
      if (t == joint_names.end())
        throw Error(ctx.at_joint(cur->name) + ": <mimic joint='" + target + "'> names a joint that does not exist (joints are: " +
                    names + ")");
      if (std::find(chain.begin(), chain.end(), target) != chain.end()) {
        std::string loop;
        for (const std::string& c : chain) loop += c + " -> ";
        throw Error(ctx.at_joint(name) + ": mimic joints form a loop: " + loop + target);
      }
      chain.push_back(target);
      const urdf::Joint& next = *in.joints_.at(target);
      if (next.type == urdf::Joint::FIXED)
        throw Error(ctx.at_joint(cur->name) + ": <mimic joint='" + target + "'> names a fixed joint (it has no position to follow)");
      // position(cur) = m * position(next) + o, and position(joint) = multiplier * position(cur) + offset.
      const double m = cur->mimic->multiplier, o = cur->mimic->offset;
      offset += multiplier * o;
      multiplier *= m;
      if (!next.mimic) {
        joint.mimic = t->second;
        break;
      }
      cur = &next;
    }
    if (!std::isfinite(multiplier) || !std::isfinite(offset))
      throw Error(ctx.at_joint(name) + ": mimic multiplier and offset must be finite");
    joint.mimic_multiplier = multiplier;
    joint.mimic_offset = offset;
  }
}

RobotModel convert(const urdf::ModelInterface& in, const Context& ctx) {
  RobotModel out;
  out.name = in.getName();
  out.prefix = ctx.options.prefix;
  out.source = ctx.source;
  const std::string& px = ctx.options.prefix;

  // Links in document order, so indices and q order follow the file.
  std::vector<std::pair<int, std::string>> link_order;
  for (const auto& [name, link] : in.links_) {
    auto it = ctx.lines.links.find(name);
    link_order.emplace_back(it != ctx.lines.links.end() ? it->second : 0, name);
  }
  std::sort(link_order.begin(), link_order.end());
  std::map<std::string, int> link_index;
  std::vector<std::string> missing_visuals;
  std::string first_missing;
  for (const auto& [line, name] : link_order) {
    const urdf::Link& l = *in.links_.at(name);
    Link link;
    link.name = px + name;
    const std::string owner = ctx.at_link(name);
    if (l.inertial) {
      link.has_inertial = true;
      link.inertial.mass = l.inertial->mass;
      link.inertial.X_LI = to_pose(l.inertial->origin);
      const auto& I = *l.inertial;
      link.inertial.I_I << I.ixx, I.ixy, I.ixz, I.ixy, I.iyy, I.iyz, I.ixz, I.iyz, I.izz;
      if (!std::isfinite(I.mass) || I.mass < 0.0)
        throw Error(owner + ": inertial mass must be a non-negative finite number");
      if (!all_finite(link.inertial.X_LI)) throw Error(owner + ": inertial origin has a non-finite value");
      if (!link.inertial.I_I.allFinite()) throw Error(owner + ": inertia has a non-finite value");
    }
    for (const auto& c : l.collision_array) link.collisions.push_back(convert_geometry(c->geometry, c->origin, true, ctx, owner));
    std::string missing;
    std::optional<Eigen::Vector4d> color;
    for (const auto& v : l.visual_array) {
      Shape s = convert_geometry(v->geometry, v->origin, false, ctx, owner, &missing);
      if (v->material) {
        const auto& c = v->material->color;
        s.rgba = Eigen::Vector4d(c.r, c.g, c.b, c.a);
        if (!color) color = s.rgba;
      }
      link.visuals.push_back(std::move(s));
    }
    if (!missing.empty()) {
      // The link is drawn (and seen by the cameras) as its collision geometry.
      link.visuals = link.collisions;
      if (color)
        for (Shape& s : link.visuals) s.rgba = *color;
      link.visuals_from_collision = true;
      missing_visuals.push_back(px + name);
      if (first_missing.empty()) first_missing = missing;
    }
    link_index[name] = static_cast<int>(out.links.size());
    out.links.push_back(std::move(link));
  }
  if (!missing_visuals.empty()) {
    std::string names;
    for (const std::string& n : missing_visuals) names += (names.empty() ? "" : ", ") + n;
    out.warnings.push_back(std::to_string(missing_visuals.size()) + " link(s) drawn as their collision geometry, their visual mesh " +
                           "not being found: " + names + " (first: " + first_missing + ")");
  }

  std::vector<std::pair<int, std::string>> joint_order;
  for (const auto& [name, joint] : in.joints_) {
    auto it = ctx.lines.joints.find(name);
    joint_order.emplace_back(it != ctx.lines.joints.end() ? it->second : 0, name);
  }
  std::sort(joint_order.begin(), joint_order.end());
  std::map<std::string, int> joint_names;  // URDF name (no prefix) -> index
  for (const auto& [line, name] : joint_order) {
    const urdf::Joint& j = *in.joints_.at(name);
    const std::string owner = ctx.at_joint(name);
    Joint joint;
    joint.name = px + name;
    joint.type = convert_joint_type(j, ctx);
    auto parent = link_index.find(j.parent_link_name);
    auto child = link_index.find(j.child_link_name);
    if (parent == link_index.end()) throw Error(owner + ": parent link '" + j.parent_link_name + "' does not exist");
    if (child == link_index.end()) throw Error(owner + ": child link '" + j.child_link_name + "' does not exist");
    joint.parent_link = parent->second;
    joint.child_link = child->second;
    joint.X_PJ = to_pose(j.parent_to_joint_origin_transform);
    if (!all_finite(joint.X_PJ)) throw Error(owner + ": origin has a non-finite value");
    if (joint.moves()) {
      const Vec3 axis(j.axis.x, j.axis.y, j.axis.z);
      if (!axis.allFinite() || axis.norm() < 1e-9)
        throw Error(owner + ": axis must be a finite non-zero vector");
      joint.axis = axis.normalized();
    }
    if (j.limits) {
      joint.velocity = j.limits->velocity;
      joint.effort = j.limits->effort;
      if (!std::isfinite(joint.velocity) || joint.velocity < 0.0 || !std::isfinite(joint.effort) || joint.effort < 0.0)
        throw Error(owner + ": limit velocity and effort must be non-negative finite numbers");
      if (joint.type == JointType::Revolute || joint.type == JointType::Prismatic) {
        joint.has_limits = true;
        joint.lower = j.limits->lower;
        joint.upper = j.limits->upper;
        if (!std::isfinite(joint.lower) || !std::isfinite(joint.upper) || joint.lower > joint.upper)
          throw Error(owner + ": limit lower/upper must be finite with lower <= upper");
      }
    } else if (joint.type == JointType::Revolute || joint.type == JointType::Prismatic) {
      throw Error(owner + ": a " + std::string(joint_type_name(joint.type)) + " joint needs a <limit> element");
    }
    Link& child_link = out.links[static_cast<std::size_t>(joint.child_link)];
    if (child_link.parent_joint >= 0)
      throw Error(owner + ": link '" + j.child_link_name + "' already has parent joint '" +
                  out.joints[static_cast<std::size_t>(child_link.parent_joint)].name +
                  "' (kinematic loops are not supported)");
    const int index = static_cast<int>(out.joints.size());
    joint_names[name] = index;
    child_link.parent_joint = index;
    out.links[static_cast<std::size_t>(joint.parent_link)].child_joints.push_back(index);
    out.joints.push_back(std::move(joint));
  }

  // Exactly one root, and every link reachable from it: anything else is a loop or a forest.
  std::vector<int> roots;
  for (std::size_t i = 0; i < out.links.size(); ++i)
    if (out.links[i].parent_joint < 0) roots.push_back(static_cast<int>(i));
  if (roots.size() != 1) {
    std::string names;
    for (int r : roots) names += (names.empty() ? "'" : ", '") + out.links[static_cast<std::size_t>(r)].name + "'";
    throw Error(ctx.source + ":" + std::to_string(ctx.lines.robot_line) + ": robot '" + out.name + "' must have exactly one root link, found " +
                (roots.empty() ? std::string("none (the joints form a loop)") : names));
  }
  out.root_link = roots.front();
  // Breadth-first from the root: parents before children, siblings in file order.
  std::vector<bool> seen(out.links.size(), false);
  std::vector<int> queue = {out.root_link};
  for (std::size_t k = 0; k < queue.size(); ++k) {
    seen[static_cast<std::size_t>(queue[k])] = true;
    for (int jn : out.links[static_cast<std::size_t>(queue[k])].child_joints) {
      out.joint_order.push_back(jn);
      queue.push_back(out.joints[static_cast<std::size_t>(jn)].child_link);
    }
  }
  for (std::size_t i = 0; i < seen.size(); ++i)
    if (!seen[i]) throw Error(ctx.at_link(link_order[i].second) + ": not connected to the root link (the joints form a loop)");
  resolve_mimics(in, ctx, joint_names, out);
  for (int jn : out.joint_order) {
    Joint& joint = out.joints[static_cast<std::size_t>(jn)];
    if (joint.moves() && !joint.is_mimic()) {
      joint.q_index = out.dof();
      out.dof_joints.push_back(jn);
    }
  }
  for (Joint& joint : out.joints)
    if (joint.is_mimic()) joint.q_index = out.joints[static_cast<std::size_t>(joint.mimic)].q_index;
  return out;
}

}  // namespace

RobotModel load_urdf_string(const std::string& xml, const std::string& source, const std::string& base_dir,
                            const UrdfOptions& options) {
  Context ctx{xml, source, base_dir, index_lines(xml, source), options};
  urdf::ModelInterfaceSharedPtr parsed;
  std::vector<std::string> messages;
  {
    std::lock_guard<std::mutex> lock(g_parse_mutex);
    CaptureHandler handler;
    console_bridge::useOutputHandler(&handler);
    try {
      parsed = urdf::parseURDF(xml);
    } catch (const std::exception& e) {
      handler.messages.push_back(e.what());
    }
    console_bridge::restorePreviousOutputHandler();
    messages = std::move(handler.messages);
  }
  if (!parsed) {
    if (messages.empty()) throw Error(source + ": urdfdom could not parse the robot description");
    // The first message is the cause; urdfdom's later ones only say that parsing stopped.
    throw Error(locate_message(messages.front(), ctx));
  }
  return convert(*parsed, ctx);
}

RobotModel load_urdf_file(const std::string& path, const UrdfOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!fs::exists(path)) throw Error(path + ": URDF file not found");
  if (!in || fs::is_directory(path)) throw Error(path + ": cannot read URDF file");
  std::ostringstream text;
  text << in.rdbuf();
  const std::string base = fs::path(path).parent_path().string();
  return load_urdf_string(text.str(), path, base.empty() ? "." : base, options);
}

}  // namespace tg::model
