// Meshes through the mesh loader (Assimp underneath): the first byte picks PLY or OBJ.
#include "fuzz/fuzz_input.h"
#include "lib/geometry/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string path =
      relume::fuzz::WriteFile(data[0] % 2 ? "mesh.obj" : "mesh.ply", data + 1, size - 1);
  relume::fuzz::ExpectLoadOrNamedError(path, [&] { relume::geometry::LoadMesh(path); });
  return 0;
}
