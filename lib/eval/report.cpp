#include "lib/eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <tuple>

#include "lib/core/stats.h"

namespace relume::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// JSON has no NaN: a figure that does not exist is null.
json Num(double x) {
  return std::isfinite(x) ? json(x) : json(nullptr);
}

double Get(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : NAN;
}

// The mean over the finite values; NaN when there is none.
double FiniteMean(const std::vector<double>& v) {
  std::vector<double> f;
  for (double x : v) {
    if (std::isfinite(x)) f.push_back(x);
  }
  return f.empty() ? NAN : core::Mean(f);
}

json PointJson(const CurvePoint& p, bool with_psnr) {
  json j = {{"frames", p.frames}, {"models", p.models}, {"bytes", p.bytes}};
  if (with_psnr) {
    j["cumulative_s"] = p.cumulative_s;
    j["psnr_mean"] = Num(p.psnr_mean);
    j["coverage_mean"] = p.coverage_mean;
  }
  return j;
}

std::string Fmt(double x) {
  if (!std::isfinite(x)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", x);
  return b;
}

const json* Find(const std::vector<json>& sections, const std::string& kind,
                 const std::string& role) {
  for (const json& s : sections) {
    if (s["kind"] == kind && s["role"] == role) return &s;
  }
  return nullptr;
}

}  // namespace

json ToSection(const EstimateRun& run) {
  json views = json::array();
  std::vector<double> psnr, psnr_aligned, noise_psnr;
  for (size_t k = 0; k < run.final_scores.size(); ++k) {
    const EstimateScore& s = run.final_scores[k];
    const double noise =
        k < run.reference_noise_psnr.size() ? run.reference_noise_psnr[k] : double{NAN};
    views.push_back(
        {{"name", k < run.views.size() ? run.views[k] : std::to_string(k)},
         {"rmse", Num(s.rmse)},
         {"psnr", Num(s.psnr)},
         {"psnr_aligned", Num(s.psnr_aligned)},
         {"aligned_gain_rgb", s.aligned_gain_rgb},
         {"view_gain_rgb",
          k < run.view_gain_rgb.size() ? run.view_gain_rgb[k] : std::array<double, 3>{1, 1, 1}},
         {"coverage", s.coverage},
         {"reference_noise_psnr", Num(noise)}});
    psnr.push_back(s.psnr);
    psnr_aligned.push_back(s.psnr_aligned);
    noise_psnr.push_back(noise);
  }
  json gains = json::array();
  for (const auto& g : run.gains) gains.push_back(g);
  json curve = json::array(), memory = json::array();
  size_t uncovered = 0;
  for (const CurvePoint& p : run.curve) {
    // A point where no view is covered yet has no error to plot (it once read 240 dB).
    if (std::isfinite(p.psnr_mean)) {
      curve.push_back(PointJson(p, true));
    } else {
      ++uncovered;
    }
  }
  for (const CurvePoint& p : run.memory) memory.push_back(PointJson(p, false));
  json j = {{"kind", "estimate"},
            {"role", run.role},
            {"name", run.name},
            {"views", views},
            {"psnr_mean", Num(FiniteMean(psnr))},
            {"psnr_aligned_mean", Num(FiniteMean(psnr_aligned))},
            {"reference_noise_psnr_mean", Num(FiniteMean(noise_psnr))},
            {"frame_gains", gains},
            {"view_gain_from", run.view_gain_from},
            {"frames",
             {{"total", run.frames_total},
              {"learned", run.frames_learned},
              {"lost", run.frames_total - run.frames_learned}}},
            {"ms_per_frame_median", core::Percentile(run.ms, 0.5)},
            {"ms_per_frame_p90", core::Percentile(run.ms, 0.9)},
            {"raycast_ms_median", core::Percentile(run.raycast_ms, 0.5)},
            {"update_ms_median", core::Percentile(run.update_ms, 0.5)},
            {"feedback_ms_median",
             Num(run.feedback_ms.empty() ? NAN : core::Percentile(run.feedback_ms, 0.5))},
            {"models", run.models},
            {"bytes", run.bytes},
            {"curve", curve},
            {"curve_points_without_coverage", uncovered},
            {"memory_curve", memory}};
  if (run.voxel_m) j["voxel_m"] = *run.voxel_m;
  if (!run.series.empty()) {
    size_t peak = std::max(run.bytes, run.peak_bytes);
    for (const CurvePoint& p : run.memory) peak = std::max(peak, p.bytes);
    j["series"] = run.series;
    j["memory_budget_mb"] = run.memory_budget_mb;
    j["peak_bytes"] = peak;
  }
  return j;
}

json ToSection(const ArRun& run) {
  json views = json::array();
  std::vector<double> changed, all, ms;
  // Every frame counts: a renderer prepares its buffers before its first frame
  // (ArRenderer::Prepare), so that frame is one like the others, and is also given apart.
  double first_ms = NAN;
  for (const ArViewResult& v : run.views) {
    views.push_back({{"name", v.name},
                     {"psnr_all", Num(v.score.psnr_all)},
                     {"psnr_changed", Num(v.score.psnr_changed)},
                     {"changed_pixels", v.score.changed_pixels},
                     {"ms", v.ms},
                     {"render_ms", v.render_ms},
                     {"denoise_ms", v.denoise_ms},
                     {"pixels_traced", v.pixels_traced},
                     {"rays", v.rays},
                     {"missing_queries", v.missing_queries}});
    changed.push_back(v.score.psnr_changed);
    all.push_back(v.score.psnr_all);
    if (v.first) first_ms = v.ms;
    ms.push_back(v.ms);
  }
  json j = {{"kind", "ar"},
            {"role", run.role},
            {"name", run.name},
            {"views", views},
            {"psnr_changed_mean", Num(FiniteMean(changed))},
            {"psnr_all_mean", Num(FiniteMean(all))},
            {"ms_per_frame_median", core::Percentile(ms, 0.5)},
            {"ms_per_frame_p90", core::Percentile(ms, 0.9)},
            {"first_frame_ms", Num(first_ms)},
            {"spp", run.spp},
            {"denoise", run.denoise},
            {"bytes", run.bytes}};
  if (run.hdr) j["hdr"] = *run.hdr;
  if (run.emitters) j["emitters"] = *run.emitters;
  j["shadow_rays"] = run.shadow_rays;
  if (!run.note.empty()) j["note"] = run.note;
  return j;
}

json HdrFitJson(const render::HdrFitResult& f) {
  return {{"rho", {f.rho.x(), f.rho.y(), f.rho.z()}},
          {"alpha_loss", f.alpha_loss},
          {"alpha_identified", f.alpha_identified},
          {"saturated_models", f.saturated_models},
          {"pixels", f.observations},
          {"ms", f.ms}};
}

json EmittersJson(const core::EmitterSet& set) {
  auto v3 = [](const Eigen::Vector3f& v) {
    return json::array({Num(v.x()), Num(v.y()), Num(v.z())});
  };
  json list = json::array();
  for (const core::Emitter& e : set.emitters) {
    list.push_back({{"area_m2", e.area_m2},
                    {"centroid_m", v3(e.centroid_world)},
                    {"normal", v3(e.normal_world)},
                    {"radiance_rgb", v3(e.radiance_rgb)},
                    {"radiance_lower_rgb", v3(e.radiance_lower_rgb)},
                    {"identified", e.identified},
                    {"relative_uncertainty", Num(e.relative_uncertainty)},
                    {"max_irradiance_share", e.max_irradiance_share},
                    {"saturated_models", e.saturated_models},
                    {"triangles", e.triangles.size()},
                    {"why", e.why}});
  }
  return {{"fit_ms", set.fit_ms},
          {"points", set.points},
          {"median_rho", v3(set.median_rho)},
          {"rms_relative_residual", set.rms_relative_residual},
          {"unseen_share", set.unseen_share},
          {"unseen_scale_rgb", v3(set.unseen_scale_rgb)},
          {"unexplained_light", set.unexplained_light},
          {"unexplained_points", set.unexplained_points},
          {"unexplained_centroid_m", v3(set.unexplained_centroid_world)},
          {"emitters", list}};
}

json AssembleReport(const std::vector<json>& unordered, const json& info) {
  // Sections arrive as their scorers finish: order them so that the report does not depend on it.
  std::vector<json> sections = unordered;
  auto rank = [](const json& s) {
    const std::string role = s.value("role", std::string());
    return std::make_tuple(s.value("kind", std::string()) == "estimate" ? 0 : 1,
                           role == "main"       ? 0
                           : role == "baseline" ? 1
                                                : 2,
                           s.contains("voxel_m") ? s["voxel_m"].get<double>() : -1.0,
                           s.value("spp", 0), s.value("denoise", false),
                           s.value("name", std::string()));
  };
  std::stable_sort(sections.begin(), sections.end(),
                   [&](const json& a, const json& b) { return rank(a) < rank(b); });
  const json* main = nullptr;
  for (const json& s : sections) {
    if (s["kind"] != "estimate" || s["role"] != "main") continue;
    if (main) throw std::invalid_argument("report: more than one main estimate section");
    main = &s;
  }
  if (!main) throw std::invalid_argument("report: no main estimate section");
  json r = info;
  r["frames"] = (*main)["frames"];
  r["learning"] = {{"name", (*main)["name"]},
                   {"ms_per_frame_median", (*main)["ms_per_frame_median"]},
                   {"ms_per_frame_p90", (*main)["ms_per_frame_p90"]},
                   {"raycast_ms_median", (*main)["raycast_ms_median"]},
                   {"update_ms_median", (*main)["update_ms_median"]},
                   {"feedback_ms_median", main->value("feedback_ms_median", json())},
                   {"models", (*main)["models"]},
                   {"model_bytes", (*main)["bytes"]},
                   {"curve", (*main)["curve"]},
                   {"memory_curve", (*main)["memory_curve"]},
                   {"frame_gains", main->value("frame_gains", json::array())},
                   {"view_gain_from", main->value("view_gain_from", json("none"))}};
  r["estimate"] = {{"psnr_mean", (*main)["psnr_mean"]},
                   {"psnr_aligned_mean", main->value("psnr_aligned_mean", json())},
                   {"reference_noise_psnr_mean", main->value("reference_noise_psnr_mean", json())}};

  json views = json::array();
  for (const json& v : (*main)["views"]) {
    views.push_back({{"name", v["name"]},
                     {"estimate",
                      {{"rmse", v["rmse"]},
                       {"psnr", v["psnr"]},
                       {"psnr_aligned", v.value("psnr_aligned", json())},
                       {"aligned_gain_rgb", v.value("aligned_gain_rgb", json())},
                       {"view_gain_rgb", v.value("view_gain_rgb", json())},
                       {"coverage", v["coverage"]},
                       {"reference_noise_psnr", v.value("reference_noise_psnr", json())}}},
                     {"estimate_baselines", json::object()}});
  }
  auto view_of = [&](const json& name) -> json* {
    for (json& v : views) {
      if (v["name"] == name) return &v;
    }
    return nullptr;
  };
  json baselines = json::array();
  for (const json& s : sections) {
    if (s["kind"] != "estimate" || s["role"] != "baseline") continue;
    for (const json& v : s["views"]) {
      if (json* out = view_of(v["name"])) {
        (*out)["estimate_baselines"][s["name"].get<std::string>()] = {
            {"psnr", v["psnr"]}, {"coverage", v["coverage"]}, {"rmse", v["rmse"]}};
      }
    }
    json b = {{"name", s["name"]},
              {"kind", "estimate"},
              {"psnr_mean", s["psnr_mean"]},
              {"bytes", s["bytes"]},
              {"ms_per_frame_median", s["ms_per_frame_median"]}};
    if (s.contains("series")) {
      for (const char* k : {"series", "memory_budget_mb", "peak_bytes"}) b[k] = s[k];
    }
    if (s.contains("voxel_m")) {
      b["voxel_m"] = s["voxel_m"];
    } else {
      b["curve"] = s["curve"];
    }
    baselines.push_back(b);
  }

  const json* ar = Find(sections, "ar", "main");
  bool any_ar = false;
  for (const json& s : sections) any_ar |= s["kind"] == "ar";
  if (any_ar && !ar) throw std::invalid_argument("report: AR sections but no main one");
  if (ar) {
    for (const json& v : (*ar)["views"]) {
      if (json* out = view_of(v["name"])) {
        (*out)["ar"] = v;
        (*out)["ar_baselines"] = json::object();
      }
    }
    json spp_curve = json::array();
    for (const json& s : sections) {
      if (s["kind"] != "ar" || &s == ar) continue;
      if (s["role"] == "sweep") {
        spp_curve.push_back({{"spp", s["spp"]},
                             {"denoise", s["denoise"]},
                             {"ms", s["ms_per_frame_median"]},
                             {"psnr_changed", s["psnr_changed_mean"]},
                             {"psnr_all", s["psnr_all_mean"]}});
        continue;
      }
      for (const json& v : s["views"]) {
        if (json* out = view_of(v["name"])) {
          (*out)["ar_baselines"][s["name"].get<std::string>()] = {
              {"psnr_all", v["psnr_all"]}, {"psnr_changed", v["psnr_changed"]}};
        }
      }
      json b = {{"name", s["name"]},
                {"kind", "ar"},
                {"psnr_mean", s["psnr_changed_mean"]},
                {"psnr_changed_mean", s["psnr_changed_mean"]},
                {"psnr_all_mean", s["psnr_all_mean"]},
                {"bytes", s["bytes"]},
                {"ms_per_frame_median", s["ms_per_frame_median"]}};
      if (s.contains("note")) b["note"] = s["note"];
      baselines.push_back(b);
    }
    std::sort(spp_curve.begin(), spp_curve.end(), [](const json& a, const json& b) {
      return std::make_pair(a["denoise"].get<bool>(), a["spp"].get<int>()) <
             std::make_pair(b["denoise"].get<bool>(), b["spp"].get<int>());
    });
    r["render"] = {{"ms_per_frame_median", (*ar)["ms_per_frame_median"]},
                   {"ms_per_frame_p90", (*ar)["ms_per_frame_p90"]},
                   {"first_frame_ms", (*ar)["first_frame_ms"]},
                   {"spp", (*ar)["spp"]},
                   {"denoise", (*ar)["denoise"]},
                   {"spp_curve", spp_curve}};
    r["ar"] = {{"psnr_changed_mean", (*ar)["psnr_changed_mean"]},
               {"psnr_all_mean", (*ar)["psnr_all_mean"]},
               {"shadow_rays", (*ar)["shadow_rays"]}};
    if (ar->contains("hdr")) r["hdr"] = (*ar)["hdr"];
    if (ar->contains("emitters")) r["emitters"] = (*ar)["emitters"];
  }
  r["views"] = views;
  r["baselines"] = baselines;
  return r;
}

namespace {

// The learner families swept over memory budgets, in the order the report lists them.
std::vector<std::string> MemorySeries(const json& r) {
  std::vector<std::string> names;
  for (const auto& b : r["baselines"]) {
    if (!b.contains("series")) continue;
    const std::string s = b["series"].get<std::string>();
    if (std::find(names.begin(), names.end(), s) == names.end()) names.push_back(s);
  }
  return names;
}

// One family's budgeted runs, by budget.
std::vector<const json*> SeriesRuns(const json& r, const std::string& series) {
  std::vector<const json*> runs;
  for (const auto& b : r["baselines"]) {
    if (b.value("series", std::string()) == series) runs.push_back(&b);
  }
  std::sort(runs.begin(), runs.end(), [](const json* a, const json* b) {
    return (*a)["memory_budget_mb"].get<double>() < (*b)["memory_budget_mb"].get<double>();
  });
  return runs;
}

void WriteData(const json& r, const fs::path& out) {
  std::ofstream d(out / "learning_curve.dat");
  auto curve = [&](const std::string& name, const json& c) {
    d << "# " << name << "\n";
    for (const auto& p : c)
      d << p["cumulative_s"] << " " << p["psnr_mean"] << " " << p["frames"] << "\n";
    d << "\n\n";
  };
  curve(r["learning"]["name"].get<std::string>(), r["learning"]["curve"]);
  for (const auto& b : r["baselines"]) {
    if (b.contains("curve")) curve(b["name"].get<std::string>(), b["curve"]);
  }
  std::ofstream vx(out / "voxels.dat");
  for (const auto& b : r["baselines"]) {
    if (b.contains("voxel_m") && b["psnr_mean"].is_number()) {
      vx << b["bytes"].get<double>() / 1e6 << " " << b["psnr_mean"] << " "
         << b["name"].get<std::string>() << "\n";
    }
  }
  std::ofstream bd(out / "budgets.dat");
  for (const std::string& series : MemorySeries(r)) {
    bd << "# " << series << "\n";
    for (const json* b : SeriesRuns(r, series)) {
      if (!(*b)["psnr_mean"].is_number()) continue;
      bd << (*b)["bytes"].get<double>() / 1e6 << " " << (*b)["psnr_mean"] << " "
         << (*b)["memory_budget_mb"].get<double>() << "MB\n";
    }
    bd << "\n\n";
  }
  std::ofstream m(out / "memory.dat");
  for (const auto& c : r["learning"]["memory_curve"]) {
    m << c["frames"] << " " << c["bytes"].get<double>() / 1e6 << "\n";
  }
  if (!r.contains("render")) return;
  std::ofstream s(out / "render_curve.dat");
  for (bool dn : {false, true}) {
    s << "# denoise " << dn << "\n";
    for (const auto& c : r["render"]["spp_curve"]) {
      if (c["denoise"].get<bool>() == dn && c["psnr_changed"].is_number()) {
        s << c["ms"] << " " << c["psnr_changed"] << " " << c["spp"] << "\n";
      }
    }
    s << "\n\n";
  }
}

// Keys sit below each plot, never on the data.
std::string GnuplotScript(const json& r) {
  std::string gp =
      "set terminal pngcairo size 640,480 noenhanced\nset grid\nset key below\n"
      "set output 'plot_learning.png'\n"
      "set title 'Estimate error against cumulative learning time'\n"
      "set xlabel 'cumulative learning time, ray-cast + update (s)'\n"
      "set ylabel 'PSNR (dB), eval views'\n"
      "plot 'learning_curve.dat' index 0 with linespoints title '" +
      r["learning"]["name"].get<std::string>() + "'";
  int index = 1;
  for (const auto& b : r["baselines"]) {
    if (!b.contains("curve")) continue;
    gp += ", '' index " + std::to_string(index++) + " with linespoints title '" +
          b["name"].get<std::string>() + "'";
  }
  char model_point[96];
  std::snprintf(model_point, sizeof model_point, "%.6f %.6f\n",
                r["learning"]["model_bytes"].get<double>() / 1e6, Get(r["estimate"], "psnr_mean"));
  gp +=
      "\nset output 'plot_voxels.png'\nset title 'Accuracy against memory'\n"
      "set xlabel 'memory (MB)'\nset logscale x\n"
      "plot 'voxels.dat' using 1:2:3 with labels point pt 7 offset 0,1 title 'voxel volumes', "
      "'-' using 1:2 with points pt 5 ps 2 title 'local linear models'";
  const std::vector<std::string> series = MemorySeries(r);
  for (size_t k = 0; k < series.size(); ++k) {
    const std::string i = std::to_string(k);
    gp += ", 'budgets.dat' index " + i + " using 1:2 with linespoints lw 2 title '" + series[k] +
          " under a memory budget', '' index " + i + " using 1:2:3 with labels offset 0," +
          (k == 0 ? "1" : "-1") + " notitle";
  }
  gp += "\n" + std::string(model_point) +
        "e\nunset logscale x\n"
        "set output 'plot_memory.png'\nset title 'Model memory against frames'\n"
        "set xlabel 'frames learned'\nset ylabel 'memory (MB)'\n"
        "plot 'memory.dat' with lines lw 2 title 'local linear models'\n";
  if (r.contains("render")) {
    gp +=
        "set output 'plot_render.png'\nset title 'AR error against render time'\n"
        "set xlabel 'ms per frame'\nset ylabel 'PSNR over changed pixels (dB)'\n"
        "set logscale x\n"
        "plot 'render_curve.dat' index 0 using 1:2:3 with linespoints title 'no denoiser', "
        "'' index 1 using 1:2:3 with linespoints title 'denoiser'\n";
  }
  return gp;
}

void RunGnuplot(const fs::path& out, const std::string& script) {
  std::ofstream(out / "plots.gp") << script;
  const std::string cmd = "cd '" + out.string() + "' && gnuplot plots.gp 2> gnuplot.log";
  if (std::system(cmd.c_str()) != 0) {
    std::cerr << "relume: report: warning: gnuplot failed or is missing (see "
              << (out / "gnuplot.log").string() << "); the report has no plots\n";
  }
}

void WriteEmittersHtml(const json& e, std::ostream& h) {
  auto v3 = [](const json& v) {
    std::string out;
    for (const auto& x : v)
      out += (out.empty() ? "" : ", ") + Fmt(x.is_number() ? x.get<double>() : NAN);
    return out;
  };
  h << "<h2>Emitters</h2><p>" << e["emitters"].size() << " found, fitted on " << e["points"]
    << " points in " << Fmt(Get(e, "fit_ms")) << " ms; median reflectance (" << v3(e["median_rho"])
    << ").";
  if (e.value("unexplained_light", false)) {
    h << " <b>Unexplained light:</b> " << e["unexplained_points"]
      << " points reflect more than the room and these emitters give them, around ("
      << v3(e["unexplained_centroid_m"]) << ") m: an emitter the camera has not seen.";
  }
  h << "</p><table><tr><th>centroid m</th><th>area m2</th><th>radiance RGB</th>"
       "<th>identified</th><th>uncertainty</th></tr>";
  for (const auto& em : e["emitters"]) {
    h << "<tr><td>" << v3(em["centroid_m"]) << "</td><td>" << Fmt(Get(em, "area_m2")) << "</td><td>"
      << v3(em["radiance_rgb"]) << "</td><td>"
      << (em["identified"].get<bool>() ? std::string("yes")
                                       : "no: " + em["why"].get<std::string>() + " (lower bound)")
      << "</td><td>" << Fmt(Get(em, "relative_uncertainty")) << "</td></tr>";
  }
  h << "</table>\n";
}

// Each family's estimate under each budget, with its memory at the end and at its peak, and the
// voxel volumes beside them (the same sequence, the same views).
void WriteBudgetsHtml(const json& r, std::ostream& h) {
  const std::vector<std::string> series = MemorySeries(r);
  if (series.empty()) return;
  std::vector<double> budgets;
  for (const auto& b : r["baselines"]) {
    if (!b.contains("series")) continue;
    const double mb = b["memory_budget_mb"].get<double>();
    if (std::find(budgets.begin(), budgets.end(), mb) == budgets.end()) budgets.push_back(mb);
  }
  std::sort(budgets.begin(), budgets.end());
  h << "<h2>Accuracy against memory budget</h2><table><tr><th>budget MB</th>";
  for (const std::string& s : series) h << "<th>" << s << " PSNR dB</th><th>MB (peak)</th>";
  h << "</tr>";
  for (double mb : budgets) {
    h << "<tr><td>" << Fmt(mb) << "</td>";
    for (const std::string& s : series) {
      const json* run = nullptr;
      for (const json* b : SeriesRuns(r, s)) {
        if ((*b)["memory_budget_mb"].get<double>() == mb) run = b;
      }
      if (!run) {
        h << "<td></td><td></td>";
        continue;
      }
      h << "<td>" << Fmt(Get(*run, "psnr_mean")) << "</td><td>" << Fmt(Get(*run, "bytes") / 1e6)
        << " (" << Fmt(Get(*run, "peak_bytes") / 1e6) << ")</td>";
    }
    h << "</tr>";
  }
  h << "</table><p>The voxel volumes of the same run are in the table above, and all of them in "
       "the accuracy-against-memory plot.</p>\n";
}

void WriteHtml(const json& r, const fs::path& out) {
  const bool has_ar = r.contains("ar");
  std::ofstream h(out / "report.html");
  h << "<!doctype html><html><head><meta charset='utf-8'><title>relume evaluation</title>"
       "<style>body{font-family:sans-serif;margin:20px}img{width:19%;margin:1px}"
       "td,th{padding:3px 8px;border-bottom:1px solid #ddd}table{border-collapse:collapse}"
       ".plots img{width:48%}</style></head><body>\n";
  const json& fr = r["frames"];
  h << "<h1>relume evaluation</h1><p>Dataset <code>" << r.value("dataset", std::string("?"))
    << "</code>, " << fr["learned"] << " frames learned (" << fr["lost"] << " lost), tracker "
    << r.value("tracker", std::string("?")) << ".</p>\n";
  if (r.contains("ar_left_out"))
    h << "<p>AR left out: " << r["ar_left_out"].get<std::string>() << "</p>\n";
  if (r.contains("rig")) h << "<p>Rig: " << r["rig"].get<std::string>() << "</p>\n";
  const json& l = r["learning"];
  h << "<h2>Summary</h2><table><tr><th>figure</th><th>value</th></tr>"
    << "<tr><td>learning ms/frame (median, p90)</td><td>" << Fmt(Get(l, "ms_per_frame_median"))
    << ", " << Fmt(Get(l, "ms_per_frame_p90")) << "</td></tr>"
    << "<tr><td>models, memory</td><td>" << l["models"] << ", " << Fmt(Get(l, "model_bytes") / 1e6)
    << " MB</td></tr>"
    << "<tr><td>estimate PSNR (mean over views)</td><td>" << Fmt(Get(r["estimate"], "psnr_mean"))
    << " dB</td></tr>"
    << "<tr><td>estimate PSNR, each view's best RGB gain applied</td><td>"
    << Fmt(Get(r["estimate"], "psnr_aligned_mean")) << " dB</td></tr>"
    << "<tr><td>the held-out views' own noise: what an exact estimate would read (mean)</td><td>"
    << Fmt(Get(r["estimate"], "reference_noise_psnr_mean")) << " dB</td></tr>"
    << "<tr><td>frames divided by a photometric gain</td><td>"
    << l.value("frame_gains", json::array()).size() << "</td></tr>"
    << "<tr><td>the views' exposure predicted from</td><td>"
    << l.value("view_gain_from", std::string("none")) << "</td></tr>";
  if (has_ar) {
    h << "<tr><td>AR PSNR changed / all (mean)</td><td>" << Fmt(Get(r["ar"], "psnr_changed_mean"))
      << " / " << Fmt(Get(r["ar"], "psnr_all_mean")) << " dB</td></tr>"
      << "<tr><td>AR ms/frame (" << r["render"]["spp"] << " spp, denoiser "
      << (r["render"]["denoise"].get<bool>() ? "on" : "off") << ")</td><td>"
      << Fmt(Get(r["render"], "ms_per_frame_median")) << "</td></tr>";
  }
  h << "</table>\n";
  if (r.contains("emitters")) WriteEmittersHtml(r["emitters"], h);
  h << "<h2>Baselines</h2><table><tr><th>name</th><th>kind</th><th>PSNR dB</th>"
       "<th>MB</th><th>ms/frame</th></tr>";
  for (const auto& b : r["baselines"]) {
    h << "<tr><td>" << b["name"].get<std::string>() << "</td><td>" << b["kind"].get<std::string>()
      << "</td><td>" << Fmt(Get(b, "psnr_mean")) << "</td><td>" << Fmt(Get(b, "bytes") / 1e6)
      << "</td><td>" << Fmt(Get(b, "ms_per_frame_median")) << "</td></tr>";
  }
  h << "</table><p>Estimate baselines: PSNR of the Eq. 4 estimate. AR baselines: PSNR over "
       "the changed pixels.</p>\n";
  WriteBudgetsHtml(r, h);
  h << "<h2>Plots</h2><div class='plots'>"
       "<img src='plot_learning.png' alt='error against learning time'>"
       "<img src='plot_voxels.png' alt='accuracy against memory'>"
       "<img src='plot_memory.png' alt='memory against frames'>";
  if (has_ar) h << "<img src='plot_render.png' alt='error against render time'>";
  h << "</div>\n<h2>Views</h2><p>estimate, ground truth, error (0 to 0.1, black: saturated, "
       "grey: no estimate)"
    << (has_ar ? ", AR composite, AR reference" : "") << "</p>\n";
  for (const auto& v : r["views"]) {
    const std::string n = v["name"].get<std::string>();
    h << "<h3>" << n << ": estimate " << Fmt(Get(v["estimate"], "psnr")) << " dB";
    if (has_ar && v.contains("ar"))
      h << ", AR changed " << Fmt(Get(v["ar"], "psnr_changed")) << " dB";
    h << "</h3><div><img src='" << n << "_estimate.png'><img src='" << n << "_truth.png'><img src='"
      << n << "_error.png'>";
    if (has_ar) h << "<img src='" << n << "_ar.png'><img src='" << n << "_ar_reference.png'>";
    h << "</div>\n";
  }
  h << "</body></html>\n";
}

}  // namespace

void WriteReport(const json& report, const std::string& out_dir) {
  const fs::path out(out_dir);
  fs::create_directories(out);
  {
    std::ofstream j(out / "report.json");
    j << report.dump(2) << "\n";
    if (!j) throw std::runtime_error((out / "report.json").string() + ": cannot write the report");
  }
  WriteData(report, out);
  RunGnuplot(out, GnuplotScript(report));
  WriteHtml(report, out);
}

}  // namespace relume::eval
