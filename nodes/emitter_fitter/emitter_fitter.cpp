#include "nodes/emitter_fitter/emitter_fitter.h"

#include <cmath>
#include <iostream>

#include "lib/core/param_error.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {

EmitterFitterNode::EmitterFitterNode(const graph::NodeConfig& config)
    : Node(config),
      snapshot_out_(DeclareOutput<msgs::IlluminationSnapshot>(
          "lit", "the same snapshots, with the emitters of the last fit")) {
  node_.mesh =
      DeclareRequiredParam<std::string>("mesh", "", "the room mesh the field was learned on");
  node_.refit_change = DeclareParam("refit_change", node_.refit_change, "",
                                    "fit again when the models change by this share");
  auto& p = params_;
  p.tau_max = static_cast<float>(DeclareParam("tau_max", static_cast<double>(p.tau_max), "",
                                              "saturation level of a model's intercept"));
  p.points = DeclareParam("points", p.points, "", "unsaturated models measured");
  p.irradiance_rays = DeclareParam("irradiance_rays", p.irradiance_rays, "",
                                   "per point, for the irradiance from the rest of the room");
  p.emitter_samples = DeclareParam("emitter_samples", p.emitter_samples, "",
                                   "per point and emitter, for its form factor");
  p.saturation_level = DeclareParam("saturation_level", p.saturation_level, "",
                                    "radiance of the top camera code (1 / exposure)");
  if (!(node_.refit_change > 0)) ThrowParamError("refit_change", "must be > 0");
  try {
    illum::Validate(p);
  } catch (const core::ParamError& e) {
    ThrowParamError(e.name(), e.complaint());
  }
  DeclareInput<msgs::IlluminationSnapshot>(
      "snapshot", [this](const auto& s) { OnSnapshot(s); }, "learned fields",
      graph::QueuePolicy::Blocking(4));
}

void EmitterFitterNode::Start() {
  mesh_ = geometry::LoadMesh(node_.mesh);
  scene_ = geometry::MakeMeshScene(mesh_);
}

void EmitterFitterNode::OnSnapshot(const std::shared_ptr<const msgs::IlluminationSnapshot>& s) {
  const auto* field = dynamic_cast<const illum::IlluminationField*>(s->field.get());
  if (!field) {
    snapshot_out_.Publish(s);  // nothing to fit: a null field, or another kind of estimate
    return;
  }
  size_t saturated = 0;
  for (size_t i = 0; i < field->models(); ++i) {
    saturated += field->model(i).Saturated(params_.tau_max);
  }
  auto changed = [&](size_t now, size_t then) {
    return std::abs(static_cast<double>(now) - static_cast<double>(then)) >
           node_.refit_change * std::max<double>(1, static_cast<double>(then));
  };
  if (!set_ || changed(saturated, fitted_saturated_) || changed(field->models(), fitted_models_)) {
    set_ = std::make_shared<const core::EmitterSet>(
        illum::FitEmitters(mesh_, *scene_, *field, params_));
    fitted_models_ = field->models();
    fitted_saturated_ = saturated;
    std::cerr << "relume: " << Context() << ": " << set_->emitters.size() << " emitters from "
              << saturated << " saturated models, " << set_->points << " points, " << set_->fit_ms
              << " ms";
    for (const auto& e : set_->emitters) {
      std::cerr << "; " << e.area_m2 << " m2 at (" << e.centroid_world.transpose() << "): L = ("
                << e.radiance_rgb.transpose() << ")" << (e.identified ? "" : " not identified: ")
                << e.why;
    }
    if (set_->unexplained_light) {
      std::cerr << "; " << set_->unexplained_points << " of " << set_->points
                << " points reflect more light than the room and these emitters give them, "
                   "around ("
                << set_->unexplained_centroid_world.transpose()
                << "): light from an emitter the camera has not seen";
    }
    std::cerr << "\n";
  }
  auto out = std::make_shared<msgs::IlluminationSnapshot>(*s);
  out->emitters = set_;
  snapshot_out_.Publish(std::shared_ptr<const msgs::IlluminationSnapshot>(std::move(out)));
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::EmitterFitterNode, "emitter_fitter",
                     "Finds the emitters of a learned field and recovers their radiance")
