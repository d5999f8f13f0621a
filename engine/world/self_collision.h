#pragma once
// Which link pairs of one arm are checked for self-collision, found as MoveIt's setup assistant
// finds them. A pair of links with collision geometry is disabled when it is
//   adjacent:  one link's nearest ancestor with collision geometry is the other;
//   default:   in collision at the default pose (q = 0, clamped into the joint limits);
//   always:    in collision in at least `always_fraction` of `samples` random poses;
//   never:     in collision in none of them;
// and checked otherwise. "In collision" is a signed distance <= 0 between the links' KCCD
// volumes (link_volumes.h), the geometry the distance queries use. Disabled pairs are left out
// of Bullet's contacts and of the link-pair distances alike; a scene can override the list.
//
// Random poses are uniform within the joint limits ([-pi, pi] for continuous joints), mimic
// joints following their joint, drawn from a fixed seed: the list is the same on every run.
#include <cstdint>
#include <string>
#include <vector>

#include "model/robot_model.h"

namespace tg::world {

enum class PairReason { Adjacent, Default, Always, Never, Scene, File };
const char* pair_reason_name(PairReason reason);

struct SelfCollisionParams {
  int samples = 10000;           // random poses (MoveIt's default density)
  double always_fraction = 0.95;  // in collision in at least this share of them: "always"
  std::uint64_t seed = 0x5E1FC011u;
};

struct LinkPair {
  int link_a = -1, link_b = -1;  // robot link indices, link_a < link_b
  PairReason reason = PairReason::Adjacent;
  double fraction = 0.0;  // share of the random poses in collision (0 for adjacent and default)
};

struct SelfCollisionTable {
  std::vector<LinkPair> disabled;  // sorted by (link_a, link_b)
  int links_with_geometry = 0;
  int pairs_considered = 0;  // pairs of links with geometry
  int samples = 0;
  double seconds = 0.0;  // time of the computation (0 when taken from the cache)
  bool from_cache = false;
  std::string from_file;  // the table file given back (tg.add_robot{self_collision = FILE}): nothing computed

  bool is_disabled(int link_a, int link_b) const;
};

// Computes the table of `robot` (its collision shapes as KCCD volumes). Results are cached per
// robot geometry and parameters for the life of the process: the second arm of a dual-arm cell
// and every later episode of a sweep reuse the first one's.
SelfCollisionTable compute_self_collision(const model::RobotModel& robot, const SelfCollisionParams& params = {});

}  // namespace tg::world

namespace tg::world {

struct Model;
struct SelfCollisionOverride;

// self_collision.json of a run: per robot, its disabled pairs (URDF link names, without the
// prefix) with their reasons, the pairs it checks, and how the table was found.
std::string self_collision_json(const Model& model);

// A scene's override read from such a file: the entry for `robot` (or the file's only entry)
// replaces the computed table. tg::Error naming the file and what is wrong.
SelfCollisionOverride read_self_collision_json(const std::string& path, const std::string& robot);

}  // namespace tg::world
