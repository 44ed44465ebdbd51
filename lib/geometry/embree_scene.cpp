#include "lib/geometry/embree_scene.h"

#include <cmath>

#include <embree3/rtcore.h>
#include <tbb/parallel_for.h>

namespace relume::geometry {

EmbreeDevice::EmbreeDevice(const std::string& config) {
  device_ = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!device_) {
    throw EmbreeError("Embree: cannot create device (error " +
                      std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
  }
  rtcSetDeviceErrorFunction(
      device_,
      [](void* user, RTCError code, const char* message) {
        OnError(user, static_cast<int>(code), message);
      },
      this);
}

EmbreeDevice::~EmbreeDevice() {
  rtcReleaseDevice(device_);
}

void EmbreeDevice::OnError(void* self, int code, const char* message) {
  auto* d = static_cast<EmbreeDevice*>(self);
  std::lock_guard<std::mutex> lock(d->mutex_);
  if (d->error_.empty()) {
    d->error_ = "Embree error " + std::to_string(code) + ": " + (message ? message : "");
  }
}

void EmbreeDevice::Check(const char* what) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!error_.empty()) {
    std::string e = std::string(what) + ": " + error_;
    error_.clear();
    throw EmbreeError(e);
  }
}

EmbreeScene::EmbreeScene(std::shared_ptr<const EmbreeDevice> device) : device_(std::move(device)) {
  scene_ = rtcNewScene(device_->get());
  device_->Check("rtcNewScene");
  rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
}

EmbreeScene::~EmbreeScene() {
  if (scene_) rtcReleaseScene(scene_);
}

uint32_t EmbreeScene::AddMesh(const core::TriangleMesh& mesh) {
  if (committed_) throw EmbreeError("EmbreeScene::AddMesh after Commit");
  for (const auto& v : mesh.vertices) {
    if (!v.allFinite()) throw EmbreeError(mesh.source + ": mesh has a non-finite vertex");
  }
  RTCGeometry g = rtcNewGeometry(device_->get(), RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
      g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.vertices.size()));
  auto* ib = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
      g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), mesh.triangles.size()));
  device_->Check("rtcSetNewGeometryBuffer");
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    for (int k = 0; k < 3; ++k) vb[3 * i + k] = mesh.vertices[i][k];
  }
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) ib[3 * i + k] = static_cast<uint32_t>(mesh.triangles[i][k]);
  }
  rtcCommitGeometry(g);
  const uint32_t id = rtcAttachGeometry(scene_, g);
  rtcReleaseGeometry(g);
  device_->Check("rtcAttachGeometry");
  triangle_counts_.push_back(mesh.triangles.size());
  return id;
}

uint32_t EmbreeScene::AddSpheres(const std::vector<Eigen::Vector4f>& spheres) {
  if (committed_) throw EmbreeError("EmbreeScene::AddSpheres after Commit");
  for (const auto& s : spheres) {
    if (!s.allFinite() || !(s.w() > 0))
      throw EmbreeError("sphere needs a finite centre and radius > 0");
  }
  RTCGeometry g = rtcNewGeometry(device_->get(), RTC_GEOMETRY_TYPE_SPHERE_POINT);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
      g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), spheres.size()));
  device_->Check("rtcSetNewGeometryBuffer");
  for (size_t i = 0; i < spheres.size(); ++i) {
    for (int k = 0; k < 4; ++k) vb[4 * i + k] = spheres[i][k];
  }
  rtcCommitGeometry(g);
  const uint32_t id = rtcAttachGeometry(scene_, g);
  rtcReleaseGeometry(g);
  device_->Check("rtcAttachGeometry");
  triangle_counts_.push_back(0);
  return id;
}

void EmbreeScene::Commit() {
  rtcCommitScene(scene_);
  device_->Check("rtcCommitScene");
  committed_ = true;
}

namespace {

constexpr int kPacket = 16;

void Fill(RTCRayHit& rh, const Ray& r) {
  rh.ray.org_x = r.origin.x();
  rh.ray.org_y = r.origin.y();
  rh.ray.org_z = r.origin.z();
  rh.ray.dir_x = r.direction.x();
  rh.ray.dir_y = r.direction.y();
  rh.ray.dir_z = r.direction.z();
  rh.ray.tnear = r.t_near;
  rh.ray.tfar = r.t_far;
  rh.ray.time = 0;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

Hit Read(const RTCRayHit& rh) {
  Hit h;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
  h.t = rh.ray.tfar;
  h.Ng = Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
  h.geom_id = rh.hit.geomID;
  h.prim_id = rh.hit.primID;
  h.u = rh.hit.u;
  h.v = rh.hit.v;
  return h;
}

}  // namespace

void EmbreeScene::IntersectPackets(const Ray* rays, Hit* hits, size_t n, size_t first_packet,
                                   size_t end_packet) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  // Coherent primary rays: flag it, so Embree may trace the packet together.
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRayHit16 packet;
  alignas(64) int valid[kPacket];
  for (size_t p = first_packet; p != end_packet; ++p) {
    const size_t first = p * kPacket;
    const int count = static_cast<int>(std::min<size_t>(kPacket, n - first));
    for (int i = 0; i < kPacket; ++i) {
      valid[i] = i < count ? -1 : 0;
      const Ray& r = rays[first + std::min(i, count - 1)];
      packet.ray.org_x[i] = r.origin.x();
      packet.ray.org_y[i] = r.origin.y();
      packet.ray.org_z[i] = r.origin.z();
      packet.ray.dir_x[i] = r.direction.x();
      packet.ray.dir_y[i] = r.direction.y();
      packet.ray.dir_z[i] = r.direction.z();
      packet.ray.tnear[i] = r.t_near;
      packet.ray.tfar[i] = r.t_far;
      packet.ray.time[i] = 0;
      packet.ray.mask[i] = 0xffffffffu;
      packet.ray.id[i] = 0;
      packet.ray.flags[i] = 0;
      packet.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
      packet.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, scene_, &ctx, &packet);
    for (int i = 0; i < count; ++i) {
      Hit& h = hits[first + i];
      if (packet.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) {
        h = Hit{};
        continue;
      }
      h.t = packet.ray.tfar[i];
      h.Ng =
          Eigen::Vector3f(packet.hit.Ng_x[i], packet.hit.Ng_y[i], packet.hit.Ng_z[i]).normalized();
      h.geom_id = packet.hit.geomID[i];
      h.prim_id = packet.hit.primID[i];
      h.u = packet.hit.u[i];
      h.v = packet.hit.v[i];
    }
  }
}

void EmbreeScene::Intersect(const Ray* rays, Hit* hits, size_t n) const {
  if (!committed_) throw EmbreeError("EmbreeScene::Intersect before Commit");
  const size_t packets = (n + kPacket - 1) / kPacket;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, packets, 64), [&](const auto& range) {
    IntersectPackets(rays, hits, n, range.begin(), range.end());
  });
}

void EmbreeScene::IntersectHere(const Ray* rays, Hit* hits, size_t n) const {
  if (!committed_) throw EmbreeError("EmbreeScene::Intersect before Commit");
  IntersectPackets(rays, hits, n, 0, (n + kPacket - 1) / kPacket);
}

Hit EmbreeScene::Intersect(const Ray& ray) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  Fill(rh, ray);
  rtcIntersect1(scene_, &ctx, &rh);
  return Read(rh);
}

Eigen::AlignedBox3f EmbreeScene::Bounds() const {
  if (!committed_) throw EmbreeError("EmbreeScene::Bounds before Commit");
  RTCBounds b;
  rtcGetSceneBounds(scene_, &b);
  return Eigen::AlignedBox3f(Eigen::Vector3f(b.lower_x, b.lower_y, b.lower_z),
                             Eigen::Vector3f(b.upper_x, b.upper_y, b.upper_z));
}

bool EmbreeScene::Occluded(const Ray& ray) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r;
  r.org_x = ray.origin.x();
  r.org_y = ray.origin.y();
  r.org_z = ray.origin.z();
  r.dir_x = ray.direction.x();
  r.dir_y = ray.direction.y();
  r.dir_z = ray.direction.z();
  r.tnear = ray.t_near;
  r.tfar = ray.t_far;
  r.time = 0;
  r.mask = 0xffffffffu;
  r.id = 0;
  r.flags = 0;
  rtcOccluded1(scene_, &ctx, &r);
  return r.tfar < 0;  // Embree sets tfar to -inf on a hit
}

}  // namespace relume::geometry
