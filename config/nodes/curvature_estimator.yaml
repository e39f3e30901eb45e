# Parameters of the curvature_estimator node (ros2 params-file format).
#   squeal-curvature --ros-args --params-file config/nodes/curvature_estimator.yaml
curvature_estimator:
  ros__parameters:
    time_constant_s: 1.0           # s, low-pass on curvature 1/R
    min_speed_m_s: 2.0             # m/s, below: radius held
    max_radius_m: 3000.0           # m, larger radius = tangent track (+inf)
    hysteresis: 0.8                # back to tangent below 0.8 / max_radius_m
    max_yaw_rate_rad_s: 1.0        # rad/s, larger |yaw rate| rejected
    publish_rate_hz: 10.0          # Hz
    input_timeout_s: 1.0           # s, stale IMU or speed: nothing published
    hardware_id: ''
