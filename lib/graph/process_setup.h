#pragma once
// Process-wide settings for a streaming pipeline, applied once at start-up by each executable.
//
// glibc serves blocks above its mmap threshold (at most 32 MiB, adapted at run time) straight
// from the kernel and unmaps them on free, and trims the heap top eagerly. A 640x480 frame
// pipeline allocates and frees several megabytes per frame, so every frame faults its buffers in
// afresh, at many times the cost of the work itself (bench/README.md). Keeping freed memory in
// the heap makes the next frame reuse it.
namespace relume::graph {

void ConfigureProcessForStreaming();

}  // namespace relume::graph
