#pragma once
// relume_msgs/FrameExposure (msgs/ros1/relume_msgs/msg/FrameExposure.msg) as a ROS 1 C++ message:
// the traits and serializer gencpp would generate from that file. ROS has no standard message for
// a frame's exposure; this one is stamped like the colour image it belongs to, so that a reader
// pairs the two by header stamp. Written by hand because Debian packages no gencpp; the MD5 sum
// is genmsg's for the .msg file (tests/io/rosbag_test.cpp checks it against genmsg through
// python3-rosbag, which also reads the message back from the bag's own definition).

#include <string>

#include <ros/message_traits.h>
#include <ros/serialization.h>
#include <std_msgs/Header.h>

namespace relume_msgs {

struct FrameExposure {
  std_msgs::Header header;
  double exposure_s = 0;
};

}  // namespace relume_msgs

namespace ros {
namespace message_traits {

template <>
struct IsMessage<relume_msgs::FrameExposure> : TrueType {};
template <>
struct IsFixedSize<relume_msgs::FrameExposure> : FalseType {};  // the header's frame_id
template <>
struct HasHeader<relume_msgs::FrameExposure> : TrueType {};

template <>
struct MD5Sum<relume_msgs::FrameExposure> {
  static const char* value() { return "39b5b0a83fe1e06ff609df2dde63e652"; }
  static const char* value(const relume_msgs::FrameExposure&) { return value(); }
  static const uint64_t static_value1 = 0x39b5b0a83fe1e06fULL;
  static const uint64_t static_value2 = 0xf609df2dde63e652ULL;
};

template <>
struct DataType<relume_msgs::FrameExposure> {
  static const char* value() { return "relume_msgs/FrameExposure"; }
  static const char* value(const relume_msgs::FrameExposure&) { return value(); }
};

// The .msg file's text followed by its dependency's, as gencpp writes a message's full
// definition (a bag stores it, and tools decode the message from it).
template <>
struct Definition<relume_msgs::FrameExposure> {
  static const char* value() {
    static const std::string text =
        std::string(
            "# The exposure time a camera reported for the colour image of the same stamp (a "
            "V4L2 control),\n"
            "# written by relume's rosbag_recorder and read by its rosbag_replay.\n"
            "std_msgs/Header header\n"
            "float64 exposure_s\n"
            "\n"
            "================================================================================\n"
            "MSG: std_msgs/Header\n") +
        Definition<std_msgs::Header>::value();
    return text.c_str();
  }
  static const char* value(const relume_msgs::FrameExposure&) { return value(); }
};

}  // namespace message_traits

namespace serialization {

template <>
struct Serializer<relume_msgs::FrameExposure> {
  template <typename Stream, typename T>
  inline static void allInOne(Stream& stream, T m) {
    stream.next(m.header);
    stream.next(m.exposure_s);
  }
  ROS_DECLARE_ALLINONE_SERIALIZER
};

}  // namespace serialization
}  // namespace ros
