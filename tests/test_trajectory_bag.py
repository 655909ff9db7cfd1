"""`visrssi trajectory-from-bag`: bags written here with rosbags, ROS 1 and ROS 2, read back."""

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from visrssi.cli import main
from visrssi.imports.bag import read_bag
from visrssi.trajectory.io import TrajectoryError, read_trajectory

T0 = 1_765_533_600 * 10**9
# A quarter circle of radius 2 m about the origin, driven counter-clockwise at 10 Hz.
ANGLES = np.linspace(0, np.pi / 2, 21)


def types(store):
    ts = get_typestore(store)
    if "tf2_msgs/msg/TFMessage" not in ts.types:  # rosbags' ROS 1 store lacks it; tf2 defines it so
        ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    return ts, ts.types


def header(t, stamp_ns, frame):
    Header = t["std_msgs/msg/Header"]
    ros1 = {"seq": 0} if "seq" in Header.__dataclass_fields__ else {}  # ROS 1 headers count messages
    return Header(**ros1, stamp=t["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
                  frame_id=frame)


def pose(t, angle):
    yaw = angle + np.pi / 2  # heading along the circle
    return (t["geometry_msgs/msg/Point"](x=2 * np.cos(angle), y=2 * np.sin(angle), z=0.3),
            t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2)))


def odometry(t, stamp, angle, frame="map"):
    position, orientation = pose(t, angle)
    covariance = np.zeros(36)
    zero = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return t["nav_msgs/msg/Odometry"](
        header=header(t, stamp, frame), child_frame_id="base_link",
        pose=t["geometry_msgs/msg/PoseWithCovariance"](
            pose=t["geometry_msgs/msg/Pose"](position=position, orientation=orientation), covariance=covariance),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=covariance))


def tf_message(t, stamp, angle):
    position, orientation = pose(t, angle)
    translation = t["geometry_msgs/msg/Vector3"](x=position.x, y=position.y, z=position.z)
    robot = t["geometry_msgs/msg/TransformStamped"](
        header=header(t, stamp, "map"), child_frame_id="base_link",
        transform=t["geometry_msgs/msg/Transform"](translation=translation, rotation=orientation))
    camera = t["geometry_msgs/msg/TransformStamped"](  # another pair on the same topic, to be ignored
        header=header(t, stamp, "base_link"), child_frame_id="camera",
        transform=t["geometry_msgs/msg/Transform"](translation=translation, rotation=orientation))
    return t["tf2_msgs/msg/TFMessage"](transforms=[robot, camera])


def write_bag(path, ros, topic, make):
    ts, t = types(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
    messages = [make(t, T0 + i * 100_000_000, angle) for i, angle in enumerate(ANGLES)]
    msgtype = type(messages[0]).__msgtype__
    writer = Ros1Writer(path) if ros == 1 else Ros2Writer(path, version=9)
    serialize = ts.serialize_ros1 if ros == 1 else ts.serialize_cdr
    with writer:
        connection = writer.add_connection(topic, msgtype, typestore=ts)
        for i, message in enumerate(messages):
            writer.write(connection, T0 + i * 100_000_000 + 5_000_000, serialize(message, msgtype))
    return path


def assert_quarter_circle(table, atol=1e-9):
    assert table["t"].tolist() == [T0 + i * 100_000_000 for i in range(len(ANGLES))]  # header stamps
    np.testing.assert_allclose(table["x"], 2 * np.cos(ANGLES), rtol=0, atol=atol)
    np.testing.assert_allclose(table["y"], 2 * np.sin(ANGLES), rtol=0, atol=atol)
    np.testing.assert_allclose(table["z"], 0.3, rtol=0, atol=atol)
    np.testing.assert_allclose(np.unwrap(table["yaw"]), ANGLES + np.pi / 2, rtol=0, atol=atol)


@pytest.mark.parametrize("ros", [1, 2])
def test_odometry_of_a_ros1_or_ros2_bag_round_trips(tmp_path, ros):
    bag = write_bag(tmp_path / ("run.bag" if ros == 1 else "run"), ros, "/odom", odometry)
    assert_quarter_circle(read_bag(bag, "/odom", "map"))
    out = tmp_path / "session" / "trajectory.csv"
    assert main(["trajectory-from-bag", str(bag), "--topic", "/odom", "--frame", "map", "-o", str(out)]) == 0
    assert_quarter_circle(read_trajectory(out), atol=1e-6)  # six decimals in the CSV


@pytest.mark.parametrize("ros", [1, 2])
def test_tf_transforms_from_the_site_frame_to_the_robot_round_trip(tmp_path, ros):
    bag = write_bag(tmp_path / ("tf.bag" if ros == 1 else "tf"), ros, "/tf", tf_message)
    assert_quarter_circle(read_bag(bag, "/tf", "map", child="base_link"))
    with pytest.raises(TrajectoryError, match="name the robot's frame with --child"):
        read_bag(bag, "/tf", "map")


def test_a_wrong_topic_or_frame_names_what_the_bag_has(tmp_path):
    bag = write_bag(tmp_path / "run", 2, "/odom", odometry)
    with pytest.raises(TrajectoryError, match=r"no topic /amcl_pose; it has /odom \(nav_msgs/msg/Odometry\)"):
        read_bag(bag, "/amcl_pose", "map")
    with pytest.raises(TrajectoryError, match="no pose on /odom in odom; its frames are map -> base_link"):
        read_bag(bag, "/odom", "odom")
    with pytest.raises(SystemExit, match="no such bag"):
        main(["trajectory-from-bag", str(tmp_path / "nothing.bag"), "--topic", "/odom", "--frame", "map"])
