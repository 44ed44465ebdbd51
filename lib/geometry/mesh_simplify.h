#pragma once
// Simplifies a fused mesh: vertex clustering, then quadric edge collapse (Garland and Heckbert
// 1997) until a collapse would move the surface by more than max_error_m, both through Open3D.
// A fused room is millions of voxel-sized triangles; its walls and floor are planes, which
// collapse to a few large triangles, and what is curved keeps its detail. Ray-casting gets
// cheaper, and per-triangle statistics (the emitter fit's) get samples enough.

#include "lib/core/triangle_mesh.h"

namespace relume::geometry {

struct MeshSimplifyParams {
  double cluster_m = 0.02;     // vertex-clustering cell; 0 = none
  double max_error_m = 0.001;  // largest surface displacement of a collapse; 0 = no collapse
};

// Throws core::ParamError naming the first parameter it cannot work with.
void Validate(const MeshSimplifyParams& params);

// Vertex colours are kept (averaged where vertices merge).
core::TriangleMesh SimplifyMesh(const core::TriangleMesh& mesh, const MeshSimplifyParams& params);

}  // namespace relume::geometry
