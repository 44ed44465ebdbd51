#include "apps/relume/fuse.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "apps/relume/cli_input.h"
#include "apps/relume/run_launch.h"
#include "lib/core/param_error.h"
#include "lib/geometry/depth_registration.h"
#include "lib/geometry/mesh_distance.h"
#include "lib/geometry/mesh_io.h"
#include "lib/geometry/tsdf_fusion.h"
#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"

namespace relume::cli {
namespace {

namespace fs = std::filesystem;

// The volume's blocks over up to 60 frames spread over the log: a lower bound on what fusing all
// of it takes, known before anything is allocated.
void CheckMemory(const io::RgbdDataset& ds, const core::CameraCalibration& calib,
                 const geometry::TsdfFusionParams& p, int stride) {
  geometry::BlockSet blocks(p);
  geometry::DepthRegistrar registrar;
  std::vector<size_t> with_pose;
  for (size_t i = 0; i < ds.frames.size(); i += static_cast<size_t>(stride)) {
    if (ds.frames[i].world_from_camera) with_pose.push_back(i);
  }
  if (with_pose.empty()) {
    throw InputError("no frame of " + ds.root + " has a pose (groundtruth.txt): fusion needs one");
  }
  const size_t step = std::max<size_t>(1, with_pose.size() / 60);
  for (size_t k = 0; k < with_pose.size(); k += step) {
    const auto& f = ds.frames[with_pose[k]];
    const auto im =
        io::LoadFrameImages(f, ds.layout, calib.intrinsics.width, calib.intrinsics.height);
    if (im.depth_raw.empty()) continue;
    blocks.Add(registrar.InColor(im.depth_raw, calib), calib, *f.world_from_camera);
  }
  const double limit = p.max_memory_mb > 0 ? p.max_memory_mb : geometry::AvailableMemoryMb();
  if (limit > 0 && blocks.MemoryMb() > limit) {
    std::ostringstream s;
    s << "voxel_m=" << p.voxel_m << " needs at least " << blocks.MemoryMb() << " MB ("
      << blocks.size() << " blocks, from " << (with_pose.size() + step - 1) / step
      << " of the frames), over the limit of " << limit << " MB"
      << (p.max_memory_mb > 0 ? " (max_memory_mb)" : " (the memory this machine has available)")
      << "; use a larger voxel_m";
    throw InputError(s.str());
  }
  std::cerr << "relume fuse: the volume takes at least " << blocks.MemoryMb() << " MB (limit "
            << limit << " MB)\n";
}

}  // namespace

int Fuse(const std::string& dataset, const std::string& out,
         const std::vector<std::string>& overrides) {
  std::vector<std::string> args = {"dataset=" + dataset, "out=" + out};
  std::string reference;
  geometry::TsdfFusionParams p;
  int stride = 1;
  std::string calibration;
  try {
    for (const std::string& w : overrides) {
      const size_t eq = w.find('=');
      if (eq == std::string::npos || eq == 0) {
        throw InputError("expected key=value, got '" + w + "'");
      }
      const std::string k = w.substr(0, eq), v = w.substr(eq + 1);
      if (k == "reference") {
        reference = v;
        continue;
      }
      if (k == "dataset" || k == "out") throw InputError("'" + k + "' is given by --" + k);
      if (k == "voxel_m")
        p.voxel_m = ParseNumber(k, v);
      else if (k == "sdf_trunc_voxels")
        p.sdf_trunc_voxels = ParseNumber(k, v);
      else if (k == "depth_max_m")
        p.depth_max_m = ParseNumber(k, v);
      else if (k == "max_memory_mb")
        p.max_memory_mb = ParseNumber(k, v);
      else if (k == "stride")
        stride = static_cast<int>(ParseNumber(k, v));
      else if (k == "calibration")
        calibration = v;
      else if (k != "outlier_k" && k != "outlier_std" && k != "outlier_stride") {
        throw InputError("unknown key '" + k +
                         "' (known: voxel_m, sdf_trunc_voxels, depth_max_m, max_memory_mb, "
                         "outlier_k, outlier_std, outlier_stride, stride, calibration, "
                         "reference)");
      }
      args.push_back(w);
    }
    if (stride < 1) throw InputError("stride must be >= 1");
    geometry::Validate(p);
    if (!fs::is_directory(dataset)) throw InputError("--dataset " + dataset + ": no such folder");
    if (!reference.empty() && !fs::exists(reference)) {
      throw InputError("reference=" + reference + ": no such file");
    }
    const io::RgbdDataset ds = io::OpenRgbdDataset(dataset);
    if (calibration.empty()) calibration = ds.calibration_path;
    if (calibration.empty()) {
      throw InputError(dataset + " has no calib/camera.yaml: pass calibration=FILE");
    }
    const core::CameraCalibration calib = io::LoadCalibration(calibration);
    CheckMemory(ds, calib, p, stride);
  } catch (const core::ParamError& e) {
    std::cerr << "relume fuse: error: parameter '" << e.name() << "' " << e.complaint() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "relume fuse: error: " << e.what() << "\n";
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = RunLaunchText(kFuseLaunchYaml, "launch/fuse.yaml", args, "", 30.0, true);
  if (rc != 0) return rc;
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json j{{"mesh", out}, {"wall_s", wall_s}};
  try {
    const core::TriangleMesh fused = geometry::LoadMesh(out);
    j["vertices"] = fused.vertices.size();
    j["triangles"] = fused.triangles.size();
    if (!reference.empty()) {
      const core::TriangleMesh ref = geometry::LoadMesh(reference);
      const auto d = geometry::MeshToMeshDistance(fused, ref);
      j["reference"] = reference;
      j["distance_to_reference"] = {
          {"points", d.points},         {"median_m", d.median_m},     {"mean_m", d.mean_m},
          {"p90_m", d.p90_m},           {"max_m", d.max_m},           {"within_1cm", d.within_1cm},
          {"within_2cm", d.within_2cm}, {"within_5cm", d.within_5cm}, {"fused_area_m2", d.area_m2}};
      std::ofstream(out + ".json") << j.dump(2) << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "relume fuse: error: " << e.what() << "\n";
    return 1;
  }
  std::cout << j.dump(2) << "\n";
  return 0;
}

}  // namespace relume::cli
