#pragma once
// The images `twinguard perceive` writes of a frame: the depth frame with the clusters and
// volumes over it, or a top view of a cloud.
#include <string>
#include <vector>

#include "perception/pipeline.h"
#include "recorded/recorded.h"

namespace tg::recorded {

// The depth frame in grey (near is light), cluster points in their colours, volume outlines.
// `labels[k]`: the label (colour) of the chain's cluster k.
void depth_overlay(const DepthFrame& f, const perception::Perception& perc, const std::vector<int>& labels,
                   const std::string& path);

// How a top view looks at the world-frame cloud: q = X_VW p in the view's frame; image right is
// q.x, image up q.y (`up_is_z` false: looking down the frame's z axis) or q.z (true: a camera
// frame, x right, y down, z forward, seen from above, from -y). `what` names it in the caption.
struct TopView {
  Pose X_VW = Pose::Identity();
  bool up_is_z = false;
  std::string what;
};

// A cloud without a depth frame: the top view at equal scale with a scale bar.
void top_view(const std::string& name, const perception::Perception& perc, const std::vector<int>& labels,
              const TopView& view, const std::string& path);

}  // namespace tg::recorded
