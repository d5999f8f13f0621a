#pragma once
// URDF → RobotModel through urdfdom. Every problem in the file is a tg::Error whose message
// names the file, the line of the offending element where known, and the element.
#include <string>

#include "model/robot_model.h"

namespace tg::model {

struct UrdfOptions {
  std::string prefix;             // prepended to every link and joint name
  bool load_visual_meshes = true;  // false: visual meshes are kept as paths only
};

RobotModel load_urdf_file(const std::string& path, const UrdfOptions& options = {});

// `source` names the text in messages; relative mesh paths resolve against `base_dir`.
RobotModel load_urdf_string(const std::string& xml, const std::string& source,
                            const std::string& base_dir, const UrdfOptions& options = {});

}  // namespace tg::model
