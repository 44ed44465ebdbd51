#pragma once
// The `relume` command line, as a function so that tests can run it in-process.

namespace relume::cli {

// Exit codes: 0 ok; 1 the graph failed at run time; 2 bad usage or a bad launch file;
// 130 aborted by a second interrupt.
int RelumeMain(int argc, char** argv);

}  // namespace relume::cli
