// DESIGN.md: layers point one way. Every #include "layer/..." in engine/ must name a layer
// that the including layer may use, nothing includes app/, and render/ never sees Bullet.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>

namespace {

namespace fs = std::filesystem;

const std::map<std::string, std::set<std::string>> kAllowed = {
    {"core", {}},
    {"model", {"core"}},
    {"geometry", {"core"}},
    {"world", {"core", "model", "geometry"}},
    {"render", {"core"}},
    {"sensors", {"core", "render"}},
    {"perception", {"core", "geometry"}},
    {"control", {"core", "model"}},
    {"report", {"core"}},  // plots and tables of results
    {"recorded", {"core", "geometry", "perception", "report"}},  // recorded sensor data in
    // The step: everything the chain runs through; the report layer for the run's video and images.
    {"twin", {"core", "model", "geometry", "world", "render", "sensors", "perception", "control", "report"}},
    {"tuning", {"core", "model", "geometry", "world", "render", "sensors", "perception", "control", "report", "twin"}},
    {"script", {"core", "model", "geometry", "world", "render", "sensors", "perception", "control", "twin", "tuning",
                "report", "recorded"}},
};

// The path of an #include line, or "" for any other line.
std::string included(const std::string& line) {
  std::size_t i = line.find_first_not_of(" \t");
  if (i == std::string::npos || line[i] != '#') return "";
  i = line.find_first_not_of(" \t", i + 1);
  if (i == std::string::npos || line.compare(i, 7, "include") != 0) return "";
  const std::size_t open = line.find_first_of("<\"", i + 7);
  if (open == std::string::npos) return "";
  const std::size_t close = line.find_first_of(">\"", open + 1);
  return close == std::string::npos ? "" : line.substr(open + 1, close - open - 1);
}

TEST(Layering, IncludesPointOneWay) {
  const fs::path engine = fs::path(TWINGUARD_ROOT_DIR) / "engine";
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(engine)) {
    if (!entry.is_regular_file()) continue;
    const std::string ext = entry.path().extension().string();
    if (ext != ".h" && ext != ".cpp") continue;
    const std::string layer = fs::relative(entry.path(), engine).begin()->string();
    ASSERT_TRUE(kAllowed.count(layer)) << "engine/" << layer << " is not a layer of DESIGN.md";
    ++files;
    std::ifstream in(entry.path());
    std::string line;
    int n = 0;
    while (std::getline(in, line)) {
      ++n;
      const std::string inc = included(line);
      if (inc.empty()) continue;
      const std::string where = entry.path().string() + ":" + std::to_string(n) + ": " + inc;
      EXPECT_NE(inc.rfind("app/", 0), 0u) << where;
      if (layer == "render") {
        for (const char* bullet : {"btBullet", "Bullet", "LinearMath/", "BulletCollision/", "BulletDynamics/"})
          EXPECT_EQ(inc.find(bullet), std::string::npos) << "render/ must not see Bullet: " << where;
      }
      const std::size_t slash = inc.find('/');
      if (slash == std::string::npos) continue;
      const std::string target = inc.substr(0, slash);
      if (!kAllowed.count(target) || target == layer) continue;
      EXPECT_TRUE(kAllowed.at(layer).count(target)) << "engine/" << layer << " may not include " << target << "/: " << where;
    }
  }
  EXPECT_GT(files, 10);
}

}  // namespace
