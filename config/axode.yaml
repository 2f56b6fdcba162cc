# Parameters of axode_node (ROS 2 params-file format); these are the built-in defaults.
#   axode_node --ros-args --params-file config/axode.yaml -p pairs:=ground
/**:
  ros__parameters:
    # The URDF: its text (as robot_state_publisher's parameter), else a file, and in any
    # case the latched topic (std_msgs/String, reliable + transient local); a new
    # description on the topic reloads the model. Empty strings disable a source.
    robot_description: ""
    urdf_path: ""
    robot_description_topic: /robot_description
    # Frame of everything published (a URDF link); empty = the URDF's root link.
    base_frame: ""
    # all | ground | a list such as [link2/link5, link3/link6] (motion of link5 relative to link2)
    pairs: all
    # Highest update rate in Hz (bursts are coalesced: the newest state is computed); 0 = every message.
    max_rate: 100.0
    # sensor_data (best effort, matches every publisher) | reliable
    joint_states_qos: sensor_data
    marker:
      # Length of each drawn axis segment in metres; 0 = twice the mechanism's size.
      axis_length: 0.0
      # Line width in metres; 0 = 1% of the mechanism's size.
      line_width: 0.0
      color_by_pitch: true
      labels: true
      instant_centres: true
    demo:
      # --demo: rate (Hz) and speed (rad/s or m/s) of the driven joint; empty joint = the first actuated one.
      rate: 50.0
      speed: 1.0
      joint: ""
