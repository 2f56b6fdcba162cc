# axode frame fan-out (iceoryx2) and logger (axode_logger, and the node's built-in
# logger thread). The `ipc:` section must be identical in every process that opens the
# service: a mismatch is an error naming the setting.
ipc:
  service_name: axode/frames     # iceoryx2 service name
  root_path: null                # iceoryx2 node/service files; null = /tmp/iceoryx2
  prefix: axode_                 # prefix of every /dev/shm object and file
  # Frames queued per subscriber (1024: 1 s at 1 kHz). `auto` (the default without this
  # file): the node chooses the largest that fits max_shared_memory for its model and
  # subscribers take it from the service (a logger then waits for the node). A number lets
  # a logger start first; frames of big models may then not fit (at 200 links, 2 MiB
  # frames: `auto` and history 0, or subscriber_buffer 100 and history <= 100).
  subscriber_buffer: 1024
  history: 256                   # frames kept for a late or restarted subscriber (<= buffer)
  max_subscribers: 4             # the built-in logger counts as one
  max_publishers: 2
  max_nodes: 16
  safe_overflow: false           # false: a full queue drops the new frame and the node counts it
  poll_interval_us: 500          # subscriber poll period
  # Shared memory the publisher's frames may take: one frame of the current model per
  # sample, max_subscribers x (subscriber_buffer + 2) + history + 2 samples, each rounded
  # up to a power of two (here 4362 x 128 KiB = 545 MiB at 50 links). Not compared between sides.
  max_shared_memory: 1073741824
logger:
  output_dir: bags               # sessions are written here
  name: axode                    # session = <name>_<unix ms>
  formats: [rosbag2]             # any of: rosbag2, mcap, csv
  topic_prefix: /axode           # /axode/axes, /axode/markers, /axode/twist/<a>/<b>
  # A frame holds every link pair; the axes topic has all of them. Markers and twists are
  # made by the node's own converters (the same MarkerBuilder as ~/markers), for the pairs
  # selected here: none | ground (pairs of link 0, the ground) | all.
  markers: true
  marker_pairs: all
  marker:                        # the node's marker.* parameters, with their defaults
    axis_length: 0.0             # m; 0 = twice the mechanism's size
    line_width: 0.0              # m; 0 = 1% of the mechanism's size
    color_by_pitch: true
    labels: true
    instant_centres: true        # planar instants
    max_pairs: 200               # most pairs drawn, base-frame pairs first; 0 = all
  twists: ground                 # none | ground | all
  chunk_bytes: 1048576           # MCAP chunk size
  flush_interval_ms: 200         # a kill -9 loses at most this much
  rotation:
    max_bytes: 536870912         # new file after 512 MiB (0 = off)
    max_seconds: 0               # new file after this many seconds (0 = off)
  max_frames_per_poll: 4096
