# Parameters of examples/ros2_node.py:
#   python3 examples/ros2_node.py --ros-args --params-file examples/ros2_params.yaml
# Topic names, frames, the agent's vocabulary and your robot's numbers (docs/ros2.md).
semsearch:
  ros__parameters:
    target: Television            # the class to find (a detector name works: tv, tv_monitor)
    # The agent's classes: the detector's class ids resolve to these through the prior's
    # alias table (couch -> Sofa, tv -> Television); list every class your detector reports.
    classes: [Television, Sofa, Bed, Toilet, Sink, Laptop, Chair, DiningTable]
    seed: 0                       # the planner's random stream

    map_topic: /map               # nav_msgs/msg/OccupancyGrid (slam_toolbox, RTAB-Map, Cartographer)
    pose_topic: /pose             # geometry_msgs/msg/PoseWithCovarianceStamped
    detections_topic: /detections # vision_msgs/msg/Detection3DArray
    cmd_vel_topic: /cmd_vel       # geometry_msgs/msg/Twist
    plan_topic: /plan             # nav_msgs/msg/Path
    status_topic: /search_status  # std_msgs/msg/String (JSON: status, declared object)
    map_frame: map
    base_frame: base_link

    # Detections: (x, y, yaw) [m, m, rad] of the detections' frame in base_frame, when they
    # are not in base_frame already (all zeros: they are); (range, bearing) variances
    # [m^2, rad^2] of a detection whose hypotheses carry no covariance.
    sensor_pose: [0.0, 0.0, 0.0]
    meas_cov_diag: [0.0008, 0.01]

    # Your robot (semsearch.agent.AgentConfig): radius [m], speed limits [m/s], [rad/s],
    # the detector's useful depth range [m] (keep a margin inside it) and field of view [rad].
    robot_radius: 0.18
    max_v: 0.2
    max_omega: 0.4
    visibility_range: [0.1, 4.5]
    detector_fov: 1.5707963267948966

    # false: a replan runs in the agent's own background thread and a step waits for it at
    # most AgentConfig.step_budget; true: every step plans to the end (lock-step, as replays).
    synchronous: false

    cmd_rate: 10.0                # [Hz] /cmd_vel republished at this rate
    cmd_timeout: 1.0              # [s] a command older than this is replaced by a stop
