#include "apps/relume/cli.h"
#include "lib/graph/process_setup.h"

int main(int argc, char** argv) {
  relume::graph::ConfigureProcessForStreaming();
  return relume::cli::RelumeMain(argc, argv);
}
