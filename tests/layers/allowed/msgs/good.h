#pragma once
#include "lib/core/camera_calibration.h"
#include "msgs/header.h"
