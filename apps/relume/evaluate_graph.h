#pragma once
// The graph `relume evaluate` runs, as a launch file: the shipped nodes with their real settings,
// wired so that every estimator and renderer is scored on the same frames.
//
//   dataset_replay -> pose_tracker -> raycaster -> illumination_learner ("adaptive")
//                                              -> illumination_learner ("constant_bandwidth")
//                                              -> voxel_learner (one per voxel size)
//   each learner -> estimate_scorer -> eval_report
//   eval_views -> ar_renderer (the field)           -> ar_scorer ("relume")          -> eval_report
//              -> ar_renderer (an environment map)  -> ar_scorer ("environment_map") -> eval_report
//              -> ar_scorer (the background alone)                                  -> eval_report
//              -> ar_renderer (1 .. max_spp spp, with and without the denoiser) -> ar_scorer
// The graph is lockstep and serial: each node is timed with the machine to itself.

#include <optional>
#include <string>
#include <vector>

namespace relume::cli {

struct EvaluateOptions {
  std::string dataset, out;             // absolute paths
  std::string tracker = "groundtruth";  // or mesh_icp, mesh_refine (the poses corrected)
  int pixel_stride = 1;
  int frame_stride = 1;
  int eval_every = 10;  // learned frames between two points of the learning curve
  int spp = 2;
  bool denoise = true;
  bool ablation = true;  // the constant-bandwidth learner
  std::vector<double> voxel_mm = {5, 7, 10, 20, 40};
  std::string envmap_at = "room_centre";
  int max_spp = 64;
  // The learners fit a gain per frame (a camera with auto exposure); unset, the node's default.
  std::optional<bool> photometric_gain;
  // Both illumination learners under this memory budget (so the ablation is at matched memory).
  double memory_budget_mb = 0;
  // The colour camera's exposure time, for the ray-caster's motion-blur weights (0: none).
  double shutter_s = 0;
  // One more adaptive learner (and constant-bandwidth one, with the ablation) under each of these
  // budgets: the report's accuracy-against-memory curve, beside the voxel volumes.
  std::vector<double> memory_sweep_mb;
  // The room mesh the graph learns and renders with ("" = <dataset>/mesh/scene.ply), e.g. one
  // fused by `relume fuse`. The estimate is scored on the views' pixels that the dataset's own
  // mesh covers when it has one (the same pixels for every mesh), else on this one's.
  std::string mesh;
  bool ar = true;           // the sequence has virtual objects and AR references
  std::string ar_left_out;  // why not, when !ar
  // The colour camera's place on the rig is fitted (relume calibrate-rig) when the calibration
  // places no depth camera and no tracked_from_color: "auto"; or never: "off".
  std::string rig_fit = "auto";
  // The calibration every node reads ("" = <dataset>/calib/camera.yaml), and what the rig fit
  // found, for the report.
  std::string calibration, rig;
};

// The launch file's text.
std::string EvaluationLaunchFile(const EvaluateOptions& options);

}  // namespace relume::cli
