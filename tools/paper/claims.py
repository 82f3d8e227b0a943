"""Every quantitative claim of the paper, checked against our numbers."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from paper.compute import Context, _diag_config
from paper.constants import (
    CASES,
    FS_CONTROL_HZ,
    FS_HZ,
    N_SB_MAX,
    N_SB_PLOT,
    NOT_REPRODUCED,
    PAPER,
    PARTLY,
    REPRODUCED,
    RPM,
    SPEEDS_RPM,
    TOL,
    Verdict,
)
from paper.measurements import (
    trend,
    two_impulse_gain,
    verdict_band,
    verdict_harmonic_counts,
    verdict_imf_selection,
    verdict_order,
    verdict_spacing,
    verdict_trend,
    verdict_value,
)


def build_claims(ctx: Context) -> None:
    """Check every quantitative claim of the paper against our numbers."""
    tv, sg, t2, dg = ctx.tvms, ctx.signals, ctx.table2, ctx.diag
    t_m = sg.t_m
    z = sg.z
    # Kinematics (Sec. 4.1)
    f_s, f_m = sg.shaft_hz, sg.mesh_hz
    ok = (abs(f_s - PAPER['shaft_hz']) <= 1e-9 * f_s and abs(f_m - PAPER['mesh_hz']) <= 1e-9 * f_m)
    _claim(ctx, 'n = 1500 rpm: f_s = 25 Hz, t_s = 0.04 s, f_m = 400 Hz, t_m = 0.0025 s '
           '(Sec. 4.1)', f'{PAPER["shaft_hz"]:g} Hz, {PAPER["impulse_period_s"]:g} s, '
           f'{PAPER["mesh_hz"]:g} Hz, {PAPER["impulse_spacing_s"]["H0"]:g} s',
           f'{f_s:g} Hz, {1 / f_s:g} s, {f_m:g} Hz, {t_m:g} s (z_p = {z})',
           REPRODUCED if ok else NOT_REPRODUCED, 'kinematics')
    # Stiffness (Figs. 7-9, 13-14)
    n_dips = {name: len(tv.cases[name].times_s) for name in CASES}
    n_spalled = {name: len(CASES[name]) for name in CASES}
    _claim(ctx, 'TVMS drops once per revolution per spalled tooth (Figs. 7b-9b)',
           'healthy 0, single 1, double 2', ', '.join(f'{k} {v}' for k, v in n_dips.items()),
           REPRODUCED if n_dips == n_spalled and all(
               tv.cases[nm].max_drop_rel > 0.01 for nm in CASES if nm != 'healthy')
           else NOT_REPRODUCED,
           f'dip depth {tv.cases["single"].max_drop_rel * 100:.0f} % with the loaded-width '
           'spall model (Eqs. 8-10 alone: ~2 %, docs/model.md)')
    for name in ('H0', 'H1', 'H2'):
        h = int(name[1])
        s = tv.cases[name].spacing_s
        _claim(ctx, f'TVMS: the two reductions {h + 1} t_m apart, {name} (Fig. '
               f'{ {0: 9, 1: 13, 2: 14}[h]}b)', f'{(h + 1) * t_m * 1e3:.1f} ms (figure)',
               f'{s * 1e3:.3f} ms ({s / t_m:.2f} t_m)',
               verdict_spacing(s, PAPER['impulse_spacing_s'][name], t_m),
               'geometry: each spalled tooth lowers k_m at its own pitch-point passage')
    # Healthy spectrum (Fig. 10)
    rel = sg.healthy_non_mesh_max / sg.healthy_mesh_max
    rel_c = sg.control_non_mesh_max / sg.control_mesh_max
    lim = TOL['healthy_non_mesh_rel']
    _claim(ctx, 'healthy: only the mesh frequency and its harmonics (Fig. 10b)',
           'TMF 400 Hz and multiples',
           f'0-{sg.f_disp_hz:.0f} Hz: largest other line {_db(rel)} re the largest mesh '
           f'line ({sg.healthy_non_mesh_max:.1e} m/s² at {sg.healthy_non_mesh_hz:.0f} '
           f'Hz, {"on" if sg.healthy_line_on_beat_grid else "off"} the '
           f'{sg.beat_grid_hz:g} Hz grid); control run at {FS_CONTROL_HZ:g} Hz '
           f'({sg.control_samples_per_mesh:g} samples per t_m): {_db(rel_c)}',
           REPRODUCED if rel < lim else PARTLY if rel_c < lim else NOT_REPRODUCED,
           f'partly = physics right, sampled output not: at {FS_HZ:g} Hz t_m is '
           f'{sg.samples_per_mesh:g} samples, the sampling pattern of the stiffness jumps '
           f'repeats every {sg.beat_samples} samples ({sg.beat_grid_hz:g} Hz) '
           f'and leaves lines the anti-alias filter does not remove (model library: '
           f'antialias.py); they vanish with a whole number of samples per t_m. Verdict '
           f'threshold {_db(lim)}')
    # Impulse period (Fig. 11)
    per = sg.cases['single'].period_s
    _claim(ctx, 'single spall: impulse period = pinion period (Fig. 11a)',
           f'{PAPER["impulse_period_s"]} s', f'{per:.4f} s (autocorrelation of the fault '
           'response energy)',
           REPRODUCED if abs(per - PAPER['impulse_period_s'])
           <= TOL['period_rel'] * PAPER['impulse_period_s'] else NOT_REPRODUCED,
           'kinematics')
    # Sidebands spaced by f_s (Fig. 11b)
    e1 = sg.cases['single']
    sb_ratio = e1.sideband_max / max(sg.healthy_sideband_max, 1e-300)
    above_art = e1.sideband_max / max(e1.off_grid_max, 1e-300)
    _claim(ctx, 'spall: sidebands spaced by the pinion rate around the mesh harmonics '
           '(Fig. 11b)', f'{PAPER["shaft_hz"]:.0f} Hz around the {PAPER["mesh_hz"]:.0f} Hz '
           'harmonics', f'n·400 ± 25 Hz lines {_fmt_ratio(sb_ratio)} the healthy level; the '
           f'largest ({e1.sideband_max:.4f} m/s² at {e1.sideband_max_hz:.0f} Hz) is '
           f'{above_art:.1f}x the largest line off the 25 Hz grid below '
           f'{sg.f_disp_hz:.0f} Hz',
           REPRODUCED if sb_ratio >= TOL['sideband_over_healthy'] and above_art > 1
           else PARTLY if sb_ratio >= TOL['sideband_over_healthy'] else NOT_REPRODUCED,
           'kinematics (a once-per-revolution change of k_m); the off-grid lines are the '
           f'{sg.beat_grid_hz:g} Hz sampling artefact mixed with the 25 Hz fault')
    # Impulse spacing (Figs. 12, 15, 16)
    for name in ('H0', 'H1', 'H2'):
        h = int(name[1])
        s = sg.cases[name].spacing_s
        fig = {0: '12', 1: '15', 2: '16'}[h]
        _claim(ctx, f'{name}: two impulses per revolution, (H+1) t_m apart (Fig. {fig}a)',
               f'{PAPER["impulse_spacing_s"][name] * 1e3:.1f} ms',
               f'{s * 1e3:.3f} ms ({s / t_m:.2f} t_m); second/first energy '
               f'{sg.cases[name].second_over_first:.2f}',
               verdict_spacing(s, PAPER['impulse_spacing_s'][name], t_m),
               'measured on the fault response (spalled minus healthy run, same start angle)')
    e0 = sg.cases['H0']
    hi, lo = e0.peak_hi, e0.peak_lo
    summ = tv.summary
    jump = summ.double_zone_mean_n_per_m / summ.single_zone_mean_n_per_m - 1.0
    _claim(ctx, 'impulses visible in the raw simulated signal (Figs. 11a, 12a)',
           'spikes once/twice per revolution (figure)',
           f'largest |a_py| per mesh period, H0: {lo:.2f}-{hi:.2f} x the median '
           f'({e0.peak_ref:.0f} m/s²): the spall lowers the next mesh-entry peak, it '
           'adds no spike',
           REPRODUCED if hi >= TOL['spike_ratio'] else
           PARTLY if max(hi - 1, 1 - lo) >= TOL['visible_change'] else NOT_REPRODUCED,
           'our raw a_py is dominated by the mesh-entry ringing of every tooth (k_m jumps by '
           f'{jump * 100:.0f} % there, the spall lowers it by '
           f'{tv.cases["single"].max_drop_rel * 100:.0f} %); the paper does not say how its TVMS '
           f'transitions were smoothed. Rule: spike >= {TOL["spike_ratio"]:g}x = reproduced, '
           f'a change >= {TOL["visible_change"] * 100:g} % = partly')
    # Sideband amplitudes (Figs. 12b, 15b, 16b)
    names = ('H0', 'H1', 'H2')
    ours = [sg.cases[n].sideband_max for n in names]
    pap = [PAPER['sideband_max'][n] for n in names]
    per_n = np.array([sg.cases[n].sb_per_n for n in names])
    n_ordered = int(np.sum((per_n[0] > per_n[1]) & (per_n[1] > per_n[2])))
    v_max = verdict_order(ours, pap)
    _claim(ctx, 'max sideband amplitude H = 0 > 1 > 2 (Figs. 12b, 15b, 16b)',
           ', '.join(f'{v:.3f}' for v in pap) + ' (unit not stated)',
           ', '.join(f'{v:.4f}' for v in ours) + f' m/s² (n = 1..{N_SB_MAX}); the order holds '
           f'at {n_ordered} of {N_SB_PLOT} mesh harmonics',
           v_max if v_max == NOT_REPRODUCED or n_ordered == N_SB_PLOT else PARTLY,
           'the order follows from kinematics: two equal impulses (H+1) t_m apart give the '
           '±f_s lines 2|cos(π(H+1)/z)| x one impulse')
    kin = [two_impulse_gain(h, z) / two_impulse_gain(0, z) for h in (1, 2)]
    _claim(ctx, 'sideband ratios H1/H0, H2/H0 (Figs. 12b, 15b, 16b)',
           f'{pap[1] / pap[0]:.2f}, {pap[2] / pap[0]:.2f}',
           f'{ours[1] / ours[0]:.2f}, {ours[2] / ours[0]:.2f} (two-impulse prediction '
           f'{kin[0]:.2f}, {kin[1]:.2f})',
           _worst(verdict_value(ours[1] / ours[0], pap[1] / pap[0]),
                  verdict_value(ours[2] / ours[0], pap[2] / pap[0])),
           'ours follow the linear two-impulse prediction; the paper\'s fall faster than any '
           'superposition of two equal spalls allows (its spectra may be of a different range '
           'or window, not stated)')
    g = two_impulse_gain(0, z)
    _claim(ctx, 'double-spall sidebands higher than single-spall (Figs. 11b, 12b)',
           'higher (figure)', f'{ours[0]:.4f} vs {e1.sideband_max:.4f} m/s² '
           f'(x{ours[0] / e1.sideband_max:.2f}; two-impulse prediction x{g:.2f})',
           REPRODUCED if ours[0] > e1.sideband_max else NOT_REPRODUCED,
           'two once-per-revolution events t_m apart add nearly in phase at ±f_s')
    # Table 2
    rows, noisy = t2.rows, t2.noisy
    cols = {'RMS': 0, 'kurtosis': 1, 'S_a': 2}
    expected = {'RMS': 'rises', 'kurtosis': 'falls', 'S_a': 'falls'}
    for label, j in cols.items():
        ours_v = [rows[r][j] for r in SPEEDS_RPM]
        pap_v = [PAPER['table2'][r][2 * j] for r in SPEEDS_RPM]
        _claim(ctx, f'Table 2: {label} {expected[label]} with speed (SIM)',
               ' → '.join(f'{v:g}' for v in pap_v),
               ' → '.join(f'{v:.3g}' for v in ours_v) + f' ({trend(ours_v)})',
               verdict_trend(ours_v, expected[label]),
               f'noise-free H = 0 runs, {ctx.duration_s:g} s each')
    ours_v = [rows[r][0] for r in SPEEDS_RPM]
    pap_v = [PAPER['table2'][r][0] for r in SPEEDS_RPM]
    o = [v / ours_v[0] for v in ours_v[1:]]
    p = [v / pap_v[0] for v in pap_v[1:]]
    _claim(ctx, 'Table 2: RMS values (SIM)', ', '.join(f'{v:g}' for v in pap_v)
           + ' (unit not stated)', ', '.join(f'{v:.1f}' for v in ours_v)
           + f' m/s² ({ours_v[0] / pap_v[0]:.0f}x at 1500 rpm)',
           _worst(*(verdict_value(a, b) for a, b in zip(ours_v, pap_v, strict=True))),
           'with Table 1 masses and a stepwise TVMS, the k_m jumps (~1e8 N/m under 695 N) '
           'give mesh-entry transients of hundreds of m/s² on the 0.676 kg pinion '
           '(docs/model.md); the paper states neither unit nor filtering')
    _claim(ctx, 'Table 2: RMS ratios 3000/1500 and 4500/1500 rpm (SIM)',
           f'{p[0]:.2f}, {p[1]:.2f}', f'{o[0]:.2f}, {o[1]:.2f}',
           _worst(*(verdict_value(a, b) for a, b in zip(o, p, strict=True))),
           'the paper does not explain its 8.6x step from 3000 to 4500 rpm; nothing in our '
           'model (modes in docs/model.md) produces one')
    for label in ('kurtosis', 'S_a'):
        j = cols[label]
        ours_v = [rows[r][j] for r in SPEEDS_RPM]
        pap_v = [PAPER['table2'][r][2 * j] for r in SPEEDS_RPM]
        vs = [verdict_value(a, b) for a, b in zip(ours_v, pap_v, strict=True)]
        _claim(ctx, f'Table 2: {label} values at 1500/3000/4500 rpm (SIM)',
               ', '.join(f'{v:g}' for v in pap_v),
               ', '.join(f'{v:.3f}' for v in ours_v) + ' (' + ', '.join(vs) + ')',
               _worst(*vs), 'dimensionless; depends on the mesh damping (ζ = 0.07, not '
               'given) and the TVMS transition shape')
    k_c = [rows[r][1] for r in SPEEDS_RPM]
    s_c = [rows[r][2] for r in SPEEDS_RPM]
    k_e = [PAPER['table2'][r][3] for r in SPEEDS_RPM]
    s_e = [PAPER['table2'][r][5] for r in SPEEDS_RPM]
    max_at_low = int(np.argmax(k_c)) == 0 and int(np.argmax(s_c)) == 0
    _claim(ctx, 'kurtosis and S_a largest at 1500 rpm, SIM and EXPM (Sec. 4.3)',
           f'SIM {PAPER["table2"][RPM][2]:g} / {PAPER["table2"][RPM][4]:g}, EXPM '
           f'{k_e[0]:g} / {s_e[0]:g} at 1500 rpm',
           f'noise-free: argmax at {SPEEDS_RPM[int(np.argmax(k_c))]:.0f} / '
           f'{SPEEDS_RPM[int(np.argmax(s_c))]:.0f} rpm',
           REPRODUCED if max_at_low else NOT_REPRODUCED, 'noise-free runs')
    # EXPM columns: the model plus one sensor noise level (fitted at 1500 rpm only)
    snr = t2.snr_kurt_db
    k_n = [noisy[r][1] for r in SPEEDS_RPM]
    s_n = [noisy[r][2] for r in SPEEDS_RPM]
    r_n = [noisy[r][0] for r in SPEEDS_RPM]
    r_e = [PAPER['table2'][r][1] for r in SPEEDS_RPM]
    fit_note = (f'ours + white noise of {t2.noise_std:.0f} m/s² at every speed, its level '
                f'set so that the kurtosis at 1500 rpm is the EXPM one (SNR {snr:.1f} dB); '
                'nothing else fitted')
    _claim(ctx, 'Table 2: RMS rises with speed (EXPM)',
           ' → '.join(f'{v:g}' for v in r_e) + f' (ratios {r_e[1] / r_e[0]:.2f}, '
           f'{r_e[2] / r_e[0]:.2f})', ' → '.join(f'{v:.0f}' for v in r_n)
           + f' m/s² (ratios {r_n[1] / r_n[0]:.2f}, {r_n[2] / r_n[0]:.2f})',
           verdict_trend(r_n, 'rises'), fit_note)
    rise = [k_n[2] > k_n[1], s_n[2] > s_n[1]]
    _claim(ctx, 'kurtosis and S_a rise again from 3000 to 4500 rpm (EXPM, Sec. 4.3)',
           f'kurtosis {k_e[1]:g} → {k_e[2]:g}, S_a {s_e[1]:g} → {s_e[2]:g}',
           f'kurtosis {k_n[1]:.3f} → {k_n[2]:.3f}, S_a {s_n[1]:.3f} → {s_n[2]:.3f}',
           REPRODUCED if all(rise) else PARTLY if any(rise) else NOT_REPRODUCED,
           'the paper blames the vibration of the whole rig at high speed, which the model '
           'does not have; ' + fit_note)
    vs = [verdict_value(a, b) for a, b in zip(k_n[1:] + s_n, k_e[1:] + s_e, strict=True)]
    _claim(ctx, 'Table 2 EXPM kurtosis (3000, 4500 rpm) and S_a (all speeds)',
           f'kurtosis {k_e[1]:g}, {k_e[2]:g}; S_a {", ".join(f"{v:g}" for v in s_e)}',
           f'kurtosis {k_n[1]:.3f}, {k_n[2]:.3f}; S_a {", ".join(f"{v:.3f}" for v in s_n)} '
           f'(kurtosis at 1500 rpm {k_n[0]:.3f}: fitted)', _worst(*vs),
           'Gaussian noise pulls both towards 3 and π, so agreement here says little'
           + ''.join(f'; EXPM kurtosis {k:g} < 3 at {r:.0f} rpm is below what any added '
                     'Gaussian noise can give' for k, r in zip(k_e, SPEEDS_RPM, strict=True)
                     if k < 3.0) + '; ' + fit_note)
    # Section 5
    main, clean = dg.main, dg.clean
    where = f'H = 0 record + white noise, SNR {dg.snr_kurt_db:.1f} dB'
    v = main.methods['vmd-fk']
    vc = clean.methods['vmd-fk']
    sel = v.selected_1based
    thr = PAPER['corr_threshold']
    n_pass = sum(r > thr for r in v.d.imf_correlations)
    n_pass_c = sum(r > thr for r in vc.d.imf_correlations)
    _claim(ctx, 'only IMF2 has correlation > 0.6 (Fig. 20)', 'IMF2 only',
           f'{n_pass} IMF(s) pass, max {max(v.d.imf_correlations):.3f}; summed IMF'
           f'{list(sel)} (best alone); noise-free: {n_pass_c} pass, max '
           f'{max(vc.d.imf_correlations):.3f}',
           verdict_imf_selection(sel if n_pass else (), PAPER['imfs_above']),
           f'{where}; with K = 7 the signal energy spreads over several modes, so no mode '
           'alone correlates > 0.6 with the whole signal')
    d = v.d
    dc = vc.d
    _claim(ctx, 'FK band of the reconstruction (Fig. 21)',
           f'{PAPER["fk_center_hz"]:.0f} Hz centre, {PAPER["fk_bandwidth_hz"]:.0f} Hz wide',
           f'{d.band_center_hz:.0f} Hz, {d.band_width_hz:.0f} Hz wide (SK '
           f'{d.band_kurtosis:.2f}); noise-free {dc.band_center_hz:.0f} Hz, '
           f'{dc.band_width_hz:.0f} Hz (SK {dc.band_kurtosis:.2f})',
           verdict_band(d.band_center_hz, d.band_width_hz, PAPER['fk_center_hz'],
                        PAPER['fk_bandwidth_hz']),
           f'{where}. Their band is set by their rig (pedestal resonances, sensor); our a_py '
           'has no transfer path (the paper gives none). ' + _clean_band_note(dc, sg))
    per = v.env_period_s
    per_c = vc.env_period_s
    _claim(ctx, 'VMD-FK filtered signal: impulse period = pinion period (Fig. 22a)',
           f'{PAPER["impulse_period_s"]} s',
           f'{per:.4f} s; noise-free {per_c:.4f} s (envelope autocorrelation)',
           _period_verdict(per), f'{where}; the autocorrelation of the envelope energy can '
           'show the once-per-revolution modulation where the pipeline\'s impulse test '
           '(next row) finds no impulse')
    imp, imp_c = v.imp, vc.imp
    sp = imp.impulse_interval_s if imp.kind == 'double' else math.nan
    _claim(ctx, 'VMD-FK: two impulses per revolution about t_m apart (Fig. 22a)',
           f'~{t_m * 1e3:.1f} ms', f'{_imp_text(imp)}; noise-free {_imp_text(imp_c)}',
           verdict_spacing(sp, t_m, t_m) if imp.kind == 'double' else NOT_REPRODUCED,
           f'{where}; synchronous average of the envelope (gear_diag_node.dsp.impulses)')
    counts = {m: len(main.methods[m].found) for m in ('vmd-fk', 'fk', 'emd-fk')}
    counts_c = {m: len(clean.methods[m].found) for m in ('vmd-fk', 'fk', 'emd-fk')}
    _claim(ctx, 'pinion harmonics visible in 0-500 Hz: VMD-FK 5, FK 1, EMD-FK 2 '
           '(Figs. 22b-24)', ', '.join(f'{m} {n}' for m, n in
                                      PAPER['harmonics_visible'].items()),
           ', '.join(f'{m} {n}' for m, n in counts.items()) + '; noise-free '
           + ', '.join(f'{m} {n}' for m, n in counts_c.items()),
           verdict_harmonic_counts(counts, PAPER['harmonics_visible']),
           f'{where}; lines >= {_diag_config("fk").min_line_snr:g}x the local median floor '
           '(the pipeline\'s own test)')
    lines = v.lines
    dev_p = max(abs(fl / (k * PAPER['shaft_hz']) - 1) for k, fl in
                enumerate(PAPER['vmd_fk_lines_hz'], start=1))
    want = set(range(1, len(PAPER['vmd_fk_lines_hz']) + 1))
    got = set(v.found) & want
    _claim(ctx, 'VMD-FK lines at pinion harmonics 1-5 (Fig. 22b)',
           ', '.join(f'{f:g}' for f in PAPER['vmd_fk_lines_hz']) + f' Hz (up to '
           f'{dev_p * 100:.1f} % off k·25 Hz)',
           (', '.join(f'{f:.2f}' for f in lines) + ' Hz') if lines else 'none found',
           REPRODUCED if got == want else PARTLY if got else NOT_REPRODUCED,
           f'{where}; our rig runs at exactly 25 Hz, theirs evidently did not')
    det = {m: main.methods[m].d.fault_detected for m in ('vmd-fk', 'fk', 'emd-fk')}
    sweep = {m: sum(rec.methods[m].d.fault_detected and rec.methods[m].band_in_span
                    for key, rec in dg.records.items() if key[0] != 'none')
             for m in det}
    n_rec = sum(1 for key in dg.records if key[0] != 'none')
    _claim(ctx, 'VMD-FK outperforms FK and EMD-FK (Sec. 5 conclusion)', 'yes (experiment)',
           'detected: ' + ', '.join(f'{m} {"yes" if det[m] else "no"}' for m in det)
           + f'; over the {n_rec} noisy records of the sweep, detections with the band inside '
           'the 25.6 kHz span: ' + ', '.join(f'{m} {n}' for m, n in sweep.items()),
           REPRODUCED if det['vmd-fk'] and not (det['fk'] and det['emd-fk'])
           and counts['vmd-fk'] > max(counts['fk'], counts['emd-fk'])
           else NOT_REPRODUCED,
           f'{where}. The diagnosis runs on the mesh residual (the tooth-periodic part '
           'removed, docs/accuracy.md); at this SNR the spalls\' own contribution lies far '
           'under the noise; see the sweep for the SNRs at which each method finds them.'
           + _high_snr_note(dg))
    runs = ctx.integrated
    if runs:
        r0 = runs[0]
        exact = sum(r.detected and r.h_estimate == r.h_true for r in runs)
        _claim(ctx, 'the double spall (two impulses per revolution t_m apart, H = 0) found in '
               'the measured record (Sec. 5), here by synchronous averaging over many '
               'revolutions', 'H = 0 from one record (experiment)',
               f'H = {r0.h_true} exact in {exact} of {len(runs)} noise seeds after '
               f'{r0.duration_s:g} s ({r0.revolutions} revolutions; found by the '
               + ', '.join(sorted({r.method for r in runs})) + ' detector; H found: '
               + ', '.join('-' if r.h_estimate is None else str(r.h_estimate) for r in runs)
               + ')',
               REPRODUCED if exact == len(runs) else PARTLY if exact else NOT_REPRODUCED,
               f'H = 0 record + white noise, SNR {r0.snr_db:.1f} dB (kurtosis {r0.kurtosis:.2f} '
               'of the first second), streamed through the integrator of diag_node '
               '(gear_diag_node.dsp.tsa, 1 s windows; tools/accuracy_integrated.py). Not the '
               "paper's method: one window of VMD-FK finds nothing at this noise (rows above); "
               'a monitoring node averages the revolutions of minutes.')


def _clean_band_note(dc: Any, sg: dict[str, Any]) -> str:
    """Where the noise-free record's band lies relative to the span and the stop band."""
    top = dc.band_center_hz + dc.band_width_hz / 2
    if top > sg.stop_edge_hz:
        return ('Noise-free, the band lies above the '
                f'{sg.stop_edge_hz:.0f} Hz stop-band edge of the anti-alias filter, where '
                f'the H0 record keeps {sg.stop_rms["H0"]:.3f} m/s² RMS against '
                f'{sg.stop_rms["healthy"]:.3f} healthy: unfiltered residue of the spall '
                '(model library), not a band a real analyser would offer')
    return (f'Noise-free, the band ({top:.0f} Hz upper edge) lies inside the 25.6 kHz span '
            '(the kurtogram offers no band above it, `fk_max_frequency_hz`), on the mesh '
            'residual of the record')


def _high_snr_note(dg: dict[str, Any]) -> str:
    rec = dg.records.get(('white', '30 dB'))
    if rec is None:
        return ''
    a = rec.methods['fk']
    d = a.d
    imp = a.imp
    if d.fault_detected or not a.found or imp.kind != 'none' or not imp.noise_sd > 0:
        return ''
    r = np.asarray(imp.residual)
    lo, hi = float(r.min() / imp.noise_sd), float(r.max() / imp.noise_sd)
    if not -lo > hi:
        return ''
    t_lo = float(np.argmin(r)) / r.shape[0] * imp.period_s
    return (f' At 30 dB, FK picks {d.band_center_hz:.0f} / {d.band_width_hz:.0f} Hz and finds '
            f'{len(a.found)} pinion harmonics there, yet no impulse: the synchronous average '
            f'of the envelope has its largest excursion as a dip of {lo:.0f} sigma at '
            f'{t_lo * 1e3:.2f} ms into the revolution (largest peak {hi:.1f} sigma). In our '
            'signal the spall lowers the following mesh-entry peak (Section 2) instead of '
            'adding one, and the impulse test looks for peaks only')


def _db(ratio: float) -> str:
    return f'{20 * math.log10(max(ratio, 1e-300)):.0f} dB'


def _imp_text(imp: Any) -> str:
    if imp.kind == 'double':
        return f'double, {imp.impulse_interval_s * 1e3:.2f} ms apart (H = {imp.h_estimate})'
    return imp.kind


def _period_verdict(per: float) -> Verdict:
    return (REPRODUCED if abs(per - PAPER['impulse_period_s'])
            <= TOL['period_rel'] * PAPER['impulse_period_s'] else NOT_REPRODUCED)


@dataclass(frozen=True)
class Claim:
    """One quantitative claim of the paper, our value and the verdict its rule gives."""

    claim: str  # what the paper states, with the figure or section
    paper: str  # the paper's value, quoted
    ours: str  # our value
    verdict: Verdict  # REPRODUCED, PARTLY or NOT_REPRODUCED
    why: str  # the reason, or the rule applied


def _claim(ctx: Context, claim: str, paper: str, ours: str, verdict: Verdict, why: str) -> None:
    ctx.claims.append(Claim(claim=claim, paper=paper, ours=ours, verdict=verdict, why=why))


def _fmt_ratio(r: float) -> str:
    return 'far above (healthy = 0)' if r > 1e6 else f'{r:.0f}x'


def _worst(*verdicts: Verdict) -> Verdict:
    rank = [REPRODUCED, PARTLY, NOT_REPRODUCED]
    return max(verdicts, key=rank.index)
