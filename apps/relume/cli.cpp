#include "apps/relume/cli.h"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/relume/calibrate_rig.h"
#include "apps/relume/evaluate.h"
#include "apps/relume/export.h"
#include "apps/relume/fuse.h"
#include "apps/relume/run_launch.h"
#include "apps/relume/simulate.h"
#include "lib/geometry/mesh_io.h"
#include "lib/geometry/trajectory_metrics.h"
#include "lib/graph/executor.h"
#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"
#include "lib/graph/node_registry.h"
#include "lib/render/sim_scene.h"

namespace relume::cli {

int RelumeMain(int argc, char** argv) {
  CLI::App app{"relume: online illumination learning and AR rendering, as a node graph"};
  app.require_subcommand(1);

  auto* run =
      app.add_subcommand("run", "Run a launch file until its sources end (or SIGINT or SIGTERM)");
  std::string launch_path;
  std::vector<std::string> overrides;
  std::string stats_path = "relume_stats.json";
  double deadlock_timeout_s = 10.0;
  bool quiet = false;
  run->add_option("launch", launch_path, "launch file (YAML)")->required();
  run->add_option("args", overrides, "launch arguments as key=value");
  run->add_option("--stats", stats_path, "where to write per-node statistics as JSON ('' = none)")
      ->capture_default_str();
  run->add_option("--deadlock-timeout", deadlock_timeout_s,
                  "seconds without any message moving, all nodes waiting, before failing")
      ->capture_default_str();
  run->add_flag("-q,--quiet", quiet, "print only errors");
  int threads = 0;
  run->add_option("--threads", threads,
                  "worker threads of the parallel nodes (ray-caster, learner, renderer); 0 = one "
                  "per core. A lockstep graph's output does not depend on it.")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();

  auto* nodes = app.add_subcommand("nodes",
                                   "List every registered node type with its ports and "
                                   "parameters");
  std::string only_type;
  nodes->add_option("type", only_type, "show only this node type");

  auto* metrics = app.add_subcommand(
      "tracking-metrics", "TUM benchmark metrics (ATE after alignment, RPE drift) of a trajectory");
  std::string estimate_path, groundtruth_path, metrics_json;
  double rpe_delta_s = 1.0, max_difference_s = 0.02;
  metrics->add_option("estimate", estimate_path, "estimated trajectory (TUM format)")->required();
  metrics->add_option("groundtruth", groundtruth_path, "ground truth (TUM format)")->required();
  metrics->add_option("--delta", rpe_delta_s, "RPE time delta in seconds")->capture_default_str();
  metrics->add_option("--max-difference", max_difference_s, "stamp association tolerance, s")
      ->capture_default_str();
  metrics->add_option("--json", metrics_json, "also write the figures as JSON");

  auto* sim_mesh = app.add_subcommand(
      "sim-mesh", "Write the geometry of a sim_camera scene file as a PLY mesh (no materials)");
  std::string sim_scene_path, sim_mesh_out;
  sim_mesh->add_option("scene", sim_scene_path, "scene file (YAML)")->required();
  sim_mesh->add_option("out", sim_mesh_out, "PLY file to write")->required();

  auto* evaluate = app.add_subcommand(
      "evaluate",
      "Learn a reference sequence, score the estimate and AR composites at its eval "
      "views against baselines; write report.json and report.html");
  std::string eval_dataset, eval_out;
  std::vector<std::string> eval_overrides;
  evaluate
      ->add_option("--dataset", eval_dataset, "sequence folder (TUM layout + calib, mesh, eval)")
      ->required();
  evaluate->add_option("--out", eval_out, "output folder")->required();
  evaluate->add_option(
      "args", eval_overrides,
      "key=value: tracker (groundtruth|mesh_icp|mesh_refine), pixel_stride, frame_stride, "
      "eval_every, spp, denoise, ablation, envmap_at (room_centre|objects), max_spp, "
      "photometric_gain, memory_budget_mb, memory_sweep (budgets in MB, e.g. 16,32,64,128: the "
      "accuracy-against-memory curve), mesh (the room mesh to use, e.g. from relume fuse), "
      "rig_fit (auto|off: fit the colour camera's place on the rig and its focal length, as "
      "relume calibrate-rig, when the calibration places no depth camera), shutter_s (the "
      "colour camera's exposure time, s: motion-blurred samples count less; 0 = off)");

  auto* simulate = app.add_subcommand(
      "simulate",
      "Record a sim_camera sequence, with its real-camera effects, as an evaluation dataset "
      "(TUM layout, mesh, held-out views with ground truth)");
  std::string sim_scene, sim_out;
  std::vector<std::string> sim_overrides;
  simulate->add_option("--scene", sim_scene, "scene file (YAML)")->required();
  simulate->add_option("--out", sim_out, "dataset folder to write")->required();
  simulate->add_option("args", sim_overrides,
                       "key=value: views, view_spp, poses_of (color|depth: whose poses the log "
                       "gives), stated_focal_scale (the calibration's colour lens misstated), "
                       "view_stamps (true|false: the views' stamps in views.json), "
                       "view_turn_deg (views turned off the trajectory, left and right in "
                       "turn), and any sim_camera parameter");

  auto* fuse = app.add_subcommand(
      "fuse",
      "Fuse a room mesh (TSDF, Open3D) from an RGB-D log with poses, for a room with no prior "
      "mesh (runs launch/fuse.yaml)");
  std::string fuse_dataset, fuse_out;
  std::vector<std::string> fuse_overrides;
  fuse->add_option("--dataset", fuse_dataset, "sequence folder (TUM or 7-Scenes layout) with poses")
      ->required();
  fuse->add_option("--out", fuse_out, "PLY file for the mesh")->required();
  fuse->add_option("args", fuse_overrides,
                   "key=value: voxel_m, sdf_trunc_voxels, depth_max_m, max_memory_mb, "
                   "outlier_k, outlier_std, outlier_stride, stride, calibration, reference "
                   "(a mesh to measure the fused one against)");

  auto* rig = app.add_subcommand(
      "calibrate-rig",
      "Fit where the colour camera sits on a rig whose logged poses are another frame's (a "
      "depth camera, a body), and its focal length, from the log's images and mesh; write the "
      "calibration with them");
  std::string rig_dataset, rig_out;
  std::vector<std::string> rig_overrides;
  rig->add_option("--dataset", rig_dataset, "sequence folder (TUM or 7-Scenes layout) with poses")
      ->required();
  rig->add_option("--out", rig_out, "calibration file to write (YAML)")->required();
  rig->add_option("args", rig_overrides,
                  "key=value: calibration, mesh, max_frames, max_points, min_cost_drop, "
                  "fit_focal (true|false)");

  auto* export_cmd = app.add_subcommand(
      "export",
      "Write learned models, a mesh's vertices or ray-cast samples as a PCL point cloud "
      "(PCD, pcl::PointXYZRGBNormal plus relume's fields)");
  ExportOptions export_options;
  export_cmd->add_option("--out", export_options.out, "PCD file to write")->required();
  export_cmd->add_option("--models", export_options.models, "a models.bin to export");
  export_cmd->add_option("--mesh", export_options.mesh, "a mesh (PLY, OBJ...) to export");
  export_cmd->add_option("--samples", export_options.samples,
                         "a dataset whose ray-cast samples to export");
  export_cmd->add_option("--room", export_options.room,
                         "the mesh the samples are cast on (default <dataset>/mesh/scene.ply)");
  export_cmd->add_option("--stride", export_options.stride, "frames between two exported frames")
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }

  if (*run) {
    std::optional<tbb::global_control> limit;
    if (threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, threads);
    return RunLaunch(launch_path, overrides, stats_path, deadlock_timeout_s, quiet);
  }
  if (*metrics) {
    geometry::TrajectoryMetrics m;
    try {
      m = geometry::EvaluateTrajectory(io::ReadTumTrajectory(estimate_path),
                                       io::ReadTumTrajectory(groundtruth_path), max_difference_s,
                                       rpe_delta_s);
    } catch (const std::exception& e) {
      std::cerr << "relume: error: " << e.what() << "\n";
      return 2;
    }
    nlohmann::json j{{"estimated", m.estimated},
                     {"ground_truth", m.ground_truth},
                     {"matched", m.matched},
                     {"ate_rmse_m", m.ate_rmse_m},
                     {"ate_mean_m", m.ate_mean_m},
                     {"ate_median_m", m.ate_median_m},
                     {"ate_max_m", m.ate_max_m},
                     {"rpe_delta_s", m.rpe_delta_s},
                     {"rpe_pairs", m.rpe_pairs},
                     {"rpe_trans_rmse_m_per_s", m.rpe_trans_rmse_m_per_s},
                     {"rpe_rot_rmse_deg_per_s", m.rpe_rot_rmse_deg_per_s}};
    std::cout << j.dump(2) << "\n";
    if (!metrics_json.empty()) std::ofstream(metrics_json) << j.dump(2) << "\n";
    return m.matched > 0 ? 0 : 1;
  }
  if (*evaluate) return Evaluate(eval_dataset, eval_out, eval_overrides);
  if (*simulate) return Simulate(sim_scene, sim_out, sim_overrides);
  if (*rig) return CalibrateRig(rig_dataset, rig_out, rig_overrides);
  if (*fuse) {
#ifdef RELUME_HAVE_OPEN3D
    return Fuse(fuse_dataset, fuse_out, fuse_overrides);
#else
    std::cerr << "relume fuse: error: this build has no mesh fusion (it needs Open3D: "
                 "libopen3d-dev)\n";
    return 2;
#endif
  }
  if (*export_cmd) {
#ifdef RELUME_HAVE_PCL
    return Export(export_options);
#else
    std::cerr << "relume export: error: this build has no PCD export (it needs PCL: "
                 "libpcl-dev)\n";
    return 2;
#endif
  }
  if (*sim_mesh) {
    try {
      geometry::SaveMeshPly(render::LoadSimScene(sim_scene_path).mesh, sim_mesh_out);
    } catch (const std::exception& e) {
      std::cerr << "relume: error: " << e.what() << "\n";
      return 2;
    }
    return 0;
  }
  if (*nodes) {
    const auto& registry = graph::NodeRegistry::Global();
    if (!only_type.empty()) {
      const auto* info = registry.Find(only_type);
      if (!info) {
        std::cerr << "relume: error: unknown node type '" << only_type << "'\n";
        return 2;
      }
      std::cout << graph::DescribeNodeType(*info);
      return 0;
    }
    for (const auto* info : registry.All()) std::cout << graph::DescribeNodeType(*info) << "\n";
    return 0;
  }
  return 2;
}

}  // namespace relume::cli
