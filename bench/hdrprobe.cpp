#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include "lib/geometry/mesh_io.h"
#include "lib/illum/model_file.h"
#include "lib/illum/illumination_learner.h"
#include "lib/io/calibration_io.h"
#include "lib/io/color_linearizer.h"
#include "lib/render/hdr_fit.h"
using namespace relume;
int main() {
  const std::string root = "../shared/data/room_a";
  illum::IlluminationLearner l;
  illum::LoadModels("/tmp/learn_a/models.bin", &l);
  auto field = l.Snapshot();
  auto calib = io::LoadCalibration(root + "/calib/camera.yaml");
  auto mesh = std::make_shared<const geometry::TriangleMesh>(geometry::LoadMesh(root + "/mesh/scene.ply"));
  auto objs = render::LoadVirtualScene(root + "/virtual/objects.json");
  render::ArScene scene(mesh, objs, 0.1);
  nlohmann::json views; std::ifstream(root + "/eval/views.json") >> views;
  Eigen::Matrix4d M; for (int r=0;r<4;++r) for(int c=0;c<4;++c) M(r,c)=views[0]["pose"][r][c].get<double>();
  cv::Mat bg = cv::imread(root + "/eval/view0_real.png");
  io::ColorLinearizer lin(calib); cv::Mat linear, sat; lin.LinearizeImage(bg, &linear, &sat);
  geometry::PixelRayTable rays(calib.intrinsics);
  render::HdrFitParams p;
  auto obs = render::GatherHdrObservations(scene, *field, rays, Eigen::Isometry3d(M), linear, sat, p);
  Eigen::Vector3f a=Eigen::Vector3f::Zero(), b=a, i=a;
  for (auto& o: obs) { a+=o.A; b+=o.B; i+=o.I_B; }
  a/=obs.size(); b/=obs.size(); i/=obs.size();
  printf("n %zu  mean A %s  B %s  I_B %s  saturated models %zu\n", obs.size(), "", "", "", field->SaturatedModels(0.95));
  printf("A %f %f %f\nB %f %f %f\nI %f %f %f\n", a.x(),a.y(),a.z(), b.x(),b.y(),b.z(), i.x(),i.y(),i.z());
  for (int k=0;k<8;++k){auto&o=obs[k*obs.size()/8]; printf("  A %.3f B %.4f I %.3f  ratio I/A %.2f\n", o.A.y(), o.B.y(), o.I_B.y(), o.I_B.y()/o.A.y());}
  auto r = render::FitRhoAlpha(obs, p, true);
  printf("fit rho %f %f %f alpha %f\n", r.rho.x(), r.rho.y(), r.rho.z(), r.alpha_loss);
}
