# Parameters of the detector node (ros2 params-file format).
#   squeal-detector --ros-args --params-file config/nodes/detector.yaml
# Values are the defaults; floats keep their decimal point.
detector:
  ros__parameters:
    sample_rate_hz: 48000.0        # Hz, of /mic/audio
    sensitivity_pa_per_unit: 1.0   # Pa per input unit (1.0: samples in Pa)
    full_scale: 0.0                # input units; clipping threshold, 0 = no check
    mounting: wayside              # wayside: Doppler tolerance f/(1 -+ V/c); onboard: none
    relative_uncertainty: 0.02     # relative frequency uncertainty of predicted tones without their own
    receiver_distance_m: 7.5       # m, wheels to a wayside microphone (glide duration)
    audible_range_m: 30.0          # m along the track within which a squealing wheel is heard
    speed_tolerance_rel: 0.1       # train speed may be this much lower when judging a track's glide
    glide_distance_factor: 2.0     # wheels up to this many receiver distances away (far rail, far track)
    policy: matched                # matched | any_tonal
    min_duration_s: 2.0            # s, squeal duration that requests friction modifier
    release_s: 5.0                 # s, absence that re-arms (hysteresis)
    use_recurrence: true           # N-of-M-trains rule
    recurrence_n: 3
    recurrence_m: 5
    min_interval_s: 120.0          # s between requests
    max_per_hour: 10
    stale_after_s: 2.0             # s, queue delay above which a block cannot cause a request
    min_match_confidence: 0.4      # policy matched: squeal counts from this match confidence
    train_gap_s: 10.0              # s, quiet time that ends a train (recurrence rule, calibration trains)
    audio_timeout_s: 1.0           # s without audio: STALE, request withdrawn
    predicted_timeout_s: 5.0       # s, older predicted tones are dropped
    speed_timeout_s: 5.0           # s, older speed: Doppler tolerance off
    queue_blocks: 32               # audio blocks queued; oldest dropped beyond
    gap_tolerance_s: 0.25          # s, lateness that counts as a gap in the audio
    max_block_s: 10.0              # s, longer blocks are refused
    use_apply_service: true        # call /friction_modifier/apply (std_srvs/Trigger) when offered
    calibration_file: ''           # site calibration learnt from squeal events ('' = do not learn)
    calibration_min_matches: 5     # consistent events a mode needs before it is calibrated
    calibration_write_interval_s: 10.0  # s, the file is rewritten at most this often
    autostart: true                # configure and activate at start-up (false: wait for a lifecycle manager)
    hardware_id: ''
