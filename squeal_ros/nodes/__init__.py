"""ROS 2 nodes of squeal_ros: thin adapters (parameters, topics, QoS, timers) around the runtime cores.

Modules:

- :mod:`.predictor_node`: speed, curve radius, friction-modifier state in;
  predicted tones out.
- :mod:`.detector_node`: microphone audio and predicted tones in;
  detections and the friction-modifier request out.
- :mod:`.lubricator_sim_node`: reference lubrication controller.
- :mod:`.curvature_estimator_node`: curve radius from an IMU yaw rate.
- :mod:`.run_all`: every node in one process (``squeal-run``).
- :mod:`.messages`, :mod:`.qos`,
  :mod:`.params`, :mod:`.diagnostics`, :mod:`.runner`: shared pieces (the decisions are in
  :mod:`squeal_ros.runtime`).

Importing this package does not import rclpy; the node modules do.
"""
