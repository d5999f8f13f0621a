#pragma once
// Shared helpers of the test suite: the dual-arm model, temporary files, the ../shared data.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "core/error.h"
#include "model/urdf_loader.h"
#include "world/model.h"

namespace tg::test {

// The message of the tg::Error that f throws, or "" when it throws none.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

inline std::string root_path(const std::string& rel) { return std::string(TWINGUARD_ROOT_DIR) + "/" + rel; }

// ../shared/data/<rel>, or "" when the shared folder is absent (a user's fresh clone).
inline std::string shared_data(const std::string& rel) {
  const std::string p = std::string(TWINGUARD_SHARED_DIR) + "/data/" + rel;
  return std::filesystem::exists(p) ? p : std::string();
}

#define TG_REQUIRE_SHARED(var, rel)                                                   \
  const std::string var = ::tg::test::shared_data(rel);                              \
  if (var.empty()) GTEST_SKIP() << "reference data ../shared/data/" << rel            \
                                << " is absent; skipping the check against it"

// The arms of ../shared/data (published URDFs with meshes), relative to it.
struct SharedRobot {
  const char* name;
  const char* urdf;
};
inline constexpr SharedRobot kSharedRobots[] = {
    {"panda", "franka-panda-hand/example-robot-data/robots/panda_description/urdf/panda.urdf"},
    {"ur10", "ur10/ur_description/urdf/ur10_robot.urdf"},
    {"kinova", "kinova-gen3-7dof/kortex_description/arms/gen3/7dof/urdf/GEN3-7DOF-NOVISION_FOR_URDF_ARM_V12.urdf"},
};

// A fresh folder under the system temp dir, removed with the object.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = std::filesystem::temp_directory_path() /
            ("twinguard-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name, const std::string& content) const {
    const std::string p = (path_ / name).string();
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }
  std::string path(const std::string& name = "") const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline model::RobotModel iiwa(const std::string& prefix = "") {
  model::UrdfOptions o;
  o.prefix = prefix;
  return model::load_urdf_file(root_path("robots/iiwa14.urdf"), o);
}

// The cell of scripts/dual_arm.lua: two arms on the stand at y = +-0.3 m, z = 0.9 m (a builder,
// for more to be added before compiling).
inline world::ModelBuilder dual_arm_builder(world::SimMode mode = world::SimMode::Dynamic, bool with_table = true) {
  world::ModelBuilder b;
  world::PhysicsSettings s;
  s.mode = mode;
  b.set_settings(s);
  world::PropSpec stand;
  stand.name = "stand";
  stand.size = Vec3(0.4, 1.0, 0.9);
  stand.X_WP.translation() = Vec3(0, 0, 0.45);
  b.add_prop(stand);
  if (with_table) {
    world::PropSpec table;
    table.name = "table";
    table.size = Vec3(0.8, 1.4, 0.75);
    table.X_WP.translation() = Vec3(0.9, 0, 0.375);
    b.add_prop(table);
  }
  b.add_robot("left", iiwa("left_"), make_pose(Vec3(0, 0.3, 0.9), Mat3::Identity()));
  b.add_robot("right", iiwa("right_"), make_pose(Vec3(0, -0.3, 0.9), Mat3::Identity()));
  return b;
}

inline std::shared_ptr<const world::Model> dual_arm_model(world::SimMode mode = world::SimMode::Dynamic,
                                                          bool with_table = true) {
  return dual_arm_builder(mode, with_table).compile();
}

#ifdef TWINGUARD_BINARY
// The twinguard binary as a user runs it: exit code and stdout and stderr together.
struct CliResult {
  int code = -1;
  std::string out;
};

// A shell command line: its exit code and its stdout and stderr together.
inline CliResult run_shell(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  CliResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline CliResult run_twinguard(const std::string& args, const std::string& env = "") {
  return run_shell(env + (env.empty() ? "" : " ") + std::string(TWINGUARD_BINARY) + " " + args);
}
#endif

inline VecX home_q() {
  VecX q(14);
  q << 0.0, 0.5, 0.0, -1.4, 0.0, 1.0, 0.0, 0.0, 0.5, 0.0, -1.4, 0.0, 1.0, 0.0;
  return q;
}

}  // namespace tg::test
