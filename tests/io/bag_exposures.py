#!/usr/bin/python3
"""Prints a bag's relume_msgs/FrameExposure messages on topic argv[2] as "stamp_ns exposure_s",
one a line, decoded by python3-rosbag from the definition stored in the bag (not relume's code).
Fails unless the connection's MD5 sum is the one genpy computes both from that definition and
from msgs/ros1/relume_msgs/msg/FrameExposure.msg."""
import os
import sys

import rosbag

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from make_test_bag import frame_exposure_class  # noqa: E402

want = frame_exposure_class()._md5sum
bag = rosbag.Bag(sys.argv[1])
for c in bag._get_connections(topics=[sys.argv[2]]):
    if c.datatype != 'relume_msgs/FrameExposure' or c.md5sum != want:
        sys.exit('%s carries %s (md5 %s, the .msg gives %s)' % (c.topic, c.datatype, c.md5sum, want))
for _, m, _ in bag.read_messages(topics=[sys.argv[2]]):
    if m._md5sum != want:
        sys.exit('the stored definition gives md5 %s, the .msg %s' % (m._md5sum, want))
    print('%d %.17g' % (m.header.stamp.to_nsec(), m.exposure_s))
