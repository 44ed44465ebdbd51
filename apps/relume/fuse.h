#pragma once
// `relume fuse --dataset DIR --out MESH.ply [key=value ...]`: a room mesh from an RGB-D log with
// poses, for a room without a prior mesh. It runs launch/fuse.yaml (built into the binary:
// dataset_replay -> mesh_fusion) with the given keys as its args, after checking, before
// anything is allocated, that the poses exist and that the volume fits in memory. With
// reference=MESH it also reports how far the fused surface lies from that mesh (median, p90,
// shares within 1/2/5 cm), as JSON on stdout and in MESH.json.

#include <string>
#include <vector>

namespace relume::cli {

// The text of launch/fuse.yaml (generated into the build from the file).
extern const char* const kFuseLaunchYaml;

// Returns the process exit code: 0 ok, 1 failed while running, 2 bad input.
int Fuse(const std::string& dataset, const std::string& out,
         const std::vector<std::string>& overrides);

}  // namespace relume::cli
