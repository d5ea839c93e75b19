"""semsearch.ros against the real ROS 2 Humble message definitions (the rosbags typestore,
vision_msgs registered from its .msg text), through CDR serialisation round trips, and
against rclpy-shaped messages (defaults, array.array sequences)."""

from __future__ import annotations

import array
import math
from types import SimpleNamespace
from typing import ClassVar

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semsearch import Command, Declaration, Detection, ros
from semsearch.mapping import OccupancyGrid
from tests.strategies import covariances, occupancy_grids, pose_covariances, poses

pytest.importorskip("rosbags")


@pytest.fixture(scope="module")
def store():
    return ros.humble_typestore()


def cdr(store, msg):
    """``msg`` serialised to CDR and read back: what a subscriber gets."""
    raw = store.serialize_cdr(msg, msg.__msgtype__)
    return store.deserialize_cdr(raw, msg.__msgtype__)


def header(T, t=0.0, frame="map"):
    sec, ns = divmod(round(t * 1e9), 10**9)
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=ns), frame_id=frame)


def quat(T, yaw):
    return T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def point(T, x, y, z=0.0):
    return T["geometry_msgs/msg/Point"](x=x, y=y, z=z)


def pose(T, x, y, yaw=0.0):
    return T["geometry_msgs/msg/Pose"](position=point(T, x, y), orientation=quat(T, yaw))


# -- map ----------------------------------------------------------------------------------------
@settings(max_examples=25)
@given(occupancy_grids(max_side=20))
def test_grid_round_trips_through_a_humble_occupancy_grid(grid):
    store = ros.humble_typestore()
    msg = cdr(store, ros.grid_to_ros(grid, store.types, stamp=3.25, frame_id="map"))
    assert msg.__msgtype__ == "nav_msgs/msg/OccupancyGrid"
    assert isinstance(msg.data, np.ndarray) and msg.data.dtype == np.int8
    assert set(np.unique(msg.data).tolist()) <= {-1, 0, 100}
    back = ros.grid_from_ros(msg)
    np.testing.assert_array_equal(back.data, grid.data)
    assert back.resolution == pytest.approx(grid.resolution, rel=1e-6)  # float32 on the wire
    assert back.origin[:2] == (grid.origin[0], grid.origin[1])
    assert math.remainder(back.origin[2] - grid.origin[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    assert ros.stamp_from_ros(msg.header.stamp) == 3.25 and msg.header.frame_id == "map"


def test_grid_from_a_hand_built_humble_message(store):
    """Independent truth: ROS values 0..100 and -1, row-major with row = +y."""
    T = store.types
    info = T["nav_msgs/msg/MapMetaData"](
        map_load_time=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0), resolution=0.5, width=3, height=2,
        origin=pose(T, -1.0, 2.0, math.pi / 2),
    )
    data = np.array([0, 100, -1, 20, 70, 50], np.int8)
    msg = cdr(store, T["nav_msgs/msg/OccupancyGrid"](header=header(T), info=info, data=data))
    grid = OccupancyGrid.from_ros(msg)
    np.testing.assert_array_equal(grid.data, [[0, 1, -1], [0, 1, -1]])
    assert grid.origin[0] == -1.0 and grid.origin[1] == 2.0
    assert grid.origin[2] == pytest.approx(math.pi / 2, abs=1e-12)


def test_to_ros_into_a_humble_message_keeps_its_array_type_and_serialises(store):
    """The issue's failure: to_ros(msg) wrote data as a list, which CDR rejects."""
    T = store.types
    grid = OccupancyGrid(data=np.array([[-1, 0], [1, 0]], np.int8), resolution=0.1, origin=(1.0, 2.0, 0.0))
    info = T["nav_msgs/msg/MapMetaData"](
        map_load_time=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0), resolution=1.0, width=1, height=1,
        origin=pose(T, 0.0, 0.0),
    )
    msg = cdr(store, T["nav_msgs/msg/OccupancyGrid"](header=header(T), info=info, data=np.zeros(1, np.int8)))
    out = grid.to_ros(msg)
    assert out is msg and isinstance(msg.data, np.ndarray) and msg.data.dtype == np.int8
    back = cdr(store, msg)
    np.testing.assert_array_equal(back.data, [-1, 0, 100, 0])
    np.testing.assert_array_equal(OccupancyGrid.from_ros(back).data, grid.data)


def test_to_ros_keeps_rclpy_array_array_and_plain_lists():
    grid = OccupancyGrid(data=np.array([[1, -1, 0]], np.int8), resolution=0.05)

    def rclpy_like(data):
        orientation = SimpleNamespace(x=0.0, y=0.0, z=0.0, w=1.0)
        origin = SimpleNamespace(position=SimpleNamespace(x=0.0, y=0.0, z=0.0), orientation=orientation)
        info = SimpleNamespace(resolution=0.0, width=0, height=0, origin=origin)
        return SimpleNamespace(info=info, data=data)

    msg = grid.to_ros(rclpy_like(array.array("b")))
    assert isinstance(msg.data, array.array) and msg.data.typecode == "b" and list(msg.data) == [100, -1, 0]
    msg = grid.to_ros(rclpy_like([]))
    assert msg.data == [100, -1, 0] and all(type(v) is int for v in msg.data)


# -- rclpy-shaped message classes: defaults, array.array for primitive sequences ------------------
def _rclpy_like_types():
    """Stand-ins for rclpy classes: every field has a default, int8[] is array.array('b')."""

    def cls(name, **defaults):
        def init(self, **kw):
            for k, v in defaults.items():
                setattr(self, k, v() if callable(v) else v)
            for k, v in kw.items():
                if k not in defaults:
                    raise TypeError(f"{name} has no field {k!r}")
                if k == "data" and name.endswith("OccupancyGrid"):
                    assert isinstance(v, array.array), "rclpy's int8[] setter wants array.array"
                setattr(self, k, v)

        return type(name.rsplit("/", 1)[1], (), {"__init__": init})

    spec = {
        "builtin_interfaces/msg/Time": {"sec": 0, "nanosec": 0},
        "std_msgs/msg/Header": {"stamp": None, "frame_id": ""},
        "geometry_msgs/msg/Point": {"x": 0.0, "y": 0.0, "z": 0.0},
        "geometry_msgs/msg/Quaternion": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
        "geometry_msgs/msg/Pose": {"position": None, "orientation": None},
        "nav_msgs/msg/MapMetaData": {"map_load_time": None, "resolution": 0.0, "width": 0, "height": 0,
                                     "origin": None},
        "nav_msgs/msg/OccupancyGrid": {"header": None, "info": None, "data": lambda: array.array("b")},
    }
    return {name: cls(name, **fields) for name, fields in spec.items()}


def test_grid_to_ros_builds_rclpy_shaped_messages_with_array_array():
    grid = OccupancyGrid(data=np.array([[0, 1], [-1, 0]], np.int8), resolution=0.25, origin=(0.5, -1.0, 0.0))
    msg = ros.grid_to_ros(grid, _rclpy_like_types(), stamp=1.5)
    assert isinstance(msg.data, array.array) and list(msg.data) == [0, 100, -1, 0]
    assert (msg.info.width, msg.info.height, msg.info.resolution) == (2, 2, 0.25)
    np.testing.assert_array_equal(OccupancyGrid.from_ros(msg).data, grid.data)


# -- pose ---------------------------------------------------------------------------------------
@settings(max_examples=30)
@given(poses(), pose_covariances())
def test_pose_round_trips_through_pose_with_covariance_stamped(mean, cov):
    store = ros.humble_typestore()
    msg = cdr(store, ros.pose_to_ros(mean, cov, store.types, stamp=12.5, frame_id="map"))
    assert msg.__msgtype__ == "geometry_msgs/msg/PoseWithCovarianceStamped"
    m, c = ros.pose_from_ros(msg)
    assert m[:2].tolist() == mean[:2].tolist()
    assert math.remainder(m[2] - mean[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(c, 0.5 * (cov + cov.T), atol=1e-15)
    m2, _ = ros.pose_from_ros(msg.pose)  # the unstamped PoseWithCovariance too
    assert m2.tolist() == m.tolist()


def test_pose_from_a_hand_built_message(store):
    T = store.types
    full = np.zeros((6, 6))
    full[0, 0], full[1, 1], full[5, 5], full[0, 1], full[1, 0], full[0, 5], full[5, 0] = 0.04, 0.09, 0.01, 0.01, 0.01, 0.002, 0.002
    full[2, 2] = full[3, 3] = full[4, 4] = 99.0  # z, roll, pitch: not ours
    pwc = T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(T, 3.0, -4.0, 2.5), covariance=full.reshape(-1))
    msg = cdr(store, T["geometry_msgs/msg/PoseWithCovarianceStamped"](header=header(T), pose=pwc))
    m, c = ros.pose_from_ros(msg)
    np.testing.assert_allclose(m, [3.0, -4.0, 2.5], atol=1e-12)
    np.testing.assert_allclose(c, [[0.04, 0.01, 0.002], [0.01, 0.09, 0.0], [0.002, 0.0, 0.01]])


def test_pose_from_ros_rejects_bad_messages(store):
    with pytest.raises(ValueError, match="PoseWithCovariance"):
        ros.pose_from_ros(SimpleNamespace(pose=SimpleNamespace(covariance=np.zeros(36))))
    T = store.types
    bad = -np.eye(6).reshape(-1)
    msg = T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(T, 0.0, 0.0), covariance=bad)
    with pytest.raises(ValueError, match="covariance"):
        ros.pose_from_ros(msg)


# -- detections ---------------------------------------------------------------------------------
def _det3d(T, x, y, hyps, cov_xy=None):
    full = np.zeros((6, 6))
    if cov_xy is not None:
        full[:2, :2] = cov_xy
    results = [
        T["vision_msgs/msg/ObjectHypothesisWithPose"](
            hypothesis=T["vision_msgs/msg/ObjectHypothesis"](class_id=name, score=score),
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(T, x, y), covariance=full.reshape(-1)),
        )
        for name, score in hyps
    ]
    bbox = T["vision_msgs/msg/BoundingBox3D"](center=pose(T, x, y),
                                              size=T["geometry_msgs/msg/Vector3"](x=0.5, y=0.5, z=0.5))
    return T["vision_msgs/msg/Detection3D"](header=header(T, frame="base_link"), results=results, bbox=bbox, id="")


def test_detections_from_a_hand_built_detection3d_array(store):
    """Class ids resolve through the prior's aliases; the centre gives range and bearing."""
    from semsearch.prior import SemanticPrior

    T = store.types
    dets = [
        _det3d(T, 3.0, 4.0, [("tv", 0.8), ("couch", 0.1), ("TV_Monitor", 0.5)]),
        _det3d(T, 1.0, -1.0, [("zebra", 0.9)]),  # no class of the vocabulary: left out
        _det3d(T, 0.0, 2.0, [("Sofa", 0.7)], cov_xy=np.diag([0.04, 0.01])),
    ]
    msg = cdr(store, T["vision_msgs/msg/Detection3DArray"](header=header(T, 2.0, "base_link"), detections=dets))
    out = ros.detections_from_ros(msg, ["Television", "Sofa", "Bed"], prior=SemanticPrior.default())
    assert len(out) == 2
    a, b = out
    assert a.range == pytest.approx(5.0) and a.bearing == pytest.approx(math.atan2(4.0, 3.0))
    np.testing.assert_allclose(a.confidences, [0.8, 0.1, 0.0])  # max over the two TV names
    np.testing.assert_allclose(a.meas_cov, ros.DEFAULT_MEAS_COV)  # a zero covariance is no covariance
    assert b.range == pytest.approx(2.0) and b.bearing == pytest.approx(math.pi / 2)
    # at bearing 90 degrees: range along +y (var 0.01), bearing across it (0.04 / r^2)
    np.testing.assert_allclose(b.meas_cov, [[0.01, 0.0], [0.0, 0.04 / 4.0]], atol=1e-15)


def test_detections_in_a_camera_frame_are_moved_to_the_base(store):
    T = store.types
    msg = cdr(store, T["vision_msgs/msg/Detection3DArray"](
        header=header(T, frame="camera"), detections=[_det3d(T, 1.0, 0.0, [("Bed", 0.9)])]))
    (d,) = ros.detections_from_ros(msg, ["Bed"], sensor_pose=[0.2, 0.0, math.pi / 2])
    # (1, 0) in a camera 0.2 m ahead of the base, turned left by 90 degrees: (0.2, 1.0) in the base
    assert d.range == pytest.approx(math.hypot(0.2, 1.0))
    assert d.bearing == pytest.approx(math.atan2(1.0, 0.2))


@settings(max_examples=25)
@given(
    st.lists(
        st.tuples(st.floats(0.3, 8.0), st.floats(-math.pi + 1e-3, math.pi - 1e-3), covariances(2, 1e-3, 0.2),
                  st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3).filter(lambda c: sum(c) > 0)),
        max_size=4,
    )
)
def test_detections_round_trip_through_detection3d_array(items):
    store = ros.humble_typestore()
    classes = ("Television", "Sofa", "Bed")
    dets = [Detection(range=r, bearing=b, meas_cov=c, confidences=p) for r, b, c, p in items]
    msg = cdr(store, ros.detections_to_ros(dets, classes, store.types, stamp=4.0, frame_id="base_link"))
    assert msg.__msgtype__ == "vision_msgs/msg/Detection3DArray" and len(msg.detections) == len(dets)
    back = ros.detections_from_ros(msg, classes)
    assert len(back) == len(dets)
    for d, e in zip(dets, back):
        assert e.range == pytest.approx(d.range, rel=1e-12)
        assert e.bearing == pytest.approx(d.bearing, abs=1e-12)
        np.testing.assert_allclose(e.meas_cov, d.meas_cov, rtol=1e-8, atol=1e-15)
        np.testing.assert_array_equal(e.confidences, d.confidences)


def test_detections_from_ros_rejects_bad_input(store):
    T = store.types
    msg = T["vision_msgs/msg/Detection3DArray"](header=header(T), detections=[_det3d(T, 1.0, 0.0, [("Bed", -0.5)])])
    with pytest.raises(ValueError, match="score of 'Bed'"):
        ros.detections_from_ros(msg, ["Bed"])
    with pytest.raises(ValueError, match="Detection3DArray"):
        ros.detections_from_ros(SimpleNamespace(), ["Bed"])
    with pytest.raises(ValueError, match="confidences must have one entry per class"):
        ros.detections_to_ros([Detection(range=1.0, bearing=0.0, meas_cov=np.eye(2), confidences=[1.0])],
                              ["A", "B"], T)


def test_class_resolver_rules():
    r = ros.ClassResolver(["Television", "GarbageCan", "DiningTable"], labels={"62": "tv"})
    assert [r(n) for n in ("Television", "tv", "62", "trash can", "dining_table", "monitor")] == [0, 0, 0, 1, 2, None]
    custom = ros.ClassResolver(["Television"], aliases={"telly": "Television"})
    assert custom("telly") == 0 and custom("tv") is None  # the given table replaces the default


# -- commands, plans, status, tf -----------------------------------------------------------------
def test_command_to_twist_round_trip(store):
    msg = cdr(store, ros.command_to_twist(Command(v=0.31, omega=-0.7), store.types))
    assert msg.__msgtype__ == "geometry_msgs/msg/Twist"
    assert ros.twist_to_velocity(msg) == (0.31, -0.7)
    assert (msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y) == (0.0, 0.0, 0.0, 0.0)


def test_path_to_ros_round_trip_and_headings(store):
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    msg = cdr(store, ros.path_to_ros(xy, store.types, stamp=1.0, frame_id="map"))
    assert msg.__msgtype__ == "nav_msgs/msg/Path" and msg.header.frame_id == "map"
    np.testing.assert_array_equal(ros.path_from_ros(msg), xy)
    yaws = [2 * math.atan2(p.pose.orientation.z, p.pose.orientation.w) for p in msg.poses]
    np.testing.assert_allclose(yaws, [0.0, math.pi / 2, math.pi / 2], atol=1e-12)
    empty = cdr(store, ros.path_to_ros(np.zeros((0, 2)), store.types))
    assert ros.path_from_ros(empty).shape == (0, 2)


def test_status_round_trip_with_a_declaration(store):
    decl = Declaration(object_id=7, class_name="Television", class_probability=0.99, mean=[1.0, 2.0],
                       cov=np.eye(2) * 0.01)
    msg = cdr(store, ros.status_to_ros(Command(v=0.0, omega=0.0, status="DONE", declared=decl), store.types))
    got = ros.status_from_ros(msg)
    assert got["status"] == "DONE" and got["declared"] == decl.to_dict()
    assert ros.status_from_ros(SimpleNamespace(data="EXPLORE")) == {"status": "EXPLORE", "declared": None}


def test_tf_to_ros(store):
    msg = cdr(store, ros.tf_to_ros([1.0, 2.0, -1.0], store.types, stamp=0.5))
    (tf,) = msg.transforms
    assert (tf.header.frame_id, tf.child_frame_id) == ("map", "base_link")
    assert (tf.transform.translation.x, tf.transform.translation.y) == (1.0, 2.0)
    assert 2 * math.atan2(tf.transform.rotation.z, tf.transform.rotation.w) == pytest.approx(-1.0)


def test_missing_message_types_and_bad_stamps_are_named():
    store = ros.humble_typestore()
    plain = {k: v for k, v in store.types.items() if not k.startswith("vision_msgs/")}
    with pytest.raises(ValueError, match="no message type 'vision_msgs/msg/Detection3DArray'"):
        ros.detections_to_ros([], ["A"], plain)
    with pytest.raises(ValueError, match="no message type 'nav_msgs/msg/OccupancyGrid'"):
        ros.grid_to_ros(OccupancyGrid(data=np.zeros((1, 1), np.int8), resolution=1.0),
                        {k: v for k, v in plain.items() if k != "nav_msgs/msg/OccupancyGrid"})
    with pytest.raises(ValueError, match="t must be a finite time"):
        ros.stamp_to_ros(-1.0, store.types)
    assert ros.stamp_from_ros(ros.stamp_to_ros(1.999999999, store.types)) == pytest.approx(1.999999999, abs=1e-12)


# -- examples/ros2_node.py on stand-in rclpy modules (no live ROS graph) -------------------------
def _fake_ros_modules(store, published):
    import types as pytypes

    mods = {}

    def module(name, **attrs):
        m = pytypes.ModuleType(name)
        m.__dict__.update(attrs)
        mods[name] = m
        return m

    for pkg in ("geometry_msgs", "nav_msgs", "std_msgs", "vision_msgs", "builtin_interfaces", "tf2_msgs"):
        module(pkg)
        prefix = f"{pkg}/msg/"
        module(f"{pkg}.msg", **{k[len(prefix):]: v for k, v in store.types.items() if k.startswith(prefix)})

    class Param:
        def __init__(self, value):
            self.value = value

    class Logger:
        def info(self, *a, **k):
            published.setdefault("log", []).append(a)

        warn = error = info

    class Pub:
        def __init__(self, topic):
            self.topic = topic

        def publish(self, msg):
            published.setdefault(self.topic, []).append(msg)

    class Node:
        overrides: ClassVar[dict] = {}

        def __init__(self, name):
            self.subs, self.timers = {}, []

        def declare_parameter(self, name, default):
            return Param(self.overrides.get(name, default))

        def create_subscription(self, typ, topic, cb, qos):
            self.subs[topic] = cb

        def create_publisher(self, typ, topic, qos):
            return Pub(topic)

        def create_timer(self, period, cb):
            self.timers.append(cb)

        def get_logger(self):
            return Logger()

        def destroy_node(self):
            pass

    module("rclpy", init=lambda: None, ok=lambda: True, spin=lambda node: None, shutdown=lambda: None)
    module("rclpy.node", Node=Node)
    return mods, Node


def test_ros2_node_steps_the_agent_off_the_callback_thread(store, monkeypatch):
    import importlib.util
    import sys
    import threading
    import time
    from pathlib import Path

    from semsearch import Observation
    from semsearch.agent import AgentConfig, SearchAgent
    from semsearch.prior import SemanticPrior
    from semsearch.sim import Simulator, generate_house

    published: dict = {}
    mods, Node = _fake_ros_modules(store, published)
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)
    world = generate_house(1, n_rooms=2, ensure=("Television",))
    classes = sorted({o.cls for o in world.objects} | {"Television"})
    Node.overrides = {"classes": classes, "target": "Television", "seed": 3, "synchronous": True}
    path = Path(__file__).resolve().parents[1] / "examples" / "ros2_node.py"
    spec = importlib.util.spec_from_file_location("ros2_node_under_test", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)

    sim = Simulator(world, world.sample_start(np.random.default_rng(0)), rng=0, target="Television",
                    classes=classes)
    obs = sim.reset(seed=0)
    T = store.types
    node = example.SemsearchNode()
    try:
        assert node._worker.is_alive() and node._worker is not threading.current_thread()
        node.subs["/map"](cdr(store, ros.grid_to_ros(obs.grid, T, stamp=obs.time)))
        node.subs["/pose"](cdr(store, ros.pose_to_ros(obs.pose_mean, obs.pose_cov, T, stamp=obs.time)))
        node.subs["/detections"](cdr(store, ros.detections_to_ros(obs.detections, classes, T, stamp=obs.time)))
        for _ in range(1200):  # the worker plans; the callbacks returned at once
            if published.get("/cmd_vel"):
                break
            time.sleep(0.05)
        (twist,) = published["/cmd_vel"]
        expected = SearchAgent("Television", classes, prior=SemanticPrior.default(), rng=3,
                               config=AgentConfig(synchronous=True)).step(
            Observation(time=0.0, grid=obs.grid, pose_mean=obs.pose_mean, pose_cov=obs.pose_cov,
                        detections=obs.detections))
        v, omega = ros.twist_to_velocity(cdr(store, twist))
        assert v == pytest.approx(expected.v, abs=1e-6) and omega == pytest.approx(expected.omega, abs=1e-6)
        assert ros.status_from_ros(published["/search_status"][0])["status"] == expected.status
        np.testing.assert_allclose(ros.path_from_ros(cdr(store, published["/plan"][0])), expected.path, atol=1e-9)
        (timer,) = node.timers
        timer()  # the newest command again ...
        assert ros.twist_to_velocity(published["/cmd_vel"][-1]) == (v, omega)
        node._last = (node._last[0] - 10.0, node._last[1])
        timer()  # ... and a stop once it is older than cmd_timeout
        assert ros.twist_to_velocity(published["/cmd_vel"][-1]) == (0.0, 0.0)
    finally:
        node.shutdown()
    assert not node._worker.is_alive()
