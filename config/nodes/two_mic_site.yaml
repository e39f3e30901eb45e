# A wayside site with two microphones at one 150 m curve (e.g. one per rail or one at each end of
# the curve): one predictor, one detector per microphone, one lubricator.
#   squeal-run --site config/nodes/two_mic_site.yaml [--ros-args -r __ns:=/site1]
# Each microphone driver publishes on its own topic (mic1/audio, mic2/audio); each detector keeps its
# detections and request on its own topics and asks the lubricator through the shared
# friction_modifier/apply service. All names are relative: a namespace moves the whole site.
nodes:
  predictor:
    kind: predictor
    parameters:
      mounting: wayside
      radius_source: parameter     # fixed site: the radius is a parameter, no track/curve_radius needed
      curve_radius_m: 150.0        # m
  mic1_detector:
    kind: detector
    remap:
      mic/audio: mic1/audio
      squeal/detections: mic1/squeal/detections
      friction_modifier/request: mic1/friction_modifier/request
    parameters:
      mounting: wayside
      sample_rate_hz: 48000.0      # Hz
      hardware_id: mic1
  mic2_detector:
    kind: detector
    remap:
      mic/audio: mic2/audio
      squeal/detections: mic2/squeal/detections
      friction_modifier/request: mic2/friction_modifier/request
    parameters:
      mounting: wayside
      sample_rate_hz: 48000.0      # Hz
      hardware_id: mic2
  lubricator_sim:
    kind: lubricator_sim
    parameters:
      apply_duration_s: 30.0       # s
