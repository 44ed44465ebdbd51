#include "msgs/pose_stamped.h"

namespace relume::msgs {

const char* ToString(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kOk:
      return "ok";
    case TrackingStatus::kLost:
      return "lost";
    case TrackingStatus::kUninitialized:
      return "uninitialized";
  }
  return "unknown";
}

}  // namespace relume::msgs
