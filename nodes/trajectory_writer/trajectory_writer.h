#pragma once
// trajectory_writer: writes a PoseStamped stream as a TUM trajectory file
// ("timestamp tx ty tz qx qy qz qw", camera-to-world), the format the TUM benchmark tools and
// `relume tracking-metrics` read. Poses whose status is not ok are left out of the trajectory
// and counted.
//
//   inputs:   pose : PoseStamped   [blocking(8)]
//   parameters:
//     out : string (required)  trajectory file (TUM format)

#include <fstream>
#include <memory>

#include "lib/graph/node.h"
#include "msgs/pose_stamped.h"

namespace relume::nodes {

class TrajectoryWriter : public graph::Node {
 public:
  explicit TrajectoryWriter(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  std::string out_;
  std::ofstream file_;
  uint64_t written_ = 0, not_ok_ = 0;
};

}  // namespace relume::nodes
