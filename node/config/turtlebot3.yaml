# lbcbf-node beside a TurtleBot 3 (burger) on Nav2, every field at its
# default unless noted; see docs/ros2.md. Flags override these values.
topics:
  cmd_in: cmd_vel_smoothed # after Nav2's velocity_smoother (docs/ros2.md, step 3; cmd_vel_cm behind the Collision Monitor)
  cmd_out: cmd_vel         # the base driver's input
  odom: odom               # in `odom`, placed in the map by map -> odom (tf)
  map: map
  scan: scan
  status: lbcbf/status
  tf: tf
  tf_static: tf_static
  stamped: false           # true for Nav2's TwistStamped (Kilted's default)
key_prefix: ""             # a namespace, as zenoh-bridge-ros2dds --namespace
key_format: bridge         # or rmw_zenoh (ROS 2's Zenoh middleware, no bridge)
rmw_zenoh:
  domain_id: 0             # ROS_DOMAIN_ID
  node_name: lbcbf_safety_filter
rate_hz: 50
delay: 0.034              # command delay [s]: what sim/mujoco/identify.py gives for the MuJoCo Burger (measure your base's)
lag: 0.012                # actuator lag [s], likewise
odom_timeout: 0.2
scan_timeout: 0.5
cmd_timeout: 0.5           # no planner command for this long: idle
stop_pub_timeout: 2.0      # idle: zeros for this long, then nothing (teleop, docking may drive)
check_stamps: true         # inputs aged by their stamps (false: clocks not synchronised)
use_sim_time: false        # true in Gazebo or Isaac: the clock is /clock
check_frames: true
resync_speed: 0.05
# tick_priority: 80        # SCHED_FIFO for the ticks (needs CAP_SYS_NICE or an rtprio limit)
# lock_memory: true        # mlockall: no page of the node reclaimed (needs CAP_IPC_LOCK or a memlock limit)
robot:
  radius: 0.12             # the burger's footprint radius plus a margin
  a_m: 0.18
  omega_m: 1.4
  v_max: 0.22
barrier:
  b: 0.1
  gamma: 1.0
  mu_v: 1.0
  mu_theta: 0.001
  epsilon: 0.000001
  spacing_cells: 1
  delta_t: 0.01
  slew: 0.5                # command slew limit, as identification used it (0: none)
  lookahead: 0             # braking look-ahead horizon [s] (0: none; 5 lags + a period see what a lag commits)
  model_error: [0.0041, 0.0044, 0.2894, 0.4170]  # |xdot - f - g u| bound per x, y, v, theta: the MuJoCo Burger's identified one, rounded up (docs/mujoco.md)
  fallback: ascent         # no input meets the condition: ascent (steer back) or brake (stop; with person_speed)
map:
  unknown_is_obstacle: true
  occupied_thresh: 65
  free_thresh: 25
  max_cells: 4000000       # a larger map message is refused (a stop that says so)
scan:
  enabled: true
  hit_radius: 0.05
  max_beams: 8192          # a scan with more beams is refused
  offset: [-0.032, 0.0, 0.0]  # the burger's LDS-01, until /tf_static gives it
  person_speed: 0          # people's top speed [m/s]; > 0: returns off the map grow by the walk margin (docs/ros2.md)
tf:
  enabled: true
  odom_frame: odom
  base_frame: base_footprint
  timeout: 0.5             # map -> odom older than this stops
  jump: 0.05               # a larger step of map -> odom is a relocalisation
  max_frames: 256          # child frames kept; more are refused (status tf_refused_full)
zenoh:
  listen: []
  connect: ["tcp/127.0.0.1:7447"]   # zenoh-bridge-ros2dds on the robot
  multicast_scouting: false
  gossip_scouting: false
  plain_tcp: loopback      # plain tcp/ only to 127.0.0.1 (any, off); else tls/
  access_control: true     # peers put only on the inputs, subscribe only to the outputs
  allowed_peers: []        # with mutual TLS: the certificate common names allowed
  # tls:                   # for tls/ endpoints (docs/ros2.md, "Who may command it")
  #   root_ca: pki/robot-ca.pem
  #   certificate: pki/lbcbf-node.crt
  #   private_key: pki/lbcbf-node.key
  #   mtls: true
  #   verify_name: true
