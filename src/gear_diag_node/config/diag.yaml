# Diagnosis defaults: read by `gear-diag analyze` (DiagnosisConfig.from_yaml) and by diag_node
# as its ROS parameters. Numbers that ROS cannot express as null use -1 for "automatic".
/**:
  ros__parameters:
    # Streaming (diag_node only): window and hop of the sliding analysis, s.
    window_s: 1.0
    hop_s: 0.25
    # diag_node only: the streams (gearboxes) one node diagnoses, as namespaces, e.g.
    # ['/gearbox_1', '/gearbox_2']: for each, <namespace>/vibration/frames, tacho/pinion_rpm
    # and vibration/metadata in, <namespace>/diagnosis/* and a status named
    # '<namespace>/diag_node: gear diagnosis' on /diagnostics out, every stream with its own
    # window, hysteresis, warm start, averages and counters. [''] (ROS cannot hold an empty
    # list; blank entries are skipped): the one stream of the node's own namespace, on the
    # relative topics. Read at start-up; an entry that is not an absolute namespace, or one
    # listed twice, stops the node.
    streams: ['']
    # diag_node only: diagnosis threads shared by the streams (1-8; read at start-up). The
    # windows of all streams wait in one queue, oldest first; a stream's windows go to one
    # thread at a time and in order (each warm-starts from the previous one). More than one
    # helps only where the diagnosis releases the GIL (numba kernels, numpy's FFTs) and there
    # is a core to spare: see README, "A fleet".
    workers: 1
    # diag_node only: windows per stream that may wait for the diagnosis, oldest first. A
    # window slower than the hop (the machine busy for a moment) then delays the next ones
    # instead of making the node skip one. The streams share one queue of window_backlog x
    # streams windows; beyond it the oldest window of the stream with the most waiting is
    # skipped (that stream's skipped_windows). 4 windows = one window length of signal,
    # results at most 1 s late; 1: only the latest.
    window_backlog: 4
    # diag_node only: reject frames of another sample rate, Hz (0: accept any).
    expected_fs_hz: 0.0
    # diag_node only: WARN when the window kurtosis exceeds this and no family matched
    # (0: off; healthy gearboxes read 4-10).
    kurtosis_warn: 0.0
    # diag_node only: consecutive windows needed to raise / to lower the level.
    raise_after: 2
    clear_after: 3
    # diag_node only: STALE after this long without frames; tachometer readings older than
    # tacho_timeout_s are ignored (both on the node clock, so use_sim_time replays work), s.
    stale_timeout_s: 3.0
    tacho_timeout_s: 2.0
    # diag_node only: DiagnosticStatus.hardware_id ("": the namespace, without its leading
    # '/'; with streams, each stream's is '<hardware_id>/<namespace>', or its namespace).
    hardware_id: ""
    # diag_node only: tooth counts (and nominal rpm) from vibration/metadata, when the source
    # publishes them, win over teeth_pinion / teeth_gear.
    prefer_metadata: true
    # diag_node only: at most one log line per kind of bad input (malformed frame kind, gap,
    # duplicate, ...) per this many seconds; every one is counted in /diagnostics.
    log_throttle_s: 5.0
    # diag_node only: synchronous averages over many windows (diagnosis/integrated/*): the
    # pinion and gear TSA and squared-envelope averages in angle bins, restarted on a gap or
    # a speed change beyond integration_speed_tolerance (relative); the detection threshold
    # is set for integration_false_alarm per decision (gear_diag_node.dsp.tsa). Angle from
    # the speed used ('speed') or from the phase of the strongest mesh harmonic
    # ('mesh_phase', for a drifting speed).
    integrate: true
    integration_angle_source: speed
    integration_false_alarm: 1.0e-6
    integration_speed_tolerance: 0.01
    # The integrated detection is re-run after this much new signal (s; between, the last
    # result is published): the averages of tens of revolutions change little in a second.
    # Each run is spread over 4 windows (one detector of one shaft per window), so a result
    # is published 3 windows after the averages it was computed on. 0: every window, at once.
    integration_evaluate_s: 1.0
    # diag_node only: level an integrated detection raises: off (published on
    # diagnosis/integrated/* and in /diagnostics only), warn, error, or baseline (error when
    # the result was tested against integration_baseline, published only without one),
    # through the same hysteresis as the window's. baseline by default, from measurements:
    # the healthy model stays quiet for minutes at 900-4500 rpm
    # (tests/gear_diag_node/test_integration_level.py), but without a reference wheels with a
    # few per cent of tooth-to-tooth variation and the healthy SpectraQuest records (16 of 16)
    # are flagged too; against the first half of the same record, 0 of 16 healthy second
    # halves are and 9-11 of 16 broken records are (docs/accuracy.md, "Measured records").
    # A window spall is an error whatever this says.
    integration_level: "baseline"
    # diag_node only: .npz of the averages of the same machine, sensor, speed and load when
    # healthy (gear-diag analyze HEALTHY --save-baseline FILE.npz); the integrated detection
    # then tests what changed since, its own tooth-to-tooth pattern cancelled. '' : none.
    # {stream} in the path names each stream's own file (a node with several streams). A
    # file that cannot be used (missing, another machine or speed) is logged and no
    # integrated result is published until it is fixed.
    integration_baseline: ""
    # diag_node only: where the service ~/save_integration_baseline (std_srvs/srv/Trigger)
    # writes the averages of every stream, of a machine known healthy, as baselines, and
    # then points integration_baseline at (commissioning from the running node). {stream}
    # in the path names each stream's own file (its namespace, '/' as '-'); needed when the
    # node diagnoses several streams. '' : the service refuses.
    integration_baseline_save_path: ""
    # Pinion speed, rev/min; -1: from the tachometer topic if it publishes, else estimated
    # from the mesh frequency and the tooth counts.
    rpm: -1.0
    teeth_pinion: 16
    teeth_gear: 24
    # established: the bearing/gear chain of Randall & Antoni (2011) and Smith & Randall (2015)
    # (docs/real_data.md): shaft-synchronous residual + cepstral prewhitening + squared envelope
    # spectrum of the analysis span for bearing families, mesh residual + Fast Kurtogram for
    # tooth families, every family scored on harmonics and sidebands. paper: Section 5 of the
    # paper with `method`. Measured: MFPT 14/14 (established) vs 8/14 (paper, vmd-fk).
    chain: established
    # vmd-fk (the paper's method), fk (Fast Kurtogram alone) or emd-fk (EMD + FK); chain: paper.
    method: vmd-fk
    # Envelope families NAME=ORDER@SHAFT: lines at k * ORDER * shaft rate. Tooth faults are
    # order 1; add bearing defect orders here, e.g. 'BPFO=3.57@pinion'.
    families: ['pinion=1@pinion', 'gear=1@gear']
    # Bearing geometries, e.g. 'n=8,d=0.235,D=1.245,angle=0' (d, D in one unit, angle in
    # degrees, optional ',shaft=gear'): each adds BPFO, BPFI, BSF, FTF families. '' = none.
    bearings: ['']
    # Established chain: harmonics scored per family (Smith & Randall score three), rolling-
    # element slip tolerance (slip is 1-2 %, Randall & Antoni 2011), speed tolerance, false-alarm
    # probability per envelope line (sets the line threshold from the bins searched), and the
    # bearing branch band (full: the analysis span of the prewhitened signal; kurtogram).
    ses_harmonics: 3
    slip_tol: 0.02
    speed_tol: 0.005
    p_false: 0.001
    bearing_band: full
    # Section 5, step 2: IMFs with correlation > 0.6 to the signal are summed.
    corr_threshold: 0.6
    # Subtract the tooth-periodic part (mean + mesh harmonics k f_m) before the VMD: what all
    # teeth do alike is not a fault, and the mesh impulses would hold the kurtogram maximum.
    mesh_residual: true
    # VMD (paper: K = 7, alpha = 2000, tau = 0).
    vmd_K: 7
    vmd_alpha: 2000.0
    vmd_tau: 0.0
    vmd_tol: 1.0e-7
    vmd_max_iter: 500
    vmd_init: 1
    # Solver of a cold VMD (`gear-diag analyze`, and diag_node's first window and the first
    # after a gap): anderson (tau = 0 only) returns the fixed point of the ADMM sweeps by
    # safeguarded Anderson acceleration, ~5x fewer passes, agreeing with vmdpy to per-mode
    # correlation >= 0.999999 where vmdpy converges (docs/vmd.md); admm runs the reference
    # codes' sweeps to vmd_tol / vmd_max_iter. Warm-started windows always sweep (below).
    vmd_solver: anderson
    # Streaming (tracking) VMD, diag_node only: each window starts from the previous window's
    # centre frequencies with its mode spectra at the fixed point of the ADMM mode update for
    # them (vmd_warm_modes: fixed_point; 'shifted' reuses the previous modes shifted by the
    # hop, which lags the converged result by ~2 % at 26 sweeps), so the sweeps only track the
    # centre frequencies; it stops when the modes change by less than 1e-11 of the window's
    # energy (u_diff <= 1e-11 N rms^2, whatever the signal's scale) or after 20 sweeps. The
    # first window, and the first after a gap, is solved cold with vmd_tol / vmd_max_iter.
    # Offline (`gear-diag analyze`) never warm-starts: it stays converged. Time and agreement
    # with the converged result: bench/bench_diag_window.py.
    vmd_warm_max_iter: 20
    vmd_warm_modes: fixed_point
    vmd_warm_rel_tol: 1.0e-11
    # EMD baseline: at most 8 IMFs, 10 siftings each (Huang's fixed-number rule).
    emd_max_imf: 8
    emd_fixed_sifts: 10
    # Fast Kurtogram depth (-1: floor(log2 N - 7), 9 at 65,536 samples) and narrowest band
    # allowed to win (-1: the mesh frequency, so impulses one mesh period apart are resolved).
    fk_nlevel: -1
    fk_min_bandwidth_hz: -1.0
    # Highest band edge the kurtogram may offer, Hz (-1: fs / 2.56, the analysis span; above
    # it lies the anti-alias filter's transition band, where a DAQ's data are not trusted).
    fk_max_frequency_hz: -1.0
    # Kurtogram bands examined, most impulsive first: 1 = the paper (maximum only); more lets
    # a runner-up band carry the diagnosis when another impulsive source holds the maximum.
    fk_candidates: 1
    band_transition: 0.1
    # Envelope family matching: 5 harmonics (the paper's Fig. 22b), a line counts at 4x the
    # local median floor (noise exceeds it with p ~ 1e-5 per line), 2 lines needed (1st or
    # 2nd among them), +-1 % search window for speed uncertainty.
    n_harmonics: 5
    harmonic_rel_tol: 0.01
    min_line_snr: 4.0
    min_harmonics: 2
    # Impulsiveness gate on the FK band: spectral kurtosis >= 0.5 and >= 6 sigma of its
    # Gaussian-noise estimate (the maximum over the whole kurtogram of white noise stays
    # below ~5 sigma).
    min_band_kurtosis: 0.5
    min_kurtosis_z: 6.0
    # Speed range searched when estimating from the mesh frequency, rev/min.
    rpm_min: 60.0
    rpm_max: 12000.0
    # Impulses in the synchronous average: 8 robust sigma (faults seen at >= 13, healthy
    # measured gearboxes reach 6.7), second >= 0.3 of the first and
    # >= 1.2 x the next largest peak to count as a second spalled tooth.
    h_min_peak_snr: 8.0
    h_min_second_ratio: 0.3
    h_min_second_over_third: 1.2
