#!/usr/bin/python3
"""Writes a small ROS 1 bag with python3-rosbag, an implementation independent of relume's
reader, for tests/io/rosbag_test.cpp. The content is a closed form the test recomputes:

  frame i (0..4), colour stamp 100 + i/30 s, 8x6 pixels:
    colour (rgb8)  pixel (r, c) = (10 r + c, 20 + 2 c + i, 250 - r)
    depth (32FC1)  pixel (r, c) = 0.5 + 0.1 r + 0.01 c + 0.001 i metres; (0, 0) NaN; (5, 7) 20 m
    depth stamps lag colour by 5 ms; one extra depth message at 99 s pairs with nothing
  camera info: fx 500, fy 510, cx 3.5, cy 2.5, plumb_bob D = 0
  /tf: world -> kinect at 100 Hz from 99.9 s: translation (t - 100, 0, 1), no rotation;
       kinect -> openni_rgb_optical_frame (leading slashes, as the TUM bags): (0.1, 0, 0) and
       the rotation about z by 90 degrees
  colour frame_id '/openni_rgb_optical_frame'

Variants (argv[2]): good, compressed (jpeg-free: png colour, 16UC1 compressedDepth depth),
posestamped (poses on /pose instead of /tf), bad_encoding (colour yuv422), no_depth_pairs
(depth 10 s after colour), no_depth_topic, short_data (frame 2's colour data cut),
garbled (CompressedImage bytes on the depth topic's Image connection: python3-rosbag keeps one
connection per topic, so they deserialise as a malformed Image).
"""
import math
import struct
import sys
import zlib

import rosbag
import rospy
from geometry_msgs.msg import PoseStamped, TransformStamped
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from tf2_msgs.msg import TFMessage

W, H = 8, 6


def png(width, height, rows, bit16):
    """A minimal PNG (greyscale, 8- or 16-bit) written by hand, so no image library is shared
    with the reader."""
    raw = b''
    for row in rows:
        raw += b'\x00' + b''.join(struct.pack('>H', v) if bit16 else bytes([v]) for v in row)
    def chunk(kind, data):
        return struct.pack('>I', len(data)) + kind + data + struct.pack(
            '>I', zlib.crc32(kind + data) & 0xffffffff)
    ihdr = struct.pack('>IIBBBBB', width, height, 16 if bit16 else 8, 0, 0, 0, 0)
    return (b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', ihdr) + chunk(b'IDAT', zlib.compress(raw)) +
            chunk(b'IEND', b''))


def png_rgb(width, height, pixels):
    raw = b''
    for row in pixels:
        raw += b'\x00' + b''.join(bytes(p) for p in row)
    def chunk(kind, data):
        return struct.pack('>I', len(data)) + kind + data + struct.pack(
            '>I', zlib.crc32(kind + data) & 0xffffffff)
    ihdr = struct.pack('>IIBBBBB', width, height, 8, 2, 0, 0, 0)
    return (b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', ihdr) + chunk(b'IDAT', zlib.compress(raw)) +
            chunk(b'IEND', b''))


def colour(i):
    return [[(10 * r + c, 20 + 2 * c + i, 250 - r) for c in range(W)] for r in range(H)]


def depth_m(i):
    d = [[0.5 + 0.1 * r + 0.01 * c + 0.001 * i for c in range(W)] for r in range(H)]
    d[0][0] = float('nan')
    d[5][7] = 20.0
    return d


def stamp(t):
    return rospy.Time.from_sec(t)


def main():
    out, variant = sys.argv[1], sys.argv[2]
    bag = rosbag.Bag(out, 'w')
    color_topic = '/camera/rgb/image_color'
    depth_topic = '/camera/depth/image'
    for k in range(0, 31):  # tf at 100 Hz, 99.9 .. 100.2 s
        t = 99.9 + 0.01 * k
        if variant == 'posestamped':
            continue
        msg = TFMessage()
        a = TransformStamped()
        a.header.stamp = stamp(t)
        a.header.frame_id = '/world'
        a.child_frame_id = '/kinect'
        a.transform.translation.x = t - 100.0
        a.transform.translation.z = 1.0
        a.transform.rotation.w = 1.0
        b = TransformStamped()
        b.header.stamp = stamp(t)
        b.header.frame_id = '/kinect'
        b.child_frame_id = '/openni_rgb_optical_frame'
        b.transform.translation.x = 0.1
        b.transform.rotation.z = math.sin(math.pi / 4)
        b.transform.rotation.w = math.cos(math.pi / 4)
        msg.transforms = [a, b]
        bag.write('/tf', msg, stamp(t))
    if variant == 'compressed':
        extra = CompressedImage()
        extra.header.stamp = stamp(99.0)
        extra.format = '16UC1; compressedDepth'
        extra.data = struct.pack('<iff', 0, 0.0, 0.0) + png(W, H, [[1000] * W] * H, True)
        bag.write(depth_topic, extra, stamp(99.0))
    elif variant != 'no_depth_topic':
        extra = Image()
        extra.header.stamp = stamp(99.0)
        extra.height, extra.width, extra.encoding, extra.step = H, W, '32FC1', 4 * W
        extra.data = struct.pack('<%df' % (W * H), *([1.0] * (W * H)))
        bag.write(depth_topic, extra, stamp(99.0))
    for i in range(5):
        tc = 100.0 + i / 30.0
        td = tc + 0.005 if variant != 'no_depth_pairs' else tc + 10.0
        info = CameraInfo()
        info.header.stamp = stamp(tc)
        info.height, info.width = H, W
        info.distortion_model = 'plumb_bob'
        info.D = [0.0] * 5
        info.K = [500.0, 0.0, 3.5, 0.0, 510.0, 2.5, 0.0, 0.0, 1.0]
        bag.write('/camera/rgb/camera_info', info, stamp(tc))
        px = colour(i)
        if variant == 'compressed':
            cm = CompressedImage()
            cm.header.stamp = stamp(tc)
            cm.header.frame_id = '/openni_rgb_optical_frame'
            cm.format = 'rgb8; png compressed bgr8'
            cm.data = png_rgb(W, H, px)
            bag.write(color_topic, cm, stamp(tc))
        else:
            im = Image()
            im.header.stamp = stamp(tc)
            im.header.frame_id = '/openni_rgb_optical_frame'
            im.height, im.width = H, W
            im.encoding = 'yuv422' if variant == 'bad_encoding' else 'rgb8'
            im.step = 3 * W + 2  # padded rows
            rows = b''.join(b''.join(bytes(p) for p in row) + b'\x00\x00' for row in px)
            im.data = rows[:-30] if (variant == 'short_data' and i == 2) else rows
            bag.write(color_topic, im, stamp(tc))
        if variant == 'no_depth_topic':
            continue
        d = depth_m(i)
        if variant in ('compressed', 'garbled'):
            dm = CompressedImage()
            dm.header.stamp = stamp(td)
            dm.format = '16UC1; compressedDepth'
            mm = [[0 if math.isnan(v) else int(round(v * 1000)) for v in row] for row in d]
            dm.data = struct.pack('<iff', 0, 0.0, 0.0) + png(W, H, mm, True)
            bag.write(depth_topic, dm, stamp(td))
        else:
            dm = Image()
            dm.header.stamp = stamp(td)
            dm.height, dm.width, dm.encoding, dm.step = H, W, '32FC1', 4 * W
            dm.data = struct.pack('<%df' % (W * H), *[v for row in d for v in row])
            bag.write(depth_topic, dm, stamp(td))
        if variant == 'posestamped':
            p = PoseStamped()
            p.header.stamp = stamp(tc)
            p.header.frame_id = 'world'
            p.pose.position.x = tc - 100.0
            p.pose.position.y = 2.0
            p.pose.orientation.w = 1.0
            bag.write('/pose', p, stamp(tc))
    bag.close()


if __name__ == '__main__':
    main()
