# Parameters of gear_sim_node/replay_node (descriptions and ranges: `ros2 param describe`).
# ros2 run gear_sim_node replay_node --ros-args --params-file config/replay.yaml \
#     -p bag_path:=bags/simulated/sim_double_h0_1500rpm
/**:
  ros__parameters:
    bag_path: ""              # required: a bag directory written by gear_msgs_py.bag
    rate: 1.0                 # 1.0 = real time; 0.01 .. 1000
    fast: false               # true: as fast as possible (best effort: a slow reader drops)
    loop: false               # replay [start_offset_s, end) again and again
    start_offset_s: 0.0       # skip frames that start earlier than this, s
    restamp: true             # stamps from the ROS time at start; false: the bag's stamps
    publish_clock: false      # publish /clock for nodes with use_sim_time
    wait_for_subscribers: 0   # hold the first frame until this many frames subscribers match
                              # (and 0.3 s more for their side of the match)
    wait_timeout_s: 30.0      # ...but no longer than this
    linger_s: 1.0             # stay alive after the last frame, s
