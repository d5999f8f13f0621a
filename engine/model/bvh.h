#pragma once
// Motion capture clips in the BVH format (Biovision hierarchy, as the CMU database ships it):
// a joint hierarchy with offsets and channels, then one line of channel values per frame.
// Positions come out in the file's own frame and units; placing them in the world is the
// caller's business (world/human.h).
#include <string>
#include <vector>

#include "core/types.h"

namespace tg::model {

enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

struct BvhJoint {
  std::string name;  // end sites are named after their parent: "<parent>_end"
  int parent = -1;
  Vec3 offset = Vec3::Zero();
  std::vector<BvhChannel> channels;
  int first_channel = 0;  // index of its first value in a frame
};

struct BvhClip {
  std::string source;  // the file it came from, for messages
  std::vector<BvhJoint> joints;  // parents before children
  int channel_count = 0;
  double frame_time = 0.0;  // s
  int frame_count = 0;
  std::vector<double> values;  // frame-major, frame_count * channel_count (angles in degrees)

  double duration() const { return frame_count > 1 ? (frame_count - 1) * frame_time : 0.0; }
  int find(const std::string& name) const;  // -1 when absent
};

// Throws tg::Error "file:line: what was expected" on malformed input (unknown keywords,
// unbalanced braces, bad channel names, a frame count or value count that does not match,
// non-finite numbers, a frame time <= 0).
BvhClip load_bvh(const std::string& path);
BvhClip parse_bvh(const std::string& text, const std::string& source);

// Global joint positions at time t (s, clamped into the clip; rotations interpolated between
// frames by slerp, translations linearly). `positions` must have joints.size() entries and
// `scratch` the same size (no allocation).
void bvh_positions(const BvhClip& clip, double t, std::vector<Vec3>& positions, std::vector<Pose>& scratch);

}  // namespace tg::model
