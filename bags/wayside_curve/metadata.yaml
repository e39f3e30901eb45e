rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    squeal_ros.ground_truth: '{"duration_s": 80.0, "events": [{"closest_time_s": 6.2,
      "end_s": 11.2, "frequencies_hz": [470.66948983230327, 2009.7700086595871], "friction_modifier":
      false, "harmonics_hz": [941.3389796646065, 1412.00846949691, 1882.677959329213,
      2353.3474491615166, 4019.5400173191742, 6029.310025978762, 8039.0800346383485,
      10048.850043297934], "index": 0, "kind": "squeal_train", "levels_db": [77.79080316711676,
      86.63645125053253], "modes": ["(2,0)", "(4,0)"], "speed_m_s": 8.0, "start_s":
      1.2000000000000002}, {"closest_time_s": 20.69090909090909, "end_s": 24.327272727272728,
      "frequencies_hz": [470.66522530808464, 2009.7446899033146], "friction_modifier":
      false, "harmonics_hz": [941.3304506161693, 1411.9956759242539, 1882.6609012323386,
      2353.326126540423, 4019.489379806629, 6029.2340697099435, 8038.978759613258,
      10048.723449516574], "index": 1, "kind": "squeal_train", "levels_db": [81.32800859767745,
      90.17609101622628], "modes": ["(2,0)", "(4,0)"], "speed_m_s": 11.0, "start_s":
      17.054545454545455}, {"closest_time_s": null, "end_s": 40.5, "frequencies_hz":
      [], "friction_modifier": true, "harmonics_hz": [], "index": 2, "kind": "quiet_train",
      "levels_db": [], "modes": [], "speed_m_s": 9.0, "start_s": 31.5}, {"closest_time_s":
      null, "end_s": 51.0, "frequencies_hz": [], "friction_modifier": false, "harmonics_hz":
      [], "index": 3, "kind": "flanging", "levels_db": [80.0], "modes": [], "speed_m_s":
      0.0, "start_s": 46.0}, {"closest_time_s": null, "end_s": 59.0, "frequencies_hz":
      [1520.0, 2470.0, 3190.0, 4060.0], "friction_modifier": false, "harmonics_hz":
      [], "index": 4, "kind": "bell", "levels_db": [82.0], "modes": [], "speed_m_s":
      0.0, "start_s": 54.0}, {"closest_time_s": 67.6, "end_s": 74.26666666666667,
      "frequencies_hz": [470.7123239467397, 2009.7969874593546], "friction_modifier":
      false, "harmonics_hz": [941.4246478934793, 1412.136971840219, 1882.8492957869587,
      2353.561619733698, 4019.593974918709, 6029.390962378063, 8039.187949837418,
      10048.984937296773], "index": 5, "kind": "squeal_train", "levels_db": [74.33221822325575,
      83.1966577900138], "modes": ["(2,0)", "(4,0)"], "speed_m_s": 6.0, "start_s":
      60.93333333333333}], "mounting": "wayside", "sample_rate_hz": 24000.0, "scenario":
      "metro_wheel", "seed": 2026, "site": "wayside_curve"}'
    squeal_ros.mounting: wayside
    squeal_ros.sample_rate_hz: '24000'
  duration:
    nanoseconds: 80000000000
  files:
  - duration:
      nanoseconds: 80000000000
    message_count: 2404
    path: wayside_curve.mcap
    starting_time:
      nanoseconds_since_epoch: 1767225600000000000
  message_count: 2404
  relative_file_paths:
  - wayside_curve.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1767225600000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 800
    topic_metadata:
      name: /mic/audio
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: best_effort
      serialization_format: cdr
      type: std_msgs/msg/Float32MultiArray
      type_description_hash: 
        RIHS01_0599f6f85b4bfca379873a0b4375a0aca022156bd2d7021275d116ed1fa8bfe0
  - message_count: 800
    topic_metadata:
      name: /train/speed
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 800
    topic_metadata:
      name: /track/curve_radius
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 3
    topic_metadata:
      name: /friction_modifier/state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 1
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Bool
      type_description_hash: 
        RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9
  - message_count: 1
    topic_metadata:
      name: /squeal_ros/meta
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 1
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  version: 9
