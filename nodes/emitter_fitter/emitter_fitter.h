#pragma once
// emitter_fitter: finds the emitters of a learned field and recovers their radiance
// (lib/illum/emitter_fit.h), and passes every snapshot on with the emitters of its last fit. It
// fits again when the field has changed materially: the count of saturated models, or of all
// models, moved by more than refit_change since the last fit. Its defaults are
// illum::EmitterFitParams' and EmitterFitterNodeParams'.
//
//   inputs:
//     snapshot : IlluminationSnapshot  learned fields (null ones pass on as they are)
//   outputs:
//     lit : IlluminationSnapshot  the same, with the emitters (an empty set: none found)
//   parameters:
//     mesh : string (required)  the room mesh the field was learned on
//     refit_change : double = 0.1  fit again when the models change by this share
//     tau_max : double = 0.95  saturation level of a model's intercept
//     points : int = 1200  unsaturated models measured
//     irradiance_rays : int = 256  per point, for the irradiance from the rest of the room
//     emitter_samples : int = 16  per point and emitter, for its form factor
//     saturation_level : double = 1  radiance of the top camera code (1 / exposure)

#include <memory>
#include <string>

#include "lib/core/triangle_mesh.h"
#include "lib/geometry/embree_scene.h"
#include "lib/graph/node.h"
#include "lib/illum/emitter_fit.h"
#include "msgs/illumination_snapshot.h"

namespace relume::nodes {

struct EmitterFitterNodeParams {
  std::string mesh;
  double refit_change = 0.1;
};

class EmitterFitterNode : public graph::Node {
 public:
  explicit EmitterFitterNode(const graph::NodeConfig& config);
  void Start() override;

 private:
  void OnSnapshot(const std::shared_ptr<const msgs::IlluminationSnapshot>& s);

  EmitterFitterNodeParams node_;
  illum::EmitterFitParams params_;
  graph::OutputPort<msgs::IlluminationSnapshot>& snapshot_out_;
  core::TriangleMesh mesh_;
  std::shared_ptr<geometry::EmbreeScene> scene_;
  std::shared_ptr<const core::EmitterSet> set_;
  size_t fitted_models_ = 0, fitted_saturated_ = 0;
};

}  // namespace relume::nodes
