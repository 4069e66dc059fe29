# One feeding run on a Kinova Gen3 through ROS 2: the embodied plate of configs/feeding.yaml, each
# arm motion sent to the robot over rosbridge by the ros2 driver (docs/robots.md, "Running on a
# real arm"; needs the extra: pip install 'empc[ros]'). Rehearse it on the fake robot first, in
# two terminals:
#
#   empc fake-robot configs/feeding_ros2.yaml
#   empc run configs/feeding_ros2.yaml
#
# The fake robot reads this file for the arm, its home pose, the address and the names below.
# Before a session with a participant: empc preflight configs/feeding_ros2.yaml
domain:
  name: feeding
  options:
    model: embodied
    plate: thanksgiving
driver:
  name: ros2
  options:
    url: ws://127.0.0.1:9090                 # rosbridge_server's WebSocket (the robot's computer)
    trajectory_action: /joint_trajectory_controller/follow_joint_trajectory   # ros2_kortex's
    trajectory_action_type: control_msgs/action/FollowJointTrajectory
    joint_states_topic: /joint_states
    fault_topic: /fault_controller/internal_fault   # true holds the run
    fault_topic_type: example_interfaces/msg/Bool   # picknik_reset_fault_controller's type
    estop_topic: null                        # a std_msgs/msg/Bool e-stop topic of your own, if any
    heartbeat_topic: /empc/heartbeat         # std_msgs/msg/Header, watched by the robot-side watchdog
    heartbeat_hz: 20
    start_tolerance_rad: 0.05                # a goal is sent only when the arm is this close to its start
policy:
  name: empc
responder:
  name: simulated_user
  options:
    choice_error: 0.1
    point_noise_px: 4.0
    angle_noise_rad: 0.1
    response_time_s: 6.0
    response_time_sigma: 0.4
user:
  g_des: 0.5
  tau_w: 0.5
  impacts: {draw_points: 1.0, shape_mcq: 0.5}
seed: 1
