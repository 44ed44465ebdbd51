#pragma once
// Everything here is allowed: a layer may include itself and the layers below it.
#include "lib/core/material.h"
#include "lib/geometry/embree_scene.h"
#include "lib/illum/voxel_volume.h"
#include "lib/render/bsdf.h"
