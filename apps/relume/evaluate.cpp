#include "apps/relume/evaluate.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lib/eval/scoring.h"
#include "lib/geometry/frame_tracker.h"
#include "lib/geometry/mesh_io.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/core/sample_flags.h"
#include "lib/geometry/surface_sampler.h"
#include "lib/graph/process_setup.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/sample_batch_view.h"
#include "lib/illum/voxel_volume.h"
#include "lib/io/calibration_io.h"
#include "lib/io/color_linearizer.h"
#include "lib/io/image_file.h"
#include "lib/io/rgbd_dataset.h"
#include "lib/render/ar_renderer.h"
#include "lib/render/distant_radiance.h"
#include "lib/render/virtual_scene.h"

namespace relume::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

double Ms(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A progress bar on a terminal; silent otherwise.
class Progress {
 public:
  Progress(std::string label, size_t total)
      : label_(std::move(label)), total_(std::max<size_t>(1, total)), tty_(isatty(2)) {
    Draw(0);
  }
  ~Progress() {
    if (tty_) std::fprintf(stderr, "\n");
  }
  void Draw(size_t done) {
    if (!tty_) return;
    const int width = 30;
    const int filled = static_cast<int>(width * done / total_);
    std::fprintf(stderr, "\r%-28s [%s%s] %zu/%zu", label_.c_str(), std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), done, total_);
    std::fflush(stderr);
  }

 private:
  std::string label_;
  size_t total_;
  bool tty_;
};

std::string Need(const fs::path& p, const std::string& what) {
  if (!fs::exists(p)) throw InputError("the dataset lacks " + p.string() + " (" + what + ")");
  return p.string();
}

struct Options {
  std::string tracker = "groundtruth";
  int pixel_stride = 1;
  int frame_stride = 1;
  int eval_every = 10;
  int spp = 2;
  bool denoise = true;
  std::vector<double> voxel_sizes_m = {0.005, 0.01, 0.02, 0.04};
  bool ablation = true;
  std::string envmap_at = "room_centre";
  int max_spp_curve = 64;
};

Options ParseOptions(const std::vector<std::string>& overrides) {
  Options o;
  for (const std::string& kv : overrides) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw InputError("argument '" + kv + "' is not key=value");
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    try {
      if (k == "tracker") {
        if (v != "groundtruth" && v != "mesh_icp") throw InputError("");
        o.tracker = v;
      } else if (k == "pixel_stride") {
        o.pixel_stride = std::stoi(v);
      } else if (k == "frame_stride") {
        o.frame_stride = std::stoi(v);
      } else if (k == "eval_every") {
        o.eval_every = std::stoi(v);
      } else if (k == "spp") {
        o.spp = std::stoi(v);
      } else if (k == "denoise") {
        o.denoise = v == "true" || v == "1";
      } else if (k == "ablation") {
        o.ablation = v == "true" || v == "1";
      } else if (k == "envmap_at") {
        if (v != "room_centre" && v != "objects") throw InputError("");
        o.envmap_at = v;
      } else if (k == "max_spp") {
        o.max_spp_curve = std::stoi(v);
      } else {
        throw InputError("unknown key '" + k +
                         "' (known: tracker, pixel_stride, frame_stride, eval_every, spp, denoise, "
                         "ablation, envmap_at, max_spp)");
      }
    } catch (const InputError& e) {
      if (std::string(e.what()).empty()) throw InputError("bad value for '" + k + "': '" + v + "'");
      throw;
    } catch (const std::exception&) {
      throw InputError("bad value for '" + k + "': '" + v + "'");
    }
  }
  if (o.pixel_stride < 1 || o.frame_stride < 1 || o.eval_every < 1 || o.spp < 1 ||
      o.max_spp_curve < 1) {
    throw InputError("pixel_stride, frame_stride, eval_every, spp and max_spp must be >= 1");
  }
  return o;
}

struct View {
  std::string name;
  Eigen::Isometry3d world_from_camera;
  cv::Mat truth_linear, real_bgr8, ar_bgr8;  // ar empty when the dataset has no objects
};

struct LearnerRun {
  std::string name;
  std::unique_ptr<illum::IlluminationLearner> learner;
  std::vector<double> ms;  // ray-cast + update, per frame
  double cumulative_ms = 0;
  std::vector<json> curve;  // {frames, cumulative_s, psnr_mean, models, bytes}
};

cv::Mat Display(const cv::Mat& linear_bgr, const io::ColorLinearizer& lin) {
  cv::Mat clean = linear_bgr.clone();
  cv::patchNaNs(clean, 0.0);
  return lin.Encode(clean);
}

void WriteGnuplot(const fs::path& out, const std::string& script) {
  const fs::path gp = out / "plots.gp";
  std::ofstream(gp) << script;
  const std::string cmd = "cd '" + out.string() + "' && gnuplot plots.gp 2> gnuplot.log";
  if (std::system(cmd.c_str()) != 0) {
    std::cerr << "relume evaluate: warning: gnuplot failed or is missing (see "
              << (out / "gnuplot.log").string() << "); the report has no plots\n";
  }
}

int Run(const std::string& dataset_dir, const std::string& out_dir,
        const std::vector<std::string>& overrides) {
  graph::ConfigureProcessForStreaming();
  const Options opt = ParseOptions(overrides);
  const fs::path root(dataset_dir), out(out_dir);
  Need(root / "rgb.txt", "TUM colour list");
  const std::string calib_path = Need(root / "calib" / "camera.yaml", "camera calibration");
  const std::string mesh_path = Need(root / "mesh" / "scene.ply", "room mesh");
  const std::string views_path = Need(root / "eval" / "views.json", "eval views");
  const bool has_objects = fs::exists(root / "virtual" / "objects.json");
  fs::create_directories(out);

  io::RgbdDataset ds = io::OpenRgbdDataset(root.string());
  if (opt.tracker == "groundtruth" && !ds.has_groundtruth) {
    throw InputError("the dataset lacks " + (root / "groundtruth.txt").string() +
                     " (ground-truth poses; or pass tracker=mesh_icp)");
  }
  const core::CameraCalibration calib = io::LoadCalibration(calib_path);
  const io::ColorLinearizer lin(calib);
  auto room_mesh = std::make_shared<const core::TriangleMesh>(geometry::LoadMesh(mesh_path));
  auto device = std::make_shared<const geometry::EmbreeDevice>();
  geometry::EmbreeScene room(device);
  room.AddMesh(*room_mesh);
  room.Commit();
  const geometry::PixelRayTable rays(calib.intrinsics);

  // Eval views.
  std::vector<View> views;
  {
    std::ifstream in(views_path);
    json j;
    try {
      in >> j;
    } catch (const std::exception& e) {
      throw InputError(views_path + ": not valid JSON: " + e.what());
    }
    for (const auto& v : j) {
      View view;
      view.name = v.at("name").get<std::string>();
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) M(r, c) = v.at("pose").at(r).at(c).get<double>();
      }
      view.world_from_camera = Eigen::Isometry3d(M);
      const fs::path e = root / "eval";
      view.truth_linear = io::ReadImage(Need(e / (view.name + "_real_linear.exr"), "ground truth"));
      view.real_bgr8 =
          cv::imread(Need(e / (view.name + "_real.png"), "AR background"), cv::IMREAD_COLOR);
      if (has_objects) {
        view.ar_bgr8 =
            cv::imread(Need(e / (view.name + "_ar.png"), "AR reference"), cv::IMREAD_COLOR);
      }
      if (view.truth_linear.type() != CV_32FC3 ||
          view.truth_linear.size() != cv::Size(rays.width(), rays.height()) ||
          view.real_bgr8.size() != view.truth_linear.size()) {
        throw InputError(view.name + ": eval images must be " + std::to_string(rays.width()) + "x" +
                         std::to_string(rays.height()) + " (3-channel)");
      }
      views.push_back(std::move(view));
    }
  }
  if (views.empty()) throw InputError(views_path + ": no views");

  // ---- Learning, in lockstep, with every baseline fed the same samples ----
  std::vector<LearnerRun> runs;
  {
    LearnerRun a;
    a.name = "adaptive";
    a.learner = std::make_unique<illum::IlluminationLearner>();
    runs.push_back(std::move(a));
    if (opt.ablation) {
      illum::LearnerParams p;
      p.bandwidth.adaptive = false;
      LearnerRun c;
      c.name = "constant_bandwidth";
      c.learner = std::make_unique<illum::IlluminationLearner>(p);
      runs.push_back(std::move(c));
    }
  }
  std::vector<illum::VoxelVolume> voxels;
  for (double s : opt.voxel_sizes_m) voxels.emplace_back(s);
  std::vector<double> voxel_ms;
  std::vector<json> memory_curve;
  geometry::SurfaceSamplerParams sp;
  sp.pixel_stride = opt.pixel_stride;
  std::unique_ptr<geometry::FrameTracker> tracker;
  size_t frames_learned = 0, frames_lost = 0;
  std::vector<const io::DatasetFrame*> frames;
  for (size_t i = 0; i < ds.frames.size(); i += opt.frame_stride) frames.push_back(&ds.frames[i]);
  std::vector<std::optional<Eigen::Isometry3d>> used_pose(frames.size());
  std::vector<std::string> voxel_names;
  for (const auto& v : voxels) {
    voxel_names.push_back("voxels_" +
                          std::to_string(static_cast<int>(std::lround(v.voxel_m() * 1000))) + "mm");
  }
  auto score_views = [&](const core::RadianceField& f) {
    std::vector<double> psnr;
    for (const View& v : views) {
      psnr.push_back(eval::ScoreEstimate(eval::RenderEstimate(room, rays, v.world_from_camera, f),
                                         v.truth_linear)
                         .psnr);
    }
    return Mean(psnr);
  };
  {
    Progress bar("learning", frames.size());
    for (size_t k = 0; k < frames.size(); ++k) {
      const io::DatasetFrame& f = *frames[k];
      io::FrameImages im =
          io::LoadFrameImages(f, ds.layout, calib.intrinsics.width, calib.intrinsics.height);
      std::optional<Eigen::Isometry3d> pose;
      double track_ms = 0;
      if (opt.tracker == "groundtruth") {
        pose = f.world_from_camera;
      } else {
        const auto t0 = Clock::now();
        // pose_tracker's logic, seeded by the first ground-truth pose, relocalizing after a loss.
        if (!tracker) {
          geometry::FrameTrackerParams tp;
          tp.relocalize = true;
          tracker = std::make_unique<geometry::FrameTracker>(room, tp);
        }
        const bool seeded = tracker->counts().tracked + tracker->counts().lost > 0;
        if (!im.depth_raw.empty()) {
          const geometry::TrackResult r =
              tracker->Track(im.depth_raw, calib.depth_scale, calib.intrinsics,
                             seeded ? std::nullopt : f.world_from_camera);
          if (r.state == geometry::TrackState::kOk) pose = r.world_from_camera;
        }
        track_ms = Ms(t0);
      }
      if (!pose || im.color_bgr8.empty()) {
        ++frames_lost;
        bar.Draw(k + 1);
        continue;
      }
      used_pose[k] = pose;
      const auto t0 = Clock::now();
      const core::SurfaceSampleSet s = geometry::SampleSurface(
          room, rays, lin, *pose, im.color_bgr8, im.depth_raw, calib.depth_scale, sp);
      const double cast_ms = Ms(t0);
      const illum::SampleBatch b = illum::BatchView(s);
      for (auto& r : runs) {
        const auto t1 = Clock::now();
        r.learner->LearnFrame(b);
        const double ms = cast_ms + track_ms + Ms(t1);
        r.ms.push_back(ms);
        r.cumulative_ms += ms;
      }
      const auto t2 = Clock::now();
      for (auto& v : voxels) {
        for (size_t i = 0; i < s.size(); ++i) {
          if (!(s.flags[i] & core::kSampleRejectMask))
            v.Add(s.position_world[i], s.radiance_linear[i]);
        }
      }
      voxel_ms.push_back(cast_ms + Ms(t2) / std::max<size_t>(1, voxels.size()));
      ++frames_learned;
      memory_curve.push_back({{"frames", frames_learned},
                              {"model_bytes", runs[0].learner->MemoryBytes()},
                              {"models", runs[0].learner->models()}});
      if (frames_learned % opt.eval_every == 0 || k + 1 == frames.size()) {
        for (auto& r : runs) {
          r.curve.push_back({{"frames", frames_learned},
                             {"cumulative_s", r.cumulative_ms / 1000},
                             {"psnr_mean", score_views(*r.learner->Snapshot())},
                             {"models", r.learner->models()},
                             {"bytes", r.learner->MemoryBytes()}});
        }
      }
      bar.Draw(k + 1);
    }
  }
  if (frames_learned == 0) throw std::runtime_error("no frame could be learned (no pose)");
  // The voxel volume at the models' memory: its memory goes as voxel_m^-k (surfaces: k near 2),
  // so interpolate k between the two fixed sizes that bracket the models' bytes, then build it in
  // a second pass over the same frames, poses and samples.
  const double model_bytes = static_cast<double>(runs[0].learner->MemoryBytes());
  if (voxels.size() >= 2) {
    size_t a = 0;
    while (a + 2 < voxels.size() && static_cast<double>(voxels[a + 1].MemoryBytes()) > model_bytes)
      ++a;
    const double ma = static_cast<double>(voxels[a].MemoryBytes());
    const double mb = static_cast<double>(voxels[a + 1].MemoryBytes());
    const double k = std::log(ma / mb) / std::log(voxels[a + 1].voxel_m() / voxels[a].voxel_m());
    const double s_eq = voxels[a].voxel_m() * std::pow(ma / model_bytes, 1.0 / k);
    if (std::isfinite(s_eq) && s_eq > 0) {
      auto build = [&](double voxel_m) {
        illum::VoxelVolume vol(voxel_m);
        for (size_t k2 = 0; k2 < frames.size(); ++k2) {
          if (!used_pose[k2]) continue;
          const io::FrameImages im = io::LoadFrameImages(
              *frames[k2], ds.layout, calib.intrinsics.width, calib.intrinsics.height);
          const core::SurfaceSampleSet s = geometry::SampleSurface(
              room, rays, lin, *used_pose[k2], im.color_bgr8, im.depth_raw, calib.depth_scale, sp);
          for (size_t i = 0; i < s.size(); ++i) {
            if (!(s.flags[i] & core::kSampleRejectMask)) {
              vol.Add(s.position_world[i], s.radiance_linear[i]);
            }
          }
        }
        return vol;
      };
      // The hash table's growth makes memory a step function of the voxel size: correct the
      // size until the bytes agree within 10% (at most three passes).
      Progress bar("voxels at equal memory", 3);
      double s_try = s_eq;
      illum::VoxelVolume eq = build(s_try);
      for (int pass = 1; pass < 3; ++pass) {
        bar.Draw(pass);
        const double ratio = static_cast<double>(eq.MemoryBytes()) / model_bytes;
        if (std::abs(ratio - 1) < 0.1) break;
        s_try *= std::pow(ratio, 1.0 / k);
        eq = build(s_try);
      }
      bar.Draw(3);
      voxels.push_back(std::move(eq));
      voxel_names.push_back("voxels_equal_memory");
    }
  }
  const auto field = runs[0].learner->Snapshot();

  // ---- Estimates per view ----
  json report;
  report["dataset"] = fs::weakly_canonical(fs::absolute(root)).string();
  report["tracker"] = opt.tracker;
  report["frames"] = {
      {"total", ds.frames.size()}, {"learned", frames_learned}, {"lost", frames_lost}};
  json view_json = json::array();
  std::vector<double> est_psnr;
  std::map<std::string, std::vector<double>> baseline_psnr;
  {
    Progress bar("estimates", views.size());
    for (size_t i = 0; i < views.size(); ++i) {
      const View& v = views[i];
      const cv::Mat est = eval::RenderEstimate(room, rays, v.world_from_camera, *field);
      io::WriteImage((out / (v.name + "_estimate.exr")).string(), est);
      const eval::EstimateScore s = eval::ScoreEstimate(est, v.truth_linear);
      est_psnr.push_back(s.psnr);
      json vj = {{"name", v.name},
                 {"estimate", {{"rmse", s.rmse}, {"psnr", s.psnr}, {"coverage", s.coverage}}}};
      cv::imwrite((out / (v.name + "_estimate.png")).string(), Display(est, lin));
      cv::imwrite((out / (v.name + "_truth.png")).string(), Display(v.truth_linear, lin));
      cv::imwrite((out / (v.name + "_error.png")).string(),
                  eval::ErrorHeatMap(est, v.truth_linear, 0.1));
      json bj = json::object();
      for (size_t r = 1; r < runs.size(); ++r) {
        const auto sc = eval::ScoreEstimate(
            eval::RenderEstimate(room, rays, v.world_from_camera, *runs[r].learner->Snapshot()),
            v.truth_linear);
        bj[runs[r].name] = {{"psnr", sc.psnr}, {"coverage", sc.coverage}, {"rmse", sc.rmse}};
        baseline_psnr[runs[r].name].push_back(sc.psnr);
      }
      for (size_t q = 0; q < voxels.size(); ++q) {
        const illum::VoxelVolume& vox = voxels[q];
        const std::string& name = voxel_names[q];
        const auto sc = eval::ScoreEstimate(
            eval::RenderEstimate(room, rays, v.world_from_camera, vox), v.truth_linear);
        bj[name] = {{"psnr", sc.psnr}, {"coverage", sc.coverage}, {"rmse", sc.rmse}};
        baseline_psnr[name].push_back(sc.psnr);
      }
      vj["estimate_baselines"] = bj;
      view_json.push_back(vj);
      bar.Draw(i + 1);
    }
  }

  // ---- AR ----
  std::vector<double> ar_changed, ar_all, render_ms, bg_changed, bg_all, env_changed, env_all;
  json spp_curve = json::array();
  json hdr_json;
  size_t env_bytes = 0;
  if (has_objects) {
    const auto objects = render::LoadVirtualScene((root / "virtual" / "objects.json").string());
    render::ArRendererParams ap;
    ap.render.spp = opt.spp;
    ap.denoise = opt.denoise;
    ap.temporal = false;  // the views are unrelated
    render::ArRenderer ar(room_mesh, ap);
    ar.Place(objects);
    // The environment-map baseline: the field seen from one point.
    Eigen::AlignedBox3f room_box;
    room_box.setEmpty();
    for (const auto& p : room_mesh->vertices) room_box.extend(p);
    std::optional<render::EnvironmentMap> env;
    render::HdrCompensation env_hdr;
    Progress bar("AR composites", views.size() * 3);
    size_t done = 0;
    for (size_t i = 0; i < views.size(); ++i) {
      View& v = views[i];
      // Warm once (the HDR fit happens on the first view), then time the frame itself.
      render::ArFrame f = ar.Render(v.real_bgr8, calib, v.world_from_camera, field, i);
      if (f.fitted && ar.fit()) {
        const auto& h = *ar.fit();
        hdr_json = {{"rho", {h.rho.x(), h.rho.y(), h.rho.z()}},
                    {"alpha_loss", h.alpha_loss},
                    {"alpha_identified", h.alpha_identified},
                    {"saturated_models", h.saturated_models},
                    {"pixels", h.observations},
                    {"ms", f.fit_ms}};  // gathering the n_t rays per pixel, and Ceres
        f = ar.Render(v.real_bgr8, calib, v.world_from_camera, field, i);
      }
      render_ms.push_back(f.total_ms);
      bar.Draw(++done);
      cv::imwrite((out / (v.name + "_ar.png")).string(), f.composite_bgr8);
      cv::imwrite((out / (v.name + "_ar_reference.png")).string(), v.ar_bgr8);
      const eval::ArScore s = eval::ScoreAr(f.composite_bgr8, v.ar_bgr8, v.real_bgr8);
      ar_changed.push_back(s.psnr_changed);
      ar_all.push_back(s.psnr_all);
      const eval::ArScore bg = eval::ScoreAr(v.real_bgr8, v.ar_bgr8, v.real_bgr8);
      bg_changed.push_back(bg.psnr_changed);
      bg_all.push_back(bg.psnr_all);
      bar.Draw(++done);
      // One capture serves every view; again only if the HDR compensation changed (a fit that
      // found no local pixel on the first view ran on a later one).
      const render::HdrCompensation hdr = ar.hdr();
      if (!env || hdr.enabled != env_hdr.enabled || hdr.alpha_loss != env_hdr.alpha_loss) {
        const Eigen::Vector3f centre =
            opt.envmap_at == "objects" ? ar.scene()->local_box().center() : room_box.center();
        env = render::EnvironmentMap::Capture(room, render::FieldRadiance(field, hdr), centre, 512);
        env_hdr = hdr;
        env_bytes = env->MemoryBytes();
      }
      const render::ArFrame fe =
          ar.Render(v.real_bgr8, calib, v.world_from_camera, field, i, &*env);
      cv::imwrite((out / (v.name + "_ar_envmap.png")).string(), fe.composite_bgr8);
      const eval::ArScore es = eval::ScoreAr(fe.composite_bgr8, v.ar_bgr8, v.real_bgr8);
      env_changed.push_back(es.psnr_changed);
      env_all.push_back(es.psnr_all);
      bar.Draw(++done);
      view_json[i]["ar"] = {{"psnr_all", s.psnr_all},
                            {"psnr_changed", s.psnr_changed},
                            {"changed_pixels", s.changed_pixels},
                            {"ms", f.total_ms},
                            {"render_ms", f.render_ms},
                            {"denoise_ms", f.denoise_ms},
                            {"pixels_traced", f.diff.stats.pixels_traced},
                            {"rays", f.diff.stats.rays},
                            {"missing_queries", f.diff.stats.missing_queries}};
      view_json[i]["ar_baselines"] = {
          {"background", {{"psnr_all", bg.psnr_all}, {"psnr_changed", bg.psnr_changed}}},
          {"environment_map", {{"psnr_all", es.psnr_all}, {"psnr_changed", es.psnr_changed}}}};
    }
    // Error against render time on the first view: one render per spp, filtered afterwards.
    const View& v0 = views[0];
    std::vector<int> spps;
    for (int s = 1; s <= opt.max_spp_curve; s *= 2) spps.push_back(s);
    Progress sbar("error vs render time", spps.size());
    for (size_t k = 0; k < spps.size(); ++k) {
      for (bool dn : {false, true}) {
        render::ArRendererParams p = ap;
        p.render.spp = spps[k];
        p.denoise = dn;
        p.rho_fixed = ar.fit() ? std::optional<Eigen::Vector3f>(ar.fit()->rho) : std::nullopt;
        render::ArRenderer r(room_mesh, p);
        r.Place(objects);
        // Same fitted HDR compensation as above: skip the fit by fixing rho; alpha from `ar`.
        const render::FieldRadiance distant(field, ar.hdr());
        const render::ArFrame f =
            r.Render(v0.real_bgr8, calib, v0.world_from_camera, field, 0, &distant);
        const eval::ArScore s = eval::ScoreAr(f.composite_bgr8, v0.ar_bgr8, v0.real_bgr8);
        spp_curve.push_back({{"spp", spps[k]},
                             {"denoise", dn},
                             {"ms", f.total_ms - f.fit_ms},
                             {"psnr_changed", s.psnr_changed},
                             {"psnr_all", s.psnr_all}});
      }
      sbar.Draw(k + 1);
    }
  }

  // ---- Report ----
  const auto& main = runs[0];
  report["learning"] = {{"ms_per_frame_median", Percentile(main.ms, 0.5)},
                        {"ms_per_frame_p90", Percentile(main.ms, 0.9)},
                        {"models", main.learner->models()},
                        {"model_bytes", main.learner->MemoryBytes()},
                        {"pixel_stride", opt.pixel_stride},
                        {"curve", main.curve},
                        {"memory_curve", memory_curve}};
  report["estimate"] = {{"psnr_mean", Mean(est_psnr)}};
  report["views"] = view_json;
  if (has_objects) {
    report["render"] = {{"ms_per_frame_median", Percentile(render_ms, 0.5)},
                        {"ms_per_frame_p90", Percentile(render_ms, 0.9)},
                        {"spp", opt.spp},
                        {"denoise", opt.denoise},
                        {"spp_curve", spp_curve}};
    report["ar"] = {{"psnr_changed_mean", Mean(ar_changed)}, {"psnr_all_mean", Mean(ar_all)}};
    report["hdr"] = hdr_json;
  }
  json baselines = json::array();
  for (size_t r = 1; r < runs.size(); ++r) {
    baselines.push_back({{"name", runs[r].name},
                         {"kind", "estimate"},
                         {"psnr_mean", Mean(baseline_psnr[runs[r].name])},
                         {"bytes", runs[r].learner->MemoryBytes()},
                         {"ms_per_frame_median", Percentile(runs[r].ms, 0.5)},
                         {"curve", runs[r].curve}});
  }
  for (size_t q = 0; q < voxels.size(); ++q) {
    const illum::VoxelVolume& vox = voxels[q];
    const std::string& name = voxel_names[q];
    baselines.push_back({{"name", name},
                         {"kind", "estimate"},
                         {"voxel_m", vox.voxel_m()},
                         {"psnr_mean", Mean(baseline_psnr[name])},
                         {"bytes", vox.MemoryBytes()},
                         {"ms_per_frame_median", Percentile(voxel_ms, 0.5)}});
  }
  if (has_objects) {
    baselines.push_back({{"name", "background"},
                         {"kind", "ar"},
                         {"psnr_mean", Mean(bg_changed)},
                         {"psnr_changed_mean", Mean(bg_changed)},
                         {"psnr_all_mean", Mean(bg_all)},
                         {"bytes", 0},
                         {"ms_per_frame_median", 0.0}});
    baselines.push_back({{"name", "environment_map"},
                         {"kind", "ar"},
                         {"capture_point", opt.envmap_at},
                         {"psnr_mean", Mean(env_changed)},
                         {"psnr_changed_mean", Mean(env_changed)},
                         {"psnr_all_mean", Mean(env_all)},
                         {"bytes", env_bytes},
                         {"ms_per_frame_median", Percentile(render_ms, 0.5)}});
  }
  report["baselines"] = baselines;
  std::ofstream(out / "report.json") << report.dump(2) << "\n";

  // Plot data and the HTML page.
  {
    std::ofstream d(out / "learning_curve.dat");
    for (const auto& r : runs) {
      d << "# " << r.name << "\n";
      for (const auto& c : r.curve)
        d << c["cumulative_s"] << " " << c["psnr_mean"] << " " << c["frames"] << "\n";
      d << "\n\n";
    }
    std::ofstream vx(out / "voxels.dat");
    for (const auto& b : baselines) {
      if (b.contains("voxel_m"))
        vx << b["bytes"].get<double>() / 1e6 << " " << b["psnr_mean"] << " " << b["name"] << "\n";
    }
    std::ofstream m(out / "memory.dat");
    for (const auto& c : memory_curve)
      m << c["frames"] << " " << c["model_bytes"].get<double>() / 1e6 << "\n";
    std::ofstream s(out / "render_curve.dat");
    for (bool dn : {false, true}) {
      s << "# denoise " << dn << "\n";
      for (const auto& c : spp_curve) {
        if (c["denoise"].get<bool>() == dn)
          s << c["ms"] << " " << c["psnr_changed"] << " " << c["spp"] << "\n";
      }
      s << "\n\n";
    }
  }
  std::string gp =
      "set terminal pngcairo size 640,420 noenhanced\nset grid\n"
      "set output 'plot_learning.png'\nset title 'Estimate error against cumulative learning "
      "time'\n"
      "set xlabel 'cumulative learning time (s)'\nset ylabel 'PSNR (dB), eval views'\n"
      "plot 'learning_curve.dat' index 0 with linespoints title 'adaptive bandwidth'";
  if (runs.size() > 1) gp += ", '' index 1 with linespoints title 'constant bandwidth'";
  gp +=
      "\nset output 'plot_voxels.png'\nset key bottom right\nset title 'Accuracy against "
      "memory'\nset xlabel 'memory "
      "(MB)'\n"
      "set logscale x\nplot 'voxels.dat' using 1:2:3 with labels point pt 7 offset 0,1 title "
      "'voxel volumes', "
      "'-' using 1:2 with points pt 5 ps 2 title 'local linear models'\n" +
      std::to_string(main.learner->MemoryBytes() / 1e6) + " " + std::to_string(Mean(est_psnr)) +
      "\ne\nunset logscale x\nset key top right\n"
      "set output 'plot_memory.png'\nset title 'Model memory against frames'\nset xlabel 'frames "
      "learned'\n"
      "set ylabel 'memory (MB)'\nplot 'memory.dat' with lines lw 2 title 'local linear models'\n";
  if (has_objects) {
    gp += "set output 'plot_render.png'\nset title 'AR error against render time (spp 1 to " +
          std::to_string(opt.max_spp_curve) +
          ")'\nset xlabel 'ms per frame'\nset ylabel 'PSNR over changed pixels (dB)'\nset logscale "
          "x\n"
          "plot 'render_curve.dat' index 0 using 1:2:3 with linespoints title 'no denoiser', "
          "'' index 1 using 1:2:3 with linespoints title 'denoiser'\n";
  }
  WriteGnuplot(out, gp);
  {
    std::ofstream h(out / "report.html");
    auto fmt = [](double x) {
      char b[32];
      std::snprintf(b, sizeof b, "%.2f", x);
      return std::string(b);
    };
    h << "<!doctype html><html><head><meta charset='utf-8'><title>relume evaluation</title>"
         "<style>body{font-family:sans-serif;margin:20px}img{width:19%;margin:1px}"
         "td,th{padding:3px 8px;border-bottom:1px solid #ddd}table{border-collapse:collapse}"
         ".plots img{width:48%}</style></head><body>\n";
    h << "<h1>relume evaluation</h1><p>Dataset <code>" << report["dataset"].get<std::string>()
      << "</code>, " << frames_learned << " frames learned (" << frames_lost << " lost), tracker "
      << opt.tracker << ".</p>\n<h2>Summary</h2><table><tr><th>figure</th><th>value</th></tr>";
    h << "<tr><td>learning ms/frame (median, p90)</td><td>" << fmt(Percentile(main.ms, 0.5)) << ", "
      << fmt(Percentile(main.ms, 0.9)) << "</td></tr>";
    h << "<tr><td>models, memory</td><td>" << main.learner->models() << ", "
      << fmt(main.learner->MemoryBytes() / 1e6) << " MB</td></tr>";
    h << "<tr><td>estimate PSNR (mean over views)</td><td>" << fmt(Mean(est_psnr))
      << " dB</td></tr>";
    if (has_objects) {
      h << "<tr><td>AR PSNR changed / all (mean)</td><td>" << fmt(Mean(ar_changed)) << " / "
        << fmt(Mean(ar_all)) << " dB</td></tr>";
      h << "<tr><td>AR ms/frame (" << opt.spp << " spp, denoiser " << (opt.denoise ? "on" : "off")
        << ")</td><td>" << fmt(Percentile(render_ms, 0.5)) << "</td></tr>";
    }
    h << "</table>\n<h2>Baselines</h2><table><tr><th>name</th><th>kind</th><th>PSNR dB</th>"
         "<th>MB</th><th>ms/frame</th></tr>";
    for (const auto& b : baselines) {
      h << "<tr><td>" << b["name"].get<std::string>() << "</td><td>" << b["kind"].get<std::string>()
        << "</td><td>" << fmt(b["psnr_mean"].get<double>()) << "</td><td>"
        << fmt(b["bytes"].get<double>() / 1e6) << "</td><td>"
        << fmt(b["ms_per_frame_median"].get<double>()) << "</td></tr>";
    }
    h << "</table><p>Estimate baselines: PSNR of the Eq. 4 estimate. AR baselines: PSNR over "
         "the changed pixels.</p>\n<h2>Plots</h2><div class='plots'>"
         "<img src='plot_learning.png' alt='error against learning time'>"
         "<img src='plot_voxels.png' alt='accuracy against memory'>"
         "<img src='plot_memory.png' alt='memory against frames'>";
    if (has_objects) h << "<img src='plot_render.png' alt='error against render time'>";
    h << "</div>\n<h2>Views</h2><p>estimate, ground truth, error (0 to 0.1, black: saturated, "
         "grey: no estimate), AR composite, AR reference</p>\n";
    for (size_t i = 0; i < views.size(); ++i) {
      const std::string& n = views[i].name;
      h << "<h3>" << n << ": estimate " << fmt(est_psnr[i]) << " dB";
      if (has_objects) h << ", AR changed " << fmt(ar_changed[i]) << " dB";
      h << "</h3><div><img src='" << n << "_estimate.png'><img src='" << n
        << "_truth.png'><img src='" << n << "_error.png'>";
      if (has_objects)
        h << "<img src='" << n << "_ar.png'><img src='" << n << "_ar_reference.png'>";
      h << "</div>\n";
    }
    h << "</body></html>\n";
  }
  std::cout << "relume evaluate: " << frames_learned << " frames; learning "
            << Percentile(main.ms, 0.5) << " ms/frame median; estimate PSNR " << Mean(est_psnr)
            << " dB";
  if (has_objects) {
    std::cout << "; AR PSNR changed " << Mean(ar_changed) << " dB (background " << Mean(bg_changed)
              << ", environment map " << Mean(env_changed) << "), " << Percentile(render_ms, 0.5)
              << " ms/frame";
  }
  std::cout << "\n  report: " << (out / "report.html").string() << "\n";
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
  } catch (const std::exception& e) {
    std::cerr << "relume evaluate: error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace relume::cli
