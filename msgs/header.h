#pragma once
// Every message starts with a Header.
//
// Conventions, stated once for the whole project:
//  - Time: `stamp_ns` is nanoseconds of data time (the sensor's or the log's clock). Live sources
//    stamp on CLOCK_MONOTONIC; replayed logs keep the log's stamps.
//  - Transforms read destination-from-source: `world_from_camera * p_camera = p_world`.
//  - Camera frame: optical axes, x right, y down, z forward. World: z up. Metres throughout.

#include <cstdint>
#include <string>

namespace relume::msgs {

struct Header {
  int64_t stamp_ns = 0;
  uint64_t seq = 0;
  std::string frame_id;
};

}  // namespace relume::msgs
