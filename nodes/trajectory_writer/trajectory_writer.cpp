#include "nodes/trajectory_writer/trajectory_writer.h"

#include <filesystem>
#include <iostream>

#include "lib/graph/node_registry.h"
#include "lib/io/rgbd_dataset.h"

namespace relume::nodes {

TrajectoryWriter::TrajectoryWriter(const graph::NodeConfig& config)
    : Node(config),
      out_(DeclareRequiredParam<std::string>("out", "", "trajectory file (TUM format)")) {
  DeclareInput<msgs::PoseStamped>(
      "pose",
      [this](const std::shared_ptr<const msgs::PoseStamped>& p) {
        if (p->status != msgs::TrackingStatus::kOk) {
          ++not_ok_;
          return;
        }
        file_ << io::FormatTumPose(p->header.stamp_ns, p->world_from_camera) << std::endl;
        ++written_;
      },
      "poses to write", graph::QueuePolicy::Blocking(8));
}

void TrajectoryWriter::Start() {
  const auto parent = std::filesystem::path(out_).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  file_.open(out_, std::ios::trunc);
  if (!file_) throw std::runtime_error(out_ + ": cannot write trajectory");
  file_ << "# timestamp tx ty tz qx qy qz qw (camera-to-world), written by relume\n";
}

void TrajectoryWriter::OnEndOfStream() {
  std::cerr << "relume: " << Context() << ": wrote " << written_ << " poses to " << out_ << " ("
            << not_ok_ << " not ok, left out)\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::TrajectoryWriter, "trajectory_writer",
                     "Writes a PoseStamped stream as a TUM trajectory file")
