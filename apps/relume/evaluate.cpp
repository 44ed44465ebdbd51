#include "apps/relume/evaluate.h"

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "apps/relume/calibrate_rig.h"
#include "apps/relume/cli_input.h"
#include "apps/relume/evaluate_graph.h"
#include "apps/relume/run_launch.h"
#include "lib/eval/eval_views.h"
#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"

namespace relume::cli {
namespace {

namespace fs = std::filesystem;

int Int(const std::string& k, const std::string& v) {
  size_t used = 0;
  int x = 0;
  try {
    x = std::stoi(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size()) throw InputError("bad value for '" + k + "': '" + v + "'");
  return x;
}

bool Bool(const std::string& k, const std::string& v) {
  if (v == "true" || v == "1") return true;
  if (v == "false" || v == "0") return false;
  throw InputError("bad value for '" + k + "': '" + v + "' (true or false)");
}

std::string OneOf(const std::string& k, const std::string& v, const std::vector<std::string>& ok) {
  for (const auto& o : ok) {
    if (v == o) return v;
  }
  std::string list;
  for (const auto& o : ok) list += (list.empty() ? "" : " or ") + o;
  throw InputError("bad value for '" + k + "': '" + v + "' (" + list + ")");
}

// A comma-separated list of positive numbers; `example` shows the unit in the error.
std::vector<double> Sizes(const std::string& k, const std::string& v,
                          const std::string& example = "sizes in mm, e.g. 5,10,20") {
  std::vector<double> out;
  std::stringstream s(v);
  std::string item;
  while (std::getline(s, item, ',')) {
    size_t used = 0;
    double x = 0;
    try {
      x = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !(x > 0) || !std::isfinite(x)) {
      throw InputError("bad value for '" + k + "': '" + v + "' (" + example + ")");
    }
    out.push_back(x);
  }
  return out;
}

EvaluateOptions ParseOptions(const std::vector<std::string>& words) {
  EvaluateOptions o;
  for (const std::string& kv : words) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw InputError("argument '" + kv + "' is not key=value");
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    if (k == "tracker") {
      o.tracker = OneOf(k, v, {"groundtruth", "mesh_icp", "mesh_refine"});
    } else if (k == "pixel_stride") {
      o.pixel_stride = Int(k, v);
    } else if (k == "frame_stride") {
      o.frame_stride = Int(k, v);
    } else if (k == "eval_every") {
      o.eval_every = Int(k, v);
    } else if (k == "spp") {
      o.spp = Int(k, v);
    } else if (k == "denoise") {
      o.denoise = Bool(k, v);
    } else if (k == "ablation") {
      o.ablation = Bool(k, v);
    } else if (k == "voxel_mm") {
      o.voxel_mm = Sizes(k, v);
    } else if (k == "envmap_at") {
      o.envmap_at = OneOf(k, v, {"room_centre", "objects"});
    } else if (k == "max_spp") {
      o.max_spp = Int(k, v);
    } else if (k == "mesh") {
      if (v.empty()) throw InputError("bad value for 'mesh': '' (a mesh file)");
      o.mesh = fs::absolute(v).string();
    } else if (k == "memory_sweep") {
      o.memory_sweep_mb = Sizes(k, v, "budgets in MB, e.g. 16,32,64,128");
    } else if (k == "rig_fit") {
      o.rig_fit = OneOf(k, v, {"auto", "off"});
    } else if (k == "photometric_gain") {
      o.photometric_gain = Bool(k, v);
    } else if (k == "shutter_s") {
      o.shutter_s = ParseNumber(k, v);
      if (!(o.shutter_s >= 0 && o.shutter_s <= 1)) {
        throw InputError("bad value for 'shutter_s': '" + v + "' (seconds, 0 = off)");
      }
    } else if (k == "memory_budget_mb") {
      size_t used = 0;
      try {
        o.memory_budget_mb = std::stod(v, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != v.size() || !(o.memory_budget_mb >= 0) ||
          !std::isfinite(o.memory_budget_mb))
        throw InputError("bad value for 'memory_budget_mb': '" + v + "' (megabytes, 0 = no limit)");
    } else {
      throw InputError(
          "unknown key '" + k +
          "' (known: tracker, pixel_stride, frame_stride, eval_every, spp, denoise, "
          "ablation, voxel_mm, envmap_at, max_spp, photometric_gain, memory_budget_mb, "
          "memory_sweep, mesh, rig_fit, shutter_s)");
    }
  }
  if (o.pixel_stride < 1 || o.frame_stride < 1 || o.eval_every < 1 || o.spp < 1 || o.max_spp < 1) {
    throw InputError("pixel_stride, frame_stride, eval_every, spp and max_spp must be >= 1");
  }
  return o;
}

void Need(const fs::path& p, const std::string& what) {
  if (!fs::exists(p)) throw InputError("the dataset lacks " + p.string() + " (" + what + ")");
}

// What the graph needs, checked before it starts, so that a missing file is named at once.
void CheckDataset(EvaluateOptions* o) {
  const fs::path root(o->dataset);
  // Either layout dataset_replay reads: rgb.txt (TUM) or frame-NNNNNN.color.png (7-Scenes).
  io::RgbdDataset ds;
  try {
    ds = io::OpenRgbdDataset(o->dataset);
  } catch (const io::DatasetError& e) {
    throw InputError(e.what());
  }
  Need(root / "calib" / "camera.yaml", "camera calibration");
  if (o->mesh.empty()) {
    Need(root / "mesh" / "scene.ply", "room mesh; or pass mesh=FILE, e.g. from relume fuse");
  } else if (!fs::exists(o->mesh)) {
    throw InputError("mesh=" + o->mesh + ": no such file");
  }
  Need(root / "eval" / "views.json", "eval views");
  if (o->tracker != "mesh_icp" && !ds.has_groundtruth) {
    throw InputError(
        ds.layout == io::DatasetLayout::kTum
            ? "the dataset lacks " + (root / "groundtruth.txt").string() +
                  " (ground-truth poses; or pass tracker=mesh_icp)"
            : o->dataset +
                  ": some frame lacks its frame-NNNNNN.pose.txt (ground-truth poses; or "
                  "pass tracker=mesh_icp)");
  }
  o->ar = eval::HasVirtualObjects(o->dataset);
  if (!o->ar) {
    o->ar_left_out = fs::exists(root / "virtual" / "objects.json")
                         ? "virtual/objects.json lists no object"
                         : "the dataset has no virtual/objects.json";
  }
}

// rig_fit=auto: a calibration that places neither a depth camera nor tracked_from_color may
// belong to a log whose poses are another frame's (a 7-Scenes log's are the depth camera's), and
// state another lens's focal length (7-Scenes states the depth camera's for both).
// What the fit takes is written to <out>/calib/camera.yaml, which every node then reads.
void FitRig(EvaluateOptions* o) {
  // mesh_icp ignores the logged poses, the fit's only reference.
  if (o->rig_fit == "off" || o->tracker == "mesh_icp") return;
  const fs::path given = fs::path(o->dataset) / "calib" / "camera.yaml";
  core::CameraCalibration c;
  try {
    c = io::LoadCalibration(given.string());
  } catch (const std::exception& e) {
    throw InputError(e.what());
  }
  if (c.depth_camera || !c.tracked_from_color.isApprox(Eigen::Isometry3d::Identity(), 0)) return;
  const DatasetRigFit r = FitDatasetRig(o->dataset, given.string(), o->mesh);
  o->rig = DescribeRigFit(r);
  std::cout << "relume evaluate: " << o->rig << "\n";
  if (!r.fit.accepted) return;
  const fs::path out = fs::path(o->out) / "calib" / "camera.yaml";
  fs::create_directories(out.parent_path());
  io::SaveCalibration(r.calibration, out.string());
  o->calibration = out.string();
}

void PrintSummary(const fs::path& out) {
  std::ifstream in(out / "report.json");
  const nlohmann::json r = nlohmann::json::parse(in);
  auto num = [](const nlohmann::json& j) { return j.is_number() ? j.get<double>() : NAN; };
  std::cout << "relume evaluate: " << r["frames"]["learned"] << " frames; learning "
            << num(r["learning"]["ms_per_frame_median"]) << " ms/frame median; estimate PSNR "
            << num(r["estimate"]["psnr_mean"]) << " dB";
  if (r.contains("ar")) {
    std::cout << "; AR PSNR changed " << num(r["ar"]["psnr_changed_mean"]) << " dB";
    for (const auto& b : r["baselines"]) {
      if (b["kind"] == "ar") {
        std::cout << " (" << b["name"].get<std::string>() << " " << num(b["psnr_changed_mean"])
                  << ")";
      }
    }
    std::cout << ", " << num(r["render"]["ms_per_frame_median"]) << " ms/frame";
  } else {
    std::cout << "; AR left out: " << r.value("ar_left_out", std::string("?"));
  }
  std::cout << "\n  report: " << (out / "report.html").string() << "\n";
}

int Run(const std::string& dataset, const std::string& out_dir,
        const std::vector<std::string>& words) {
  EvaluateOptions o = ParseOptions(words);
  o.dataset = fs::weakly_canonical(fs::absolute(dataset)).string();
  o.out = fs::weakly_canonical(fs::absolute(out_dir)).string();
  CheckDataset(&o);
  fs::create_directories(o.out);
  FitRig(&o);
  const fs::path launch = fs::path(o.out) / "evaluate.launch.yaml";
  {
    std::ofstream f(launch);
    f << EvaluationLaunchFile(o);
    if (!f) throw InputError(launch.string() + ": cannot write the launch file");
  }
  const int rc =
      RunLaunch(launch.string(), {}, (fs::path(o.out) / "relume_stats.json").string(), 10.0, true);
  if (rc != 0) return rc;
  PrintSummary(o.out);
  return 0;
}

}  // namespace

int Evaluate(const std::string& dataset, const std::string& out,
             const std::vector<std::string>& overrides) {
  try {
    return Run(dataset, out, overrides);
  } catch (const InputError& e) {
    std::cerr << "relume evaluate: error: " << e.what() << "\n";
    return 2;
  } catch (const io::DatasetError& e) {
    std::cerr << "relume evaluate: error: " << e.what() << "\n";
    return 2;
  } catch (const eval::EvalDataError& e) {
    std::cerr << "relume evaluate: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "relume evaluate: error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace relume::cli
