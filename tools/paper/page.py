"""The Markdown page (docs/paper/README.md)."""

from __future__ import annotations

import dataclasses
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from paper.compute import MAIN, Context, _diag_config
from paper.constants import (
    CASE_TITLE,
    CASES,
    FS_CONTROL_HZ,
    FS_HZ,
    N_SB_MAX,
    NOT_REPRODUCED,
    PAPER,
    PARTLY,
    REPO,
    REPRODUCED,
    RPM,
    SEED,
    SPEEDS_RPM,
    TOL,
)
from paper.figures import _record_title

_GIVEN = {'rpm', 'duration_s', 'fs_hz', 'input_torque_nm', 'load_torque_nm', 'module_m',
          'pressure_angle_deg', 'face_width_m', 'youngs_modulus_pa', 'poisson_ratio', 'teeth',
          'mass_kg', 'inertia_kgm2', 'stiffness_n_per_m', 'damping_ns_per_m', 'radius_m',
          'depth_m', 'count', 'spalled_teeth'}
_WHY = {
    'mesh_damping_ratio': 'c_m = 2 ζ √(k_m m_e); the paper only cites [48]',
    'te_amplitude_m': "Δf'_ic of Eq. 13: a realistic ground-pair deviation, far below the "
                      'Eq. 14 tolerance bound (which would separate the teeth)',
    'te_phase_rad': 'φ of Eq. 13 (symbol only)',
    'bore_radius_m': "h_f = r_f / r_int in Sainsot's Eq. 5 (PHM-BGU default)",
    'width_model': 'the pits also shorten the load-carrying width (Chaari 2008); Eqs. 8-10 '
                   'alone lower k_m by ~2 % (docs/model.md)',
    'center_offset_m': 'pits centred on the pitch line ("near the pitch line")',
    'addendum_coeff': 'ISO 53 basic rack, no profile shift (not given)',
    'dedendum_coeff': 'ISO 53 basic rack, no profile shift (not given)',
    'line_of_action_angle_deg': 'y along the line of action: a_py is "in the direction of the '
                                'meshing line"',
    'noise_std_ms2': 'sensor noise (off); Section 4 of this page adds noise to the record',
    'seed': 'noise seed',
    'substeps': 'integration steps per output sample (converged, docs/model.md)',
    'settle_s': 'start transient discarded',
    'initial_angle_rad': 'tooth 0 enters contact at t = 0',
    'eccentricity_m': 'extension beyond the paper',
    'eccentricity_phase_rad': 'extension beyond the paper',
    'speed_fluctuation': 'extension beyond the paper',
    'transfer_path_hz': 'mesh-to-sensor resonance; off: a_py is the pinion body, as the '
                        "paper's simulation",
    'transfer_path_damping': 'used only with a transfer path',
    'te_harmonics_m': 'extension beyond the paper (off): Eq. 13 has the mesh fundamental only',
    'runout_modulation': 'extension beyond the paper (off)',
    'anti_alias': "the acquisition's anti-alias filter (B&K 3560C at 65,536 Hz: 25.6 kHz "
                  'span); the paper does not say whether its simulated signals were band-'
                  'limited',
    'anti_alias_hz': 'None = fs / 2.56 = 25.6 kHz, the usual analyser span',
}


def parameter_rows() -> list[tuple[str, str, str, str]]:
    """(field, value, source, why) for every model parameter, introspected from SimConfig."""
    from gear_sim_node.model import SimConfig

    cfg = SimConfig()
    rows: list[tuple[str, str, str, str]] = []

    def walk(obj: Any, prefix: str) -> None:
        for f in dataclasses.fields(obj):
            val = getattr(obj, f.name)
            name = f'{prefix}{f.name}'
            if dataclasses.is_dataclass(val):
                walk(val, f'{name}.')
                continue
            given = f.name in _GIVEN
            src = 'paper (Table 1 / Sec. 4)' if given else '**not given**: our choice'
            text = f'{val:g}' if isinstance(val, float) else repr(val)
            rows.append((name, text, src, '' if given else
                         _WHY.get(f.name, 'see docs/model.md')))

    walk(cfg, '')
    return rows


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(str(c).replace('|', '\\|') for c in r) + ' |' for r in rows]
    return '\n'.join(lines)


def _git_rev() -> str:
    try:
        rev = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=REPO, check=True,
                             capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no'],
                               cwd=REPO, check=True, capture_output=True, text=True,
                               timeout=10).stdout.strip()
        return rev + (' + uncommitted changes' if dirty else '')
    except (OSError, subprocess.SubprocessError):
        return 'unknown'


def write_page(ctx: Context, elapsed_s: float) -> Path:
    """Write docs/paper/README.md from the computed values and claims."""
    tv, sg, t2, dg = ctx.tvms, ctx.signals, ctx.table2, ctx.diag
    t_m = sg.t_m
    counts: dict[str, int] = {}
    for c in ctx.claims:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    headline = ', '.join(f'{counts.get(v, 0)} {v}' for v in
                         (REPRODUCED, PARTLY, NOT_REPRODUCED))
    mode = (f' (quick mode: {ctx.duration_s:g} s records, short SNR sweep)'
            if ctx.quick else '')
    s = tv.summary
    p = []
    p.append('# Reproducing Shi et al., "Dynamic characteristics of a gear system with '
             'double-teeth spalling fault and its fault feature analysis"\n')
    p.append(f'Generated by `make paper` (`tools/make_paper.py`) in {elapsed_s:.0f} s{mode}, '
             f'code {_git_rev()}. Every number below is computed by that run from '
             '`gear_sim_node.model` and `gear_diag_node.dsp.pipeline`, except the paper\'s '
             'own values, which are quoted as such; every verdict is computed from our '
             'numbers by the rules stated in Section 5. Nothing was tuned to the paper.\n')
    p.append(f'**Claims: {headline}** (of {len(ctx.claims)}; table in Section 5).\n')
    p.append('Records: 65,536 Hz, '
             f'{ctx.duration_s:g} s, pinion {RPM:.0f} rpm (f_s = {sg.shaft_hz:g} Hz, '
             f'f_m = {sg.mesh_hz:g} Hz, t_m = {t_m * 1e3:g} ms) unless stated; spalled '
             'teeth 0 (single), 0+1 (H = 0), 0+2 (H = 1), 0+3 (H = 2); spall r = 0.75 mm, '
             'h = 1 mm, s = 3 (Sec. 4.1). All signals are the pinion acceleration a_py along '
             'the line of action in m/s², band-limited by the simulated acquisition\'s '
             f'anti-alias filter (-6 dB at {sg.span_hz:.0f} Hz = fs/2.56).\n')

    p.append('## Parameters the paper does not give, and what we chose\n')
    p.append('All fields of `SimConfig` at their defaults (the values used on this page), '
             'introspected at run time. Rationale in [../model.md](../model.md).\n')
    rows = parameter_rows()
    p.append(_table(('field', 'value', 'why'),
                    [(r[0], r[1], r[3]) for r in rows if 'not given' in r[2]]))
    p.append('\nFrom the paper (Table 1, Sec. 4): ' + ', '.join(
        f'{r[0]} = {r[1]}' for r in rows if 'not given' not in r[2]) + '.\n')
    p.append('Pipeline settings (`src/gear_diag_node/config/diag.yaml`): ' + ', '.join(
        f'{k} = {getattr(_diag_config("vmd-fk"), k)!r}' for k in (
            'vmd_K', 'vmd_alpha', 'vmd_tau', 'corr_threshold', 'emd_max_imf',
            'emd_fixed_sifts', 'fk_nlevel', 'fk_min_bandwidth_hz', 'min_line_snr',
            'harmonic_rel_tol', 'mesh_residual', 'fk_max_frequency_hz')) + ' (None = '
        'automatic: deepest level the window allows; narrowest band = f_m; highest band edge '
        '= fs/2.56). Not in the paper, our additions: the window\'s tooth-periodic part (mean '
        'and mesh harmonics) is subtracted before the decomposition (`mesh_residual`, the '
        'residual signal of gear diagnostics: on our model the stiffness step at every tooth '
        'engagement otherwise holds the kurtogram maximum, see docs/accuracy.md), and the '
        'kurtogram offers no band above the analysis span. K, alpha, tau and 0.6 are the '
        'paper\'s; not given by the '
        'paper: the EMD stopping rule, the FK depth, the band-pass shape, the '
        'envelope-spectrum window and what counts as a visible line. The paper also gives '
        'no noise model for its simulated signals, no spectrum normalisation or range for '
        'its sideband amplitudes and no unit for its RMS.\n')

    p.append('## 1. Mesh stiffness (Figs. 7-9, 13-14)\n')
    p.append(f'Healthy TVMS: mean {s.mean_n_per_m:.3e} N/m, single-contact zone '
             f'{s.single_zone_mean_n_per_m:.3e}, double-contact zone '
             f'{s.double_zone_mean_n_per_m:.3e} N/m, contact ratio {s.contact_ratio:.4f}. The '
             'paper prints no stiffness values.\n')
    rows = []
    for name in CASES:
        e = tv.cases[name]
        rows.append((name, CASE_TITLE[name], str(len(e.times_s)),
                     f'{e.max_drop_rel * 100:.1f} %',
                     f'{e.spacing_s * 1e3:.3f} ms = {e.spacing_s / t_m:.2f} t_m'
                     if e.spacing_s is not None else '-'))
    p.append(_table(('case', 'paper figure', 'dips per revolution', 'largest k_m reduction',
                     'dip spacing'), rows))
    p.append('\n![TVMS](tvms.png)\n')

    p.append('## 2. Simulated signals and spectra (Figs. 10-12, 15-16)\n')
    p.append('Spectra: single-sided amplitude spectrum of the noise-free a_py, rectangular '
             f'window over the whole record ({ctx.duration_s:g} s = '
             f'{ctx.duration_s * sg.shaft_hz:g} revolutions, so every pinion-order line '
             'falls on a bin), amplitude = 2|X_k|/N in m/s². "Sideband" = the line '
             f'n·f_m ± f_s, n = 1..{N_SB_MAX} '
             f'(0-{N_SB_MAX * sg.mesh_hz + sg.shaft_hz:.0f} Hz, our choice); the '
             'paper states neither its normalisation nor its range, so only ratios are '
             'compared. Impulse spacing: energy of the fault response (spalled minus healthy '
             'run, same start angle) averaged over pinion angle, two largest peaks at least '
             't_m/2 apart.\n')
    rows = []
    for name in ('single', 'H0', 'H1', 'H2'):
        e = sg.cases[name]
        rows.append((name, f'{e.sideband_max:.4f} at {e.sideband_max_hz:.0f} Hz',
                     f'{PAPER["sideband_max"][name]:.3f}' if name in PAPER['sideband_max']
                     else '-', f'{e.off_grid_max:.4f}',
                     f'{e.spacing_s * 1e3:.3f} ms' if e.spacing_s is not None
                     else f'period {e.period_s:.4f} s',
                     f'{PAPER["impulse_spacing_s"][name] * 1e3:.1f} ms'
                     if name in PAPER['impulse_spacing_s'] else
                     f'period {PAPER["impulse_period_s"]} s',
                     f'{e.peak_lo:.2f}-{e.peak_hi:.2f}'))
    p.append(_table(('case', 'max sideband, ours (m/s²)', 'paper (no unit)',
                     f'largest line off the 25 Hz grid below {sg.f_disp_hz:.0f} Hz (m/s²)',
                     'impulse spacing, ours', 'paper',
                     'raw |a_py| peak per mesh period / median'), rows))
    a_sp, f_sp = sg.healthy_non_mesh_span
    p.append(f'\nHealthy: 400 Hz line {sg.healthy_mesh_amp:.4f} m/s²; largest non-mesh line '
             f'{sg.healthy_non_mesh_max:.1e} m/s² (at {sg.healthy_non_mesh_hz:.0f} Hz) '
             f'up to {sg.f_disp_hz:.0f} Hz and {a_sp:.2f} m/s² (at {f_sp:.0f} Hz) up to '
             f'{sg.span_hz:.0f} Hz, where the largest mesh line is '
             f'{sg.healthy_mesh_max_span:.1f} m/s² at {sg.healthy_mesh_max_span_hz:.0f} '
             'Hz (the mesh harmonics near the model\'s modes, docs/model.md, dominate a_py). '
             'The largest non-mesh line is '
             f'{"on" if sg.healthy_line_on_beat_grid else "off"} a '
             f'{sg.beat_grid_hz:g} Hz grid: at {FS_HZ:g} Hz a mesh period is '
             f'{sg.samples_per_mesh:g} samples and the sampling pattern of the stiffness '
             f'jumps repeats every {sg.beat_samples} samples. The same healthy run at '
             f'{FS_CONTROL_HZ:g} Hz ({sg.control_samples_per_mesh:g} samples per mesh '
             f'period) has none: {sg.control_non_mesh_max:.1e} m/s² against a largest mesh '
             f'line of {sg.control_mesh_max:.2f} m/s² below {sg.f_disp_hz:.0f} Hz.\n')
    p.append('![sidebands](sidebands.png)\n')
    for name in CASES:
        p.append(f'![{name}](signal_{name}.png)\n')

    p.append('## 3. Table 2: effect of speed (H = 0)\n')
    rows = []
    for r in SPEEDS_RPM:
        o = t2.rows[r]
        nz = t2.noisy[r]
        q = PAPER['table2'][r]
        rows.append((f'{r:.0f}', f'{q[0]:g}', f'{q[1]:g}', f'{o[0]:.1f}', f'{nz[0]:.1f}',
                     f'{q[2]:g}', f'{q[3]:g}', f'{o[1]:.3f}', f'{nz[1]:.3f}',
                     f'{q[4]:g}', f'{q[5]:g}', f'{o[2]:.3f}', f'{nz[2]:.3f}'))
    p.append(_table(('rpm', 'RMS SIM', 'RMS EXPM', 'RMS ours', 'RMS ours+noise',
                     'kurt. SIM', 'kurt. EXPM', 'kurt. ours', 'kurt. ours+noise',
                     'S_a SIM', 'S_a EXPM', 'S_a ours', 'S_a ours+noise'), rows))
    p.append('\nSIM and EXPM: the paper\'s Table 2 (RMS unit not stated). Ours: Eqs. 15-17 '
             '(`gear_sim_node.model.rms/kurtosis/sa_parameter`) on the whole noise-free '
             f'{ctx.duration_s:g} s record, RMS in m/s². Ours+noise: the same records plus '
             'white Gaussian noise of '
             f'one standard deviation, {t2.noise_std:.1f} m/s², at all three speeds; its '
             f'level (SNR {t2.snr_kurt_db:.2f} dB at 1500 rpm) is the one that turns our '
             f'kurtosis into the EXPM kurtosis at 1500 rpm (independent Gaussian noise: '
             'u = sqrt((K_s - 3)/(K_t - 3)) - 1). That one number is fitted; everything else '
             'in the ours+noise columns is a prediction. The figure compares RMS normalised '
             'to 1500 rpm, since our RMS is ~100x the paper\'s.\n')
    p.append('![Table 2](table2.png)\n')
    p.append('![speeds](speeds.png)\n')

    p.append('## 4. Feature extraction: VMD-FK, FK, EMD-FK (Figs. 19-24)\n')
    snr_k, snr_r = dg.snr_kurt_db, dg.snr_rms_db
    main = dg.main
    p.append(f'The paper diagnoses its measured record; we diagnose the simulated H = 0 '
             f'record ({RPM:.0f} rpm, {ctx.diag_duration_s:g} s, speed given as from a '
             'tachometer) noise-free and with noise. Main record: white Gaussian noise '
             f'(seed {SEED}) of std {dg.noise_std:.1f} m/s², SNR {snr_k:.2f} dB (measured '
             f'{main.measured_snr_db:.2f} dB): the level at which the record\'s kurtosis '
             f'({main.kurtosis:.3f}) is the paper\'s measured {PAPER["table2"][RPM][3]:g} '
             '(Table 2, EXPM, 1500 rpm), added after the anti-alias filter like a DAQ\'s own '
             'noise floor (the model\'s `SensorNoise` stage). The paper\'s Table 2 implies '
             f'a second estimate: {snr_r:.1f} dB if EXPM RMS² = SIM RMS² + noise² '
             f'({PAPER["table2"][RPM][1]}² = {PAPER["table2"][RPM][0]}² + noise²); the two '
             'disagree, so their experimental record is not just their simulation plus '
             'Gaussian noise. "Band-limited" noise is the same draw passed through the '
             'anti-alias filter first (noise entering before the filter). No transfer path: '
             'the model has one (`ExtensionParams.transfer_path_hz`) but the paper gives no '
             'pedestal resonance, and taking it from their FK band would make the Fig. 21 '
             'comparison circular.\n')
    rows = []
    for key, rec in (((('none', 'noise-free')), dg.clean), (MAIN, main)):
        for m in ('vmd-fk', 'fk', 'emd-fk'):
            a = rec.methods[m]
            d = a.d
            rows.append((_record_title(rec, key), m, 'yes' if d.fault_detected else 'no',
                         d.fault_kind, '-' if d.h_estimate is None else str(d.h_estimate),
                         f'{d.band_center_hz:.0f} / {d.band_width_hz:.0f}',
                         'yes' if a.band_in_span else '**no**', f'{d.band_kurtosis:.2f}',
                         str(list(a.found)),
                         str(list(a.selected_1based)) if m != 'fk' else '-',
                         f'{d.processing_time_s * 1e3:.0f} ms'))
    p.append(_table(('record', 'method', 'fault detected', 'kind', 'H',
                     'FK band centre / width (Hz)', f'band inside {sg.span_hz:.0f} Hz span',
                     'band SK', 'pinion harmonics visible (0-500 Hz)', 'IMFs summed',
                     'time'), rows))
    p.append('\n"Visible" = at least '
             f'{_diag_config("fk").min_line_snr:g}x the local median of the envelope '
             'spectrum (the pipeline\'s own line test, `families.match_families`). VMD IMFs '
             'numbered by centre frequency, EMD IMFs in extraction order. A band above the '
             'span lies in the anti-alias filter\'s transition and stop band, where a real '
             'analyser shows nothing; a detection there would not survive a real '
             'acquisition\'s noise floor. Above the stop-band edge '
             f'({sg.stop_edge_hz:.0f} Hz, < -90 dB) the noise-free H0 record keeps '
             f'{sg.stop_rms["H0"]:.3f} m/s² RMS, the healthy one '
             f'{sg.stop_rms["healthy"]:.3f} m/s²: the spall adds content the anti-alias '
             'filter does not band-limit (it treats the contact-change jumps of k_m; the pit '
             'edges, where Eq. 8 gives k_m an infinite slope, apparently are not). The '
             'diagnosis does not offer kurtogram bands above the span '
             '(`fk_max_frequency_hz`, default fs/2.56), so that residue cannot carry a '
             'detection.\n')
    p.append('![VMD modes](vmd_modes.png)\n')
    p.append('![IMF correlations](imf_correlations.png)\n')
    p.append('![kurtogram](kurtogram.png)\n')
    p.append('![VMD-FK](vmd_fk.png)\n')
    p.append('![envelope spectra](envelope_spectra.png)\n')
    p.append('### SNR sweep (same record, same noise draw, noise scaled)\n')
    rows = []
    for key, rec in dg.records.items():
        for m in ('vmd-fk', 'fk', 'emd-fk'):
            a = rec.methods[m]
            d = a.d
            rows.append((key[0], key[1] if key[0] != 'none' else '-',
                         f'{rec.snr_db:.1f}', f'{rec.kurtosis:.2f}', m,
                         'yes' if d.fault_detected else 'no', d.fault_kind,
                         '-' if d.h_estimate is None else str(d.h_estimate),
                         f'{d.band_center_hz:.0f} / {d.band_width_hz:.0f}',
                         'yes' if a.band_in_span else '**no**', str(len(a.found))))
    p.append(_table(('noise', 'level', 'SNR (dB)', 'kurtosis', 'method', 'detected', 'kind',
                     'H', 'band (Hz)', 'band in span', 'harmonics visible'), rows))

    p.append('\n## 5. Every quantitative claim\n')
    p.append('Verdict rules: spacings within '
             f'{TOL["spacing_frac_tm"]:g} t_m; periods within {TOL["period_rel"] * 100:g} %; '
             f'values within {TOL["value_rel_reproduced"] * 100:g} % = reproduced, within a '
             f'factor {1 + TOL["value_rel_partly"]:g} = partly; orders and trends must match '
             'exactly; FK band: overlapping with a width within a factor 2 = reproduced, '
             'within a factor 8 = partly. Other rules are stated in the row. The Section 5 '
             'claims are '
             'checked on the main noisy record (the paper\'s are on its measured one).\n')
    p.append(_table(('claim', 'paper', 'ours', 'verdict', 'where we differ, why'),
                    [(c.claim, c.paper, c.ours, f'**{c.verdict}**', c.why)
                     for c in ctx.claims]))
    p.append('')
    page = ctx.out / 'README.md'
    page.write_text('\n'.join(p) + '\n', encoding='utf-8')
    return page
