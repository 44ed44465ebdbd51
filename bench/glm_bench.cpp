// GLM against Eigen on the work relume's geometry does most: transforming points by a pose and
// taking dot products with normals (10 M points, one thread). Baseline in the same run: Eigen.
//
//   glm_bench [points=10000000]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  const size_t n = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 10000000;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> U(-3, 3);
  std::vector<Eigen::Vector3f> pe(n);
  std::vector<glm::vec3> pg(n);
  for (size_t i = 0; i < n; ++i) {
    pe[i] = {U(rng), U(rng), U(rng)};
    pg[i] = {pe[i].x(), pe[i].y(), pe[i].z()};
  }
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = Eigen::AngleAxisf(0.3f, Eigen::Vector3f(1, 2, 3).normalized()).matrix();
  T.translation() = Eigen::Vector3f(0.1f, -0.2f, 1.5f);
  glm::mat4 G(1.0f);
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) G[c][r] = T.matrix()(r, c);
  }
  const Eigen::Vector3f ne = Eigen::Vector3f(0.2f, 0.3f, 0.9f).normalized();
  const glm::vec3 ng(ne.x(), ne.y(), ne.z());
  auto time = [](auto&& f) {
    const auto t0 = Clock::now();
    const double s = f();
    return std::make_pair(std::chrono::duration<double, std::milli>(Clock::now() - t0).count(), s);
  };
  for (int round = 0; round < 3; ++round) {
    const auto [eigen_ms, es] = time([&] {
      double s = 0;
      for (size_t i = 0; i < n; ++i) s += ne.dot(T * pe[i]);
      return s;
    });
    const auto [glm_ms, gs] = time([&] {
      double s = 0;
      for (size_t i = 0; i < n; ++i) s += glm::dot(ng, glm::vec3(G * glm::vec4(pg[i], 1.0f)));
      return s;
    });
    std::printf("%zu points: Eigen %.1f ms, GLM %.1f ms, ratio GLM / Eigen %.2f (sums %.3g %.3g)\n",
                n, eigen_ms, glm_ms, glm_ms / eigen_ms, es, gs);
  }
  return 0;
}
