# Parameters of sim_node (ros2 run gear_sim_node sim_node --ros-args --params-file sim.yaml).
# Physical model parameters (Table 1 and the choices of docs/model.md) live in SimConfig;
# point model_config at a YAML of SimConfig fields to change them.
/**:
  ros__parameters:
    rpm: 1500.0            # pinion speed, rev/min (10 .. 12000)
    torque_nm: 23.5        # input torque T_M, N m; load T_L = T_M * 24/16
    spalled_teeth: [0, 1]  # spalled pinion teeth ([] or "" = healthy; also "0,1"); H = healthy teeth between
    spall_radius_m: 0.00075
    spall_depth_m: 0.001
    spall_count: 3
    noise_std_ms2: 0.0     # white sensor noise, m/s^2
    chunk_size: 4096       # samples per frame (62.5 ms at 65,536 Hz)
    real_time: true        # false: publish as fast as subscribers take frames
    seed: -1               # noise seed, -1 = random
    duration_s: 0.0        # 0 = run until SIGINT
    fs_hz: 65536.0         # fixed
    model_config: ""
