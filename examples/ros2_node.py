"""A ROS 2 node that runs semsearch's SearchAgent on a robot (rclpy).

    ros2 run <your_pkg> ros2_node --ros-args --params-file examples/ros2_params.yaml
    python3 examples/ros2_node.py --ros-args --params-file examples/ros2_params.yaml

Subscribes to the map (nav_msgs/msg/OccupancyGrid), the pose
(geometry_msgs/msg/PoseWithCovarianceStamped) and the detections
(vision_msgs/msg/Detection3DArray); publishes /cmd_vel (geometry_msgs/msg/Twist), /plan
(nav_msgs/msg/Path) and /search_status (std_msgs/msg/String, JSON). Every conversion is a
function of semsearch.ros, tested against the real ROS 2 Humble definitions through CDR;
this node itself has NOT been run against a live ROS graph (docs/ros2.md).

Threads: the subscription callbacks only store the newest message. A worker thread steps
the agent on each new detections frame (planning can take a second; frames that arrive
meanwhile are dropped, newest wins, and counted). A timer republishes the newest command
at ``cmd_rate`` and sends a zero Twist when that command is older than ``cmd_timeout``
(the worker is stuck, or the inputs stopped), so the robot never drives blind.
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseWithCovarianceStamped, Twist
from nav_msgs.msg import OccupancyGrid as RosGrid
from nav_msgs.msg import Path
from rclpy.node import Node
from std_msgs.msg import String
from vision_msgs.msg import Detection3DArray

from semsearch import Command, Observation, ros
from semsearch.agent import AgentConfig, SearchAgent
from semsearch.prior import SemanticPrior


class SemsearchNode(Node):
    """The agent between the topics; parameters in examples/ros2_params.yaml."""

    def __init__(self) -> None:
        super().__init__("semsearch")
        p = self.declare_parameter
        self.target = str(p("target", "Television").value)
        classes = [str(c) for c in p("classes", ["Television", "Sofa", "Bed", "Toilet"]).value]
        self.base_frame = str(p("base_frame", "base_link").value)
        self.map_frame = str(p("map_frame", "map").value)
        self.meas_cov = np.diag([float(v) for v in p("meas_cov_diag", [8e-4, 0.01]).value])
        sensor_pose = [float(v) for v in p("sensor_pose", [0.0, 0.0, 0.0]).value]
        self.sensor_pose = np.array(sensor_pose) if any(sensor_pose) else None
        self.cmd_timeout = float(p("cmd_timeout", 1.0).value)  # [s]
        d = AgentConfig()
        config = AgentConfig(
            robot_radius=float(p("robot_radius", d.robot_radius).value),
            max_v=float(p("max_v", d.max_v).value),
            max_omega=float(p("max_omega", d.max_omega).value),
            visibility_range=tuple(float(v) for v in p("visibility_range", list(d.visibility_range)).value),
            detector_fov=float(p("detector_fov", d.detector_fov).value),
            synchronous=bool(p("synchronous", d.synchronous).value),
        )
        prior = SemanticPrior.default()
        self.resolver = ros.ClassResolver(classes, prior.aliases)
        self.agent = SearchAgent(self.target, classes, prior=prior, config=config,
                                 rng=int(p("seed", 0).value))
        self.types = ros.rclpy_types()

        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._grid: Any = None
        self._pose: tuple[np.ndarray, np.ndarray] | None = None
        self._frame: Any = None  # newest detections message not yet stepped
        self._dropped = 0
        self._last: tuple[float, Command] | None = None  # (monotonic time, command)
        self._t0: float | None = None
        self._stop = False

        self.create_subscription(RosGrid, str(p("map_topic", "/map").value), self.on_map, 1)
        self.create_subscription(PoseWithCovarianceStamped, str(p("pose_topic", "/pose").value),
                                 self.on_pose, 10)
        self.create_subscription(Detection3DArray, str(p("detections_topic", "/detections").value),
                                 self.on_detections, 10)
        self.cmd_pub = self.create_publisher(Twist, str(p("cmd_vel_topic", "/cmd_vel").value), 10)
        self.plan_pub = self.create_publisher(Path, str(p("plan_topic", "/plan").value), 1)
        self.status_pub = self.create_publisher(String, str(p("status_topic", "/search_status").value), 1)
        self.create_timer(1.0 / float(p("cmd_rate", 10.0).value), self.on_cmd_timer)
        self._worker = threading.Thread(target=self.run, name="semsearch-planner", daemon=True)
        self._worker.start()

    # -- callbacks: store the newest message, nothing else ------------------------------------
    def on_map(self, msg: RosGrid) -> None:
        grid = ros.grid_from_ros(msg)
        with self._lock:
            self._grid = grid

    def on_pose(self, msg: PoseWithCovarianceStamped) -> None:
        pose = ros.pose_from_ros(msg)
        with self._lock:
            self._pose = pose

    def on_detections(self, msg: Detection3DArray) -> None:
        with self._wake:
            if self._frame is not None:
                self._dropped += 1
            self._frame = msg
            self._wake.notify()

    def on_cmd_timer(self) -> None:
        with self._lock:
            last = self._last
        if last is None:
            return
        stamp, cmd = last
        if time.monotonic() - stamp > self.cmd_timeout or cmd.status in ("DONE", "FAILED"):
            cmd = Command(v=0.0, omega=0.0, status=cmd.status)
        self.cmd_pub.publish(ros.command_to_twist(cmd, self.types))

    # -- the planner thread ------------------------------------------------------------------
    def run(self) -> None:
        while True:
            with self._wake:
                while self._frame is None and not self._stop:
                    self._wake.wait(timeout=0.5)
                if self._stop:
                    return
                msg, self._frame = self._frame, None
                grid, pose = self._grid, self._pose
            if grid is None or pose is None:
                continue  # no map or pose yet
            try:
                self.step(msg, grid, pose)
            except Exception as exc:  # keep the node alive; the timer stops the robot
                self.get_logger().error(f"semsearch step failed: {exc!r}")

    def step(self, msg: Detection3DArray, grid: Any, pose: tuple[np.ndarray, np.ndarray]) -> None:
        stamp = ros.stamp_from_ros(msg.header.stamp)
        if self._t0 is None:
            self._t0 = stamp
        sensor_pose = self.sensor_pose
        if msg.header.frame_id and msg.header.frame_id != self.base_frame and sensor_pose is None:
            self.get_logger().warn(
                f"detections in frame {msg.header.frame_id!r}, not {self.base_frame!r}: set sensor_pose",
                throttle_duration_sec=10.0,
            )
        dets = ros.detections_from_ros(msg, self.resolver, meas_cov=self.meas_cov, sensor_pose=sensor_pose)
        obs = Observation(time=max(0.0, stamp - self._t0), grid=grid, pose_mean=pose[0], pose_cov=pose[1],
                          detections=dets)
        cmd = self.agent.step(obs)
        with self._lock:
            self._last = (time.monotonic(), cmd)
        now = obs.time + self._t0
        self.cmd_pub.publish(ros.command_to_twist(cmd, self.types))
        self.plan_pub.publish(ros.path_to_ros(cmd.path, self.types, stamp=now, frame_id=self.map_frame))
        self.status_pub.publish(ros.status_to_ros(cmd, self.types))
        if cmd.status in ("DONE", "FAILED"):
            text = json.loads(ros.status_to_ros(cmd, self.types).data)
            self.get_logger().info(f"search ended: {text} (dropped {self._dropped} frames while planning)")

    def shutdown(self) -> None:
        with self._wake:
            self._stop = True
            self._wake.notify()
        self._worker.join(timeout=5.0)
        self.agent.close()
        self.cmd_pub.publish(ros.command_to_twist(Command(v=0.0, omega=0.0), self.types))


def main() -> None:
    rclpy.init()
    node = SemsearchNode()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    main()
