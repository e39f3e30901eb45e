# Parameters of the lubricator_sim node (ros2 params-file format).
#   squeal-lubricator-sim --ros-args --params-file config/nodes/lubricator_sim.yaml
lubricator_sim:
  ros__parameters:
    apply_duration_s: 30.0         # s the friction modifier stays on the rail
    lockout_s: 10.0                # s from the end of one application to the next
    max_per_hour: 20
    autostart: true                # configure and activate at start-up
    hardware_id: ''
