"""`visrssi trajectory-from-bag`: a session's trajectory.csv from a ROS 1 or ROS 2 bag.

Reads nav_msgs/Odometry (and PoseStamped, PoseWithCovarianceStamped, as AMCL publishes) or
tf2_msgs/TFMessage with rosbags, a pure-Python reader: no ROS installation. Each pose's time is
its header stamp (the robot's clock; set `poses.trajectory.clock_offset_s` if that is not the
collector's), its yaw the heading of its orientation.
"""

from __future__ import annotations

import argparse
import logging
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.typesys import Stores, get_typestore

from visrssi.trajectory.io import TrajectoryError, write_trajectory

log = logging.getLogger(__name__)

TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
POSE_TYPES = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped")


def _yaw(q) -> float:
    """Heading (rad, counter-clockwise from +x) of a quaternion."""
    return float(np.arctan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z)))


def _stamp(header) -> int:
    return int(header.stamp.sec) * 10**9 + int(header.stamp.nanosec)


def _pose_of(msg):
    """The geometry_msgs/Pose of a pose-like message."""
    pose = msg.pose
    return pose.pose if hasattr(pose, "pose") else pose


def read_bag(bag: Path | str, topic: str, frame: str, child: str | None = None) -> pd.DataFrame:
    """t (ns), x, y, z, yaw of the poses on `topic` in `frame`: for TF, the transforms from `frame`
    to `child`; for pose messages, the ones whose header names `frame` (and `child`, if given)."""
    bag = Path(bag)
    rows, seen = [], Counter()
    try:
        with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            connections = [c for c in reader.connections if c.topic == topic]
            if not connections:
                topics = sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections})
                raise TrajectoryError(f"{bag}: no topic {topic}; it has {', '.join(topics) or 'none'}")
            msgtype = connections[0].msgtype
            if msgtype not in TF_TYPES + POSE_TYPES:
                raise TrajectoryError(f"{bag}: {topic} carries {msgtype}; give an odometry, pose or TF topic "
                                      f"({', '.join(POSE_TYPES + TF_TYPES)})")
            if msgtype in TF_TYPES and child is None:
                raise TrajectoryError(f"{bag}: {topic} is a TF topic; name the robot's frame with --child")
            for connection, _, raw in reader.messages(connections=connections):
                msg = reader.deserialize(raw, connection.msgtype)
                if msgtype in TF_TYPES:
                    for tf in msg.transforms:
                        seen[(tf.header.frame_id, tf.child_frame_id)] += 1
                        if tf.header.frame_id == frame and tf.child_frame_id == child:
                            p = tf.transform.translation
                            rows.append((_stamp(tf.header), p.x, p.y, p.z, _yaw(tf.transform.rotation)))
                    continue
                child_frame = getattr(msg, "child_frame_id", None)
                seen[(msg.header.frame_id, child_frame)] += 1
                if msg.header.frame_id == frame and (child is None or child_frame == child):
                    pose = _pose_of(msg)
                    rows.append((_stamp(msg.header), pose.position.x, pose.position.y, pose.position.z,
                                 _yaw(pose.orientation)))
    except FileNotFoundError:
        raise TrajectoryError(f"{bag}: no such bag (a ROS 1 .bag file, or a ROS 2 bag folder)") from None
    except AnyReaderError as err:
        raise TrajectoryError(f"{bag}: cannot be read as a ROS bag ({err})") from None
    if not rows:
        pairs = ", ".join(f"{p} -> {c}" if c else p for p, c in sorted(seen, key=str)) or "none"
        wanted = f"{frame} -> {child}" if child else frame
        raise TrajectoryError(f"{bag}: no pose on {topic} in {wanted}; its frames are {pairs}")
    table = pd.DataFrame(rows, columns=["t", "x", "y", "z", "yaw"]).sort_values("t", kind="stable")
    return table.drop_duplicates("t", keep="last").reset_index(drop=True)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "trajectory-from-bag", help="write a session's trajectory.csv from a ROS 1 or ROS 2 bag",
        description="Poses from an odometry, pose or TF topic of a bag, without ROS (docs/real-data.md).")
    parser.add_argument("bag", type=Path, help="a ROS 1 .bag file, or a ROS 2 bag folder")
    parser.add_argument("--topic", required=True, help="e.g. /odom, /amcl_pose or /tf")
    parser.add_argument("--frame", required=True,
                        help="the site frame the poses are in (e.g. map): the header frame, or the TF parent")
    parser.add_argument("--child", help="the robot's frame (e.g. base_link): needed for TF, checked for odometry")
    parser.add_argument("-o", "--output", type=Path, default=Path("trajectory.csv"),
                        help="trajectory.csv or .parquet to write (default ./trajectory.csv)")
    parser.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        table = read_bag(args.bag, args.topic, args.frame, args.child)
    except TrajectoryError as err:
        raise SystemExit(f"visrssi trajectory-from-bag: {err}") from None
    args.output.parent.mkdir(parents=True, exist_ok=True)
    write_trajectory(table, args.output)
    seconds = (table["t"].iloc[-1] - table["t"].iloc[0]) / 1e9
    print(f"wrote {len(table)} poses over {seconds:.1f} s to {args.output}")
    return 0
