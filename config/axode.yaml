# Parameters of axode_node (ROS 2 params-file format); these are the built-in defaults,
# those of the table in crates/axode-ros/src/param_table.rs (a test checks this file against
# it; `axode_node --help` lists them).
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
    # Tolerances of the analysis, relative to the mechanism's size for lengths (a metre-size
    # robot rounded to micrometres passes the defaults; `axode check FILE` shows the gaps and
    # the rank margin of a model).
    tolerance:
      # Loop closure: the largest gap accepted (loops that cannot close exactly, as
      # CAD-rounded over-constrained ones, close to their least-squares minimum).
      closure: 1.0e-5
      # Rank of the constraints: pivots at most this, relative to the largest, count as zero.
      rank: 1.0e-5
      # JointStates that over-determine the pose (every joint given): farther than `warn`
      # from the closure (rad, lengths / size) they are projected onto it with a warning,
      # farther than `refuse` the message is refused, naming the joints.
      warn: 1.0e-3
      refuse: 5.0e-2
    # Highest update rate in Hz (bursts are coalesced: the newest state is computed); 0 = every message.
    max_rate: 100.0
    # sensor_data (best effort, matches every publisher) | reliable
    joint_states_qos: sensor_data
    # SCHED_FIFO priority of every thread of the node (as `chrt -f`; ros2_control's
    # controller_manager has the same parameter): 1..99, 0 = normal scheduling. Needs
    # CAP_SYS_NICE or an rtprio limit; otherwise a warning, and normal scheduling.
    thread_priority: 0
    # CPUs every thread of the node runs on, as `taskset -c` (ros2_control's controller_manager
    # has the same parameter); read at start-up. Not set (the default, []) = every CPU.
    # cpu_affinity: [1]
    # While no JointState arrives, re-run the analysis of the last instant this often (Hz;
    # nothing is published) so that the node's code and data stay in the CPU's caches: an
    # idle CPU loses them within milliseconds (README "ROS 2 latency"). 0 = never. Costs a
    # wake-up and one analysis per period while idle (about 5 µs for the four-bar).
    keep_warm_rate: 0.0
    # ROS time from /clock (rosgraph_msgs/Clock, e.g. a simulator or `ros2 bag play --clock`)
    # instead of the system clock, as every rclcpp node has it: it stamps what the node
    # originates (the demo's joint states, parameter events, marker deletions); the computed
    # outputs carry the stamp of the JointState they answer either way.
    use_sim_time: false
    # Most ~/twist/<a>/<b> topics (a DDS writer each), pairs with the base frame first; 0 = all.
    max_twist_topics: 200
    marker:
      # Length of each drawn axis segment in metres; 0 = twice the mechanism's size.
      axis_length: 0.0
      # Line width in metres; 0 = 1% of the mechanism's size.
      line_width: 0.0
      color_by_pitch: true
      labels: true
      instant_centres: true
      # Most pairs drawn, those with the base frame first (0 = all); the axis array has every pair.
      max_pairs: 200
    axodes:
      # ~/axodes: each drawn pair's fixed axode over the last `window` seconds (0 = off).
      window: 0.0
      samples: 200
    demo:
      # --demo: rate (Hz) and speed (rad/s or m/s) of the driven joint; empty joint = the first actuated one.
      rate: 50.0
      speed: 1.0
      joint: ""
    # The frame fan-out (iceoryx2): one axode::frame::AxisFrame per update on a
    # publish-subscribe service that axode_logger (or any local process) subscribes to.
    # The node never blocks on a subscriber; frames a full queue could not take are counted
    # (status line, exit summary). iceoryx2's own signal handling is off (the node owns
    # SIGINT/SIGTERM). Failure to open the service is a warning: the node keeps running on DDS.
    # logger_config: the file with the `ipc:` and `logger:` sections (config/logger.yaml
    # format), the same one `axode_logger --config` reads; both sides must agree on `ipc:`.
    # Empty = the built-in defaults (those of axode_logger without --config).
    logger_config: ""
    ipc:
      enabled: true
      # Non-empty values override the file's (as axode_logger --service/--root/--prefix do).
      service_name: ""     # file's, or without a file <node>/frames: axode/frames for /axode
      root_path: ""        # iceoryx2 node/service files; file default: /tmp/iceoryx2
      prefix: ""           # prefix of the /dev/shm objects; file default: axode_
    logger:
      # The built-in logger: a thread of this process recording the frames (in-process
      # fan-out through the same service). A logger error or panic is reported and the
      # node keeps publishing.
      enabled: false
      output_dir: ""       # overrides logger.output_dir of the file (default: bags)
      formats: ""          # overrides logger.formats: e.g. [rosbag2, mcap]; any of rosbag2, mcap, csv
