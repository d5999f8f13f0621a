#pragma once
// Robot link collision geometry as KCCD volumes (in link frames): a cylinder becomes the
// capsule around it (its axis plus its radius: conservative at the ends), a box its 8 corners,
// a sphere its centre plus radius, a mesh its hull points simplified by Algorithm 1.
#include <vector>

#include "geometry/fit_volume.h"
#include "geometry/volume.h"
#include "model/kinematic_tree.h"
#include "model/robot_model.h"

namespace tg::world {

struct LinkVolume {
  int link = -1;   // tree link index
  int robot = -1;  // robot index
  geometry::Volume volume;  // in the link frame
};

geometry::Volume shape_volume(const model::Shape& shape, const geometry::FitParams& mesh_fit);

}  // namespace tg::world
