# empc_watchdog's parameters (docs/robots.md, "The watchdog"); the defaults fit ros2_kortex on a Gen3
# and empc's ros2 driver. Times in seconds.
empc_watchdog:
  ros__parameters:
    heartbeat_topic: /empc/heartbeat          # the ros2 driver's heartbeat_topic (std_msgs/msg/Header, 20 Hz)
    heartbeat_timeout_s: 0.4                  # lost after this long without one
    check_period_s: 0.02
    trajectory_action: /joint_trajectory_controller/follow_joint_trajectory
    # every other action server that moves the arm, cancelled too (the driver's skills), e.g.:
    # skill_actions: [/AcquireFood, /MoveToMouth]
    cancel_timeout_s: 0.25                    # wait this long for each cancel's answer
    stop_timeout_s: 0.5                       # a goal whose cancel was accepted must end within this
    cancel_attempts: 3                        # then the last resort
    deactivate_on_failure: true               # the last resort: deactivate the trajectory controller
    controller_manager: /controller_manager
    trajectory_controller: joint_trajectory_controller
    switch_timeout_s: 1.0
    switch_attempts: 3                        # then: press the e-stop
    guard_before_first_heartbeat: true        # cancel goals accepted before empc's first heartbeat too
