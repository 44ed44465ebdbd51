#include "lib/io/rosbag_log.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <console_bridge/console.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include "lib/io/ros1_frame_exposure.h"

namespace relume::io {
namespace {

constexpr const char* kImage = "sensor_msgs/Image";
constexpr const char* kCompressed = "sensor_msgs/CompressedImage";
constexpr const char* kCameraInfo = "sensor_msgs/CameraInfo";
constexpr const char* kPoseStamped = "geometry_msgs/PoseStamped";
constexpr const char* kTfMessage = "tf2_msgs/TFMessage";
constexpr const char* kFrameExposure = "relume_msgs/FrameExposure";
constexpr const char* kTf = "/tf";
constexpr const char* kTfStatic = "/tf_static";

// tf2 refuses frame ids with a leading '/', which ROS's older drivers (and the TUM bags) wrote.
std::string StripSlash(const std::string& frame) {
  size_t i = 0;
  while (i < frame.size() && frame[i] == '/') ++i;
  return frame.substr(i);
}

int64_t StampNs(const std_msgs::Header& h, const rosbag::MessageInstance& m) {
  const int64_t s = static_cast<int64_t>(h.stamp.toNSec());
  return s != 0 ? s : static_cast<int64_t>(m.getTime().toNSec());
}

ros::Time RosTime(int64_t stamp_ns) {
  ros::Time t;
  t.fromNSec(static_cast<uint64_t>(std::max<int64_t>(stamp_ns, 1)));
  return t;
}

Eigen::Isometry3d IsometryFrom(double tx, double ty, double tz, double qx, double qy, double qz,
                               double qw, const std::string& what) {
  const double n = std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
  if (!std::isfinite(tx + ty + tz + n) || std::abs(n - 1) > 1e-3) {
    throw std::runtime_error(what + " is not a rigid transform (translation not finite, or |q| = " +
                             std::to_string(n) + ")");
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(tx, ty, tz);
  return T;
}

struct StampedMsg {
  int64_t stamp_ns;
  size_t index;
};

}  // namespace

struct RosbagReader::Impl {
  std::string path;
  RosbagTopics topics;
  int64_t max_diff_ns = 0;
  rosbag::Bag bag;
  bool color_compressed = false, depth_compressed = false;
  std::optional<RosCameraInfo> info;
  std::string depth_encoding, camera_frame, first_pose_failure;
  // Paired (colour index, depth index), by colour stamp, and each pair's pose.
  std::vector<std::pair<size_t, size_t>> pairs;
  std::vector<int64_t> pair_stamp_ns;
  std::vector<int64_t> pair_depth_stamp_ns;
  std::vector<std::optional<Eigen::Isometry3d>> pair_pose;
  std::vector<double> pair_exposure_s;              // 0: none
  bool has_exposure = false;                        // the exposure topic is in the bag
  std::map<size_t, size_t> color_pair, depth_pair;  // message index -> pair

  // Playback: one pass over the colour and depth topics, holding messages until their pair is
  // next.
  std::unique_ptr<rosbag::View> view;
  rosbag::View::iterator it;
  size_t color_seen = 0, depth_seen = 0, next_pair = 0;
  std::map<size_t, rosbag::MessageInstance> color_held, depth_held;

  std::string Where(const std::string& topic, size_t index) const {
    return path + ": topic '" + topic + "' message #" + std::to_string(index);
  }

  [[noreturn]] void Fail(const std::string& what) const { throw RosbagError(path + ": " + what); }

  std::string ListTopics(rosbag::View& all) const {
    std::string out;
    for (const rosbag::ConnectionInfo* c : all.getConnections()) {
      out += (out.empty() ? "" : ", ") + c->topic + " (" + c->datatype + ")";
    }
    return out.empty() ? "none" : out;
  }

  void Open();
  void Index();
  void ComputePoses(const tf2::BufferCore* tf,
                    const std::vector<std::pair<int64_t, Eigen::Isometry3d>>& poses);
  BagFrame Decode(size_t pair, const rosbag::MessageInstance& color,
                  const rosbag::MessageInstance& depth, double depth_scale, int width,
                  int height) const;
};

void RosbagReader::Impl::Open() {
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    Fail(std::string("cannot be read as a ROS bag: ") + e.what() +
         " (a bag cut short has lost its index; `rosbag reindex` recovers what was written)");
  }
  rosbag::View all(bag);
  std::map<std::string, std::string> types;
  for (const rosbag::ConnectionInfo* c : all.getConnections()) types[c->topic] = c->datatype;
  auto require = [&](const std::string& topic, std::vector<std::string> allowed, const char* role) {
    auto t = types.find(topic);
    if (t == types.end()) {
      Fail(std::string(role) + " topic '" + topic + "' is not in the bag; it has " +
           ListTopics(all));
    }
    if (std::find(allowed.begin(), allowed.end(), t->second) == allowed.end()) {
      std::string want;
      for (const auto& a : allowed) want += (want.empty() ? "" : " or ") + a;
      Fail(std::string(role) + " topic '" + topic + "' carries " + t->second + ", not " + want);
    }
    return t->second;
  };
  if (topics.color == topics.depth)
    Fail("the colour and depth topics are both '" + topics.color + "'");
  color_compressed = require(topics.color, {kImage, kCompressed}, "colour") == kCompressed;
  depth_compressed = require(topics.depth, {kImage, kCompressed}, "depth") == kCompressed;
  if (!topics.pose.empty()) {
    require(topics.pose, {kPoseStamped}, "pose");
  } else if (types.count(kTf) == 0 && types.count(kTfStatic) == 0) {
    Fail("no pose topic was given and the bag has neither /tf nor /tf_static; it has " +
         ListTopics(all) + " (set pose_topic to a geometry_msgs/PoseStamped topic)");
  }
  for (const char* t : {kTf, kTfStatic}) {
    if (topics.pose.empty() && types.count(t)) require(t, {kTfMessage}, "tf");
  }
  if (!topics.info.empty() && types.count(topics.info))
    require(topics.info, {kCameraInfo}, "camera info");
  has_exposure = !topics.exposure.empty() && types.count(topics.exposure);
  if (has_exposure) require(topics.exposure, {kFrameExposure}, "exposure");
}

void RosbagReader::Impl::Index() {
  std::vector<std::string> wanted = {topics.color, topics.depth};
  if (!topics.info.empty()) wanted.push_back(topics.info);
  if (has_exposure) wanted.push_back(topics.exposure);
  if (!topics.pose.empty()) {
    wanted.push_back(topics.pose);
  } else {
    wanted.push_back(kTf);
    wanted.push_back(kTfStatic);
  }
  rosbag::View view(bag, rosbag::TopicQuery(wanted));
  const double span_s = (view.getEndTime() - view.getBeginTime()).toSec();
  // Keep every transform of the bag: the frames are looked up after the whole bag is read.
  auto tf = std::make_unique<tf2::BufferCore>(ros::Duration(std::min(span_s + 60.0, 2.0e9)));
  std::vector<StampedMsg> color, depth;
  std::vector<std::pair<int64_t, Eigen::Isometry3d>> poses;
  std::map<int64_t, double> exposure_s;  // by stamp
  size_t n_color = 0, n_depth = 0, n_info = 0, n_pose = 0, n_exposure = 0;
  std::map<std::string, size_t> n_tf;
  std::string color_frame;
  // Where the pass is, for errors thrown from inside ROS's deserialisation.
  std::string at_topic;
  size_t at_index = 0;
  try {
    for (const rosbag::MessageInstance& m : view) {
      const std::string& topic = m.getTopic();
      at_topic = topic;
      if (topic == topics.color || topic == topics.depth) {
        const bool is_color = topic == topics.color;
        const size_t index = is_color ? n_color++ : n_depth++;
        at_index = index;
        std_msgs::Header header;
        std::string encoding;
        if (is_color ? color_compressed : depth_compressed) {
          auto msg = m.instantiate<sensor_msgs::CompressedImage>();
          if (!msg) throw RosbagError(Where(topic, index) + ": does not deserialise");
          header = msg->header;
          encoding = msg->format;
        } else {
          auto msg = m.instantiate<sensor_msgs::Image>();
          if (!msg) throw RosbagError(Where(topic, index) + ": does not deserialise");
          header = msg->header;
          encoding = msg->encoding;
        }
        (is_color ? color : depth).push_back({StampNs(header, m), index});
        if (is_color && index == 0) color_frame = StripSlash(header.frame_id);
        if (!is_color && index == 0) depth_encoding = encoding;
      } else if (topic == topics.info) {
        const size_t index = n_info++;
        at_index = index;
        if (info) continue;
        auto msg = m.instantiate<sensor_msgs::CameraInfo>();
        if (!msg) throw RosbagError(Where(topic, index) + ": does not deserialise");
        RosCameraInfo ci;
        ci.width = msg->width;
        ci.height = msg->height;
        ci.distortion_model = msg->distortion_model;
        ci.D = msg->D;
        std::copy(msg->K.begin(), msg->K.end(), ci.K.begin());
        info = ci;
      } else if (has_exposure && topic == topics.exposure) {
        const size_t index = n_exposure++;
        at_index = index;
        auto msg = m.instantiate<relume_msgs::FrameExposure>();
        if (!msg) throw RosbagError(Where(topic, index) + ": does not deserialise");
        if (!(std::isfinite(msg->exposure_s) && msg->exposure_s > 0)) {
          throw RosbagError(Where(topic, index) + ": exposure_s is " +
                            std::to_string(msg->exposure_s) + ", not a positive time");
        }
        const int64_t t = StampNs(msg->header, m);
        if (!exposure_s.emplace(t, msg->exposure_s).second) {
          throw RosbagError(Where(topic, index) + ": a second exposure for stamp " +
                            FormatStamp(t));
        }
      } else if (!topics.pose.empty() && topic == topics.pose) {
        const size_t index = n_pose++;
        at_index = index;
        auto msg = m.instantiate<geometry_msgs::PoseStamped>();
        if (!msg) throw RosbagError(Where(topic, index) + ": does not deserialise");
        const auto& p = msg->pose;
        try {
          poses.emplace_back(
              StampNs(msg->header, m),
              IsometryFrom(p.position.x, p.position.y, p.position.z, p.orientation.x,
                           p.orientation.y, p.orientation.z, p.orientation.w, "the pose"));
        } catch (const std::runtime_error& e) {
          throw RosbagError(Where(topic, index) + ": " + e.what());
        }
      } else if (topic == kTf || topic == kTfStatic) {
        const size_t index = n_tf[topic]++;
        at_index = index;
        auto msg = m.instantiate<tf2_msgs::TFMessage>();
        if (!msg) throw RosbagError(Where(topic, index) + ": does not deserialise");
        for (geometry_msgs::TransformStamped t : msg->transforms) {
          t.header.frame_id = StripSlash(t.header.frame_id);
          t.child_frame_id = StripSlash(t.child_frame_id);
          const auto& r = t.transform.rotation;
          const auto& x = t.transform.translation;
          try {
            IsometryFrom(x.x, x.y, x.z, r.x, r.y, r.z, r.w,
                         "the transform " + t.header.frame_id + " -> " + t.child_frame_id);
          } catch (const std::runtime_error& e) {
            throw RosbagError(Where(topic, index) + ": " + e.what());
          }
          tf->setTransform(t, "bag", topic == kTfStatic);
        }
      }
    }
  } catch (const rosbag::BagException& e) {
    Fail(std::string("reading failed: ") + e.what() +
         " (a bag cut short has lost its index; `rosbag reindex` recovers what was written)");
  } catch (const RosbagError&) {
    throw;
  } catch (const std::exception& e) {  // ros::serialization's, for a message cut or malformed
    throw RosbagError(Where(at_topic, at_index) + ": " + e.what());
  }
  if (n_color == 0) Fail("colour topic '" + topics.color + "' has no messages");
  if (n_depth == 0) {
    Fail("colour topic '" + topics.color + "' has " + std::to_string(n_color) +
         " messages but depth topic '" + topics.depth + "' has none");
  }
  // Pairing works in stamp order; messages keep their index in the bag's order.
  auto by_stamp = [](const StampedMsg& a, const StampedMsg& b) {
    return a.stamp_ns != b.stamp_ns ? a.stamp_ns < b.stamp_ns : a.index < b.index;
  };
  std::sort(color.begin(), color.end(), by_stamp);
  std::sort(depth.begin(), depth.end(), by_stamp);
  std::vector<int64_t> cs(color.size()), ds(depth.size());
  for (size_t i = 0; i < color.size(); ++i) cs[i] = color[i].stamp_ns;
  for (size_t i = 0; i < depth.size(); ++i) ds[i] = depth[i].stamp_ns;
  for (const auto& [i, j] : AssociateStamps(cs, ds, max_diff_ns)) {
    color_pair[color[i].index] = pairs.size();
    depth_pair[depth[j].index] = pairs.size();
    pairs.emplace_back(color[i].index, depth[j].index);
    pair_stamp_ns.push_back(color[i].stamp_ns);
    pair_depth_stamp_ns.push_back(depth[j].stamp_ns);
    const auto e = exposure_s.find(color[i].stamp_ns);
    pair_exposure_s.push_back(e != exposure_s.end() ? e->second : 0.0);
  }
  if (pairs.empty()) {
    Fail("no message of colour topic '" + topics.color + "' (" + std::to_string(n_color) +
         ") has a message of depth topic '" + topics.depth + "' (" + std::to_string(n_depth) +
         ") within " + std::to_string(max_diff_ns * 1e-9) + " s of its stamp");
  }
  camera_frame = topics.camera_frame.empty() ? color_frame : StripSlash(topics.camera_frame);
  ComputePoses(topics.pose.empty() ? tf.get() : nullptr, poses);
}

void RosbagReader::Impl::ComputePoses(
    const tf2::BufferCore* tf, const std::vector<std::pair<int64_t, Eigen::Isometry3d>>& poses) {
  pair_pose.assign(pairs.size(), std::nullopt);
  std::vector<StampedPose> trajectory;
  for (const auto& [t, T] : poses) trajectory.push_back({t, T});
  std::sort(trajectory.begin(), trajectory.end(),
            [](const StampedPose& a, const StampedPose& b) { return a.stamp_ns < b.stamp_ns; });
  const std::string world = StripSlash(topics.world_frame);
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (!tf) {
      pair_pose[k] = PoseAt(trajectory, pair_stamp_ns[k], max_diff_ns);
      if (!pair_pose[k] && first_pose_failure.empty()) {
        first_pose_failure = "no message of pose topic '" + topics.pose + "' within " +
                             std::to_string(max_diff_ns * 1e-9) + " s of stamp " +
                             FormatStamp(pair_stamp_ns[k]);
      }
      continue;
    }
    if (camera_frame.empty()) {
      if (first_pose_failure.empty()) {
        first_pose_failure = "the colour images have no frame_id; set camera_frame";
      }
      continue;
    }
    try {
      ros::Time t;
      t.fromNSec(static_cast<uint64_t>(pair_stamp_ns[k]));
      const geometry_msgs::TransformStamped w = tf->lookupTransform(world, camera_frame, t);
      const auto& x = w.transform.translation;
      const auto& r = w.transform.rotation;
      pair_pose[k] = IsometryFrom(x.x, x.y, x.z, r.x, r.y, r.z, r.w, "tf " + world);
    } catch (const tf2::TransformException& e) {
      if (first_pose_failure.empty()) {
        first_pose_failure = "tf has no " + world + " -> " + camera_frame + " at stamp " +
                             FormatStamp(pair_stamp_ns[k]) + ": " + e.what();
      }
    }
  }
}

BagFrame RosbagReader::Impl::Decode(size_t k, const rosbag::MessageInstance& cm,
                                    const rosbag::MessageInstance& dm, double depth_scale,
                                    int width, int height) const {
  BagFrame f;
  f.color_index = pairs[k].first;
  f.depth_index = pairs[k].second;
  f.stamp_ns = pair_stamp_ns[k];
  f.depth_stamp_ns = pair_depth_stamp_ns[k];
  f.world_from_camera = pair_pose[k];
  f.exposure_s = pair_exposure_s[k];
  auto check = [&](const cv::Mat& m, const std::string& topic, size_t index) {
    if (m.cols != width || m.rows != height) {
      throw RosbagError(Where(topic, index) + ": image is " + std::to_string(m.cols) + "x" +
                        std::to_string(m.rows) + ", the calibration's " + std::to_string(width) +
                        "x" + std::to_string(height));
    }
  };
  try {
    if (color_compressed) {
      auto msg = cm.instantiate<sensor_msgs::CompressedImage>();
      if (!msg) throw RosImageError("does not deserialise");
      f.frame_id = msg->header.frame_id;
      f.color_bgr8 = ColorFromCompressed(msg->format, msg->data.data(), msg->data.size());
    } else {
      auto msg = cm.instantiate<sensor_msgs::Image>();
      if (!msg) throw RosImageError("does not deserialise");
      f.frame_id = msg->header.frame_id;
      f.color_bgr8 = ColorFromRosImage({msg->height, msg->width, msg->encoding, msg->is_bigendian,
                                        msg->step, msg->data.data(), msg->data.size()});
    }
  } catch (const RosImageError& e) {
    throw RosbagError(Where(topics.color, f.color_index) + ": " + e.what());
  } catch (const std::exception& e) {  // rosbag's and ros::serialization's
    throw RosbagError(Where(topics.color, f.color_index) + ": " + e.what());
  }
  check(f.color_bgr8, topics.color, f.color_index);
  try {
    if (depth_compressed) {
      auto msg = dm.instantiate<sensor_msgs::CompressedImage>();
      if (!msg) throw RosImageError("does not deserialise");
      f.depth_raw = DepthFromCompressed(msg->format, msg->data.data(), msg->data.size(),
                                        depth_scale, &f.depth_out_of_range);
    } else {
      auto msg = dm.instantiate<sensor_msgs::Image>();
      if (!msg) throw RosImageError("does not deserialise");
      f.depth_raw = DepthFromRosImage({msg->height, msg->width, msg->encoding, msg->is_bigendian,
                                       msg->step, msg->data.data(), msg->data.size()},
                                      depth_scale, &f.depth_out_of_range);
    }
  } catch (const RosImageError& e) {
    throw RosbagError(Where(topics.depth, f.depth_index) + ": " + e.what());
  } catch (const std::exception& e) {  // rosbag's and ros::serialization's
    throw RosbagError(Where(topics.depth, f.depth_index) + ": " + e.what());
  }
  check(f.depth_raw, topics.depth, f.depth_index);
  return f;
}

RosbagReader::RosbagReader(const std::string& path, const RosbagTopics& topics,
                           double max_difference_s)
    : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->topics = topics;
  if (!(max_difference_s >= 0) || !std::isfinite(max_difference_s)) {
    throw RosbagError(path + ": max_difference_s must be finite and >= 0");
  }
  impl_->max_diff_ns = static_cast<int64_t>(std::llround(max_difference_s * 1e9));
  impl_->Open();
  impl_->Index();
  Rewind();
}

RosbagReader::~RosbagReader() = default;

const std::string& RosbagReader::path() const {
  return impl_->path;
}
size_t RosbagReader::frames() const {
  return impl_->pairs.size();
}
const std::optional<RosCameraInfo>& RosbagReader::camera_info() const {
  return impl_->info;
}
const std::string& RosbagReader::depth_encoding() const {
  return impl_->depth_encoding;
}
const std::string& RosbagReader::first_pose_failure() const {
  return impl_->first_pose_failure;
}
size_t RosbagReader::frames_with_exposure() const {
  return static_cast<size_t>(std::count_if(impl_->pair_exposure_s.begin(),
                                           impl_->pair_exposure_s.end(),
                                           [](double e) { return e > 0; }));
}
size_t RosbagReader::frames_with_pose() const {
  return static_cast<size_t>(std::count_if(impl_->pair_pose.begin(), impl_->pair_pose.end(),
                                           [](const auto& p) { return p.has_value(); }));
}

void RosbagReader::Rewind() {
  Impl& d = *impl_;
  d.view = std::make_unique<rosbag::View>(
      d.bag, rosbag::TopicQuery(std::vector<std::string>{d.topics.color, d.topics.depth}));
  d.it = d.view->begin();
  d.color_seen = d.depth_seen = d.next_pair = 0;
  d.color_held.clear();
  d.depth_held.clear();
}

std::optional<BagFrame> RosbagReader::Next(double depth_scale, int width, int height) {
  Impl& d = *impl_;
  if (d.next_pair == d.pairs.size()) return std::nullopt;
  const auto [ci, di] = d.pairs[d.next_pair];
  try {
    while (!d.color_held.count(ci) || !d.depth_held.count(di)) {
      if (d.it == d.view->end()) {
        d.Fail("the bag ended before frame " + std::to_string(d.next_pair) + " (colour #" +
               std::to_string(ci) + ", depth #" + std::to_string(di) + ")");
      }
      const rosbag::MessageInstance& m = *d.it;
      const bool is_color = m.getTopic() == d.topics.color;
      const size_t index = is_color ? d.color_seen++ : d.depth_seen++;
      auto& pair_of = is_color ? d.color_pair : d.depth_pair;
      auto p = pair_of.find(index);
      if (p != pair_of.end() && p->second >= d.next_pair) {
        (is_color ? d.color_held : d.depth_held).emplace(index, m);
      }
      ++d.it;
    }
  } catch (const rosbag::BagException& e) {
    d.Fail(std::string("reading failed: ") + e.what());
  }
  const size_t k = d.next_pair++;
  const rosbag::MessageInstance cm = d.color_held.at(ci), dm = d.depth_held.at(di);
  d.color_held.erase(ci);
  d.depth_held.erase(di);
  return d.Decode(k, cm, dm, depth_scale, width, height);
}

// ---- writing ----

struct RosbagWriter::Impl {
  rosbag::Bag bag;
};

RosbagWriter::RosbagWriter(const std::string& path) : impl_(std::make_unique<Impl>()), path_(path) {
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);
  try {
    impl_->bag.open(path, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    throw RosbagError(path + ": cannot create the bag: " + e.what());
  }
}

RosbagWriter::~RosbagWriter() {
  try {
    Close();
  } catch (const std::exception&) {
  }
}

void RosbagWriter::Close() {
  if (!impl_->bag.isOpen()) return;
  try {
    impl_->bag.close();
  } catch (const rosbag::BagException& e) {
    throw RosbagError(path_ + ": closing the bag failed: " + e.what());
  }
}

namespace {
template <typename M>
void Write(rosbag::Bag& bag, const std::string& path, const std::string& topic, int64_t stamp_ns,
           const M& msg) {
  try {
    bag.write(topic, RosTime(stamp_ns), msg);
  } catch (const rosbag::BagException& e) {
    throw RosbagError(path + ": writing topic '" + topic + "' failed: " + e.what());
  }
}
}  // namespace

void RosbagWriter::WriteImage(const std::string& topic, int64_t stamp_ns,
                              const std::string& frame_id, const RosImageData& image) {
  sensor_msgs::Image m;
  m.header.stamp = RosTime(stamp_ns);
  m.header.frame_id = frame_id;
  m.height = image.height;
  m.width = image.width;
  m.encoding = image.encoding;
  m.is_bigendian = 0;
  m.step = image.step;
  m.data = image.data;
  Write(impl_->bag, path_, topic, stamp_ns, m);
  ++messages_;
}

void RosbagWriter::WriteCameraInfo(const std::string& topic, int64_t stamp_ns,
                                   const std::string& frame_id,
                                   const core::CameraIntrinsics& intrinsics) {
  const RosCameraInfo info = CameraInfoFromIntrinsics(intrinsics);
  sensor_msgs::CameraInfo m;
  m.header.stamp = RosTime(stamp_ns);
  m.header.frame_id = frame_id;
  m.width = info.width;
  m.height = info.height;
  m.distortion_model = info.distortion_model;
  m.D = info.D;
  std::copy(info.K.begin(), info.K.end(), m.K.begin());
  m.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  m.P = {info.K[0], 0, info.K[2], 0, 0, info.K[4], info.K[5], 0, 0, 0, 1, 0};
  Write(impl_->bag, path_, topic, stamp_ns, m);
  ++messages_;
}

void RosbagWriter::WritePose(const std::string& topic, int64_t stamp_ns,
                             const std::string& world_frame, const Eigen::Isometry3d& T) {
  geometry_msgs::PoseStamped m;
  m.header.stamp = RosTime(stamp_ns);
  m.header.frame_id = world_frame;
  const Eigen::Quaterniond q(T.rotation());
  m.pose.position.x = T.translation().x();
  m.pose.position.y = T.translation().y();
  m.pose.position.z = T.translation().z();
  m.pose.orientation.x = q.x();
  m.pose.orientation.y = q.y();
  m.pose.orientation.z = q.z();
  m.pose.orientation.w = q.w();
  Write(impl_->bag, path_, topic, stamp_ns, m);
  ++messages_;
}

void RosbagWriter::WriteExposure(const std::string& topic, int64_t stamp_ns,
                                 const std::string& frame_id, double exposure_s) {
  if (!(std::isfinite(exposure_s) && exposure_s > 0)) {
    throw RosbagError(path_ + ": topic '" + topic + "': exposure_s " + std::to_string(exposure_s) +
                      " is not a positive time");
  }
  relume_msgs::FrameExposure m;
  m.header.stamp = RosTime(stamp_ns);
  m.header.frame_id = frame_id;
  m.exposure_s = exposure_s;
  Write(impl_->bag, path_, topic, stamp_ns, m);
  ++messages_;
}

void RosbagWriter::WriteTf(int64_t stamp_ns, const std::string& parent, const std::string& child,
                           const Eigen::Isometry3d& T) {
  tf2_msgs::TFMessage m;
  geometry_msgs::TransformStamped t;
  t.header.stamp = RosTime(stamp_ns);
  t.header.frame_id = parent;
  t.child_frame_id = child;
  const Eigen::Quaterniond q(T.rotation());
  t.transform.translation.x = T.translation().x();
  t.transform.translation.y = T.translation().y();
  t.transform.translation.z = T.translation().z();
  t.transform.rotation.x = q.x();
  t.transform.rotation.y = q.y();
  t.transform.rotation.z = q.z();
  t.transform.rotation.w = q.w();
  m.transforms.push_back(t);
  Write(impl_->bag, path_, kTf, stamp_ns, m);
  ++messages_;
}

}  // namespace relume::io
