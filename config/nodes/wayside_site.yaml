# squeal-run at a fixed wayside site: one file, one section per node.
#   squeal-run --ros-args --params-file config/nodes/wayside_site.yaml
# The curve radius of the site is a parameter (no track/curve_radius needed).
# Section keys without a leading '/' apply in the root namespace only; with -r __ns:=/site1 write
# '/site1/predictor:' or '/**/predictor:' (see the README, Parameters and overrides).
predictor:
  ros__parameters:
    mounting: wayside
    radius_source: parameter
    curve_radius_m: 150.0
detector:
  ros__parameters:
    mounting: wayside
    sample_rate_hz: 48000.0
lubricator_sim:
  ros__parameters:
    apply_duration_s: 30.0
