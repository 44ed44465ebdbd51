// Hostile model files: each crafted file breaks one field and carries a recomputed checksum, so
// that the load reaches the check meant for that field.
#include "lib/illum/model_file.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include <unistd.h>

#include <gtest/gtest.h>

#include "tests/illum/synthetic.h"

namespace relume::illum {
namespace {

namespace fs = std::filesystem;

// The record layout, as model_file.cpp writes it (offsets in bytes within one model).
constexpr size_t kXc = 0, kNc = 24, kTu = 36, kTv = 48, kB = 60, kP = 64, kBeta = 112,
                 kLambda = 148, kW = 156, kE = 160;
constexpr size_t kCountAt = 12, kCellAt = 20;

std::vector<uint8_t> GoodFile() {
  IlluminationLearner l;
  std::mt19937 rng(3);
  auto s = test::PlaneSamples(
      Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.05, 0.004,
      [](double u, double) { return Eigen::Vector3f::Constant(0.3f + 0.5f * float(u)); }, 0.01,
      rng);
  l.LearnFrame(s.Batch());
  l.LearnFrame(s.Batch());
  // One file per process: ctest runs each test in a process of its own, two at a time, and
  // with one shared name a suite read the file another was writing (a 8191-byte file).
  const fs::path path =
      fs::temp_directory_path() / ("relume_models_good_" + std::to_string(getpid()) + ".bin");
  SaveModels(l, l.grid_cell_m(), path.string());
  std::vector<uint8_t> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  fs::remove(path);
  return bytes;
}

template <class T>
void Poke(std::vector<uint8_t>* bytes, size_t at, T v) {
  std::memcpy(bytes->data() + at, &v, sizeof v);
}
template <class T>
T Peek(const std::vector<uint8_t>& bytes, size_t at) {
  T v;
  std::memcpy(&v, bytes.data() + at, sizeof v);
  return v;
}
size_t Model(size_t i, size_t field) {
  return kModelFileHeaderBytes + i * kModelRecordBytes + field;
}

// Recomputes the trailing checksum, as a forger would.
void Reseal(std::vector<uint8_t>* bytes) {
  Poke(bytes, bytes->size() - 8, ModelFileChecksum(bytes->data(), bytes->size() - 8));
}

std::string LoadError(std::vector<uint8_t> bytes, bool reseal = true) {
  if (reseal) Reseal(&bytes);
  IlluminationLearner l;
  try {
    LoadModelsFromBytes(bytes, "crafted.bin", &l);
  } catch (const ModelFileError& e) {
    return e.what();
  }
  return "(accepted)";
}

class CraftedModelFile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { good_ = new std::vector<uint8_t>(GoodFile()); }
  static void TearDownTestSuite() { delete good_; }
  std::vector<uint8_t> Good() const { return *good_; }
  // The error for the good file with model 1's field set to v, resealed.
  template <class T>
  std::string WithField(size_t field, T v, size_t model = 1) const {
    auto bytes = Good();
    Poke(&bytes, Model(model, field), v);
    return LoadError(bytes);
  }
  static std::vector<uint8_t>* good_;
};
std::vector<uint8_t>* CraftedModelFile::good_ = nullptr;

#define EXPECT_NAMES(error, field)                                    \
  do {                                                                \
    const std::string e_ = (error);                                   \
    EXPECT_NE(e_.find("crafted.bin"), std::string::npos) << e_;       \
    EXPECT_NE(e_.find("field '" field "'"), std::string::npos) << e_; \
  } while (0)

constexpr float kNanF = std::numeric_limits<float>::quiet_NaN();
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST_F(CraftedModelFile, TheGoodFileLoadsAndHasSeveralModels) {
  const auto bytes = Good();
  ASSERT_GT(Peek<uint64_t>(bytes, kCountAt), 2u);
  EXPECT_EQ(LoadError(bytes, false), "(accepted)");
}

TEST_F(CraftedModelFile, CountIsCheckedAgainstTheFileSizeBeforeAllocating) {
  auto bytes = Good();
  const uint64_t count = Peek<uint64_t>(bytes, kCountAt);
  Poke(&bytes, kCountAt, count + 1);
  EXPECT_NAMES(LoadError(bytes), "count");
  // A count that would ask for exabytes is refused before any reserve.
  Poke(&bytes, kCountAt, uint64_t{1} << 62);
  EXPECT_NAMES(LoadError(bytes), "count");
  // Truncated mid-record and resealed: the size no longer fits the count.
  bytes = Good();
  bytes.erase(bytes.begin() + Model(1, 10), bytes.begin() + Model(1, 60));
  EXPECT_NAMES(LoadError(bytes), "count");
  // A whole record dropped but the count kept, and a record of padding added.
  bytes = Good();
  bytes.erase(bytes.begin() + Model(0, 0), bytes.begin() + Model(1, 0));
  EXPECT_NAMES(LoadError(bytes), "count");
  bytes = Good();
  bytes.insert(bytes.end() - 8, kModelRecordBytes, 0);
  EXPECT_NAMES(LoadError(bytes), "count");
}

TEST_F(CraftedModelFile, UnsealedChangesAreCorruption) {
  auto bytes = Good();
  Poke(&bytes, Model(1, kB), 0.02f);
  EXPECT_NE(LoadError(bytes, false).find("checksum"), std::string::npos);
}

TEST_F(CraftedModelFile, GridCellOutsideItsRange) {
  for (double cell : {1e-300, 0.0, -0.05, kNan, kInf, 1e300}) {
    auto bytes = Good();
    Poke(&bytes, kCellAt, cell);
    EXPECT_NAMES(LoadError(bytes), "grid_cell_m");
  }
}

TEST_F(CraftedModelFile, CentreMustBeFinite) {
  EXPECT_NAMES(WithField(kXc + 8, kInf), "x_c");
  EXPECT_NAMES(WithField(kXc, kNan), "x_c");
  EXPECT_NAMES(WithField(kXc + 16, -1e12), "x_c");  // finite, but its grid cell overflows
}

TEST_F(CraftedModelFile, NormalAndTangentsMustBeUnitAndOrthogonal) {
  EXPECT_NAMES(WithField(kNc, kNanF), "N_c");
  const size_t nc = Model(1, kNc);
  auto bytes = Good();
  for (int k = 0; k < 3; ++k) Poke(&bytes, nc + 4 * k, 0.5f * Peek<float>(bytes, nc + 4 * k));
  EXPECT_NAMES(LoadError(bytes), "N_c");
  EXPECT_NAMES(WithField(kTu + 4, 2.0f), "t_u");
  EXPECT_NAMES(WithField(kTv, kNanF), "t_v");
  // Unit, but t_u copied from N_c.
  bytes = Good();
  std::memcpy(bytes.data() + Model(1, kTu), bytes.data() + nc, 12);
  EXPECT_NAMES(LoadError(bytes), "t_u");
  // Orthonormal, but left-handed: the model derives t_v = N_c x t_u, so it would flip v's slopes.
  bytes = Good();
  const size_t tv = Model(1, kTv);
  for (int k = 0; k < 3; ++k) Poke(&bytes, tv + 4 * k, -Peek<float>(bytes, tv + 4 * k));
  EXPECT_NAMES(LoadError(bytes), "t_v");
}

TEST_F(CraftedModelFile, BandwidthWithinTheLearnersBounds) {
  const BandwidthParams p;
  EXPECT_NAMES(WithField(kB, 1e-30f), "b");
  EXPECT_NAMES(WithField(kB, 0.0f), "b");
  EXPECT_NAMES(WithField(kB, -0.01f), "b");
  EXPECT_NAMES(WithField(kB, kNanF), "b");
  EXPECT_NAMES(WithField(kB, static_cast<float>(2 * p.b_max)), "b");
  // Within [b_min, b_max], but reaching hundreds of the file's smallest allowed cells.
  auto bytes = Good();
  IlluminationLearner l;
  Poke(&bytes, kCellAt, l.GridCellRange().first);
  Poke(&bytes, Model(0, kB), static_cast<float>(p.b_max));
  const std::string e = LoadError(bytes);
  EXPECT_NAMES(e, "b");
  EXPECT_NE(e.find("grid cells"), std::string::npos) << e;
}

TEST_F(CraftedModelFile, CovarianceSymmetricPositiveAndBounded) {
  const RlsParams rls;
  EXPECT_NAMES(WithField(kP, kNan), "P");
  EXPECT_NAMES(WithField(kP + 8 * 3, kInf), "P");
  EXPECT_NAMES(WithField(kP, 100 * rls.p_max), "P");  // P_00 above p_max
  EXPECT_NAMES(WithField(kP, -1.0), "P");             // indefinite
  EXPECT_NAMES(WithField(kP + 8 * 1, 1e39), "P");     // beyond the float it is kept in
  auto bytes = Good();
  for (int k = 0; k < 6; ++k) Poke(&bytes, Model(1, kP) + 8 * k, 0.0);
  EXPECT_NAMES(LoadError(bytes), "P");  // singular
}

TEST_F(CraftedModelFile, FitForgettingAndTracesMustBeFiniteAndInRange) {
  EXPECT_NAMES(WithField(kBeta + 4 * 5, std::numeric_limits<float>::infinity()), "beta");
  EXPECT_NAMES(WithField(kLambda, 0.0f), "lambda");
  EXPECT_NAMES(WithField(kLambda, 1.5f), "lambda");
  EXPECT_NAMES(WithField(kLambda, kNanF), "lambda");
  EXPECT_NAMES(WithField(kW, -1.0f), "W");
  EXPECT_NAMES(WithField(kE, kNanF), "E");
}

TEST_F(CraftedModelFile, TheErrorNamesTheModelsIndex) {
  const size_t last = Peek<uint64_t>(Good(), kCountAt) - 1;
  const std::string e = WithField(kB, -1.0f, last);
  EXPECT_NE(e.find("model " + std::to_string(last) + ":"), std::string::npos) << e;
}

TEST_F(CraftedModelFile, AFailedLoadLeavesTheLearnerAsItWas) {
  auto bytes = Good();
  IlluminationLearner l;
  LoadModelsFromBytes(bytes, "good.bin", &l);
  const size_t before = l.models();
  Poke(&bytes, Model(before - 1, kLambda), 2.0f);
  Reseal(&bytes);
  EXPECT_THROW(LoadModelsFromBytes(bytes, "crafted.bin", &l), ModelFileError);
  EXPECT_EQ(l.models(), before);
}

}  // namespace
}  // namespace relume::illum

namespace relume::illum {
namespace {

// A run whose out folder holds nothing else (launch/learn.yaml with feedback_every=0) still
// saves its models: the folder is made, and the file reads back byte for byte.
TEST(ModelFile, SaveMakesTheFolder) {
  const fs::path dir = fs::temp_directory_path() / "relume_models_fresh_dir";
  fs::remove_all(dir);
  IlluminationLearner l;
  std::mt19937 rng(5);
  auto s = test::PlaneSamples(
      Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.05, 0.004,
      [](double, double) { return Eigen::Vector3f::Constant(0.4f); }, 0.01, rng);
  l.LearnFrame(s.Batch());
  const fs::path path = dir / "a" / "models.bin";
  SaveModels(l, l.grid_cell_m(), path.string());
  ASSERT_TRUE(fs::exists(path));
  const fs::path again = fs::temp_directory_path() / "relume_models_fresh_again.bin";
  SaveModels(l, l.grid_cell_m(), again.string());
  std::ifstream a(path, std::ios::binary), b(again, std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}),
            std::string(std::istreambuf_iterator<char>(b), {}));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace relume::illum
