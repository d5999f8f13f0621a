#include "geometry/tracker.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "geometry/distance.h"

namespace tg::geometry {
namespace {

Vec3 centroid(std::span<const Vec3> pts) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : pts) c += p;
  return c / static_cast<double>(pts.size());
}

// Volume for a matched track, in place of its previous one: the previous support points that
// the data still supports (within drop_distance of a current point) joined with the cluster's
// own hull vertices, then hull + Algorithm 1 over that set, covering the whole cluster.
// Measuring coverage against the cluster's hull, not the previous radius, keeps the radius from
// ratcheting up frame by frame.
void refit(Volume& volume, std::span<const Vec3> cluster, const TrackParams& p, FitScratch& s, std::vector<Vec3>& seed) {
  Hull& hull = s.hull;
  convex_hull(cluster, hull, s.hull_scratch);
  std::vector<Vec3>& cover = s.cover;
  cover.clear();
  for (int i : hull.vertices) cover.push_back(cluster[static_cast<std::size_t>(i)]);
  seed.assign(cover.begin(), cover.end());
  const double drop2 = p.drop_distance * p.drop_distance;
  for (const Vec3& v : volume.points)
    for (const Vec3& q : cluster)
      if ((q - v).squaredNorm() <= drop2) {
        seed.push_back(v);
        break;
      }
  convex_hull(seed, hull, s.hull_scratch);
  std::vector<Vec3>& support = s.support;
  support.clear();
  for (int i : hull.vertices) support.push_back(seed[static_cast<std::size_t>(i)]);
  simplify_volume(support, cover, p.fit, s, volume);
}

// Whether a track's volume is within `reach` of one of the hiding volumes.
bool hidden(const Volume& v, const TrackFrame& f) {
  if (v.points.empty()) return false;
  for (const Volume& h : f.hiders) {
    if (h.points.empty()) continue;
    if (distance(v, h).distance <= f.reach) return true;
  }
  return false;
}

}  // namespace

void validate(const TrackParams& p) {
  validate(p.fit);
  if (!(std::isfinite(p.match_distance) && p.match_distance > 0.0))
    throw Error("tracker: match_distance must be a finite number > 0");
  if (!(std::isfinite(p.drop_distance) && p.drop_distance >= 0.0))
    throw Error("tracker: drop_distance must be a finite number >= 0");
  if (p.max_missed < 0) throw Error("tracker: max_missed must be >= 0");
  if (p.max_coast < 0) throw Error("tracker: max_coast must be >= 0");
  if (!(std::isfinite(p.velocity_smoothing) && p.velocity_smoothing > 0.0 && p.velocity_smoothing <= 1.0))
    throw Error("tracker: velocity_smoothing must be in (0, 1]");
}

VolumeTracker::VolumeTracker(const TrackParams& params) : params_(params) { validate(params_); }

void VolumeTracker::update(const std::vector<std::span<const Vec3>>& clusters, const TrackFrame& frame) {
  if (!(std::isfinite(frame.dt) && frame.dt >= 0.0)) throw Error("tracker: the frame's dt must be a finite number >= 0");
  if (!(std::isfinite(frame.reach) && frame.reach >= 0.0)) throw Error("tracker: the frame's reach must be a finite number >= 0");
  std::vector<Vec3>& centroids = centroids_;
  centroids.clear();
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    if (clusters[c].empty()) throw Error("tracker: cluster " + std::to_string(c + 1) + " has no points");
    for (const Vec3& q : clusters[c])
      if (!q.allFinite()) throw Error("tracker: cluster " + std::to_string(c + 1) + " has a non-finite point");
    centroids.push_back(centroid(clusters[c]));
  }
  // Greedy one-to-one matching, nearest pairs first.
  std::vector<Pair>& pairs = pairs_;
  pairs.clear();
  for (std::size_t t = 0; t < tracks_.size(); ++t)
    for (std::size_t c = 0; c < clusters.size(); ++c) {
      const double d = (tracks_[t].centroid - centroids[c]).norm();
      if (d <= params_.match_distance) pairs.push_back({d, t, c});
    }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    return a.d < b.d || (a.d == b.d && (a.track < b.track || (a.track == b.track && a.cluster < b.cluster)));
  });
  std::vector<int>& track_cluster = track_cluster_;
  track_cluster.assign(tracks_.size(), -1);
  std::vector<char>& used = used_;
  used.assign(clusters.size(), 0);
  for (const Pair& p : pairs) {
    if (track_cluster[p.track] >= 0 || used[p.cluster]) continue;
    track_cluster[p.track] = static_cast<int>(p.cluster);
    used[p.cluster] = 1;
  }
  // The tracks that stay move up in their order; a retired one goes to the spares.
  std::size_t kept = 0;
  for (std::size_t t = 0; t < tracks_.size(); ++t) {
    Track& tr = tracks_[t];
    ++tr.age;
    const int c = track_cluster[t];
    if (c >= 0) {
      refit(tr.volume, clusters[static_cast<std::size_t>(c)], params_, fit_, seed_);
      const Vec3& now = centroids[static_cast<std::size_t>(c)];
      // The displacement since the frame it was last seen in, over the time between them.
      const double dt = tr.since_seen_s + frame.dt;
      if (dt > 0.0) {  // 0: the same data again (a frozen frame)
        const Vec3 v = (now - tr.centroid) / dt;
        const double a = params_.velocity_smoothing;
        tr.velocity = tr.velocity.allFinite() ? Vec3(a * v + (1.0 - a) * tr.velocity) : v;
      }
      tr.since_seen_s = 0.0;
      tr.centroid = now;
      tr.missed = 0;
      tr.cluster = c;
      tr.coasting = false;
    } else {
      tr.cluster = -1;
      tr.since_seen_s += frame.dt;
      tr.coasting = hidden(tr.volume, frame);
      if (tr.coasting) tr.hidden_s += frame.dt;
      if (++tr.missed > (tr.coasting ? std::max(params_.max_coast, params_.max_missed) : params_.max_missed)) {
        ++retired_;
        spare_.push_back(std::move(tr));
        continue;
      }
    }
    if (kept != t) tracks_[kept] = std::move(tr);
    ++kept;
  }
  tracks_.resize(kept);
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    if (used[c]) continue;
    Track tr;
    if (!spare_.empty()) {
      tr.volume = std::move(spare_.back().volume);
      spare_.pop_back();
    }
    fit_volume(clusters[c], params_.fit, fit_, tr.volume);
    tr.id = next_id_++;
    tr.centroid = centroids[c];
    tr.cluster = static_cast<int>(c);
    ++born_;
    tracks_.push_back(std::move(tr));
  }
}

}  // namespace tg::geometry
