rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 13944000000
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 3487
  topics_with_message_count:
  - topic_metadata:
      name: /franka_robot_state_broadcaster/current_pose
      type: geometry_msgs/msg/PoseStamped
      serialization_format: cdr
      offered_qos_profiles: []
      type_description_hash: ''
    message_count: 3487
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - demo_snap_fit_0.mcap
  files:
  - path: demo_snap_fit_0.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 13944000000
    message_count: 3487
  custom_data: {}
  ros_distro: jazzy
