#include "lib/illum/model_file.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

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
  const Eigen::Vector3f t_v = m.t_v();
  for (int k = 0; k < 3; ++k) w.Put(t_v[k]);
  w.Put(m.b);
  for (int k = 0; k < 6; ++k) w.Put(double{m.rls.P[k]});  // the format's double
  for (int k = 0; k < 9; ++k) w.Put(m.rls.beta.data()[k]);
  w.Put(m.rls.lambda);
  w.Put(m.rls.updates);
  w.Put(m.traces.W);
  w.Put(m.traces.E);
  w.Put(m.traces.n);
  w.Put(m.saturated_samples);
}

// *t_v gets the file's t_v, which the model derives (LocalModel::t_v) rather than keeps.
LocalModel GetModel(Reader& r, Eigen::Vector3f* t_v) {
  LocalModel m;
  for (int k = 0; k < 3; ++k) m.x_c[k] = r.Get<double>();
  for (int k = 0; k < 3; ++k) m.N_c[k] = r.Get<float>();
  for (int k = 0; k < 3; ++k) m.t_u[k] = r.Get<float>();
  for (int k = 0; k < 3; ++k) (*t_v)[k] = r.Get<float>();
  m.b = r.Get<float>();
  for (int k = 0; k < 6; ++k) m.rls.P[k] = static_cast<float>(r.Get<double>());
  for (int k = 0; k < 9; ++k) m.rls.beta.data()[k] = r.Get<float>();
  m.rls.lambda = r.Get<float>();
  m.rls.updates = r.Get<uint32_t>();
  m.traces.W = r.Get<float>();
  m.traces.E = r.Get<float>();
  m.traces.n = r.Get<uint32_t>();
  m.saturated_samples = r.Get<uint32_t>();
  return m;
}

// Float storage rounds unit vectors and bounds to about 1e-7; these leave room for it.
constexpr double kUnitTolerance = 1e-4;
constexpr double kBoundTolerance = 1e-6;

void Check(bool ok, const std::string& name, uint64_t index, const char* field,
           const std::string& what) {
  if (!ok) {
    throw ModelFileError(name + ": model " + std::to_string(index) + ": field '" + field + "' " +
                         what);
  }
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

void ValidateModel(const LocalModel& m, const Eigen::Vector3f& t_v,
                   const IlluminationLearner& learner, double cell_m, const std::string& name,
                   uint64_t i) {
  const LearnerParams& p = learner.params();
  Check(m.x_c.allFinite(), name, i, "x_c", "is not finite");
  Check(m.x_c.cwiseAbs().maxCoeff() <= kMaxModelCoordinateM, name, i, "x_c",
        "is more than " + Num(kMaxModelCoordinateM) + " m from the origin");
  auto unit = [](const Eigen::Vector3f& v) {
    return v.allFinite() && std::abs(v.cast<double>().norm() - 1) <= kUnitTolerance;
  };
  Check(unit(m.N_c), name, i, "N_c", "is not a unit vector (|N_c| = " + Num(m.N_c.norm()) + ")");
  Check(unit(m.t_u), name, i, "t_u", "is not a unit vector (|t_u| = " + Num(m.t_u.norm()) + ")");
  Check(unit(t_v), name, i, "t_v", "is not a unit vector (|t_v| = " + Num(t_v.norm()) + ")");
  const Eigen::Vector3d n = m.N_c.cast<double>(), u = m.t_u.cast<double>(), v = t_v.cast<double>();
  Check(std::abs(n.dot(u)) <= kUnitTolerance && std::abs(n.dot(v)) <= kUnitTolerance &&
            std::abs(u.dot(v)) <= kUnitTolerance,
        name, i, "t_u", "is not orthogonal to N_c and t_v");
  // The model keeps N_c x t_u: a left-handed frame would flip the sign of its v slopes.
  Check((v - n.cross(u)).cwiseAbs().maxCoeff() <= kUnitTolerance, name, i, "t_v",
        "is not N_c x t_u (the frame is left-handed)");
  const double b_min = p.bandwidth.b_min * (1 - kBoundTolerance);
  const double b_max = p.bandwidth.b_max * (1 + kBoundTolerance);
  Check(std::isfinite(m.b) && m.b >= b_min && m.b <= b_max, name, i, "b",
        "= " + Num(m.b) + " m is outside the learner's [b_min, b_max] = [" +
            Num(p.bandwidth.b_min) + ", " + Num(p.bandwidth.b_max) + "]");
  Check(learner.SupportRadius(m.b) <= kMaxModelReachCells * cell_m, name, i, "b",
        "= " + Num(m.b) + " m reaches more than " + Num(kMaxModelReachCells) + " grid cells of " +
            Num(cell_m) + " m");
  const RlsState s = m.rls.Unpack();
  Check(s.P.allFinite(), name, i, "P", "is not finite");
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(s.P, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d l = eig.eigenvalues();
  Check(l.minCoeff() > 0 && l.maxCoeff() <= p.rls.p_max * (1 + kBoundTolerance), name, i, "P",
        "has eigenvalues [" + Num(l.minCoeff()) + ", " + Num(l.maxCoeff()) +
            "] outside (0, p_max = " + Num(p.rls.p_max) + "]");
  Check(s.beta.allFinite(), name, i, "beta", "is not finite");
  Check(m.rls.lambda > 0 && m.rls.lambda <= 1, name, i, "lambda",
        "= " + Num(m.rls.lambda) + " is outside (0, 1]");
  Check(std::isfinite(m.traces.W) && m.traces.W >= 0, name, i, "W",
        "= " + Num(m.traces.W) + " is not a finite weight >= 0");
  Check(std::isfinite(m.traces.E) && m.traces.E >= 0, name, i, "E",
        "= " + Num(m.traces.E) + " is not a finite error >= 0");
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
  // A run's out folder may have no other file in it (launch/learn.yaml with feedback_every=0).
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  if (ec) throw ModelFileError(path + ": cannot create its folder: " + ec.message());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw ModelFileError(path + ": cannot write model file");
  out.write(reinterpret_cast<const char*>(w.bytes.data()),
            static_cast<std::streamsize>(w.bytes.size()));
  if (!out) throw ModelFileError(path + ": write failed");
}

uint64_t ModelFileChecksum(const uint8_t* bytes, size_t n) {
  return Fnv1a(bytes, n);
}

void LoadModels(const std::string& path, IlluminationLearner* learner) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelFileError(path + ": cannot open model file");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (in.bad()) throw ModelFileError(path + ": read failed");
  LoadModelsFromBytes(bytes, path, learner);
}

void LoadModelsFromBytes(const std::vector<uint8_t>& bytes, const std::string& path,
                         IlluminationLearner* learner) {
  if (bytes.size() < kModelFileHeaderBytes + 8 || std::memcmp(bytes.data(), kMagic, 8) != 0) {
    throw ModelFileError(path + ": not a relume model file");
  }
  Reader r{bytes, 8, path};
  const uint32_t version = r.Get<uint32_t>();
  if (version != kModelFileVersion) {
    throw ModelFileError(path + ": model file version " + std::to_string(version) +
                         ", this build reads version " + std::to_string(kModelFileVersion));
  }
  const uint64_t count = r.Get<uint64_t>();
  const double cell = r.Get<double>();
  const uint64_t records = bytes.size() - kModelFileHeaderBytes - 8;
  if (records % kModelRecordBytes != 0 || count != records / kModelRecordBytes) {
    throw ModelFileError(path + ": field 'count' = " + std::to_string(count) +
                         " does not fit the " + std::to_string(bytes.size()) +
                         "-byte file (truncated or padded)");
  }
  uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  if (Fnv1a(bytes.data(), bytes.size() - 8) != stored)
    throw ModelFileError(path + ": corrupt model file (checksum)");
  const auto [cell_lo, cell_hi] = learner->GridCellRange();
  if (!(cell >= cell_lo && cell <= cell_hi)) {
    throw ModelFileError(path + ": field 'grid_cell_m' = " + Num(cell) + " is outside [" +
                         Num(cell_lo) + ", " + Num(cell_hi) + "] m");
  }
  std::vector<LocalModel> models;
  models.reserve(count);
  for (uint64_t i = 0; i < count; ++i) {
    Eigen::Vector3f t_v;
    models.push_back(GetModel(r, &t_v));
    ValidateModel(models.back(), t_v, *learner, cell, path, i);
  }
  learner->Restore(std::move(models), cell);
}

}  // namespace relume::illum
