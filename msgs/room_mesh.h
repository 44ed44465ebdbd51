#pragma once
// RoomMesh: the room's triangle mesh as it stands at a frame, from a node that builds it (the
// mesh_fusion node). One per frame consumed (the lockstep contract); `mesh` is null until the
// first mesh exists, and a message whose version equals the last one's carries the same mesh.

#include <cstdint>
#include <memory>

#include "lib/core/triangle_mesh.h"
#include "msgs/header.h"

namespace relume::msgs {

struct RoomMesh {
  static constexpr const char* kTypeName = "RoomMesh";
  Header header;  // frame_id: the world frame; stamp of the frame it includes last
  std::shared_ptr<const core::TriangleMesh> mesh;
  uint64_t version = 0;  // 0 = none yet; grows by one with each new mesh
  uint64_t frames = 0;   // frames fused into it
};

}  // namespace relume::msgs
