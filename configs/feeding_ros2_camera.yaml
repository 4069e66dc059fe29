# A feeding run through ROS 2 that looks through the arm's wrist camera: the ros2 driver of
# configs/feeding_ros2.yaml, the ros2 camera (the Gen3 vision module's topics, gen3_vision preset),
# the classical segmenter and the example skill estimator (an example so the path runs without a
# trained model, not the paper's model; docs/perception.md). The arm rests between bites at a
# perception pose with the wrist camera 0.35 m above the plate looking down (home_rad: the
# inverse kinematics of that camera pose, empc_feeding.execution.perception_home), and every
# attempt's motion ends back there (end_at_home), so each decision looks at the plate from it.
# Rehearse it on the fake robot, which then starts at that pose, in two terminals:
#
#   empc fake-robot configs/feeding_ros2_camera.yaml --camera
#   empc run configs/feeding_ros2_camera.yaml
#
# On a real arm, bring it to home_rad before the run: the driver sends no goal while the arm is
# more than start_tolerance_rad from where the motion starts.
domain:
  name: feeding
  options:
    model: embodied
    plate: thanksgiving
    execution:
      home_rad: [-0.0007, 0.2877, 3.1469, -1.7947, -0.0017, -1.0592, 1.576]
      end_at_home: true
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
perception:
  camera: {name: ros2, options: {url: ws://127.0.0.1:9090, preset: gen3_vision}}
  segmenter: {name: classical}
  skill_estimator: {name: example, options: {across: [skewer, twirl]}}
  passes: 16
  max_frame_age_s: 1.0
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
