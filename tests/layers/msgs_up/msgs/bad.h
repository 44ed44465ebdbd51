#pragma once
// A message that reaches into an algorithm layer: the layering check must refuse it.
#include "lib/core/sample_flags.h"
#include "lib/geometry/embree_scene.h"
