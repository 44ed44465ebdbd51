#include "lib/graph/process_setup.h"

#include <malloc.h>

namespace relume::graph {

void ConfigureProcessForStreaming() {
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
}

}  // namespace relume::graph
