#pragma once
// A node that includes another node: refused (nodes meet through messages).
#include "msgs/rgbd_frame.h"
#include "nodes/b/b.h"
