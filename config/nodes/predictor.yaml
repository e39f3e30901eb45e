# Parameters of the predictor node (ros2 params-file format).
#   squeal-predictor --ros-args --params-file config/nodes/predictor.yaml
# Values are the defaults; floats keep their decimal point.
predictor:
  ros__parameters:
    scenario: metro_wheel          # preset in config/scenarios or a YAML path
    mounting: wayside              # wayside: receiver 7.5 m (ISO 3095); onboard: 0.3 m
    radius_source: topic           # topic: /track/curve_radius; parameter: curve_radius_m
    curve_radius_m: 150.0          # m, fixed wayside site (radius_source: parameter); .inf = tangent
    speed_tolerance_m_s: 0.25      # m/s, speed change that triggers a new prediction
    radius_tolerance: 0.02         # relative change of curvature 1/R that triggers one
    update_rate_hz: 20.0           # Hz, newest inputs looked at (coalescing)
    publish_rate_hz: 1.0           # Hz, republication of an unchanged prediction
    input_timeout_s: 2.0           # s, older speed/radius: STALE, empty prediction
    cache_size: 64                 # operating points kept
    calibration_file: ''           # site calibration YAML applied to the model ('' = none); reloaded on change
    hardware_id: ''                # '' = host name
