#pragma once
// The evaluation report (relume evaluate): what each scoring node gathered about one estimator or
// one AR renderer becomes a section; the sections together become report.json, and WriteReport
// draws the plots (gnuplot) and report.html beside it.
//
// report.json:
//   dataset, tracker, frames {total, learned, lost}
//   learning  {ms_per_frame_median, ms_per_frame_p90, models, model_bytes, curve, memory_curve}:
//             the main estimator; curve points {frames, cumulative_s, psnr_mean, coverage_mean,
//             models, bytes} only where some view is covered
//   estimate  {psnr_mean, psnr_aligned_mean, reference_noise_psnr_mean}
//   views     per view: estimate {rmse, psnr, psnr_aligned, aligned_gain_rgb, coverage,
//             reference_noise_psnr (about what an exact estimate would read against the view's
//             noisy truth, lib/eval/reference_noise.h)}, estimate_baselines {name: ...},
//             ar {psnr_all, psnr_changed, changed_pixels, ms, ...}, ar_baselines {name: ...}
//   render    {ms_per_frame_median, ms_per_frame_p90, first_frame_ms, spp, denoise, spp_curve}
//             (with AR); spp_curve points {spp, denoise, ms, psnr_changed, psnr_all} are the
//             sweep renderers' means over the views
//   ar        {psnr_changed_mean, psnr_all_mean, shadow_rays}; hdr (the fit, when there are no
//             emitters); emitters (EmittersJson, when some saturated); ar_left_out (no AR);
//             rig (the rig fit, when one ran)
//   baselines [{name, kind (estimate | ar), psnr_mean, bytes, ms_per_frame_median, ...}]
// Timings are ray-cast plus update per learned frame for estimators, and the AR renderer's own
// frame time (HDR fit excluded) for renderers, over every frame (the first also as
// first_frame_ms).

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lib/core/emitter.h"
#include "lib/eval/scoring.h"
#include "lib/render/hdr_fit.h"

namespace relume::eval {

struct CurvePoint {
  size_t frames = 0;  // learned so far
  double cumulative_s = 0;
  double psnr_mean = 0;  // over the views with some coverage
  double coverage_mean = 0;
  size_t models = 0, bytes = 0;
};

// What an estimate scorer gathered about one estimator over a run.
struct EstimateRun {
  std::string name;
  std::string role = "main";      // "main" (the method) or "baseline"
  std::optional<double> voxel_m;  // voxel volumes: their voxel size
  // A point of an accuracy-against-memory curve: its learner family and budget ('' = none).
  std::string series;
  double memory_budget_mb = 0;
  std::vector<std::string> views;           // names, in views.json order
  std::vector<EstimateScore> final_scores;  // per view, of the last field
  // Per view, the gain its last estimate was predicted at (view_gain.h), and where it came from:
  // "stamp", "mean" (of the learned frames) or "none".
  std::vector<std::array<double, 3>> view_gain_rgb;
  std::string view_gain_from = "none";
  // Per view, about what an exact estimate would read against its noisy truth
  // (reference_noise.h); empty: not measured.
  std::vector<double> reference_noise_psnr;
  std::vector<CurvePoint> curve;   // at each field the estimator published
  std::vector<CurvePoint> memory;  // at each learned frame (psnr unset)
  size_t frames_total = 0, frames_learned = 0;
  std::vector<double> ms;                     // ray-cast + update, per learned frame
  std::vector<double> raycast_ms, update_ms;  // its two parts
  std::vector<double> feedback_ms;            // the feedback and confidence images, when made
  // The photometric gains frames were divided by: [seq, R, G, B, 1 if fitted to that frame or 0
  // if held from the last], for every frame divided by a gain other than 1.
  std::vector<std::array<double, 5>> gains;
  size_t models = 0, bytes = 0;
  size_t peak_bytes = 0;  // the most the estimator held at any time (what a budget bounds)
};

struct ArViewResult {
  std::string name;
  bool first = false;  // the first frame its renderer rendered
  ArScore score;
  double ms = 0, render_ms = 0, denoise_ms = 0;
  uint64_t pixels_traced = 0, rays = 0, missing_queries = 0;
};

// What an AR scorer gathered about one renderer (or the background alone) over the eval views.
struct ArRun {
  std::string name;
  std::string role = "main";  // "main", "baseline" or "sweep" (the error-against-time curve)
  std::vector<ArViewResult> views;
  int spp = 0;
  bool denoise = false;
  std::optional<nlohmann::json> hdr;       // HdrFitJson of the renderer's fit
  std::optional<nlohmann::json> emitters;  // EmittersJson of what lit its frames
  uint64_t shadow_rays = 0;                // over all its frames
  size_t bytes = 0;                        // what the renderer holds besides the field (envmap)
  std::string note;                        // e.g. the environment map's capture point
};

nlohmann::json ToSection(const EstimateRun& run);
nlohmann::json ToSection(const ArRun& run);

// The fit as it is reported everywhere (report.json, ar_summary.json).
nlohmann::json HdrFitJson(const render::HdrFitResult& fit);
// The emitters, likewise: {fit_ms, points, median_rho, emitters: [{area_m2, centroid_m,
// normal, radiance_rgb, radiance_lower_rgb, identified, relative_uncertainty,
// max_irradiance_share, saturated_models, triangles, why}]}.
nlohmann::json EmittersJson(const core::EmitterSet& set);

// The report from every section; `info` carries dataset, tracker and pixel_stride, and
// ar_left_out when the sequence has no AR part. Throws std::invalid_argument without exactly one
// main estimate section, or with AR sections but no main one.
nlohmann::json AssembleReport(const std::vector<nlohmann::json>& sections,
                              const nlohmann::json& info);

// Writes report.json, the plots' data and script (gnuplot draws them; without gnuplot the report
// says so and has no plots) and report.html into out_dir.
void WriteReport(const nlohmann::json& report, const std::string& out_dir);

}  // namespace relume::eval
