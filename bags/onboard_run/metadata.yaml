rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    squeal_ros.ground_truth: '{"duration_s": 40.0, "events": [{"closest_time_s": null,
      "end_s": 30.0, "frequencies_hz": [470.6669965131374], "friction_modifier": false,
      "harmonics_hz": [941.4412499190271, 1412.1618748785409, 1882.8824998380542,
      2353.6031247975675], "index": 0, "kind": "squeal_train", "levels_db": [109.00384402062376],
      "modes": ["(2,0)"], "speed_m_s": 8.0, "start_s": 11.5}], "mounting": "onboard",
      "sample_rate_hz": 24000.0, "scenario": "metro_wheel", "seed": 7, "site": "onboard_run"}'
    squeal_ros.mounting: onboard
    squeal_ros.sample_rate_hz: '24000'
  duration:
    nanoseconds: 40000000000
  files:
  - duration:
      nanoseconds: 40000000000
    message_count: 4401
    path: onboard_run.mcap
    starting_time:
      nanoseconds_since_epoch: 1767225600000000000
  message_count: 4401
  relative_file_paths:
  - onboard_run.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1767225600000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 400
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
  - message_count: 2000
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
  - message_count: 2000
    topic_metadata:
      name: /imu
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
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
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
