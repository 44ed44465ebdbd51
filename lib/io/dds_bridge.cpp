#include "lib/io/dds_bridge.h"

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "geometry_msgs/msg/PoseStampedPubSubTypes.h"
#include "lib/io/shm_zombies.h"
#include "relume_msgs/msg/FrameExposurePubSubTypes.h"
#include "sensor_msgs/msg/CameraInfoPubSubTypes.h"
#include "sensor_msgs/msg/ImagePubSubTypes.h"

namespace relume::io {
namespace dds = eprosima::fastdds::dds;
namespace {

using Image = sensor_msgs::msg::dds_::Image_;
using CameraInfo = sensor_msgs::msg::dds_::CameraInfo_;
using PoseStamped = geometry_msgs::msg::dds_::PoseStamped_;
using FrameExposure = relume_msgs::msg::dds_::FrameExposure_;

std::string DdsTopic(const std::string& ros_topic) {
  return "rt" + (ros_topic.empty() || ros_topic[0] != '/' ? "/" + ros_topic : ros_topic);
}

eprosima::fastrtps::Duration_t Seconds(double s) {
  const double whole = std::floor(s);
  return {static_cast<int32_t>(whole), static_cast<uint32_t>((s - whole) * 1e9)};
}

template <class Sample>
void SetHeader(std_msgs::msg::dds_::Header_& h, const Sample& s) {
  const int64_t ns = std::max<int64_t>(s.stamp_ns, 0);
  h.stamp().sec(static_cast<int32_t>(ns / 1000000000));
  h.stamp().nanosec(static_cast<uint32_t>(ns % 1000000000));
  h.frame_id(s.frame_id);
}

template <class Sample>
void GetHeader(const std_msgs::msg::dds_::Header_& h, Sample* s) {
  s->stamp_ns = int64_t{h.stamp().sec()} * 1000000000 + h.stamp().nanosec();
  s->frame_id = h.frame_id();
}

dds::TypeSupport TypeFor(DdsKind kind) {
  switch (kind) {
    case DdsKind::kImage:
      return dds::TypeSupport(new sensor_msgs::msg::dds_::Image_PubSubType());
    case DdsKind::kCameraInfo:
      return dds::TypeSupport(new sensor_msgs::msg::dds_::CameraInfo_PubSubType());
    case DdsKind::kPose:
      return dds::TypeSupport(new geometry_msgs::msg::dds_::PoseStamped_PubSubType());
    case DdsKind::kExposure:
      return dds::TypeSupport(new relume_msgs::msg::dds_::FrameExposure_PubSubType());
  }
  throw DdsError("unknown DDS kind");
}

// One participant and its topics; both ends share the set-up and the tear-down.
struct Participant {
  dds::DomainParticipant* participant = nullptr;
  std::map<std::string, dds::Topic*> topics;  // by ROS name
  std::map<std::string, DdsKind> kinds;

  ShmZombies zombies;  // removed before this participant made its own segment

  Participant(int domain_id, const DdsQos& qos, dds::DomainParticipantListener* listener) {
    if (domain_id < 0 || domain_id > 232) {
      throw DdsError("domain_id " + std::to_string(domain_id) + " is outside DDS's 0..232");
    }
    if (!(qos.lease_s >= 0.5) || !std::isfinite(qos.lease_s)) {
      throw DdsError("lease_s must be >= 0.5 s, got " + std::to_string(qos.lease_s));
    }
    dds::DomainParticipantQos pqos = dds::PARTICIPANT_QOS_DEFAULT;
    pqos.name("relume");
    auto& discovery = pqos.wire_protocol().builtin.discovery_config;
    discovery.leaseDuration = Seconds(qos.lease_s);
    discovery.leaseDuration_announcementperiod = Seconds(qos.lease_s / 4);
    // Shared memory between processes on one host, with segments that hold several frames: with
    // Fast DDS's 512 kB segments and its UDP loopback, a 1.2 MB depth image lost fragments to
    // full buffers and waited a heartbeat for them (room_a: p99 56 ms, median 0.7 ms). UDP
    // stays for peers on other machines.
    // Dead processes' segments are freed here, since nothing else frees them (shm_zombies.h).
    zombies = RemoveZombieShmSegments();
    auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    shm->segment_size(32 * 1024 * 1024);
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    pqos.transport().use_builtin_transports = false;
    pqos.transport().user_transports.push_back(shm);
    pqos.transport().user_transports.push_back(udp);
    participant = dds::DomainParticipantFactory::get_instance()->create_participant(
        domain_id, pqos, listener, dds::StatusMask::none());
    if (!participant)
      throw DdsError("cannot create a DDS participant on domain " + std::to_string(domain_id));
  }
  ~Participant() {
    participant->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  }

  dds::Topic* Add(const std::string& ros_topic, DdsKind kind) {
    if (topics.count(ros_topic)) throw DdsError("topic '" + ros_topic + "' declared twice");
    dds::TypeSupport type = TypeFor(kind);
    type.register_type(participant);
    dds::Topic* t = participant->create_topic(DdsTopic(ros_topic), type.get_type_name(),
                                              dds::TOPIC_QOS_DEFAULT);
    if (!t) throw DdsError("cannot create DDS topic '" + DdsTopic(ros_topic) + "'");
    topics[ros_topic] = t;
    kinds[ros_topic] = kind;
    return t;
  }
};

template <class QosT>
void ApplyQos(QosT& q, const DdsQos& qos) {
  q.reliability().kind =
      qos.reliable ? dds::RELIABLE_RELIABILITY_QOS : dds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind =
      qos.transient_local ? dds::TRANSIENT_LOCAL_DURABILITY_QOS : dds::VOLATILE_DURABILITY_QOS;
  if (qos.depth > 0) {
    q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = qos.depth;
  } else {
    q.history().kind = dds::KEEP_ALL_HISTORY_QOS;
  }
}

}  // namespace

const char* DdsTypeName(DdsKind kind) {
  switch (kind) {
    case DdsKind::kImage:
      return "sensor_msgs::msg::dds_::Image_";
    case DdsKind::kCameraInfo:
      return "sensor_msgs::msg::dds_::CameraInfo_";
    case DdsKind::kPose:
      return "geometry_msgs::msg::dds_::PoseStamped_";
    case DdsKind::kExposure:
      return "relume_msgs::msg::dds_::FrameExposure_";
  }
  return "";
}

// ---- publisher ----

struct DdsPublisher::Impl {
  DdsQos qos;
  std::unique_ptr<Participant> p;
  dds::Publisher* publisher = nullptr;
  std::map<std::string, dds::DataWriter*> writers;
  std::set<std::string> awaited;

  dds::DataWriter* Writer(const std::string& topic, DdsKind kind) const {
    auto it = writers.find(topic);
    if (it == writers.end()) throw DdsError("topic '" + topic + "' was not declared");
    if (p->kinds.at(topic) != kind) {
      throw DdsError("topic '" + topic + "' carries " + DdsTypeName(p->kinds.at(topic)) + ", not " +
                     DdsTypeName(kind));
    }
    return it->second;
  }
};

DdsPublisher::DdsPublisher(int domain_id, const DdsQos& qos) : impl_(std::make_unique<Impl>()) {
  impl_->qos = qos;
  impl_->p = std::make_unique<Participant>(domain_id, qos, nullptr);
  impl_->publisher = impl_->p->participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  if (!impl_->publisher) throw DdsError("cannot create a DDS publisher");
}

DdsPublisher::~DdsPublisher() = default;

void DdsPublisher::AddTopic(const std::string& topic, DdsKind kind, bool awaited) {
  dds::Topic* t = impl_->p->Add(topic, kind);
  dds::DataWriterQos q = dds::DATAWRITER_QOS_DEFAULT;
  ApplyQos(q, impl_->qos);
  // A frame is megabytes, larger than a datagram: written fragmented, from Fast DDS's own
  // thread, so that a slow reader never blocks the graph beyond the reliability window.
  q.publish_mode().kind = dds::ASYNCHRONOUS_PUBLISH_MODE;
  q.reliability().max_blocking_time = Seconds(5.0);
  // A lost fragment, or a first sample sent before the reader had matched this writer, is
  // resent at the next heartbeat: 50 ms instead of Fast DDS's 3 s keeps a frame's worst case
  // within a few frame periods.
  q.reliable_writer_qos().times.heartbeatPeriod = Seconds(0.05);
  dds::DataWriter* w = impl_->publisher->create_datawriter(t, q);
  if (!w) throw DdsError("cannot create a DDS writer on '" + DdsTopic(topic) + "'");
  impl_->writers[topic] = w;
  if (awaited) impl_->awaited.insert(topic);
}

namespace {
template <class M>
void WriteOrThrow(dds::DataWriter* w, M* m, const std::string& topic) {
  // false: the reliable history stayed full for max_blocking_time (a reader that stopped
  // reading), or the sample could not be serialised.
  if (!w->write(m)) {
    throw DdsError("writing DDS topic '" + DdsTopic(topic) +
                   "' failed: a reliable subscriber stopped acknowledging for 5 s");
  }
}
}  // namespace

void DdsPublisher::Publish(const std::string& topic, const DdsImageSample& s) {
  Image m;
  SetHeader(m.header(), s);
  m.height(s.image.height);
  m.width(s.image.width);
  m.encoding(s.image.encoding);
  m.is_bigendian(s.image.is_bigendian);
  m.step(s.image.step);
  m.data(s.image.data);
  WriteOrThrow(impl_->Writer(topic, DdsKind::kImage), &m, topic);
}

void DdsPublisher::Publish(const std::string& topic, const DdsCameraInfoSample& s) {
  CameraInfo m;
  SetHeader(m.header(), s);
  m.height(s.info.height);
  m.width(s.info.width);
  m.distortion_model(s.info.distortion_model);
  m.d(s.info.D);
  std::copy(s.info.K.begin(), s.info.K.end(), m.k().begin());
  m.r() = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const auto& K = s.info.K;
  m.p() = {K[0], 0, K[2], 0, 0, K[4], K[5], 0, 0, 0, 1, 0};
  WriteOrThrow(impl_->Writer(topic, DdsKind::kCameraInfo), &m, topic);
}

void DdsPublisher::Publish(const std::string& topic, const DdsPoseSample& s) {
  PoseStamped m;
  SetHeader(m.header(), s);
  const Eigen::Quaterniond q(s.pose.rotation());
  m.pose().position().x(s.pose.translation().x());
  m.pose().position().y(s.pose.translation().y());
  m.pose().position().z(s.pose.translation().z());
  m.pose().orientation().x(q.x());
  m.pose().orientation().y(q.y());
  m.pose().orientation().z(q.z());
  m.pose().orientation().w(q.w());
  WriteOrThrow(impl_->Writer(topic, DdsKind::kPose), &m, topic);
}

void DdsPublisher::Publish(const std::string& topic, const DdsExposureSample& s) {
  if (!(std::isfinite(s.exposure_s) && s.exposure_s > 0)) {
    throw DdsError("DDS topic '" + DdsTopic(topic) + "': exposure_s " +
                   std::to_string(s.exposure_s) + " is not a positive time");
  }
  FrameExposure m;
  SetHeader(m.header(), s);
  m.exposure_s(s.exposure_s);
  WriteOrThrow(impl_->Writer(topic, DdsKind::kExposure), &m, topic);
}

const ShmZombies& DdsPublisher::zombies_removed() const {
  return impl_->p->zombies;
}

int DdsPublisher::Matched(const std::string& topic) const {
  auto it = impl_->writers.find(topic);
  if (it == impl_->writers.end()) return 0;
  dds::PublicationMatchedStatus st;
  it->second->get_publication_matched_status(st);
  return st.current_count;
}

bool DdsPublisher::WaitForReaders(int n, std::chrono::milliseconds timeout) const {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (true) {
    bool all = true;
    for (const std::string& topic : impl_->awaited) all &= Matched(topic) >= n;
    if (all) return true;
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

bool DdsPublisher::WaitForReader(const std::string& topic, int n,
                                 std::chrono::milliseconds timeout) const {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (Matched(topic) < n) {
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

bool DdsPublisher::Flush(const std::string& topic, std::chrono::milliseconds timeout) {
  auto it = impl_->writers.find(topic);
  if (it == impl_->writers.end()) throw DdsError("topic '" + topic + "' was not declared");
  return it->second->wait_for_acknowledgments(Seconds(timeout.count() / 1e3)) ==
         eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
}

bool DdsPublisher::Flush(std::chrono::milliseconds timeout) {
  bool ok = true;
  for (const auto& [topic, w] : impl_->writers) {
    ok &= w->wait_for_acknowledgments(Seconds(timeout.count() / 1e3)) ==
          eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  return ok;
}

// ---- subscriber ----

struct DdsSubscriber::Impl : dds::DomainParticipantListener {
  DdsQos qos;
  std::unique_ptr<Participant> p;
  dds::Subscriber* subscriber = nullptr;
  std::map<dds::DataReader*, std::string> reader_topic;
  std::map<std::string, std::string> type_of_topic;  // DDS name -> our type name

  mutable std::mutex mu;
  std::condition_variable cv;
  std::deque<DdsReceived> queue;
  std::atomic<int> matched{0};
  std::map<std::string, int> matched_on;  // by ROS topic, under mu
  std::atomic<bool> ever_matched{false};
  std::string incompatibility;

  void Push(DdsReceived r) {
    {
      std::lock_guard<std::mutex> lock(mu);
      queue.push_back(std::move(r));
    }
    cv.notify_one();
  }

  static double TransitMs(const dds::SampleInfo& info) {
    const auto& s = info.source_timestamp;
    const auto& r = info.reception_timestamp;
    return ((r.seconds() - s.seconds()) * 1e9 + (double(r.nanosec()) - double(s.nanosec()))) * 1e-6;
  }

  void on_data_available(dds::DataReader* reader) override {
    std::string topic;
    {
      std::lock_guard<std::mutex> lock(mu);
      topic = reader_topic.at(reader);
    }
    dds::SampleInfo info;
    switch (p->kinds.at(topic)) {
      case DdsKind::kImage: {
        Image m;
        while (reader->take_next_sample(&m, &info) ==
               eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
          if (!info.valid_data) continue;
          DdsImageSample s;
          GetHeader(m.header(), &s);
          s.image = {m.height(), m.width(),           m.encoding(),
                     m.step(),   std::move(m.data()), m.is_bigendian()};
          Push({topic, std::move(s), TransitMs(info)});
        }
        break;
      }
      case DdsKind::kCameraInfo: {
        CameraInfo m;
        while (reader->take_next_sample(&m, &info) ==
               eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
          if (!info.valid_data) continue;
          DdsCameraInfoSample s;
          GetHeader(m.header(), &s);
          s.info.width = m.width();
          s.info.height = m.height();
          s.info.distortion_model = m.distortion_model();
          s.info.D = m.d();
          std::copy(m.k().begin(), m.k().end(), s.info.K.begin());
          Push({topic, std::move(s), TransitMs(info)});
        }
        break;
      }
      case DdsKind::kPose: {
        PoseStamped m;
        while (reader->take_next_sample(&m, &info) ==
               eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
          if (!info.valid_data) continue;
          DdsPoseSample s;
          GetHeader(m.header(), &s);
          const auto& x = m.pose().position();
          const auto& q = m.pose().orientation();
          const double n = std::sqrt(q.x() * q.x() + q.y() * q.y() + q.z() * q.z() + q.w() * q.w());
          if (!std::isfinite(x.x() + x.y() + x.z() + n) || std::abs(n - 1) > 1e-3) {
            std::lock_guard<std::mutex> lock(mu);
            if (incompatibility.empty()) {
              incompatibility =
                  "topic '" + DdsTopic(topic) +
                  "' sent a pose that is not a rigid transform (|q| = " + std::to_string(n) + ")";
            }
            cv.notify_one();
            continue;
          }
          s.pose.linear() =
              Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
          s.pose.translation() = Eigen::Vector3d(x.x(), x.y(), x.z());
          Push({topic, std::move(s), TransitMs(info)});
        }
        break;
      }
      case DdsKind::kExposure: {
        FrameExposure m;
        while (reader->take_next_sample(&m, &info) ==
               eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
          if (!info.valid_data) continue;
          if (!(std::isfinite(m.exposure_s()) && m.exposure_s() > 0)) {
            std::lock_guard<std::mutex> lock(mu);
            if (incompatibility.empty()) {
              incompatibility = "topic '" + DdsTopic(topic) + "' sent exposure_s " +
                                std::to_string(m.exposure_s()) + ", not a positive time";
            }
            cv.notify_one();
            continue;
          }
          DdsExposureSample s;
          GetHeader(m.header(), &s);
          s.exposure_s = m.exposure_s();
          Push({topic, std::move(s), TransitMs(info)});
        }
        break;
      }
    }
  }

  void on_subscription_matched(dds::DataReader* reader,
                               const dds::SubscriptionMatchedStatus& status) override {
    matched += status.current_count_change;
    {
      std::lock_guard<std::mutex> lock(mu);
      matched_on[reader_topic[reader]] = status.current_count;
    }
    if (status.current_count > 0) ever_matched = true;
    cv.notify_one();
  }

  void on_requested_incompatible_qos(dds::DataReader* reader,
                                     const dds::RequestedIncompatibleQosStatus&) override {
    std::lock_guard<std::mutex> lock(mu);
    if (incompatibility.empty()) {
      incompatibility = "a writer on '" + DdsTopic(reader_topic[reader]) +
                        "' offers a QoS this reader cannot match (a best-effort writer for a "
                        "reliable reader, or a volatile writer for a transient-local one?): set "
                        "reliability to best_effort or durability to volatile";
    }
    cv.notify_one();
  }

  void on_publisher_discovery(dds::DomainParticipant*,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    const std::string topic = info.info.topicName().to_string();
    const std::string type = info.info.typeName().to_string();
    std::lock_guard<std::mutex> lock(mu);
    auto it = type_of_topic.find(topic);
    if (it != type_of_topic.end() && it->second != type && incompatibility.empty()) {
      incompatibility =
          "topic '" + topic + "' is published with type " + type + ", expected " + it->second;
    }
    cv.notify_one();
  }
};

DdsSubscriber::DdsSubscriber(int domain_id, const DdsQos& qos) : impl_(std::make_unique<Impl>()) {
  impl_->qos = qos;
  impl_->p = std::make_unique<Participant>(domain_id, qos, impl_.get());
  impl_->subscriber = impl_->p->participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (!impl_->subscriber) throw DdsError("cannot create a DDS subscriber");
}

DdsSubscriber::~DdsSubscriber() {
  // Readers call back into impl_: the participant goes first.
  impl_->p.reset();
}

void DdsSubscriber::AddTopic(const std::string& topic, DdsKind kind) {
  dds::Topic* t = impl_->p->Add(topic, kind);
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->type_of_topic[DdsTopic(topic)] = DdsTypeName(kind);
  }
  dds::DataReaderQos q = dds::DATAREADER_QOS_DEFAULT;
  ApplyQos(q, impl_->qos);
  // Frames are megabytes: the history grows as samples need, not preallocated at its depth.
  q.endpoint().history_memory_policy =
      eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  std::lock_guard<std::mutex> lock(impl_->mu);
  dds::DataReader* r = impl_->subscriber->create_datareader(t, q, impl_.get());
  if (!r) throw DdsError("cannot create a DDS reader on '" + DdsTopic(topic) + "'");
  impl_->reader_topic[r] = topic;
}

std::optional<DdsReceived> DdsSubscriber::Take(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(impl_->mu);
  if (!impl_->cv.wait_for(lock, timeout, [&] { return !impl_->queue.empty(); })) {
    return std::nullopt;
  }
  DdsReceived r = std::move(impl_->queue.front());
  impl_->queue.pop_front();
  return r;
}

const ShmZombies& DdsSubscriber::zombies_removed() const {
  return impl_->p->zombies;
}

int DdsSubscriber::Matched() const {
  return impl_->matched;
}
int DdsSubscriber::Matched(const std::string& topic) const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  auto it = impl_->matched_on.find(topic);
  return it == impl_->matched_on.end() ? 0 : it->second;
}
bool DdsSubscriber::EverMatched() const {
  return impl_->ever_matched;
}
std::string DdsSubscriber::Incompatibility() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->incompatibility;
}

}  // namespace relume::io
