#include "lib/illum/model_file.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <vector>

namespace relume::illum {

namespace {

constexpr char kMagic[8] = {'R', 'E', 'L', 'U', 'M', 'E', 'M', 'D'};

struct Writer {
  std::vector<uint8_t> bytes;
  template <class T>
  void Put(const T& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof(T));
  }
};

struct Reader {
  const std::vector<uint8_t>& bytes;
  size_t at = 0;
  const std::string& path;
  template <class T>
  T Get() {
    if (at + sizeof(T) > bytes.size()) throw ModelFileError(path + ": truncated model file");
    T v;
    std::memcpy(&v, bytes.data() + at, sizeof(T));
    at += sizeof(T);
    return v;
  }
};

uint64_t Fnv1a(const uint8_t* p, size_t n) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ULL;
  return h;
}

void PutModel(Writer& w, const LocalModel& m) {
  for (int k = 0; k < 3; ++k) w.Put(m.x_c[k]);
  for (int k = 0; k < 3; ++k) w.Put(m.N_c[k]);
  for (int k = 0; k < 3; ++k) w.Put(m.t_u[k]);
  for (int k = 0; k < 3; ++k) w.Put(m.t_v[k]);
  w.Put(m.b);
  for (int k = 0; k < 6; ++k) w.Put(m.rls.P[k]);
  for (int k = 0; k < 9; ++k) w.Put(m.rls.beta.data()[k]);
  w.Put(m.rls.lambda);
  w.Put(m.rls.updates);
  w.Put(m.traces.W);
  w.Put(m.traces.E);
  w.Put(m.traces.n);
  w.Put(m.saturated_samples);
}

LocalModel GetModel(Reader& r) {
  LocalModel m;
  for (int k = 0; k < 3; ++k) m.x_c[k] = r.Get<double>();
  for (int k = 0; k < 3; ++k) m.N_c[k] = r.Get<float>();
  for (int k = 0; k < 3; ++k) m.t_u[k] = r.Get<float>();
  for (int k = 0; k < 3; ++k) m.t_v[k] = r.Get<float>();
  m.b = r.Get<float>();
  for (int k = 0; k < 6; ++k) m.rls.P[k] = r.Get<double>();
  for (int k = 0; k < 9; ++k) m.rls.beta.data()[k] = r.Get<float>();
  m.rls.lambda = r.Get<float>();
  m.rls.updates = r.Get<uint32_t>();
  m.traces.W = r.Get<float>();
  m.traces.E = r.Get<float>();
  m.traces.n = r.Get<uint32_t>();
  m.saturated_samples = r.Get<uint32_t>();
  if (!m.x_c.allFinite() || !m.rls.Unpack().P.allFinite() || !m.rls.beta.allFinite() ||
      !(m.b > 0) || !std::isfinite(m.b)) {
    throw ModelFileError(r.path + ": model holds non-finite values");
  }
  return m;
}

}  // namespace

void SaveModels(const IlluminationLearner& learner, double grid_cell_m, const std::string& path) {
  Writer w;
  w.bytes.insert(w.bytes.end(), kMagic, kMagic + 8);
  w.Put(kModelFileVersion);
  w.Put(static_cast<uint64_t>(learner.models()));
  w.Put(grid_cell_m);
  for (size_t i = 0; i < learner.models(); ++i) PutModel(w, learner.model(i));
  w.Put(Fnv1a(w.bytes.data(), w.bytes.size()));
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw ModelFileError(path + ": cannot write model file");
  out.write(reinterpret_cast<const char*>(w.bytes.data()),
            static_cast<std::streamsize>(w.bytes.size()));
  if (!out) throw ModelFileError(path + ": write failed");
}

void LoadModels(const std::string& path, IlluminationLearner* learner) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelFileError(path + ": cannot open model file");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (bytes.size() < 8 + 4 + 8 + 8 + 8 || std::memcmp(bytes.data(), kMagic, 8) != 0) {
    throw ModelFileError(path + ": not a relume model file");
  }
  Reader r{bytes, 8, path};
  const uint32_t version = r.Get<uint32_t>();
  if (version != kModelFileVersion) {
    throw ModelFileError(path + ": model file version " + std::to_string(version) +
                         ", this build reads version " + std::to_string(kModelFileVersion));
  }
  uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  if (Fnv1a(bytes.data(), bytes.size() - 8) != stored)
    throw ModelFileError(path + ": corrupt model file (checksum)");
  const uint64_t count = r.Get<uint64_t>();
  const double cell = r.Get<double>();
  if (!(cell > 0) || !std::isfinite(cell)) throw ModelFileError(path + ": bad grid cell size");
  std::vector<LocalModel> models;
  if (count > (bytes.size() / 100))
    throw ModelFileError(path + ": model count does not fit the file");
  models.reserve(count);
  for (uint64_t i = 0; i < count; ++i) models.push_back(GetModel(r));
  if (r.at != bytes.size() - 8) throw ModelFileError(path + ": trailing bytes after the models");
  learner->Restore(std::move(models), cell);
}

}  // namespace relume::illum
