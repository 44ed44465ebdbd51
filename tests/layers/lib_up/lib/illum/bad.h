#pragma once
// An illumination header that includes the renderer, a layer above it: refused.
#include "lib/geometry/frame_sampler.h"
#include "lib/render/ar_renderer.h"
