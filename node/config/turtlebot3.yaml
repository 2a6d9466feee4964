# lbcbf-node beside a TurtleBot 3 (burger) on Nav2, every field at its
# default unless noted; see docs/ros2.md. Flags override these values.
topics:
  cmd_in: cmd_vel_nav      # Nav2's controller output
  cmd_out: cmd_vel         # the base driver's input
  odom: odom               # must be in the map's frame (check_frames)
  map: map
  scan: scan
  status: lbcbf/status
key_prefix: ""             # a namespace, as zenoh-bridge-ros2dds --namespace
rate_hz: 50
delay_ms: 20               # measured command delay of the base (here: 20 ms)
lag_ms: 0
odom_timeout: 0.2
scan_timeout: 0.5
cmd_timeout: 0.5
check_frames: true
resync_speed: 0.05
robot:
  radius: 0.12             # the burger's footprint radius plus a margin
  a_max: 0.18
  omega_max: 1.4
  v_max: 0.22
barrier:
  level: 0.1
  gamma: 1.0
  mu_v: 1.0
  mu_theta: 0.001
  epsilon: 0.000001
  spacing_cells: 1
  delta_t: 0.01
map:
  unknown_is_obstacle: true
  occupied_thresh: 65
  free_thresh: 25
scan:
  enabled: true
  hit_radius: 0.05
  offset: [-0.032, 0.0, 0.0]  # the burger's LDS-01 behind the base's centre
zenoh:
  listen: []
  connect: ["tcp/127.0.0.1:7447"]   # zenoh-bridge-ros2dds on the robot
  multicast_scouting: false
