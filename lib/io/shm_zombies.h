#pragma once
// Fast DDS's shared-memory segments left behind by processes that died without closing them.
//
// Each participant's segment /dev/shm/fastrtps_<16 characters> comes with a lock file of the same
// name plus "_el", on which the owner holds an exclusive flock while it lives; the kernel drops
// the lock when the process dies, however it dies. A segment whose lock file no process holds is
// therefore a zombie: nothing will map or free it again. This is the test of Fast DDS's own
// `fastdds shm clean`, a tool that Debian's libfastrtps packages do not ship. Without it, every
// SIGKILLed or crashed DDS node leaks its segment (32 MB, lib/io/dds_bridge.cpp) until reboot.
//
// Ports (fastrtps_port<N>) are left alone: every participant of a domain shares them, and Fast
// DDS reopens a dead owner's port itself.

#include <cstdint>
#include <string>

namespace relume::io {

struct ShmZombies {
  int segments = 0;     // removed, each with its lock file
  uintmax_t bytes = 0;  // the removed segments' size
  int skipped = 0;      // zombies that could not be removed (another user's, a race)
};

// Removes from `dir` every segment whose lock file no process holds and was made at least
// min_age_s ago: a participant creates its lock file a moment before it locks it, and one
// starting beside this call must not lose its segment. Anything the call cannot open, lock or
// remove is counted or left, never thrown; a missing dir removes nothing.
ShmZombies RemoveZombieShmSegments(const std::string& dir = "/dev/shm", double min_age_s = 10);

// What a node says of them: "" where nothing was removed or skipped.
std::string Describe(const ShmZombies& z);

}  // namespace relume::io
