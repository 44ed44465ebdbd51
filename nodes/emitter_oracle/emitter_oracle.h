#pragma once
// emitter_oracle: for the oracle row of an evaluation only. Passes every snapshot on with its
// emitters at their true radiance, read from the rendered reference's meta.json
// (lib/eval/true_emitters.h): the ceiling that the emitter fit is measured against. Never part
// of a graph that estimates.
//
//   inputs:
//     snapshot : IlluminationSnapshot  snapshots with fitted emitters
//   outputs:
//     oracle : IlluminationSnapshot  the same, each emitter at its true radiance
//   parameters:
//     dataset : string (required)  the reference sequence whose meta.json lists the true emitters
//     margin_m : double = 0.1 [m]  how far a fitted centroid may lie outside a true rectangle

#include <memory>
#include <string>
#include <vector>

#include "lib/eval/true_emitters.h"
#include "lib/graph/node.h"
#include "msgs/illumination_snapshot.h"

namespace relume::nodes {

struct EmitterOracleParams {
  std::string dataset;
  double margin_m = 0.1;
};

class EmitterOracleNode : public graph::Node {
 public:
  explicit EmitterOracleNode(const graph::NodeConfig& config);
  void Start() override;

 private:
  void OnSnapshot(const std::shared_ptr<const msgs::IlluminationSnapshot>& s);

  EmitterOracleParams params_;
  graph::OutputPort<msgs::IlluminationSnapshot>& out_;
  std::vector<eval::TrueEmitter> truth_;
  std::shared_ptr<const core::EmitterSet> fitted_, oracle_;
};

}  // namespace relume::nodes
