#!/usr/bin/python3
"""Writes a TUM RGB-D folder's first N frames to a ROS 1 bag with python3-rosbag, decoding the
PNGs here (zlib and PNG's row filters, no image library), so that neither the images nor the bag
pass through relume's code on the way in:

  /camera/rgb/image_color  sensor_msgs/Image rgb8
  /camera/depth/image      sensor_msgs/Image 32FC1, metres = raw / depth_scale (NaN for 0)
  /camera/pose             geometry_msgs/PoseStamped from groundtruth.txt, frame 'world'

Usage: tum_to_bag.py DATASET OUT.bag [N] [DEPTH_SCALE]  (depth colour pairs: same stamp in both
lists, as relume's recordings and the reference rooms have them).
"""
import math
import struct
import sys
import zlib

import rosbag
import rospy
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import Image


def read_png(path):
    data = open(path, 'rb').read()
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        raise ValueError(path + ': not a PNG')
    pos, idat = 8, b''
    while pos < len(data):
        (n,) = struct.unpack('>I', data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b'IHDR':
            w, h, depth, ctype, _, _, interlace = struct.unpack('>IIBBBBB', body)
            if interlace:
                raise ValueError(path + ': interlaced PNG')
        elif kind == b'IDAT':
            idat += body
        elif kind == b'IEND':
            break
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[ctype]
    bpp = channels * depth // 8
    stride = w * bpp
    raw = zlib.decompress(idat)
    out = bytearray(h * stride)
    prev = bytearray(stride)
    i = 0
    for r in range(h):
        f = raw[i]
        line = bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        if f == 1:
            for x in range(bpp, stride):
                line[x] = (line[x] + line[x - bpp]) & 255
        elif f == 2:
            for x in range(stride):
                line[x] = (line[x] + prev[x]) & 255
        elif f == 3:
            for x in range(stride):
                a = line[x - bpp] if x >= bpp else 0
                line[x] = (line[x] + ((a + prev[x]) >> 1)) & 255
        elif f == 4:
            for x in range(stride):
                a = line[x - bpp] if x >= bpp else 0
                b = prev[x]
                c = prev[x - bpp] if x >= bpp else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if (pa <= pb and pa <= pc) else (b if pb <= pc else c)
                line[x] = (line[x] + pred) & 255
        out[r * stride:(r + 1) * stride] = line
        prev = line
    return w, h, channels, depth, bytes(out)


def read_list(path):
    rows = []
    for line in open(path):
        line = line.strip()
        if line and not line.startswith('#'):
            rows.append(line.split())
    return rows


def ros_time(text):
    sec, _, frac = text.partition('.')
    return rospy.Time(int(sec), int((frac + '000000000')[:9]))


def main():
    root, out = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 10**9
    depth_scale = float(sys.argv[4]) if len(sys.argv) > 4 else 5000.0
    rgb = read_list(root + '/rgb.txt')[:n]
    depth = {row[0]: row[1] for row in read_list(root + '/depth.txt')}
    gt = {row[0]: row[1:] for row in read_list(root + '/groundtruth.txt')}
    bag = rosbag.Bag(out, 'w')
    for stamp, rel in rgb:
        t = ros_time(stamp)
        w, h, ch, bits, px = read_png(root + '/' + rel)
        if bits != 8 or ch not in (3, 4):
            raise ValueError(rel + ': not 8-bit RGB')
        if ch == 4:
            px = b''.join(px[i:i + 3] for i in range(0, len(px), 4))
        im = Image()
        im.header.stamp, im.header.frame_id = t, 'camera'
        im.height, im.width, im.encoding, im.step = h, w, 'rgb8', 3 * w
        im.data = px
        bag.write('/camera/rgb/image_color', im, t)
        dw, dh, dch, dbits, dpx = read_png(root + '/' + depth[stamp])
        raw = struct.unpack('>%dH' % (dw * dh), dpx)
        metres = [v / depth_scale if v else math.nan for v in raw]
        dm = Image()
        dm.header.stamp, dm.header.frame_id = t, 'camera'
        dm.height, dm.width, dm.encoding, dm.step = dh, dw, '32FC1', 4 * dw
        dm.data = struct.pack('<%df' % len(metres), *metres)
        bag.write('/camera/depth/image', dm, t)
        if stamp in gt:
            tx, ty, tz, qx, qy, qz, qw = map(float, gt[stamp])
            p = PoseStamped()
            p.header.stamp, p.header.frame_id = t, 'world'
            p.pose.position.x, p.pose.position.y, p.pose.position.z = tx, ty, tz
            p.pose.orientation.x, p.pose.orientation.y = qx, qy
            p.pose.orientation.z, p.pose.orientation.w = qz, qw
            bag.write('/camera/pose', p, t)
    bag.close()


if __name__ == '__main__':
    main()
