#pragma once
// Recorded sensor data in: 16-bit depth PNGs with their camera's intrinsics and pose as JSON
// (the format sensors write with frame:save_info, or Open3D's camera.json with an
// intrinsic_matrix), camera trajectories in the Redwood .log format, and PCD point clouds
// (through PCL's IO, in a module loaded when a cloud is first read or written).
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/types.h"
#include "perception/pipeline.h"

namespace tg::recorded {

// A camera as a recorded file describes it.
struct CameraInfo {
  perception::DepthCamera camera;  // pose: camera_to_world, identity when the file has none
  double depth_scale = 1000.0;     // stored units per metre (1000: millimetres; TUM uses 5000)
  bool has_pose = false;
  std::string source;              // the file it came from (for messages)
};

// Reads either format; tg::Error naming the file and the missing or bad field.
CameraInfo read_camera_info(const std::string& path);

// A depth image in metres (0 = no measurement) with its camera.
struct DepthFrame {
  std::string path;
  perception::DepthCamera camera;
  std::vector<float> depth;
  long long valid = 0;  // pixels with a measurement
  perception::DepthView view() const { return {camera, depth.data()}; }
};

// Reads a 16-bit PNG and scales it by 1 / info.depth_scale. tg::Error when the PNG is not
// 16-bit grey or its size differs from the intrinsics'.
DepthFrame read_depth_frame(const std::string& png, const CameraInfo& info);

// The intrinsics beside a depth PNG: X.json for X.png, if there is one.
std::optional<std::string> info_beside(const std::string& png);

// Redwood / Open3D trajectory.log: per frame a line "id id frame" and a 4x4 camera_to_world.
std::vector<Pose> read_trajectory_log(const std::string& path);

// A point cloud read with PCL's IO: x, y, z of every finite point as stored, in the sensor's
// frame (`dropped` counts the others), and the header's VIEWPOINT (tx ty tz qw qx qy qz), the
// sensor's pose in the world, as PCL's sensor_origin_ and sensor_orientation_ hold it. tg::Error
// when the file is missing, corrupt, has no x, y, z fields or a VIEWPOINT that is no pose.
struct Cloud {
  std::vector<Vec3> points;
  long long dropped = 0;
  Pose X_WS = Pose::Identity();  // p_W = X_WS p_S
  bool has_viewpoint = false;    // a VIEWPOINT other than the identity
};
Cloud read_pcd(const std::string& path);

// The plane holding the most of `points` within `tolerance` (m), by PCL's SACSegmentation
// (SACMODEL_PLANE, RANSAC with PCL's fixed seed, coefficients refined on the inliers):
// a x + b y + c z + d = 0 with (a, b, c) of length 1 and d >= 0, and the indices of its inliers
// in ascending order. No inliers when there is no plane (fewer than 3 points).
struct Plane {
  Eigen::Vector4d coefficients = Eigen::Vector4d::Zero();
  std::vector<int> inliers;
};
Plane fit_plane(std::span<const Vec3> points, double tolerance);

// Loads the PCL module now (tg::Error when it is missing), so that a stage timed later does not
// count the loading (about 0.1 s: PCL's IO links VTK).
void load_pcl_module();

// A distinct, bright colour per cluster label (golden-ratio steps of hue), as RGB bytes.
void label_colour(int label, unsigned char* rgb);

// Points with a cluster label each (and a colour per label), written with PCL's IO as binary
// PCD or PLY (chosen by the extension, .pcd or .ply).
void write_labelled_cloud(const std::string& path, const std::vector<Vec3>& points, const std::vector<int>& labels);

}  // namespace tg::recorded
