"""A ROS 2 node that runs semsearch's SearchAgent on a real robot (rclpy; not run in CI).

    ros2 run <your_pkg> ros2_node --ros-args -p target:=Television

Subscribes to /map (nav_msgs/OccupancyGrid), /pose (geometry_msgs/PoseWithCovarianceStamped)
and /detections (vision_msgs/Detection3DArray, object centres already in the robot base
frame, one class hypothesis per result); publishes /cmd_vel (geometry_msgs/Twist), /plan
(nav_msgs/Path) and /search_status (std_msgs/String). See docs/ros2.md for the mapping.
"""

from __future__ import annotations

import math

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist
from nav_msgs.msg import OccupancyGrid as RosGrid
from nav_msgs.msg import Path
from rclpy.node import Node
from std_msgs.msg import String
from vision_msgs.msg import Detection3DArray

from semsearch import Detection, Observation
from semsearch.agent import SearchAgent
from semsearch.mapping import OccupancyGrid

CLASSES = ("Television", "Sofa", "Bed", "Toilet", "Sink", "Laptop", "Chair", "DiningTable")
MEAS_COV = np.diag([8e-4, 0.01])  # range [m^2], bearing [rad^2]: your depth sensor's model


class SemsearchNode(Node):
    def __init__(self) -> None:
        super().__init__("semsearch")
        target = self.declare_parameter("target", "Television").value
        self.agent = SearchAgent(target, CLASSES)
        self.grid: OccupancyGrid | None = None
        self.pose: tuple[np.ndarray, np.ndarray] | None = None
        self.create_subscription(RosGrid, "/map", self.on_map, 1)
        self.create_subscription(PoseWithCovarianceStamped, "/pose", self.on_pose, 10)
        self.create_subscription(Detection3DArray, "/detections", self.on_detections, 10)
        self.cmd = self.create_publisher(Twist, "/cmd_vel", 10)
        self.plan = self.create_publisher(Path, "/plan", 1)
        self.status = self.create_publisher(String, "/search_status", 1)

    def on_map(self, msg: RosGrid) -> None:
        self.grid = OccupancyGrid.from_ros(msg)

    def on_pose(self, msg: PoseWithCovarianceStamped) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        c = np.asarray(msg.pose.covariance, dtype=float).reshape(6, 6)[np.ix_([0, 1, 5], [0, 1, 5])]
        self.pose = (np.array([p.x, p.y, yaw]), 0.5 * (c + c.T))

    def on_detections(self, msg: Detection3DArray) -> None:
        if self.grid is None or self.pose is None:
            return
        detections = []
        for det in msg.detections:
            centre = det.bbox.center.position
            scores = np.full(len(CLASSES), 1e-3)
            for hyp in det.results:
                name = hyp.hypothesis.class_id
                if name in CLASSES:
                    scores[CLASSES.index(name)] = max(scores[CLASSES.index(name)], hyp.hypothesis.score)
            detections.append(Detection(range=math.hypot(centre.x, centre.y),
                                        bearing=math.atan2(centre.y, centre.x),
                                        meas_cov=MEAS_COV, confidences=scores))
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        obs = Observation(time=stamp, grid=self.grid, pose_mean=self.pose[0], pose_cov=self.pose[1],
                          detections=tuple(detections))
        command = self.agent.step(obs)
        twist = Twist()
        twist.linear.x, twist.angular.z = float(command.v), float(command.omega)
        self.cmd.publish(twist)
        path = Path()
        path.header = msg.header
        path.header.frame_id = "map"
        for x, y in command.path:
            ps = PoseStamped()
            ps.header = path.header
            ps.pose.position.x, ps.pose.position.y = float(x), float(y)
            path.poses.append(ps)
        self.plan.publish(path)
        text = command.status
        if command.declared is not None:
            d = command.declared
            text += f" {d.class_name} at ({d.mean[0]:.2f}, {d.mean[1]:.2f}) p={d.class_probability:.3f}"
        self.status.publish(String(data=text))


def main() -> None:
    rclpy.init()
    node = SemsearchNode()
    try:
        rclpy.spin(node)
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
