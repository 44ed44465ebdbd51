#pragma once
// `relume simulate --scene FILE --out DIR [key=value ...]`: a sim_camera sequence written as an
// evaluation dataset: the TUM-layout recording (rgb.txt, depth.txt, groundtruth.txt, calib/)
// of sim_camera with the given parameters (its real-camera effects included), the scene's mesh
// (mesh/scene.ply), and held-out views between the recorded frames with their linear ground
// truth rendered without any camera effect (eval/views.json, eval/*_real_linear.exr). The
// effects' truth per frame goes to effects_truth.json. `relume evaluate` scores it as it scores
// a rendered room; it has no virtual objects, so AR is left out. poses_of=depth logs the depth
// camera's poses (training and held-out) instead of the colour camera's, as 7-Scenes does; with
// report_depth_extrinsic=true its calibration then also gives tracked_from_color.

#include <string>
#include <vector>

namespace relume::cli {

// Returns the process exit code: 0 ok, 1 failed while running, 2 bad input.
int Simulate(const std::string& scene, const std::string& out,
             const std::vector<std::string>& overrides);

}  // namespace relume::cli
