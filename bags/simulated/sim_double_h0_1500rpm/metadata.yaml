rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 1937500000
  starting_time:
    nanoseconds_since_epoch: 1704067200000000000
  message_count: 33
  topics_with_message_count:
  - topic_metadata:
      name: /vibration/metadata
      type: diagnostic_msgs/msg/DiagnosticStatus
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1
        reliability: reliable
        durability: transient_local
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4
    message_count: 1
  - topic_metadata:
      name: /vibration/frames
      type: sensor_msgs/msg/LaserScan
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 64
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828
    message_count: 32
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - sim_double_h0_1500rpm_0.mcap
  files:
  - path: sim_double_h0_1500rpm_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1704067200000000000
    duration:
      nanoseconds: 1937500000
    message_count: 33
  custom_data:
    format: gear_monitoring.frames/1
    fs_hz: '65536.0'
    channel: a_py
    unit: m/s^2
    start_ns: '1704067200000000000'
    n_samples: '131072'
    frame_size: '4096'
    n_frames: '32'
    duration_s: '2.0'
    full_scale_ms2: inf
    samples_sha256: 67dda293da6d707758cba5f8dc2e262556a976ec354a8d34ffa5860f0c898269
    source: simulated
    nominal_rpm: '1500.0'
    teeth_pinion: '16'
    teeth_gear: '24'
    spalled_teeth: 0,1
    h: '0'
    input_torque_nm: '23.5'
    load_torque_nm: '35.3'
    spall_radius_m: '0.00075'
    spall_depth_m: '0.001'
    spall_count: '3'
    noise_std_ms2: '0.0'
    seed: '20240101'
    condition: two adjacent spalled teeth (H = 0)
    ground_truth_fault: spalls on pinion teeth 0 and 1, H = 0
    fs_basis: exact (simulation)
    sensor_location: pinion centre, along the line of action (a_py of Eq. 11)
    load: T_M = 23.5 N m, T_L = 35.3 N m
    provenance: 'gear_sim_node.model.simulate (6-DOF model of Shi et al., Eq. 11,
      Table 1 parameters) via tools/make_bags.py; config: SimConfig(rpm=1500.0, spalled_teeth=(0,
      1), duration_s=2.0, fs_hz=65536.0, noise_std_ms2=0.0, seed=20240101, input_torque_nm=23.5,
      load_torque_nm=35.3, spall=SpallGeometry(radius_m=0.00075, depth_m=0.001, count=3,
      center_offset_m=0.0, width_model=''loaded-width''), pair=GearPairParams(pinion=GearParams(teeth=16,
      mass_kg=0.676, inertia_kgm2=0.000407, bore_radius_m=0.01, bearing=BearingParams(stiffness_n_per_m=3500000000.0,
      damping_ns_per_m=4860.0)), gear=GearParams(teeth=24, mass_kg=1.084, inertia_kgm2=0.001168,
      bore_radius_m=0.01, bearing=BearingParams(stiffness_n_per_m=3500000000.0, damping_ns_per_m=6160.0)),
      module_m=0.0045, pressure_angle_deg=20.0, face_width_m=0.014, youngs_modulus_pa=206000000000.0,
      poisson_ratio=0.3, addendum_coeff=1.0, dedendum_coeff=1.25, mesh_damping_ratio=0.07,
      line_of_action_angle_deg=90.0, te_amplitude_m=2e-06, te_phase_rad=0.0), extensions=ExtensionParams(eccentricity_m=0.0,
      eccentricity_phase_rad=0.0, speed_fluctuation=0.0, transfer_path_hz=0.0, transfer_path_damping=0.05,
      te_harmonics_m=(), runout_modulation=0.0), substeps=1, settle_s=0.02, initial_angle_rad=0.0,
      anti_alias=True, anti_alias_hz=None)'
    assumptions: 'model assumptions of the paper: rigid casing, identical bearings,
      parallel shafts, circular spalls near the pitch line'
  ros_distro: jazzy
