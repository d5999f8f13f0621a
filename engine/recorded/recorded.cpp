#include "recorded/recorded.h"

#include <dlfcn.h>

#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/json.h"
#include "core/module.h"
#include "report/png.h"

namespace tg::recorded {
namespace fs = std::filesystem;

namespace {

double number_field(const JsonValue& doc, const char* key, const std::string& path) {
  const JsonValue* v = doc.find(key);
  if (!v) throw Error(path + ": no \"" + key + "\" (camera intrinsics need width, height, fx, fy, cx, cy or an intrinsic_matrix)");
  if (!v->is_number()) throw Error(path + ": \"" + key + "\" must be a number");
  return v->number();
}

int size_field(const JsonValue& doc, const char* key, const std::string& path) {
  const double v = number_field(doc, key, path);
  if (!(v >= 1 && v <= 20000 && v == std::floor(v)))
    throw Error(path + ": \"" + key + "\" must be a whole number of pixels in 1..20000, got " + std::to_string(v));
  return static_cast<int>(v);
}

// A proper rotation: orthonormal and right-handed, to the precision files are written in.
bool is_rotation(const Mat3& R) {
  return (R.transpose() * R - Mat3::Identity()).norm() < 1e-4 && std::fabs(R.determinant() - 1.0) < 1e-4;
}

}  // namespace

CameraInfo read_camera_info(const std::string& path) {
  const JsonValue doc = read_json_file(path);
  if (!doc.is_object()) throw Error(path + ": camera intrinsics must be a JSON object");
  CameraInfo info;
  info.source = path;
  perception::DepthCamera& K = info.camera;
  K.width = size_field(doc, "width", path);
  K.height = size_field(doc, "height", path);
  if (const JsonValue* m = doc.find("intrinsic_matrix")) {
    // Open3D: the 3x3 matrix column by column.
    if (!m->is_array() || m->array().size() != 9) throw Error(path + ": \"intrinsic_matrix\" must be an array of 9 numbers");
    double a[9];
    for (int i = 0; i < 9; ++i) {
      if (!m->array()[static_cast<std::size_t>(i)].is_number()) throw Error(path + ": \"intrinsic_matrix\" must be an array of 9 numbers");
      a[i] = m->array()[static_cast<std::size_t>(i)].number();
    }
    // A pinhole without skew: [fx 0 0; 0 fy 0; cx cy 1] column by column. Other entries would be
    // read as nothing, so they are an error.
    if (a[1] != 0.0 || a[2] != 0.0 || a[3] != 0.0 || a[5] != 0.0 || a[8] != 1.0)
      throw Error(path + ": \"intrinsic_matrix\" must be a pinhole without skew, [fx, 0, 0, 0, fy, 0, cx, cy, 1] "
                         "(column by column); entries 2, 3, 4, 6 must be 0 and entry 9 must be 1");
    K.fx = a[0];
    K.fy = a[4];
    K.cx = a[6];
    K.cy = a[7];
  } else {
    K.fx = number_field(doc, "fx", path);
    K.fy = number_field(doc, "fy", path);
    K.cx = number_field(doc, "cx", path);
    K.cy = number_field(doc, "cy", path);
  }
  if (!(K.fx > 0 && K.fy > 0 && std::isfinite(K.fx) && std::isfinite(K.fy)))
    throw Error(path + ": the focal lengths fx, fy must be > 0");
  if (!(std::isfinite(K.cx) && std::isfinite(K.cy))) throw Error(path + ": cx, cy must be finite");
  if (const JsonValue* s = doc.find("depth_scale")) {
    if (!s->is_number() || !(s->number() > 0)) throw Error(path + ": \"depth_scale\" (units per metre) must be a number > 0");
    info.depth_scale = s->number();
  }
  if (const JsonValue* T = doc.find("camera_to_world")) {
    // Rows of a 4x4 matrix.
    bool ok = T->is_array() && T->array().size() == 4;
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    for (int r = 0; ok && r < 4; ++r) {
      const JsonValue& row = T->array()[static_cast<std::size_t>(r)];
      ok = row.is_array() && row.array().size() == 4;
      for (int c = 0; ok && c < 4; ++c) {
        ok = row.array()[static_cast<std::size_t>(c)].is_number();
        if (ok) M(r, c) = row.array()[static_cast<std::size_t>(c)].number();
      }
    }
    if (!ok) throw Error(path + ": \"camera_to_world\" must be 4 rows of 4 numbers");
    if (M(3, 0) != 0.0 || M(3, 1) != 0.0 || M(3, 2) != 0.0 || M(3, 3) != 1.0)
      throw Error(path + ": \"camera_to_world\" is not a rigid transform (its last row must be 0, 0, 0, 1)");
    if (!M.allFinite()) throw Error(path + ": \"camera_to_world\" has a number that is not finite");
    const Mat3 R = M.topLeftCorner<3, 3>();
    if (!is_rotation(R))
      throw Error(path + ": \"camera_to_world\" is not a rigid transform (its rotation is not orthonormal)");
    K.X_WC.linear() = R;
    K.X_WC.translation() = M.topRightCorner<3, 1>();
    info.has_pose = true;
  }
  return info;
}

DepthFrame read_depth_frame(const std::string& png, const CameraInfo& info) {
  const report::Gray16Image img = report::read_png_gray16(png);
  if (img.width != info.camera.width || img.height != info.camera.height)
    throw Error(png + ": the image is " + std::to_string(img.width) + " x " + std::to_string(img.height) +
                " but its intrinsics (" + info.source + ") say " + std::to_string(info.camera.width) + " x " +
                std::to_string(info.camera.height));
  DepthFrame f;
  f.path = png;
  f.camera = info.camera;
  f.depth.resize(img.values.size());
  // Each depth rounded once from the exact quotient (3000 / 1000 is 3 m exactly, 700 / 1000 the
  // float nearest 0.7 m, which the depth range's bounds compare equal to).
  const double scale = info.depth_scale;
  for (std::size_t i = 0; i < img.values.size(); ++i) {
    f.depth[i] = static_cast<float>(static_cast<double>(img.values[i]) / scale);
    f.valid += img.values[i] != 0;
  }
  return f;
}

std::optional<std::string> info_beside(const std::string& png) {
  fs::path p(png);
  p.replace_extension(".json");
  if (fs::exists(p)) return p.string();
  return std::nullopt;
}

std::vector<Pose> read_trajectory_log(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open (missing file?)");
  std::vector<Pose> poses;
  std::string line;
  int line_no = 0;
  auto next = [&]() -> bool {
    while (std::getline(in, line)) {
      ++line_no;
      if (line.find_first_not_of(" \t\r") != std::string::npos) return true;
    }
    return false;
  };
  while (next()) {
    std::istringstream head(line);
    long a = 0, b = 0, c = 0;
    if (!(head >> a >> b >> c)) throw Error(path + ":" + std::to_string(line_no) + ": expected a line of three frame numbers");
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r) {
      if (!next()) throw Error(path + ":" + std::to_string(line_no) + ": the file ends inside a 4x4 pose");
      std::istringstream row(line);
      for (int k = 0; k < 4; ++k)
        if (!(row >> M(r, k)) || !std::isfinite(M(r, k)))
          throw Error(path + ":" + std::to_string(line_no) + ": expected four numbers of a 4x4 pose");
      std::string extra;
      if (row >> extra)
        throw Error(path + ":" + std::to_string(line_no) + ": a row of a 4x4 pose has four numbers, this one has more ('" +
                    extra + "' after the fourth)");
    }
    if (M(3, 0) != 0.0 || M(3, 1) != 0.0 || M(3, 2) != 0.0 || M(3, 3) != 1.0)
      throw Error(path + ":" + std::to_string(line_no) + ": the last row of a rigid 4x4 pose is 0 0 0 1");
    Pose X = Pose::Identity();
    X.linear() = M.topLeftCorner<3, 3>();
    X.translation() = M.topRightCorner<3, 1>();
    if (!is_rotation(X.linear()))
      throw Error(path + ":" + std::to_string(line_no) + ": the pose's rotation is not orthonormal");
    poses.push_back(X);
  }
  if (poses.empty()) throw Error(path + ": no poses in the trajectory");
  return poses;
}

namespace {

struct PclModule {
  int (*read)(const char*, float**, long*, long*, double*, char*, int) = nullptr;
  void (*release)(float*) = nullptr;
  int (*write)(const char*, const float*, const int*, const unsigned char*, long, int, char*, int) = nullptr;
  int (*fit_plane)(const float*, long, double, int, long*, long*, double*, char*, int) = nullptr;
  std::string why;
};

const PclModule& pcl_module() {
  static const PclModule m = [] {
    PclModule r;
    static const char* const names[] = {"tg_pcl_read_pcd", "tg_pcl_free", "tg_pcl_write", "tg_pcl_fit_plane"};
#ifdef TG_PCL_MODULE
    const char* built = TG_PCL_MODULE;
#else
    const char* built = nullptr;
#endif
    void* lib = load_module("libtg_pcl_io.so", built, names, 4, "the PCL IO module", r.why);
    if (!lib) return r;
    r.read = reinterpret_cast<decltype(r.read)>(dlsym(lib, names[0]));
    r.release = reinterpret_cast<decltype(r.release)>(dlsym(lib, names[1]));
    r.write = reinterpret_cast<decltype(r.write)>(dlsym(lib, names[2]));
    r.fit_plane = reinterpret_cast<decltype(r.fit_plane)>(dlsym(lib, names[3]));
    return r;
  }();
  if (!m.read) throw Error("the PCL IO module is missing (" + m.why + ")");
  return m;
}

}  // namespace

void label_colour(int label, unsigned char* rgb) {
  const double h = std::fmod(0.13 + 0.618033988749895 * label, 1.0) * 6.0;
  const double x = 1.0 - std::fabs(std::fmod(h, 2.0) - 1.0);
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(h)) {
    case 0: r = 1; g = x; break;
    case 1: r = x; g = 1; break;
    case 2: g = 1; b = x; break;
    case 3: g = x; b = 1; break;
    case 4: r = x; b = 1; break;
    default: r = 1; b = x; break;
  }
  rgb[0] = static_cast<unsigned char>(40 + 215 * r);
  rgb[1] = static_cast<unsigned char>(40 + 215 * g);
  rgb[2] = static_cast<unsigned char>(40 + 215 * b);
}

namespace {

// Products and sums of header counts, saturated at LLONG_MAX (a header may declare any count).
long long sat_mul(long long a, long long b) {
  long long r = 0;
  return __builtin_mul_overflow(a, b, &r) ? std::numeric_limits<long long>::max() : r;
}
long long sat_add(long long a, long long b) {
  long long r = 0;
  return __builtin_add_overflow(a, b, &r) ? std::numeric_limits<long long>::max() : r;
}

// PCL's reader trusts the header (a file without FIELDS crashes it): the header is checked
// here first, entry by entry, up to its DATA line.
void check_pcd_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open (missing file?)");
  std::string line;
  int line_no = 0;
  std::size_t fields = 0;
  bool has_fields = false, has_size = false, has_type = false, has_width = false, has_viewpoint = false;
  std::vector<long long> sizes, counts;
  std::vector<std::string> types;
  long long width = 0, height = 1, points = -1;
  auto bad = [&](const std::string& what) { throw Error(path + ":" + std::to_string(line_no) + ": " + what + " (not a PCD file?)"); };
  while (std::getline(in, line)) {
    ++line_no;
    if (line_no > 1000) bad("no DATA line in the header");
    // PCL splits a header line at white space and reads its first word as the key: a line that
    // starts with a space, tab or carriage return crashes its reader (PCL 1.13).
    if (!line.empty() && (line[0] == ' ' || line[0] == '\t' || line[0] == '\r'))
      bad("a header line starts with white space");
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string key, word;
    ss >> key;
    std::vector<std::string> words;
    while (ss >> word) words.push_back(word);
    auto whole = [&](const char* what) {
      if (words.size() != 1) bad(std::string(what) + " needs one number");
      long long v = -1;
      try {
        std::size_t used = 0;
        v = std::stoll(words[0], &used);
        if (used != words[0].size()) v = -1;
      } catch (const std::exception&) {
        v = -1;
      }
      if (v < 0) bad(std::string(what) + " must be a whole number >= 0, got '" + words[0] + "'");
      return v;
    };
    if (key == "VERSION") continue;
    if (key == "VIEWPOINT") {
      // The sensor's pose, which the points are taken through into the world: seven finite
      // numbers, a unit quaternion (PCL reads whatever is there, and missing numbers as zeros).
      if (has_viewpoint) bad("a second VIEWPOINT line (the header gives the sensor's pose once)");
      has_viewpoint = true;
      if (words.size() != 7) bad("VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz), got " + std::to_string(words.size()));
      double q2 = 0.0;
      for (std::size_t k = 0; k < 7; ++k) {
        char* end = nullptr;
        const double v = std::strtod(words[k].c_str(), &end);
        if (end == words[k].c_str() || *end != '\0' || !std::isfinite(v) || std::fabs(v) > 1e9)
          bad("VIEWPOINT entry " + std::to_string(k + 1) + " must be a finite number, got '" + words[k].substr(0, 20) + "'");
        if (k >= 3) q2 += v * v;
      }
      if (std::fabs(std::sqrt(q2) - 1.0) > 1e-3)
        bad("VIEWPOINT's quaternion qw qx qy qz has length " + std::to_string(std::sqrt(q2)) + ", not 1");
      continue;
    }
    if (key == "FIELDS" || key == "COLUMNS") {
      if (words.empty()) bad("FIELDS lists no field");
      if (has_fields) bad("a second FIELDS line (the header gives its fields once)");
      fields = words.size();
      has_fields = true;
    } else if (key == "SIZE" || key == "TYPE" || key == "COUNT") {
      if (!has_fields) bad(key + " before FIELDS");
      if (words.size() != fields)
        bad(key + " has " + std::to_string(words.size()) + " entries for " + std::to_string(fields) + " fields");
      if (key == "SIZE") has_size = true;
      if (key == "TYPE") {
        has_type = true;
        for (const std::string& w : words)
          if (w != "F" && w != "I" && w != "U") bad("TYPE entries must be F, I or U, got '" + w.substr(0, 20) + "'");
        types = words;
      }
      if (key == "SIZE" || key == "COUNT") {
        std::vector<long long>& dst = key == "SIZE" ? sizes : counts;
        dst.clear();
        for (const std::string& w : words) {
          long long v = 0;
          try {
            std::size_t used = 0;
            v = std::stoll(w, &used);
            if (used != w.size()) v = 0;  // "4x" is not 4
          } catch (const std::exception&) {
            v = 0;
          }
          if (v < 1 || v > 1 << 20) bad(key + " entries must be whole numbers >= 1, got '" + w.substr(0, 20) + "'");
          dst.push_back(v);
        }
      }
    } else if (key == "WIDTH") {
      width = whole("WIDTH");
      has_width = true;
    } else if (key == "HEIGHT") {
      height = whole("HEIGHT");
    } else if (key == "POINTS") {
      points = whole("POINTS");
    } else if (key == "DATA") {
      if (words.size() != 1 || (words[0] != "ascii" && words[0] != "binary" && words[0] != "binary_compressed"))
        bad("DATA must be ascii, binary or binary_compressed");
      if (!has_fields || !has_size || !has_type) bad("the header needs FIELDS, SIZE and TYPE before DATA");
      if (!has_width) bad("the header needs WIDTH before DATA");
      if (points < 0) points = sat_mul(width, height);
      if (points != sat_mul(width, height))
        bad("POINTS " + std::to_string(points) + " is not WIDTH x HEIGHT (" + std::to_string(width) + " x " + std::to_string(height) + ")");
      if (sizes.size() != fields || types.size() != fields || (!counts.empty() && counts.size() != fields))
        bad("SIZE, TYPE and COUNT must each have one entry per field");
      for (std::size_t k = 0; k < fields; ++k) {
        const long long sz = sizes[k];
        const bool ok = types[k] == "F" ? (sz == 4 || sz == 8) : (sz == 1 || sz == 2 || sz == 4 || sz == 8);
        if (!ok)
          bad("field " + std::to_string(k + 1) + " is TYPE " + types[k] + " of SIZE " + std::to_string(sz) +
              " (F takes 4 or 8 bytes, I and U 1, 2, 4 or 8)");
      }
      // PCL's reader goes on reading lines after DATA as header (blank lines, comments and any
      // line whose first word starts with a header key) until one that is none of those: a data
      // line it would take as TYPE or COUNT changes the layout it reads the data with.
      {
        const std::streampos data_start = in.tellg();
        static const char* const keys[] = {"VERSION", "FIELDS", "COLUMNS", "SIZE", "TYPE", "COUNT",
                                           "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
        std::string next;
        for (int k = 0; k < 1000 && std::getline(in, next); ++k) {
          std::istringstream ns(next);
          std::string first;
          if (!(ns >> first)) continue;      // blank: PCL reads on
          if (first[0] == '#') continue;     // a comment to PCL
          for (const char* key : keys)
            if (first.compare(0, std::strlen(key), key) == 0)
              bad("the data after DATA starts a line with '" + first.substr(0, 20) + "', which PCL would read as a header entry");
          break;
        }
        in.clear();
        in.seekg(data_start);
      }
      // Binary data must hold every point (PCL reads past a short file without a word).
      long long point_bytes = 0;
      for (std::size_t k = 0; k < sizes.size(); ++k) point_bytes = sat_add(point_bytes, sat_mul(sizes[k], counts.empty() ? 1 : counts[k]));
      const long long offset = static_cast<long long>(in.tellg());
      const long long left = static_cast<long long>(fs::file_size(path)) - offset;
      if (words[0] == "ascii") {
        // Every value must parse, every line hold one point; PCL would read what does not as 0.
        long long values = 0;
        for (std::size_t k = 0; k < fields; ++k) values = sat_add(values, counts.empty() ? 1 : counts[k]);
        if (left < sat_mul(points, values))  // at least a byte per value, before PCL allocates for them
          throw Error(path + ": the header declares " + std::to_string(points) + " points of " + std::to_string(values) +
                      " values, more than the " + std::to_string(left) + " bytes of data can hold (a truncated file?)");
        auto bad_data = [&](const std::string& what) { throw Error(path + ":" + std::to_string(line_no) + ": " + what); };
        long long seen = 0;
        while (std::getline(in, line)) {
          ++line_no;
          if (!line.empty() && line.back() == '\r') line.pop_back();
          if (line.find_first_not_of(" \t") == std::string::npos) continue;
          if (++seen > points) bad_data("more data lines than the " + std::to_string(points) + " points the header declares");
          std::istringstream ls(line);
          long long n = 0;
          for (std::string tok; ls >> tok; ++n) {
            char* end = nullptr;
            std::strtod(tok.c_str(), &end);
            if (end == tok.c_str() || *end != '\0') bad_data("'" + tok.substr(0, 40) + "' is not a number");
          }
          if (n != values) bad_data(std::to_string(n) + " values on a point's line, the header's fields make " + std::to_string(values));
        }
        if (seen < points)
          throw Error(path + ": " + std::to_string(seen) + " data lines for the " + std::to_string(points) +
                      " points the header declares (a truncated file?)");
        return;
      }
      if (words[0] == "binary" && left < sat_mul(points, point_bytes))
        throw Error(path + ": binary data of " + std::to_string(left) + " bytes is too short for " + std::to_string(points) +
                    " points of " + std::to_string(point_bytes) + " bytes (a truncated file?)");
      if (words[0] == "binary_compressed") {
        std::uint32_t sz[2] = {0, 0};
        if (!in.read(reinterpret_cast<char*>(sz), sizeof sz) || left - 8 < static_cast<long long>(sz[0]))
          throw Error(path + ": compressed data is cut short (a truncated file?)");
        if (static_cast<long long>(sz[1]) != sat_mul(points, point_bytes))
          throw Error(path + ": compressed data unpacks to " + std::to_string(sz[1]) + " bytes, the header says " +
                      std::to_string(points * point_bytes));
      }
      return;
    } else {
      bad("unknown header entry '" + key.substr(0, 40) + "'");
    }
  }
  bad("the file ends before the header's DATA line");
}

}  // namespace

Cloud read_pcd(const std::string& path) {
  if (!fs::exists(path)) throw Error(path + ": cannot open (missing file?)");
  if (fs::is_directory(path)) throw Error(path + ": is a folder, not a PCD file");
  check_pcd_header(path);
  const PclModule& m = pcl_module();
  float* xyz = nullptr;
  long n = 0, dropped = 0;
  double vp[7] = {0, 0, 0, 1, 0, 0, 0};
  char err[512] = {0};
  if (m.read(path.c_str(), &xyz, &n, &dropped, vp, err, sizeof err) != 0) throw Error(path + ": " + err);
  Cloud c;
  c.points.resize(static_cast<std::size_t>(n));
  for (long i = 0; i < n; ++i) c.points[static_cast<std::size_t>(i)] = Vec3(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  m.release(xyz);
  c.dropped = dropped;
  // PCL stores the VIEWPOINT in floats: normalized again (the header check held it to length 1).
  const Eigen::Quaterniond q(vp[3], vp[4], vp[5], vp[6]);
  c.X_WS.linear() = q.normalized().toRotationMatrix();
  c.X_WS.translation() = Vec3(vp[0], vp[1], vp[2]);
  c.has_viewpoint = c.X_WS.matrix() != Eigen::Matrix4d::Identity();
  return c;
}

void load_pcl_module() { pcl_module(); }

Plane fit_plane(std::span<const Vec3> points, double tolerance) {
  if (!(std::isfinite(tolerance) && tolerance > 0)) throw Error("plane fit: the tolerance must be a distance > 0");
  Plane plane;
  if (points.size() < 3) return plane;
  std::vector<float> xyz(points.size() * 3);
  for (std::size_t i = 0; i < points.size(); ++i)
    for (int k = 0; k < 3; ++k) xyz[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(points[i][k]);
  std::vector<long> inliers(points.size());
  long count = 0;
  double abcd[4] = {0, 0, 0, 0};
  char err[512] = {0};
  if (pcl_module().fit_plane(xyz.data(), static_cast<long>(points.size()), tolerance, 1000, inliers.data(), &count, abcd,
                             err, sizeof err) != 0)
    throw Error(std::string("plane fit: ") + err);
  const double norm = Vec3(abcd[0], abcd[1], abcd[2]).norm();
  if (count == 0 || !(norm > 0) || !std::isfinite(norm)) return plane;
  // One orientation for every plane: unit normal, signed so that d >= 0.
  const double s = (abcd[3] < 0 ? -1.0 : 1.0) / norm;
  plane.coefficients = Eigen::Vector4d(abcd[0], abcd[1], abcd[2], abcd[3]) * s;
  plane.inliers.assign(inliers.begin(), inliers.begin() + count);
  return plane;
}

void write_labelled_cloud(const std::string& path, const std::vector<Vec3>& points, const std::vector<int>& labels) {
  const std::string ext = fs::path(path).extension().string();
  if (ext != ".pcd" && ext != ".ply") throw Error(path + ": a cloud is written as .pcd or .ply");
  if (labels.size() != points.size()) throw Error(path + ": one label per point is needed");
  std::vector<float> xyz(points.size() * 3);
  std::vector<unsigned char> rgb(points.size() * 3);
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (int k = 0; k < 3; ++k) xyz[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(points[i][k]);
    label_colour(labels[i], &rgb[3 * i]);
  }
  char err[512] = {0};
  if (pcl_module().write(path.c_str(), xyz.data(), labels.data(), rgb.data(), static_cast<long>(points.size()),
                         ext == ".ply", err, sizeof err) != 0)
    throw Error(path + ": " + err);
}

}  // namespace tg::recorded
