#include "lib/core/material.h"

namespace relume::core {

const char* ToString(MaterialType type) {
  switch (type) {
    case MaterialType::kDiffuse:
      return "diffuse";
    case MaterialType::kMirror:
      return "mirror";
    case MaterialType::kGlossy:
      return "glossy";
  }
  return "?";
}

}  // namespace relume::core
