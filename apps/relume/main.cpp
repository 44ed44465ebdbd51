#include "apps/relume/cli.h"

int main(int argc, char** argv) { return relume::cli::RelumeMain(argc, argv); }
