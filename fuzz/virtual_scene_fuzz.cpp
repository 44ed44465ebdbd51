// Virtual-object scene files: the first byte picks relume's YAML, the datasets' objects.json
// (through the scene loader), or objects.json as relume evaluate first reads it. A valid
// ball.ply sits beside them, so that a scene naming it gets past the mesh.
#include <filesystem>

#include "fuzz/fuzz_input.h"
#include "lib/eval/eval_views.h"
#include "lib/render/virtual_scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  using relume::fuzz::ExpectLoadOrNamedError;
  using relume::fuzz::WriteFile;
  static const bool mesh_written = [] {
    WriteFile("ball.ply",
              "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
              "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    return true;
  }();
  (void)mesh_written;
  const int kind = data[0] % 3;
  if (kind < 2) {
    const std::string p = WriteFile(kind ? "objects.json" : "objects.yaml", data + 1, size - 1);
    ExpectLoadOrNamedError(p, [&] { relume::render::LoadVirtualScene(p); });
  } else {
    const std::string dir = relume::fuzz::Scratch() + "/dataset";
    std::filesystem::create_directories(dir + "/virtual");
    const std::string p = WriteFile("dataset/virtual/objects.json", data + 1, size - 1);
    ExpectLoadOrNamedError(p, [&] { relume::eval::HasVirtualObjects(dir); });
  }
  return 0;
}
