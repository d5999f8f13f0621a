#pragma once
// Motion generators (paper Fig. 5): what a task wants, as a reference pose over time.
#include <string>
#include <variant>
#include <vector>

#include "core/types.h"

namespace tg::control {

struct FixedPose {
  Pose X;
};

// Holds `before` until t_step, then `after` (a step input, paper section 4.4).
struct StepInput {
  Pose before, after;
  double t_step = 0.0;
};

// Piecewise-linear positions and slerped orientations through timed poses; holds the last.
struct Waypoints {
  std::vector<Pose> poses;
  std::vector<double> times;  // ascending, same length as poses
};

// A circle of the position in the plane spanned by axes u, v (unit, orthogonal) around
// centre, one revolution per period, starting at phase; the orientation stays fixed.
struct Circle {
  Vec3 centre = Vec3::Zero();
  double radius = 0.1;
  Vec3 u = Vec3::UnitY(), v = Vec3::UnitZ();
  double period = 10.0;
  double phase = 0.0;  // rad
  Mat3 R = Mat3::Identity();
};

using MotionGenerator = std::variant<FixedPose, StepInput, Waypoints, Circle>;

Pose reference_at(const MotionGenerator& g, double t);

// tg::Error naming the task when the generator is malformed (times not ascending, zero
// period, non-unit axes, non-finite values).
void validate(const MotionGenerator& g, const std::string& task);

// A circle through `start` (its position and orientation), in the plane with normal n.
Circle circle_from(const Pose& start, const Vec3& normal, double radius, double period);

}  // namespace tg::control
