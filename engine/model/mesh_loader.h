#pragma once
// Triangle meshes from files (OBJ, STL, glTF, ... through Assimp).
#include <array>
#include <string>
#include <vector>

#include "core/types.h"

namespace tg::model {

struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};

// Throws tg::Error naming the file when it cannot be read or holds no triangles.
TriangleMesh load_mesh(const std::string& path, const Vec3& scale);

}  // namespace tg::model
