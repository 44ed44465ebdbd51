#include "nodes/emitter_oracle/emitter_oracle.h"

#include <iostream>

#include "lib/graph/node_registry.h"

namespace relume::nodes {

EmitterOracleNode::EmitterOracleNode(const graph::NodeConfig& config)
    : Node(config),
      out_(DeclareOutput<msgs::IlluminationSnapshot>(
          "oracle", "the same, each emitter at its true radiance")) {
  params_.dataset = DeclareRequiredParam<std::string>(
      "dataset", "", "the reference sequence whose meta.json lists the true emitters");
  params_.margin_m = DeclareParam("margin_m", params_.margin_m, "m",
                                  "how far a fitted centroid may lie outside a true rectangle");
  if (!(params_.margin_m >= 0)) ThrowParamError("margin_m", "must be >= 0");
  DeclareInput<msgs::IlluminationSnapshot>(
      "snapshot", [this](const auto& s) { OnSnapshot(s); }, "snapshots with fitted emitters",
      graph::QueuePolicy::Blocking(4));
}

void EmitterOracleNode::Start() {
  truth_ = eval::LoadTrueEmitters(params_.dataset);
  if (truth_.empty()) {
    ThrowParamError("dataset", "'" + params_.dataset + "/meta.json' lists no emitters");
  }
}

void EmitterOracleNode::OnSnapshot(const std::shared_ptr<const msgs::IlluminationSnapshot>& s) {
  if (!s->emitters) {
    out_.Publish(s);
    return;
  }
  if (s->emitters != fitted_) {
    size_t matched = 0;
    fitted_ = s->emitters;
    oracle_ = std::make_shared<const core::EmitterSet>(eval::WithTrueRadiance(
        *s->emitters, truth_, static_cast<float>(params_.margin_m), &matched));
    std::cerr << "relume: " << Context() << ": " << matched << " of "
              << s->emitters->emitters.size() << " fitted emitters lie on one of the "
              << truth_.size() << " true ones\n";
  }
  auto out = std::make_shared<msgs::IlluminationSnapshot>(*s);
  out->emitters = oracle_;
  out_.Publish(std::shared_ptr<const msgs::IlluminationSnapshot>(std::move(out)));
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::EmitterOracleNode, "emitter_oracle",
                     "Evaluation only: the fitted emitters at their true radiance (meta.json)")
