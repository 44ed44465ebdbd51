#pragma once
// `relume export --out FILE.pcd (--models models.bin | --mesh MESH.ply | --samples DATASET)`:
// relume's points as a PCD file (lib/io/pcd_file.h) for PCL-based tools and pcl_viewer.
//  - models: one point per learned model: its centre, normal, the radiance of Eq. 4 at the
//    centre (the intercept), its bandwidth and its sample count;
//  - mesh: its vertices, with area-weighted normals and the vertex colours as radiance;
//  - samples: the used ray-cast samples of every stride-th frame of a dataset, on its mesh
//    (--room, default <DATASET>/mesh/scene.ply), with their linear radiance.

#include <string>

namespace relume::cli {

struct ExportOptions {
  std::string out, models, mesh, samples, room;
  int stride = 10;
};

// Returns the process exit code: 0 ok, 1 failed while writing, 2 bad input.
int Export(const ExportOptions& options);

}  // namespace relume::cli
