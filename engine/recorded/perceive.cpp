#include "recorded/perceive.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numeric>
#include <set>

#include "core/error.h"
#include "core/json.h"
#include "recorded/overlay.h"
#include "recorded/recorded.h"

namespace tg::recorded {
namespace fs = std::filesystem;

namespace {

std::string lower_extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

void write_stage(JsonWriter& j, const std::string& name, const StageStats& s) {
  j.key(name).begin_object();
  j.key("mean_ms").value(s.mean_s() * 1e3);
  j.key("std_ms").value(s.stddev_s() * 1e3);
  j.key("max_ms").value(s.max_s * 1e3);
  j.key("count").value(static_cast<long long>(s.count));
  // Over every frame it ran in: with PNG and PCD frames mixed the stages run in different
  // frames (their counts differ), and these, not the means, add up to total's.
  j.key("total_ms").value(s.total_s * 1e3);
  j.end_object();
}

void write_point(JsonWriter& j, const Vec3& p) {
  j.begin_array().value(p.x()).value(p.y()).value(p.z()).end_array();
}

class InfoCache {
 public:
  InfoCache(const PerceiveOptions& o) : o_(o) {}
  const CameraInfo& for_png(const std::string& png) {
    std::string path = o_.intrinsics;
    if (path.empty()) {
      const auto beside = info_beside(png);
      if (!beside)
        throw Error(png + ": no camera intrinsics: give --intrinsics FILE.json (or put " +
                    fs::path(png).replace_extension(".json").filename().string() + " beside it)");
      path = *beside;
    }
    auto it = cache_.find(path);
    if (it == cache_.end()) {
      CameraInfo info = read_camera_info(path);
      if (o_.depth_scale) info.depth_scale = *o_.depth_scale;
      it = cache_.emplace(path, std::move(info)).first;
    }
    return it->second;
  }

 private:
  const PerceiveOptions& o_;
  std::map<std::string, CameraInfo> cache_;
};

// An option's name as the user wrote it: "--crop-frame" on the command line, "crop_frame" in Lua.
std::string spelt(Spelling s, std::string name) {
  if (s == Spelling::CommandLine) return "--" + name;
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
}

bool any_input(const std::vector<std::string>& inputs, const char* ext) {
  return std::any_of(inputs.begin(), inputs.end(), [&](const std::string& in) { return lower_extension(in) == ext; });
}

// Bounds included, to within the precision the coordinates were stored in (PCD floats, depths
// deprojected in float): a point written as 0.6 is 0.6000000238 as a float, and would fall
// outside a bound of 0.6 compared in double.
bool inside(const CropBox& b, const Vec3& p) {
  constexpr double kFloat = 4.0 * std::numeric_limits<float>::epsilon();
  for (int k = 0; k < 3; ++k) {
    const double lo = b.lo[k] - kFloat * std::max(1.0, std::fabs(b.lo[k]));
    const double hi = b.hi[k] + kFloat * std::max(1.0, std::fabs(b.hi[k]));
    if (!(p[k] >= lo && p[k] <= hi)) return false;
  }
  return true;
}

// The stages a recorded frame can run, in chain order, and the frame's total.
// "other" is the part of a frame's total in none of the stages before it (the chain's own
// bookkeeping between them), so that the stages listed add up to the total.
enum StageId { kBackground, kDepthRange, kCloud, kCrop, kPlane, kClustering, kVolumes, kOther, kTotal, kStageCount };
constexpr const char* kStageNames[kStageCount] = {"background", "depth_range", "cloud", "crop", "plane",
                                                  "clustering", "volumes",     "other", "total"};

// What one of the chain's own timers recorded during a frame, into the named stage.
void take(StageStats& to, const StageStats& before, const StageStats& after) {
  if (after.count > before.count) to.add(after.last_s);
}

// Planes out of the downsampled cloud, largest first, while they hold at least min_points
// points: their entries in `keep` cleared, each plane in r.planes.
void remove_planes(std::span<const Vec3> cloud, std::vector<std::uint8_t>& keep, double tolerance, int count, int min_points,
                   FrameResult& r) {
  std::vector<int> index;
  std::vector<Vec3> left;
  for (int k = 0; k < count; ++k) {
    index.clear();
    left.clear();
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (keep[i]) {
        index.push_back(static_cast<int>(i));
        left.push_back(cloud[i]);
      }
    const Plane plane = fit_plane(left, tolerance);
    const long long n = static_cast<long long>(plane.inliers.size());
    if (n < min_points) {
      r.smaller_plane = n;
      return;
    }
    for (int i : plane.inliers) keep[static_cast<std::size_t>(index[static_cast<std::size_t>(i)])] = 0;
    r.planes.push_back({plane.coefficients, n});
  }
}

// The counts of a frame, in perceive.json and X_volumes.json alike.
void write_counts(JsonWriter& j, const FrameResult& r) {
  if (r.cloud_file) j.key("points_read").value(r.points_read).key("non_finite").value(r.non_finite);
  else j.key("valid_pixels").value(r.valid_pixels).key("foreground_pixels").value(r.foreground);
  j.key("outside_depth").value(r.outside_depth);
  j.key("outside_crop").value(r.outside_crop);
  j.key("voxels").value(r.voxels);
  j.key("planes").begin_array();
  for (const RemovedPlane& p : r.planes) {
    j.begin_object().key("points").value(p.points).key("coefficients").begin_array();
    for (int k = 0; k < 4; ++k) j.value(p.coefficients[k]);
    j.end_array().end_object();
  }
  j.end_array();
  j.key("clustered_points").value(r.clustered);
  j.key("small_clusters_left_out").value(static_cast<long long>(r.small_clusters));
  j.key("small_cluster_points").value(r.small_cluster_points);
  j.key("large_clusters_left_out").value(static_cast<long long>(r.large_clusters));
  j.key("large_cluster_points").value(r.large_cluster_points);
}

// Volumes whose tracks found no cluster in the frame: carried over from an earlier one.
long long carried_volumes(const FrameResult& r) {
  return std::count_if(r.volume_missed.begin(), r.volume_missed.end(), [](int m) { return m > 0; });
}

}  // namespace

Frame parse_frame(const std::string& text, const std::string& option) {
  if (text == "cloud") return Frame::Cloud;
  if (text == "world") return Frame::World;
  throw Error(option + " must be cloud or world, got '" + text.substr(0, 40) + "'");
}

void check_crop(const CropBox& b, const std::string& option) {
  static const char* const axis[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    if (!(std::isfinite(b.lo[k]) && std::isfinite(b.hi[k])))
      throw Error(option + ": the box's bounds must be finite numbers (metres), got " + axis[k] + " " + number_text(b.lo[k]) +
                  " to " + number_text(b.hi[k]));
    if (!(b.lo[k] < b.hi[k]))
      throw Error(option + ": " + axis[k] + " min " + number_text(b.lo[k]) + " must be below " + axis[k] + " max " +
                  number_text(b.hi[k]));
  }
}

// The chain's parameters: of clouds alone, a depth limit not given is none (the defaults are a
// depth camera's, and a cloud takes only the limits given), so that --set max_depth=0.05 is not
// checked against a min_depth of 0.3 the user never set.
perception::PerceptionParams chain_params(const PerceiveOptions& o) {
  perception::PerceptionParams p = o.params;
  const bool png = any_input(o.inputs, ".png"), pcd = any_input(o.inputs, ".pcd");
  if (pcd && !png) {
    if (!o.min_depth_given) p.min_depth = 0.0;
    if (!o.max_depth_given) p.max_depth = std::numeric_limits<double>::max();
  }
  return p;
}

void validate(const PerceiveOptions& o, Spelling s) {
  if (o.inputs.empty()) throw Error("perceive: no input files (depth .png or .pcd)");
  if (o.out_dir.empty()) throw Error("perceive: needs an output folder");
  if (o.cameras < 1 || o.cameras > 16) throw Error("perceive: cameras must be 1..16, got " + std::to_string(o.cameras));
  if (o.depth_scale && !(std::isfinite(*o.depth_scale) && *o.depth_scale > 0))
    throw Error("perceive: depth_scale must be a number > 0 (units per metre, 1000 for millimetres), got " +
                number_text(*o.depth_scale));
  auto name = [&](const char* n) { return spelt(s, n); };
  // Options of depth frames, with clouds alone: an error, not silence.
  const bool png = any_input(o.inputs, ".png"), pcd = any_input(o.inputs, ".pcd");
  if (pcd && !png) {
    const std::pair<bool, const char*> depth_only[] = {{!o.background.empty(), "background"},
                                                       {!o.intrinsics.empty(), "intrinsics"},
                                                       {o.depth_scale.has_value(), "depth-scale"},
                                                       {!o.trajectory.empty(), "trajectory"}};
    for (const auto& [given, option] : depth_only)
      if (given)
        throw Error("perceive: " + name(option) + " applies to depth .png frames, and every input is a .pcd cloud" +
                    (std::string(option) == "background"
                         ? " (a cloud has no background subtraction: " + name("crop") + " and " + name("remove-plane") +
                               " take the room out of it)"
                         : std::string(option) == "trajectory" ? " (a cloud's pose is its VIEWPOINT)" : ""));
  }
  if (o.cameras > 1 && !o.intrinsics.empty())
    throw Error("perceive: " + name("intrinsics") + " gives one camera's intrinsics and pose to every frame, and a frame set of " +
                std::to_string(o.cameras) + " cameras has a pose per camera: leave it out and put each frame's JSON beside it");
  if (o.cameras > 1)
    for (const std::string& in : o.inputs)
      if (lower_extension(in) == ".pcd")
        throw Error(in + ": a frame set of " + std::to_string(o.cameras) + " cameras takes depth .png files only");
  if (o.crop_frame && !o.crop) throw Error("perceive: " + name("crop-frame") + " needs " + name("crop") + " (the box it is the frame of)");
  if (o.crop) check_crop(*o.crop, "perceive: " + name("crop"));
  if (o.crop && o.crop_frame.value_or(Frame::Cloud) == Frame::Cloud && o.cameras > 1)
    throw Error("perceive: a crop box in the cloud frame needs one camera (each of a frame set of " + std::to_string(o.cameras) +
                " has its own frame): give " + name("crop-frame") + " world");
  if (!o.plane_tolerance && (o.planes || o.plane_min_points))
    throw Error("perceive: " + name(o.planes ? "planes" : "plane-min-points") + " needs " + name("remove-plane") + " TOL");
  if (o.plane_tolerance && !(std::isfinite(*o.plane_tolerance) && *o.plane_tolerance > 0 && *o.plane_tolerance <= 1))
    throw Error("perceive: " + name("remove-plane") + " is the planes' inlier distance, in (0, 1] m (e.g. 0.02), got " +
                number_text(*o.plane_tolerance));
  if (o.planes && (*o.planes < 1 || *o.planes > 20))
    throw Error("perceive: " + name("planes") + " must be 1..20, got " + std::to_string(*o.planes));
  if (o.plane_min_points && *o.plane_min_points < 3)
    throw Error("perceive: " + name("plane-min-points") + " must be a whole number >= 3, got " + std::to_string(*o.plane_min_points));
  if (o.top_view && !pcd)
    throw Error("perceive: " + name("top-view") + " applies to .pcd clouds (a depth frame's overlay is its camera's image)");
  const std::string set = s == Spelling::CommandLine ? "--set " : "";
  for (const std::string& p : o.params_given) {
    std::string why;
    if (p == "self_margin" || p == "self_margin_z2" || p == "near_person" || p == "coast_reach" || p == "max_coast")
      why = "belongs to the robot self-filter, and recorded data has no robot to filter";
    else if ((p == "bg_threshold" || p == "bg_threshold_z2") && o.background.empty())
      why = "applies to background subtraction, and no " + name("background") + " is given" +
            (pcd && !png ? " (a cloud has none)" : "");
    else if (o.independent && (p == "match_distance" || p == "drop_distance" || p == "max_missed" ||
                               p == "velocity_smoothing" || p == "frame_period"))
      why = "belongs to the tracker, and " + name("independent") + " frames are not tracked";
    if (!why.empty()) throw Error("perceive: " + set + p + " " + why);
  }
  perception::validate(chain_params(o));
}

PerceiveResult perceive(const PerceiveOptions& o, std::ostream* log) {
  validate(o);
  for (const std::string& in : o.inputs) {
    const std::string e = lower_extension(in);
    if (e != ".png" && e != ".pcd") throw Error(in + ": unknown input type '" + e + "' (give depth .png or .pcd files)");
    if (!fs::exists(in)) throw Error(in + ": cannot open (missing file?)");
  }
  // Background frames: files, or folders of them (every .png inside, by name).
  std::vector<std::string> background;
  for (const std::string& b : o.background) {
    if (fs::is_directory(b)) {
      std::vector<std::string> found;
      for (const auto& e : fs::directory_iterator(b))
        if (e.is_regular_file() && lower_extension(e.path().string()) == ".png") found.push_back(e.path().string());
      if (found.empty()) throw Error(b + ": a background folder without .png frames");
      std::sort(found.begin(), found.end());
      background.insert(background.end(), found.begin(), found.end());
      continue;
    }
    if (lower_extension(b) != ".png") throw Error(b + ": a background frame must be a depth .png (or a folder of them)");
    background.push_back(b);
  }
  const int N = o.cameras;
  const std::size_t n = static_cast<std::size_t>(N);
  if (N > 1) {
    if (o.inputs.size() % n != 0)
      throw Error("perceive: " + std::to_string(o.inputs.size()) + " depth frames do not make whole sets of " + std::to_string(N) +
                  " cameras (give them set by set, camera 1 first)");
    if (background.size() % n != 0)
      throw Error("perceive: " + std::to_string(background.size()) + " background frames do not make whole sets of " +
                  std::to_string(N) + " cameras");
    if (!o.trajectory.empty())
      throw Error("perceive: a trajectory gives one camera's poses; with several cameras each frame's pose comes from its JSON");
  }
  std::vector<Pose> trajectory;
  if (!o.trajectory.empty()) trajectory = read_trajectory_log(o.trajectory);

  InfoCache infos(o);
  perception::Perception perc(chain_params(o));
  perc.begin_background(N);
  std::vector<int> cam_w(n, 0), cam_h(n, 0);  // each camera's image size, from its first frame
  auto check_size = [&](std::size_t c, const DepthFrame& f) {
    if (cam_w[c] == 0) {
      cam_w[c] = f.camera.width;
      cam_h[c] = f.camera.height;
      return;
    }
    if (f.camera.width != cam_w[c] || f.camera.height != cam_h[c])
      throw Error(f.path + ": is " + std::to_string(f.camera.width) + " x " + std::to_string(f.camera.height) +
                  " but the frames before it (and the background) " + (N > 1 ? "of camera " + std::to_string(c + 1) + " " : "") +
                  "are " + std::to_string(cam_w[c]) + " x " + std::to_string(cam_h[c]));
  };
  // Each camera's background pose (from its frames' JSON, where they give one): a background is
  // learned by the camera that takes the frames, and one learned by another camera (a frame set
  // in another order, a folder of another camera's frames) subtracts the wrong scene.
  std::vector<std::optional<Pose>> bg_pose(n);
  std::vector<std::string> bg_pose_file(n);
  auto check_pose = [&](std::size_t c, const std::string& file, const CameraInfo& info, bool background_frame) {
    if (!info.has_pose || !o.trajectory.empty()) return;
    if (!bg_pose[c]) {
      if (!background_frame) return;  // the background gave no pose to check against
      bg_pose[c] = info.camera.X_WC;
      bg_pose_file[c] = file;
      return;
    }
    const Pose& B = *bg_pose[c];
    const double dp = (info.camera.X_WC.translation() - B.translation()).norm();
    const double da = Eigen::AngleAxisd(B.linear().transpose() * info.camera.X_WC.linear()).angle();
    if (dp > 1e-3 || da > 1e-3) {
      char what[160];
      std::snprintf(what, sizeof what, "%.3f m and %.1f deg", dp, da * 180.0 / M_PI);
      throw Error(file + ": " + (N > 1 ? "camera " + std::to_string(c + 1) + "'s" : std::string("its camera's")) + " pose (" +
                  info.source + ") is " + what + " from that of the background frame " + bg_pose_file[c] +
                  ": a background is learned by the camera that takes the frames (" +
                  (N > 1 ? "give the background sets and the frame sets in the same camera order" : "give this camera's background") +
                  ")");
    }
  };
  for (std::size_t k = 0; k < background.size(); ++k) {
    const CameraInfo& info = infos.for_png(background[k]);
    const DepthFrame f = read_depth_frame(background[k], info);
    check_size(k % n, f);
    check_pose(k % n, background[k], info, true);
    perc.learn_background(static_cast<int>(k % n), f.view());
  }

  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec || !fs::is_directory(o.out_dir)) throw Error(o.out_dir + ": cannot create the output folder");

  // Recorded data's own stages in the chain: the crop box for depth frames (their points are
  // made inside it), plane removal on the downsampled cloud of every frame.
  StageStats stages[kStageCount];
  FrameResult* current = nullptr;  // the frame they count into
  const Frame crop_frame = o.crop_frame.value_or(Frame::Cloud);
  std::vector<Pose> X_CW(n, Pose::Identity());  // world to each camera of the frame set
  perception::Perception::CloudStages cloud_stages;
  if (o.crop)
    cloud_stages.keep = [&](int c, const Vec3& p_W) {
      const bool in = inside(*o.crop, crop_frame == Frame::Cloud ? X_CW[static_cast<std::size_t>(c)] * p_W : p_W);
      current->outside_crop += !in;
      return in;
    };
  if (o.plane_tolerance) load_pcl_module();  // before the plane stage's first timing
  if (o.plane_tolerance)
    cloud_stages.select = [&](std::span<const Vec3> cloud, std::vector<std::uint8_t>& keep) {
      const double t0 = now_seconds();
      current->voxels = static_cast<long long>(cloud.size());
      remove_planes(cloud, keep, *o.plane_tolerance, o.planes.value_or(1), o.plane_min_points.value_or(1000), *current);
      stages[kPlane].add(now_seconds() - t0);
    };
  perc.set_cloud_stages(std::move(cloud_stages));
  const double min_depth = o.params.min_depth, max_depth = o.params.max_depth;

  PerceiveResult result;
  std::set<std::string> stems;
  int depth_index = 0;
  std::vector<DepthFrame> frames(n);
  std::vector<perception::DepthView> views(n);
  bool background_set = !background.empty();
  for (std::size_t first = 0; first < o.inputs.size();) {
    std::int64_t counts_before[kStageCount];
    for (int k = 0; k < kStageCount; ++k) counts_before[k] = stages[k].count;
    const bool cloud_file = lower_extension(o.inputs[first]) == ".pcd";
    const std::size_t count = cloud_file ? 1 : n;
    const std::string& in = o.inputs[first];
    FrameResult r;
    current = &r;
    r.input = in;
    r.inputs.assign(o.inputs.begin() + static_cast<long>(first), o.inputs.begin() + static_cast<long>(first + count));
    first += count;
    r.stem = fs::path(in).stem().string();
    for (int k = 2; stems.count(r.stem); ++k) r.stem = fs::path(in).stem().string() + "_" + std::to_string(k);
    stems.insert(r.stem);
    r.cloud_file = cloud_file;
    if (o.independent) perc.reset_tracks();
    const perception::PerceptionTimings before = perc.timings();
    double t0 = 0.0;
    Pose X_WS = Pose::Identity();  // a cloud's VIEWPOINT
    bool has_viewpoint = false;
    if (r.cloud_file) {
      Cloud c = read_pcd(in);
      r.points_read = static_cast<long long>(c.points.size()) + c.dropped;
      r.non_finite = c.dropped;
      X_WS = c.X_WS;
      has_viewpoint = c.has_viewpoint;
      t0 = now_seconds();
      std::vector<Vec3>& pts = c.points;
      // The depth range along z in the cloud's (the sensor's) frame, as PCL's PassThrough on z.
      if (o.min_depth_given || o.max_depth_given) {
        const double t = now_seconds();
        const auto end = std::remove_if(pts.begin(), pts.end(), [&](const Vec3& p) {
          return (o.min_depth_given && !(p.z() > min_depth)) || (o.max_depth_given && !(p.z() < max_depth));
        });
        r.outside_depth = pts.end() - end;
        pts.erase(end, pts.end());
        stages[kDepthRange].add(now_seconds() - t);
      }
      // Into the world through the VIEWPOINT (p_W = X_WS p_S), the crop box tested in its frame.
      const double t = now_seconds();
      std::size_t kept = 0;
      for (std::size_t i = 0; i < pts.size(); ++i) {
        const Vec3 p_S = pts[i], p_W = X_WS * p_S;
        if (o.crop && !inside(*o.crop, crop_frame == Frame::Cloud ? p_S : p_W)) {
          ++r.outside_crop;
          continue;
        }
        pts[kept++] = p_W;
      }
      pts.resize(kept);
      if (o.crop) stages[kCrop].add(now_seconds() - t);
      perc.update_points(pts, {});
    } else {
      for (std::size_t c = 0; c < n; ++c) {
        const std::string& file = r.inputs[c];
        const CameraInfo& info = infos.for_png(file);
        frames[c] = read_depth_frame(file, info);
        if (!background.empty()) check_pose(c, file, info, false);
        if (!trajectory.empty()) {
          if (depth_index >= static_cast<int>(trajectory.size()))
            throw Error(o.trajectory + ": has " + std::to_string(trajectory.size()) + " poses, too few for depth frame " +
                        std::to_string(depth_index + 1) + " (" + file + ")");
          frames[c].camera.X_WC = trajectory[static_cast<std::size_t>(depth_index)];
        }
        ++depth_index;
        check_size(c, frames[c]);
        if (!background_set) perc.no_background(static_cast<int>(c), cam_w[c], cam_h[c]);
        views[c] = frames[c].view();
        X_CW[c] = frames[c].camera.X_WC.inverse();
        r.valid_pixels += frames[c].valid;
        // In float, as the chain's mask compares them (a pixel at exactly min_depth is outside
        // the range there, and was counted nowhere when this compared in double).
        const float lo = static_cast<float>(min_depth), hi = static_cast<float>(max_depth);
        for (const float z : frames[c].depth) r.outside_depth += z > 0.0f && !(z > lo && z < hi);
      }
      background_set = true;
      t0 = now_seconds();
      perc.update(views, {});
      r.foreground = perc.foreground_pixels();
      // Without background frames that pass is the depth range alone.
      take(stages[background.empty() ? kDepthRange : kBackground], before.background, perc.timings().background);
    }
    const double total_s = now_seconds() - t0;
    stages[kTotal].add(total_s);
    r.total_ms = total_s * 1e3;
    take(stages[kCloud], before.cloud, perc.timings().cloud);
    take(stages[kClustering], before.clustering, perc.timings().clustering);
    take(stages[kVolumes], before.volumes, perc.timings().volumes);
    double listed_s = 0.0;
    for (int k = 0; k < kOther; ++k)
      if (stages[k].count > counts_before[k]) listed_s += stages[k].last_s;
    if (total_s > listed_s) stages[kOther].add(total_s - listed_s);
    if (!o.plane_tolerance) r.voxels = perc.points_before_filter();
    r.clustered = static_cast<long long>(perc.cloud().size());

    // Cluster labels by size, largest first (as PCL's EuclideanClusterExtraction sorts them),
    // ties in the chain's order: labels[k] is the label of the chain's cluster k.
    const auto& cl = perc.clusters();
    std::vector<int> order(static_cast<std::size_t>(cl.cluster_count())), labels(order.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return cl.cluster(a).size() > cl.cluster(b).size(); });
    for (std::size_t rank = 0; rank < order.size(); ++rank) labels[static_cast<std::size_t>(order[rank])] = static_cast<int>(rank + 1);
    std::vector<Vec3> pts;
    std::vector<int> point_labels;
    for (const int k : order) {
      r.cluster_sizes.push_back(static_cast<int>(cl.cluster(k).size()));
      for (int i : cl.cluster(k)) {
        pts.push_back(perc.cloud()[static_cast<std::size_t>(i)]);
        point_labels.push_back(labels[static_cast<std::size_t>(k)]);
      }
    }
    r.small_clusters = cl.dropped().small_clusters;
    r.small_cluster_points = cl.dropped().small_points;
    r.large_clusters = cl.dropped().large_clusters;
    r.large_cluster_points = cl.dropped().large_points;
    r.volumes.assign(perc.obstacles().begin(), perc.obstacles().end());
    for (const auto& t : perc.tracks()) {
      r.track_ids.push_back(t.id);
      r.volume_labels.push_back(t.cluster >= 0 ? labels[static_cast<std::size_t>(t.cluster)] : 0);
      r.volume_missed.push_back(t.missed);
      r.volume_coasting.push_back(t.coasting);
    }

    const fs::path base = fs::path(o.out_dir) / r.stem;
    if (!pts.empty()) {
      write_labelled_cloud(base.string() + "_clusters.pcd", pts, point_labels);
      write_labelled_cloud(base.string() + "_clusters.ply", pts, point_labels);
    }
    JsonWriter j;
    j.begin_object();
    j.key("input").value(in);
    j.key("inputs").begin_array();
    for (const std::string& f : r.inputs) j.value(f);
    j.end_array();
    write_counts(j, r);
    j.key("clusters").begin_array();
    for (std::size_t rank = 0; rank < order.size(); ++rank) {
      const auto members = cl.cluster(order[rank]);
      Vec3 c = Vec3::Zero();
      for (int i : members) c += perc.cloud()[static_cast<std::size_t>(i)];
      c /= static_cast<double>(std::max<std::size_t>(1, members.size()));
      j.begin_object().key("label").value(static_cast<long long>(rank + 1));
      j.key("points").value(static_cast<long long>(members.size()));
      j.key("centroid");
      write_point(j, c);
      j.end_object();
    }
    j.end_array();
    j.key("volumes").begin_array();
    for (std::size_t k = 0; k < r.volumes.size(); ++k) {
      j.begin_object().key("track").value(static_cast<long long>(r.track_ids[k]));
      j.key("cluster_label").value(static_cast<long long>(r.volume_labels[k]));
      j.key("missed_frames").value(static_cast<long long>(r.volume_missed[k]));
      j.key("coasting").value(r.volume_coasting[k] != 0);
      j.key("radius").value(r.volumes[k].radius);
      j.key("points").begin_array();
      for (const Vec3& p : r.volumes[k].points) write_point(j, p);
      j.end_array().end_object();
    }
    j.end_array();
    j.key("total_ms").value(r.total_ms);
    j.end_object();
    write_text_file(base.string() + "_volumes.json", j.str());
    if (r.cloud_file) {
      // From above: down the world's z axis, or a camera frame's from -y (its up), as the label says.
      TopView view;
      if (o.top_view.value_or(has_viewpoint ? Frame::World : Frame::Cloud) == Frame::World) {
        view.what = "top view of the world frame, looking down z: x right, y up";
      } else {
        view.X_VW = X_WS.inverse();
        view.up_is_z = true;
        view.what = "top view of the cloud frame from above, from -y: x right, z up";
      }
      top_view(fs::path(in).filename().string(), perc, labels, view, base.string() + "_overlay.png");
    } else {
      for (std::size_t c = 0; c < n; ++c) {
        // One image per camera of the set: X_overlay.png, or X_cam1_overlay.png ... for a set.
        depth_overlay(frames[c], perc, labels,
                      base.string() + (N > 1 ? "_cam" + std::to_string(c + 1) : std::string()) + "_overlay.png");
      }
    }
    if (log) {
      const char* grain = o.params.voxel > 0 ? " voxels" : " points";
      *log << in;
      for (std::size_t c = 1; c < r.inputs.size(); ++c) *log << " + " << fs::path(r.inputs[c]).filename().string();
      *log << ": ";
      if (r.cloud_file) *log << r.points_read << " points read, ";
      else
        *log << frames[0].camera.width << " x " << frames[0].camera.height << (N > 1 ? " x " + std::to_string(N) + " cameras" : "")
             << ", " << r.foreground << " foreground pixels, ";
      *log << r.voxels << (o.params.voxel > 0 ? " voxels" : " points kept");
      std::string left;
      auto also = [&](long long count, const std::string& what) {
        if (count > 0) left += (left.empty() ? "" : ", ") + std::to_string(count) + what;
      };
      also(r.non_finite, " non-finite");
      also(r.outside_depth, r.cloud_file ? " outside the depth range" : " pixels outside the depth range");
      also(r.outside_crop, " outside the crop box");
      if (!left.empty()) *log << " (left out: " << left << ")";
      for (std::size_t k = 0; k < r.planes.size(); ++k) *log << ", plane " << k + 1 << " removed " << r.planes[k].points << grain;
      if (o.plane_tolerance && static_cast<int>(r.planes.size()) < o.planes.value_or(1))
        *log << ", no " << (r.planes.empty() ? "" : "further ") << "plane of " << o.plane_min_points.value_or(1000) << grain
             << " or more (the largest: " << r.smaller_plane << ")";
      char ms[32];
      std::snprintf(ms, sizeof ms, "%.2f", r.total_ms);
      *log << ", " << cl.cluster_count() << " clusters";
      std::string dropped;
      if (r.large_clusters > 0)
        dropped += std::to_string(r.large_clusters) + " of more than max_points = " + std::to_string(o.params.cluster.max_points) +
                   " (" + std::to_string(r.large_cluster_points) + grain + ": no volume)";
      if (r.small_clusters > 0)
        dropped += (dropped.empty() ? "" : ", ") + std::to_string(r.small_clusters) + " of fewer than min_points = " +
                   std::to_string(o.params.cluster.min_points) + " (" + std::to_string(r.small_cluster_points) + grain + ")";
      if (!dropped.empty()) *log << " (left out: " << dropped << ")";
      *log << ", " << r.volumes.size() << " volumes";
      if (const long long carried = carried_volumes(r); carried > 0)
        *log << " (" << carried << " carried over: " << (carried == 1 ? "its track" : "their tracks")
             << " found no cluster in this frame)";
      *log << ", " << ms << " ms\n";
    }
    result.frames.push_back(std::move(r));
  }
  current = nullptr;
  for (int k = 0; k < kStageCount; ++k)
    if (stages[k].count > 0) result.stages.push_back({kStageNames[k], stages[k]});

  JsonWriter j;
  j.begin_object();
  j.key("frames").begin_array();
  for (const FrameResult& r : result.frames) {
    j.begin_object().key("input").value(r.input).key("stem").value(r.stem);
    write_counts(j, r);
    j.key("clusters").value(static_cast<long long>(r.cluster_sizes.size()));
    j.key("cluster_sizes").begin_array();
    for (const int size : r.cluster_sizes) j.value(static_cast<long long>(size));
    j.end_array();
    j.key("volumes").value(static_cast<long long>(r.volumes.size()));
    j.key("volumes_carried_over").value(carried_volumes(r));
    j.key("total_ms").value(r.total_ms);
    j.end_object();
  }
  j.end_array();
  j.key("timings").begin_object();
  for (const NamedStage& s : result.stages) write_stage(j, s.name, s.stats);
  j.end_object();
  j.end_object();
  write_text_file((fs::path(o.out_dir) / "perceive.json").string(), j.str());
  return result;
}

}  // namespace tg::recorded
