#include "apps/relume/evaluate_graph.h"

#include "lib/eval/true_emitters.h"

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>
#include <utility>

namespace relume::cli {
namespace {

// A YAML double-quoted scalar.
std::string Q(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

using Fields = std::vector<std::pair<std::string, std::string>>;

std::string Map(const Fields& fields) {
  std::string s = "{";
  for (size_t i = 0; i < fields.size(); ++i) {
    s += (i ? ", " : "") + fields[i].first + ": " + fields[i].second;
  }
  return s + "}";
}

class GraphText {
 public:
  // The nodes that read the dataset's calibration are given this one instead, when set.
  explicit GraphText(std::string calibration) : calibration_(std::move(calibration)) {}
  void Comment(const std::string& text) { s_ << "  # " << text << "\n"; }
  void Node(const std::string& type, const std::string& name, Fields params,
            const Fields& remap = {}) {
    static const std::set<std::string> reads_calibration = {"dataset_replay", "eval_views",
                                                            "estimate_scorer", "ar_scorer"};
    if (!calibration_.empty() && reads_calibration.count(type)) {
      params.push_back({"calibration", Q(calibration_)});
    }
    s_ << "  - {type: " << type << ", name: " << name << ", params: " << Map(params);
    if (!remap.empty()) s_ << ", remap: " << Map(remap);
    s_ << "}\n";
  }
  std::string str() const { return s_.str(); }

 private:
  std::string calibration_;
  std::ostringstream s_;
};

std::string Bool(bool b) {
  return b ? "true" : "false";
}

void Learners(const EvaluateOptions& o, const std::string& mesh, GraphText* g) {
  const std::string every = std::to_string(o.eval_every);
  g->Comment("estimators, fed the same samples, each scored at every field it publishes");
  auto scored = [&](const std::string& name, const std::string& role, const Fields& extra) {
    Fields score = {
        {"dataset", Q(o.dataset)}, {"mesh", Q(mesh)}, {"name", Q(name)}, {"role", role}};
    score.insert(score.end(), extra.begin(), extra.end());
    g->Node(
        "estimate_scorer", "score_" + name, score,
        {{"stats", name + "/stats"}, {"snapshot", name + "/snapshot"}, {"section", "sections"}});
  };
  const Fields learner_out = {{"snapshot", "adaptive/snapshot"},
                              {"last", "adaptive/last"},
                              {"stats", "adaptive/stats"},
                              {"feedback", "adaptive/feedback"},
                              {"confidence", "adaptive/confidence"}};
  char budget[32];
  std::snprintf(budget, sizeof budget, "%.9g", o.memory_budget_mb);
  Fields learner_params = {
      {"feedback_every", "0"}, {"snapshot_every", every}, {"memory_budget_mb", budget}};
  if (o.photometric_gain) {
    learner_params.push_back({"photometric_gain", *o.photometric_gain ? "true" : "false"});
  }
  // The main learner also makes its live feedback and confidence images at each scored field, so
  // that the report times them (the other learners make none: no node reads theirs).
  Fields main_params = learner_params;
  for (auto& [k, v] : main_params) {
    if (k == "feedback_every") v = every;
  }
  g->Node("illumination_learner", "adaptive", main_params, learner_out);
  for (const char* image : {"feedback", "confidence"}) {
    g->Node("image_writer", std::string(image) + "_writer",
            {{"pattern", Q(o.out + "/" + image + "_{seq:04}.png")}},
            {{"image", std::string("adaptive/") + image}});
  }
  scored("adaptive", "main", {{"images", Q(o.out)}});
  if (o.ablation) {
    Fields constant = learner_params;
    constant.insert(constant.begin(), {"adaptive_bandwidth", "false"});
    g->Node("illumination_learner", "constant_bandwidth", constant,
            {{"snapshot", "constant_bandwidth/snapshot"},
             {"last", "constant_bandwidth/last"},
             {"stats", "constant_bandwidth/stats"},
             {"feedback", "constant_bandwidth/feedback"},
             {"confidence", "constant_bandwidth/confidence"}});
    scored("constant_bandwidth", "baseline", {});
  }
  for (double mb : o.memory_sweep_mb) {
    char budget_mb[32];
    std::snprintf(budget_mb, sizeof budget_mb, "%.9g", mb);
    for (const bool adaptive : {true, false}) {
      if (!adaptive && !o.ablation) continue;
      const std::string series = adaptive ? "adaptive" : "constant_bandwidth";
      const std::string name = series + "_" + budget_mb + "mb";
      Fields params = learner_params;
      for (auto& [k, v] : params) {
        if (k == "memory_budget_mb") v = budget_mb;
      }
      if (!adaptive) params.insert(params.begin(), {"adaptive_bandwidth", "false"});
      g->Node("illumination_learner", name, params,
              {{"snapshot", name + "/snapshot"},
               {"last", name + "/last"},
               {"stats", name + "/stats"},
               {"feedback", name + "/feedback"},
               {"confidence", name + "/confidence"}});
      scored(name, "baseline", {{"series", series}, {"memory_budget_mb", budget_mb}});
    }
  }
  for (double mm : o.voxel_mm) {
    char name[32];
    std::snprintf(name, sizeof name, "voxels_%gmm", mm);
    char metres[32];
    std::snprintf(metres, sizeof metres, "%.9g", mm / 1000);
    g->Node("voxel_learner", name, {{"voxel_m", metres}},
            {{"snapshot", std::string(name) + "/snapshot"},
             {"last", std::string(name) + "/last"},
             {"stats", std::string(name) + "/stats"}});
    scored(name, "baseline", {});
  }
}

void ArPart(const EvaluateOptions& o, const std::string& mesh, GraphText* g) {
  const std::string objects = o.dataset + "/virtual/objects.json";
  g->Comment("AR: the held-out views through the renderer, with its real settings");
  g->Node("eval_views", "views", {{"dataset", Q(o.dataset)}},
          {{"frame", "views/frame"}, {"pose", "views/pose"}});
  g->Node("virtual_scene_loader", "objects", {{"file", Q(objects)}}, {{"scene", "objects"}});
  g->Node("emitter_fitter", "emitters", {{"mesh", Q(mesh)}},
          {{"snapshot", "adaptive/last"}, {"lit", "adaptive/lit"}});
  // The views are rendered once learning is over, with its last field only (a renderer that held
  // earlier fields would make the learner copy what it changes, and time that).
  auto renderer = [&](const std::string& name, const std::string& views, Fields params,
                      const std::string& snapshot = "adaptive/lit") {
    params.insert(params.begin(), {"mesh", Q(mesh)});
    // The held-out views were never learned, so no learner's stats give their gain: they are
    // composited at the field's scale (an unpublished topic leaves the optional input closed).
    g->Node("ar_renderer", name, params,
            {{"scene", "objects"},
             {"stats", views + "/unlearned"},
             {"frame", views + "/frame"},
             {"pose", views + "/pose"},
             {"snapshot", snapshot},
             {"image", name + "/image"},
             {"render_stats", name + "/stats"},
             {"mask_M", name + "/mask_M"},
             {"mask_a", name + "/mask_a"}});
  };
  auto scorer = [&](const std::string& renderer_name, const std::string& name,
                    const std::string& role, const Fields& extra) {
    Fields p = {{"dataset", Q(o.dataset)}, {"name", Q(name)}, {"role", role}};
    p.insert(p.end(), extra.begin(), extra.end());
    g->Node("ar_scorer", "score_" + renderer_name, p,
            {{"image", renderer_name + "/image"},
             {"stats", renderer_name + "/stats"},
             {"section", "sections"}});
  };
  const Fields quality = {{"spp", std::to_string(o.spp)}, {"denoise", Bool(o.denoise)}};
  Fields main = quality;
  main.push_back({"summary", Q(o.out + "/ar_summary.json")});
  renderer("ar", "views", main);
  scorer("ar", "relume", "main",
         {{"write", Q(o.out + "/{view}_ar.png")},
          {"write_reference", Q(o.out + "/{view}_ar_reference.png")}});
  Fields env = quality;
  env.push_back({"distant", "environment_map"});
  env.push_back({"envmap_at", o.envmap_at});
  renderer("ar_envmap", "views", env);
  scorer("ar_envmap", "environment_map", "baseline",
         {{"write", Q(o.out + "/{view}_ar_envmap.png")},
          {"note", Q("one map of the field, captured at the " + o.envmap_at)}});
  if (!eval::LoadTrueEmitters(o.dataset).empty()) {
    g->Comment(
        "oracle: the fitted emitters at their true radiance (meta.json, read for this row only)");
    g->Node("emitter_oracle", "oracle", {{"dataset", Q(o.dataset)}},
            {{"snapshot", "adaptive/lit"}, {"oracle", "adaptive/oracle"}});
    renderer("ar_oracle", "views", quality, "adaptive/oracle");
    scorer("ar_oracle", "oracle_emitters", "baseline",
           {{"write", Q(o.out + "/{view}_ar_oracle.png")},
            {"note", Q("the fitted emitters at their true radiance: the ceiling of the fit")}});
  }
  g->Node("ar_scorer", "score_background",
          {{"dataset", Q(o.dataset)},
           {"name", "background"},
           {"role", "baseline"},
           {"source", "frame"}},
          {{"frame", "views/frame"}, {"section", "sections"}});

  g->Comment("AR error against render time");
  for (int spp = 1; spp <= o.max_spp; spp *= 2) {
    for (bool dn : {false, true}) {
      const std::string name = "sweep_spp" + std::to_string(spp) + (dn ? "_denoised" : "");
      renderer(name, "views", {{"spp", std::to_string(spp)}, {"denoise", Bool(dn)}});
      scorer(name, name, "sweep", {});
    }
  }
}

}  // namespace

std::string EvaluationLaunchFile(const EvaluateOptions& o) {
  const std::string given = o.dataset + "/mesh/scene.ply";
  const std::string mesh = o.mesh.empty() ? given : o.mesh;
  const std::string score_mesh = std::filesystem::exists(given) ? given : mesh;
  GraphText g(o.calibration);
  g.Comment("the sequence, its poses and its samples");
  g.Node("dataset_replay", "replay",
         {{"path", Q(o.dataset)}, {"stride", std::to_string(o.frame_stride)}},
         {{"pose", "replay/pose"}});
  if (o.tracker == "mesh_icp") {
    g.Node("pose_tracker", "tracker",
           {{"mode", "mesh_icp"}, {"mesh", Q(mesh)}, {"prior", "first"}, {"relocalize", "true"}},
           {{"prior", "replay/pose"}});
  } else if (o.tracker == "mesh_refine") {
    g.Node("pose_tracker", "tracker",
           {{"mode", "mesh_icp"}, {"mesh", Q(mesh)}, {"prior", "refine"}},
           {{"prior", "replay/pose"}});
  } else {
    g.Node("pose_tracker", "tracker", {{"mode", "passthrough"}}, {{"prior", "replay/pose"}});
  }
  Fields raycaster = {{"mesh", Q(mesh)}, {"pixel_stride", std::to_string(o.pixel_stride)}};
  if (o.shutter_s > 0) {
    char shutter[32];
    std::snprintf(shutter, sizeof shutter, "%.9g", o.shutter_s);
    raycaster.push_back({"shutter_s", shutter});
  }
  g.Node("raycaster", "raycaster", raycaster);
  Learners(o, score_mesh, &g);
  if (o.ar) ArPart(o, mesh, &g);
  g.Comment("the report");
  Fields report = {{"out", Q(o.out)},
                   {"dataset", Q(o.dataset)},
                   {"tracker", o.tracker},
                   {"pixel_stride", std::to_string(o.pixel_stride)}};
  if (!o.ar_left_out.empty()) report.push_back({"ar_left_out", Q(o.ar_left_out)});
  if (!o.rig.empty()) report.push_back({"rig", Q(o.rig)});
  g.Node("eval_report", "report", report, {{"section", "sections"}});
  return "# Written by relume evaluate: the whole evaluation of " + o.dataset +
         " as one graph.\n# Run it again with: relume run " + o.out +
         "/evaluate.launch.yaml\n"
         "# Lockstep and serial: every node sees every message in stamp order, and runs with the\n"
         "# machine to itself, so that its timings are its own.\n"
         "mode: lockstep\nserial: true\nnodes:\n" +
         g.str();
}

}  // namespace relume::cli
