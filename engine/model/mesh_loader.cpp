#include "model/mesh_loader.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "core/error.h"

namespace tg::model {
namespace {

void collect(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent, const Vec3& scale,
             TriangleMesh& out) {
  const aiMatrix4x4 T = parent * node->mTransformation;
  for (unsigned m = 0; m < node->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[node->mMeshes[m]];
    const int base = static_cast<int>(out.vertices.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D p = T * mesh->mVertices[v];
      out.vertices.emplace_back(p.x * scale.x(), p.y * scale.y(), p.z * scale.z());
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines carry no surface
      out.triangles.push_back({base + static_cast<int>(face.mIndices[0]),
                               base + static_cast<int>(face.mIndices[1]),
                               base + static_cast<int>(face.mIndices[2])});
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) collect(scene, node->mChildren[c], T, scale, out);
}

}  // namespace

TriangleMesh load_mesh(const std::string& path, const Vec3& scale) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(
      path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (!scene || !scene->mRootNode)
    throw Error(path + ": cannot read mesh: " + importer.GetErrorString());
  TriangleMesh out;
  collect(scene, scene->mRootNode, aiMatrix4x4(), scale, out);
  if (out.triangles.empty()) throw Error(path + ": mesh has no triangles");
  for (const Vec3& v : out.vertices)
    if (!v.allFinite()) throw Error(path + ": mesh has a non-finite vertex");
  return out;
}

}  // namespace tg::model
