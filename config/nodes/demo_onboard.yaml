# squeal-run for `squeal-demo --bag bags/onboard_run`: a microphone 0.3 m from the leading inner
# wheel sampled at 24 kHz; the curve radius comes from the curvature estimator on the bag's /imu
# (squeal-demo starts it with --with-curvature).
predictor:
  ros__parameters:
    mounting: onboard
    radius_source: topic
    # the replayed speed arrives at 10 Hz (20 Hz at 2x): generous stale timeout
    input_timeout_s: 5.0
detector:
  ros__parameters:
    mounting: onboard
    sample_rate_hz: 24000.0
curvature_estimator:
  ros__parameters:
    input_timeout_s: 5.0
