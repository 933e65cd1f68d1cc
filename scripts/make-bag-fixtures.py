#!/usr/bin/env python3
"""Writes the ROS 2 bag fixtures of tests/bags.rs from a noise-free synthetic recording.

The bags are written by `rosbags` (pure Python, https://gitlab.com/ternaris/rosbags), so
their bytes are another implementation's CDR and storage, not handeye's own:

    python3 -m venv /tmp/venv-ros && /tmp/venv-ros/bin/pip install rosbags==0.11.9
    target/release/handeye synth --out /tmp/bagsrc --frames 60 --eye-rotation-noise 0 \
        --eye-translation-noise 0 --outliers 0 --force
    /tmp/venv-ros/bin/python scripts/make-bag-fixtures.py /tmp/bagsrc tests/fixtures/bags

(or with tests/fixtures/bags/source as the source, the recording the committed bags hold).

Each bag holds the same robot and camera (metres, as ROS has them):
- /tf_static: world -> base_link and link_6 -> tool0 (the flange), both fixed;
- /tf: base_link -> link_3 and link_3 -> link_6 in one message per hand stamp, so that
  base_link_from_tool0 = base_link_from_link_3 * link_3_from_link_6 * link_6_from_tool0 is the
  synthetic hand pose; camera_optical_frame -> target in messages of their own;
- the eye pose camera_optical_frame_from_target also as a PoseStamped (/aruco/pose), a
  TransformStamped (/marker/transform), an Odometry (/camera/odom) and a
  PoseWithCovarianceStamped (/marker/pose_cov);
- /camera/image, a sensor_msgs/Image no calibration reads (uniform, 256 x 256 in MCAP so that
  its zstd chunks are several, 4 x 4 in SQLite).
Header stamps are the recording's times after 1.7e9 s; the bag's receive times lag them (2 ms
for the robot, 35 ms for the camera), so a reader that took receive times would misalign the
streams.
"""

import math
import shutil
import sys
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types
START_S = 1_700_000_000


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def qconj(q):
    return (q[0], -q[1], -q[2], -q[3])


def rotate(q, v):
    w, x, y, z = qmul(qmul(q, (0.0, *v)), qconj(q))
    return (x, y, z)


def compose(a, b):
    """a * b for poses (q, t): the rigid map of b then a."""
    (qa, ta), (qb, tb) = a, b
    r = rotate(qa, tb)
    return (qmul(qa, qb), (ta[0] + r[0], ta[1] + r[1], ta[2] + r[2]))


def inverse(a):
    q, t = a
    qi = qconj(q)
    r = rotate(qi, t)
    return (qi, (-r[0], -r[1], -r[2]))


def about(axis, angle, t):
    s = math.sin(angle / 2)
    return ((math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s), t)


def read_tum(path):
    """(seconds, (q, t in metres)) per line of a TUM file in millimetres."""
    poses = []
    for line in Path(path).read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        t, x, y, z, qx, qy, qz, qw = (float(v) for v in line.split())
        poses.append((t, ((qw, qx, qy, qz), (x / 1000, y / 1000, z / 1000))))
    return poses


def stamp(seconds):
    ns = round(seconds * 1e9)
    return T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(seconds, frame):
    return T["std_msgs/msg/Header"](stamp=stamp(seconds), frame_id=frame)


def transform(pose):
    (w, x, y, z), (tx, ty, tz) = pose
    return T["geometry_msgs/msg/Transform"](
        translation=T["geometry_msgs/msg/Vector3"](x=tx, y=ty, z=tz),
        rotation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
    )


def pose_msg(pose):
    (w, x, y, z), (tx, ty, tz) = pose
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=tx, y=ty, z=tz),
        orientation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
    )


def stamped(seconds, parent, child, pose):
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(seconds, parent), child_frame_id=child, transform=transform(pose)
    )


def covariance(diagonal):
    import numpy as np

    return np.diag([diagonal] * 6).reshape(36).astype(np.float64)


def write_bag(out, plugin, hand, eye):
    # MCAP: images of 64 KiB, which zstd shrinks to almost nothing, so that the 1 MiB chunks
    # rosbags writes are several (a truncated file then has whole chunks before its damage);
    # SQLite stores them raw, so there they stay small.
    side = 256 if plugin == StoragePlugin.MCAP else 4
    if out.exists():
        shutil.rmtree(out)
    writer = Writer(out, version=8, storage_plugin=plugin)
    if plugin == StoragePlugin.MCAP:
        # Chunks compressed with zstd, as `ros2 bag record --storage-preset-profile zstd_fast`.
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        conn = {}
        for topic, kind in [
            ("/tf_static", "tf2_msgs/msg/TFMessage"),
            ("/tf", "tf2_msgs/msg/TFMessage"),
            ("/aruco/pose", "geometry_msgs/msg/PoseStamped"),
            ("/marker/transform", "geometry_msgs/msg/TransformStamped"),
            ("/camera/odom", "nav_msgs/msg/Odometry"),
            ("/marker/pose_cov", "geometry_msgs/msg/PoseWithCovarianceStamped"),
            ("/camera/image", "sensor_msgs/msg/Image"),
        ]:
            conn[topic] = writer.add_connection(topic, kind, typestore=STORE)

        def put(topic, kind, message, receive_s):
            data = STORE.serialize_cdr(message, kind)
            writer.write(conn[topic], round(receive_s * 1e9), data)

        first = START_S + hand[0][0]
        world_from_base = about((0, 0, 1), 0.3, (1.0, 0.5, 0.0))
        link6_from_tool0 = about((1, 0, 0), math.radians(10), (0.0, 0.0, 0.08))
        put(
            "/tf_static",
            "tf2_msgs/msg/TFMessage",
            T["tf2_msgs/msg/TFMessage"](
                transforms=[
                    stamped(first, "world", "base_link", world_from_base),
                    stamped(first, "link_6", "tool0", link6_from_tool0),
                ]
            ),
            first,
        )
        events = []
        for k, (t, base_from_tool0) in enumerate(hand):
            s = START_S + t
            base_from_link3 = about((0, 0, 1), 0.4 * math.sin(0.3 * k), (0.0, 0.0, 0.3))
            link3_from_link6 = compose(
                compose(inverse(base_from_link3), base_from_tool0), inverse(link6_from_tool0)
            )
            message = T["tf2_msgs/msg/TFMessage"](
                transforms=[
                    stamped(s, "base_link", "link_3", base_from_link3),
                    stamped(s, "link_3", "link_6", link3_from_link6),
                ]
            )
            events.append((s + 0.002, "/tf", "tf2_msgs/msg/TFMessage", message))
        for t, camera_from_target in eye:
            s = START_S + t
            late = s + 0.035
            frame = "camera_optical_frame"
            events.append(
                (
                    late,
                    "/tf",
                    "tf2_msgs/msg/TFMessage",
                    T["tf2_msgs/msg/TFMessage"](
                        transforms=[stamped(s, frame, "target", camera_from_target)]
                    ),
                )
            )
            events.append(
                (
                    late,
                    "/aruco/pose",
                    "geometry_msgs/msg/PoseStamped",
                    T["geometry_msgs/msg/PoseStamped"](
                        header=header(s, frame), pose=pose_msg(camera_from_target)
                    ),
                )
            )
            events.append(
                (
                    late,
                    "/marker/transform",
                    "geometry_msgs/msg/TransformStamped",
                    stamped(s, frame, "target", camera_from_target),
                )
            )
            events.append(
                (
                    late,
                    "/camera/odom",
                    "nav_msgs/msg/Odometry",
                    T["nav_msgs/msg/Odometry"](
                        header=header(s, frame),
                        child_frame_id="target",
                        pose=T["geometry_msgs/msg/PoseWithCovariance"](
                            pose=pose_msg(camera_from_target), covariance=covariance(1e-4)
                        ),
                        twist=T["geometry_msgs/msg/TwistWithCovariance"](
                            twist=T["geometry_msgs/msg/Twist"](
                                linear=T["geometry_msgs/msg/Vector3"](x=0.1, y=0.2, z=0.3),
                                angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.5),
                            ),
                            covariance=covariance(1e-3),
                        ),
                    ),
                )
            )
            events.append(
                (
                    late,
                    "/marker/pose_cov",
                    "geometry_msgs/msg/PoseWithCovarianceStamped",
                    T["geometry_msgs/msg/PoseWithCovarianceStamped"](
                        header=header(s, frame),
                        pose=T["geometry_msgs/msg/PoseWithCovariance"](
                            pose=pose_msg(camera_from_target), covariance=covariance(1e-4)
                        ),
                    ),
                )
            )
            import numpy as np

            events.append(
                (
                    s + 0.030,
                    "/camera/image",
                    "sensor_msgs/msg/Image",
                    T["sensor_msgs/msg/Image"](
                        header=header(s, frame),
                        height=side,
                        width=side,
                        encoding="mono8",
                        is_bigendian=0,
                        step=side,
                        data=np.full(side * side, 7, dtype=np.uint8),
                    ),
                )
            )
        events.sort(key=lambda e: e[0])
        for receive_s, topic, kind, message in events:
            put(topic, kind, message, receive_s)


def main():
    source, out = Path(sys.argv[1]), Path(sys.argv[2])
    hand = read_tum(source / "hand.tum")
    eye = read_tum(source / "eye.tum")
    out.mkdir(parents=True, exist_ok=True)
    write_bag(out / "robot_mcap", StoragePlugin.MCAP, hand, eye)
    write_bag(out / "robot_sqlite", StoragePlugin.SQLITE3, hand, eye)
    # The source recording (hand.tum, eye.tum, truth.json in mm) is kept beside the bags.
    for name in ("hand.tum", "eye.tum", "truth.json"):
        if (source / name).resolve() != (out / "source" / name).resolve():
            (out / "source").mkdir(exist_ok=True)
            shutil.copy(source / name, out / "source" / name)


if __name__ == "__main__":
    main()
