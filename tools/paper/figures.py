"""The PNG figures of the page."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from paper.compute import MAIN, Context, _diag_config, _sim_config
from paper.constants import (
    CASE_TITLE,
    CASES,
    FS_HZ,
    METHOD_FIG,
    N_SB_MAX,
    N_SB_PLOT,
    PAPER,
    RPM,
    SPEEDS_RPM,
)
from paper.measurements import analysis_span_hz, two_impulse_gain


def _plt() -> Any:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def _save(ctx: Context, fig: Any, name: str) -> None:
    plt = _plt()
    fig.tight_layout()
    fig.savefig(ctx.out / name, dpi=100)
    plt.close(fig)
    ctx.figures[name] = name


def fig_tvms(ctx: Context) -> None:
    """Figs. 7-9, 13-14: TVMS of the five cases over one revolution."""
    plt = _plt()
    tv = ctx.tvms
    fig, axes = plt.subplots(len(CASES), 1, figsize=(8.5, 9.5), sharex=True, sharey=True)
    t_ms = tv.t_s * 1e3
    for ax, name in zip(axes, CASES, strict=True):
        if name != 'healthy':
            ax.plot(t_ms, tv.k['healthy'] / 1e8, color='0.65', lw=0.8, label='healthy')
        ax.plot(t_ms, tv.k[name] / 1e8, lw=0.9, color='tab:blue', label=name)
        for tt in tv.cases[name].times_s:
            ax.axvline(tt * 1e3, color='tab:red', ls='--', lw=0.7)
        title = CASE_TITLE[name]
        if tv.cases[name].spacing_s is not None:
            t1, t2 = sorted(tv.cases[name].times_s)
            y = 0.9
            ax.annotate('', xy=(t2 * 1e3, y), xytext=(t1 * 1e3, y),
                        arrowprops={'arrowstyle': '<->', 'color': 'tab:red', 'lw': 0.9})
            ax.text(t2 * 1e3 + 0.4, y, f'{tv.cases[name].spacing_s * 1e3:.2f} ms = '
                    f'{tv.cases[name].spacing_s / tv.t_m:.2f} t_m', color='tab:red',
                    fontsize=8, va='center')
        if name != 'healthy':
            drop = tv.cases[name].max_drop_rel
            title += f': k_m lowered by up to {drop * 100:.0f} % (red: dips)'
        ax.set_title(title, fontsize=9)
        ax.set_ylabel('k_m (10⁸ N/m)', fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].set_ylim(0.8, 2.25)
    axes[1].legend(fontsize=7, loc='lower right', ncol=2)
    axes[-1].set_xlabel('time (ms) at 1500 rpm: one pinion revolution '
                        f'(t_m = {tv.t_m * 1e3:g} ms per tooth)')
    _save(ctx, fig, 'tvms.png')


def _pitch_times_ms(ctx: Context, name: str, t_end_s: float, rpm: float = RPM) -> list[float]:
    """Return the times (ms) at which the spalled teeth of ``name`` pass the pitch point.

    These are the TVMS dips (tooth 0 entering contact at t = 0), repeated every revolution up
    to ``t_end_s``.
    """
    tv = ctx.tvms
    t_rev = 60.0 / rpm
    scale = RPM / rpm
    out = []
    for rev in range(int(t_end_s / t_rev) + 2):
        for tt in tv.cases[name].times_s:
            t = rev * t_rev + tt * scale
            if t <= t_end_s:
                out.append(t * 1e3)
    return sorted(out)


def fig_signals(ctx: Context) -> None:
    """Figs. 10-12, 15-16: raw a_py, fault response and spectrum per case."""
    plt = _plt()
    sg = ctx.signals
    t_m, shaft, mesh = sg.t_m, sg.shaft_hz, sg.mesh_hz
    t_rev = 1.0 / shaft
    f = sg.freqs
    for name in CASES:
        r = sg.res[name]
        t = r.time_s
        n_show = int(round(2 * t_rev * FS_HZ))
        t_end = float(t[n_show - 1])
        rows = 2 if name == 'healthy' else 3
        fig, axes = plt.subplots(rows, 1, figsize=(8.5, 2.7 * rows))
        ax = axes[0]
        ax.plot(t[:n_show] * 1e3, r.a_py[:n_show], lw=0.4)
        title = f'(a) simulated a_py (noise-free), {CASE_TITLE[name]}'
        if name != 'healthy':
            top = float(np.max(np.abs(r.a_py[:n_show])))
            for x_ms in _pitch_times_ms(ctx, name, t_end):
                ax.plot(x_ms, 1.08 * top, 'v', color='tab:red', ms=5)
            e = sg.cases[name]
            title += (f'\n▼ spalled tooth at the pitch point; largest |a_py| per mesh period: '
                      f'{e.peak_lo:.2f}-{e.peak_hi:.2f} x the median '
                      f'({e.peak_ref:.0f} m/s²)')
            ax.set_ylim(-1.2 * top, 1.2 * top)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel('time (ms)', fontsize=8)
        ax.set_ylabel('a_py (m/s²)', fontsize=8)
        if name != 'healthy':
            e = sg.cases[name]
            ax = axes[1]
            y = e.resid[:n_show]
            ax.plot(t[:n_show] * 1e3, y, lw=0.4, color='tab:purple')
            top = float(np.max(np.abs(y)))
            times = [x for x in (np.array([rev * t_rev + tt for rev in range(3)
                                           for tt in e.times_s]) * 1e3)
                     if 0 <= x <= t_end * 1e3]
            for x_ms in times:
                ax.axvline(x_ms, color='tab:red', ls='--', lw=0.6)
            first = sorted(e.times_s)
            if e.spacing_s is not None:
                x1, x2 = first[0] * 1e3, first[1] * 1e3
                ax.annotate('', xy=(x2, 1.1 * top), xytext=(x1, 1.1 * top),
                            arrowprops={'arrowstyle': '<->', 'color': 'tab:red', 'lw': 0.9})
                ax.text(x2 + 0.6, 1.1 * top, f'(H+1) t_m: {e.spacing_s * 1e3:.2f} ms = '
                        f'{e.spacing_s / t_m:.2f} t_m', color='tab:red', fontsize=8,
                        va='center')
            x1 = first[0] * 1e3
            ax.annotate('', xy=(x1 + e.period_s * 1e3, -1.1 * top), xytext=(x1, -1.1 * top),
                        arrowprops={'arrowstyle': '<->', 'color': 'tab:green', 'lw': 0.9})
            ax.text(x1 + e.period_s * 500, -1.1 * top, f't_s: {e.period_s * 1e3:.1f} ms',
                    color='tab:green', fontsize=8, ha='center', va='bottom',
                    bbox={'fc': 'white', 'ec': 'none', 'pad': 0.5})
            ax.set_ylim(-1.3 * top, 1.3 * top)
            ax.set_title('(b) fault response a_py(spalled) - a_py(healthy): impulses (red) '
                         'and their period (green)', fontsize=9)
            ax.set_xlabel('time (ms)', fontsize=8)
            ax.set_ylabel('Δa_py (m/s²)', fontsize=8)
        ax = axes[-1]
        amp = sg.spec[name]
        sel = f <= sg.f_disp_hz
        ax.semilogy(f[sel], np.maximum(amp[sel], 1e-9), lw=0.6)
        for n in range(1, N_SB_MAX + 1):
            ax.axvline(n * mesh, color='tab:green', lw=0.6, alpha=0.6)
        letter = 'b' if name == 'healthy' else 'c'
        if name != 'healthy':
            for fr, a in sg.cases[name].sidebands:
                ax.plot(fr, a * 1.6, 'v', color='tab:red', ms=4)
            ax.set_title(f'({letter}) amplitude spectrum: mesh harmonics n·{mesh:.0f} Hz '
                         f'(green), sidebands n·{mesh:.0f} ± {shaft:.0f} Hz (▼);\nlargest '
                         f'sideband {sg.cases[name].sideband_max:.4f} m/s² at '
                         f'{sg.cases[name].sideband_max_hz:.0f} Hz', fontsize=9)
        else:
            ax.set_title(f'({letter}) amplitude spectrum: mesh harmonics (green);\nlargest '
                         f'other line below {sg.f_disp_hz:.0f} Hz: '
                         f'{sg.healthy_non_mesh_max:.1e} m/s² at '
                         f'{sg.healthy_non_mesh_hz:.0f} Hz'
                         + (f' (on the {sg.beat_grid_hz:g} Hz sampling-beat grid)'
                            if sg.healthy_line_on_beat_grid else ''),
                         fontsize=9)
        ax.set_ylim(1e-5, 2.0)
        ax.set_xlabel('frequency (Hz)', fontsize=8)
        ax.set_ylabel('amplitude (m/s²)', fontsize=8)
        for a in axes:
            a.tick_params(labelsize=7)
        _save(ctx, fig, f'signal_{name}.png')


def fig_sidebands(ctx: Context) -> None:
    """Sideband maxima and ratios against H = 0, ours, paper and two-impulse prediction."""
    plt = _plt()
    sg = ctx.signals
    z = sg.z
    names = ['single', 'H0', 'H1', 'H2']
    ref = sg.cases['H0'].sideband_max
    ours = [sg.cases[n].sideband_max / ref for n in names]
    paper = [math.nan] + [PAPER['sideband_max'][n] / PAPER['sideband_max']['H0']
                          for n in names[1:]]
    g0 = two_impulse_gain(0, z)
    kin = [1.0 / g0] + [two_impulse_gain(h, z) / g0 for h in (0, 1, 2)]
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.6))
    ax = axes[0]
    x = np.arange(len(names))
    ax.bar(x - 0.2, ours, 0.4, label=f'ours (n = 1..{N_SB_MAX})')
    ax.bar(x + 0.2, paper, 0.4, label='paper (Figs. 12b, 15b, 16b)')
    ax.plot(x, kin, 'k_', ms=22, mew=2, label='two equal impulses: 2|cos(π(H+1)/z)|')
    ax.set_xticks(x, names)
    ax.set_ylabel('largest sideband / that of H0')
    ax.set_ylim(0, 1.35)
    ax.set_title('(a) largest n·f_m ± f_s line, relative to H = 0 (units cancel)', fontsize=9)
    ax.legend(fontsize=7, loc='upper right')
    ax = axes[1]
    n = np.arange(1, N_SB_PLOT + 1)
    colors = {'single': 'tab:blue', 'H1': 'tab:green', 'H2': 'tab:red'}
    h0 = np.asarray(sg.cases['H0'].sb_per_n)
    for name, k in zip(('single', 'H1', 'H2'), (kin[0], kin[2], kin[3]), strict=True):
        ax.plot(n, np.asarray(sg.cases[name].sb_per_n) / h0, 'o-', ms=3, color=colors[name],
                label=f'{name} / H0')
        ax.axhline(k, color=colors[name], ls=':', lw=0.9)
    for name in ('H1', 'H2'):
        ax.axhline(PAPER['sideband_max'][name] / PAPER['sideband_max']['H0'],
                   color=colors[name], ls='--', lw=0.9, alpha=0.6)
    ax.set_xlabel('mesh harmonic n')
    ax.set_ylabel('sideband ratio')
    ax.set_ylim(0, 1.1)
    ax.set_title('(b) per mesh harmonic; dotted: two-impulse prediction, dashed: paper',
                 fontsize=9)
    ax.legend(fontsize=7, loc='lower right', ncol=3)
    _save(ctx, fig, 'sidebands.png')


def fig_table2(ctx: Context) -> None:
    """Table 2 as curves over speed, and the simulated a_py at the three speeds (cf. Fig. 17)."""
    plt = _plt()
    t2 = ctx.table2
    rows, noisy = t2.rows, t2.noisy
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 3.4))
    rpm = np.array(SPEEDS_RPM)
    for j, (ax, label) in enumerate(zip(axes, ('RMS', 'kurtosis', 'S_a'), strict=True)):
        series = {'ours, noise-free': [rows[r][j] for r in SPEEDS_RPM],
                  'ours + noise': [noisy[r][j] for r in SPEEDS_RPM],
                  'paper SIM': [PAPER['table2'][r][2 * j] for r in SPEEDS_RPM],
                  'paper EXPM': [PAPER['table2'][r][2 * j + 1] for r in SPEEDS_RPM]}
        if j == 0:  # units differ (~100x): compare the shape, normalised to 1500 rpm
            series = {k: np.asarray(v) / v[0] for k, v in series.items()}
            label = 'RMS / RMS at 1500 rpm'
        for (k, v), st in zip(series.items(), ('o-', 'o--', 's-', '^:'), strict=True):
            ax.plot(rpm, v, st, label=k, color={'o-': 'tab:blue', 'o--': 'tab:cyan',
                                                's-': 'tab:orange', '^:': 'tab:green'}[st])
        ax.set_xlabel('pinion speed (rpm)')
        ax.set_title(label + (' (Eq. 15)' if j == 0 else ' (Eq. 16)' if j == 1 else
                              ' (Eq. 17)'), fontsize=9)
        ax.set_xticks(rpm)
    axes[0].legend(fontsize=7)
    fig.suptitle(f'Table 2, H = 0; "ours + noise": white noise of {t2.noise_std:.0f} m/s² '
                 f'(SNR {t2.snr_kurt_db:.1f} dB at 1500 rpm, matched to the EXPM kurtosis '
                 'there) at every speed', fontsize=9)
    _save(ctx, fig, 'table2.png')

    sig = t2.signals
    fig, axes = plt.subplots(3, 1, figsize=(8.5, 6.5), sharex=True)
    for ax, r in zip(axes, SPEEDS_RPM, strict=True):
        n = int(round(0.08 * FS_HZ))
        y = sig[r][:n]
        ax.plot(np.arange(n) / FS_HZ * 1e3, y, lw=0.4)
        top = float(np.max(np.abs(y)))
        for x_ms in _pitch_times_ms(ctx, 'H0', 0.08, rpm=r):
            ax.plot(x_ms, 1.1 * top, 'v', color='tab:red', ms=4)
        ax.set_ylim(-1.25 * top, 1.25 * top)
        ax.set_title(f'simulated a_py, H = 0, {r:.0f} rpm (cf. Fig. 17, experimental); '
                     f'▼ spalled tooth at the pitch point; kurtosis {rows[r][1]:.2f}',
                     fontsize=9)
        ax.set_ylabel('a_py (m/s²)', fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel('time (ms)')
    _save(ctx, fig, 'speeds.png')


def _record_title(rec: dict[str, Any], key: tuple[str, str]) -> str:
    if key[0] == 'none':
        return 'noise-free'
    return f'{key[0]} noise, SNR {rec.snr_db:.1f} dB (kurtosis {rec.kurtosis:.2f})'


def fig_diagnosis(ctx: Context) -> None:
    """Figs. 19-24 for the noise-free and the main noisy record."""
    plt = _plt()
    dg = ctx.diag
    main, clean = dg.main, dg.clean
    pairs = ((('none', 'noise-free'), clean), (MAIN, main))
    x = main.signal
    t = np.arange(x.shape[0]) / FS_HZ
    v = main.methods['vmd-fk']
    d = v.d
    order = v.order
    alpha = _diag_config('vmd-fk').vmd_alpha
    fig, axes = plt.subplots(len(order) + 1, 1, figsize=(8.5, 1.15 * (len(order) + 1)),
                             sharex=True)
    axes[0].plot(t, x, lw=0.3, color='k')
    axes[0].set_ylabel('signal\n(m/s²)', rotation=0, ha='right', va='center', fontsize=7)
    for row, i in enumerate(order, start=1):
        axes[row].plot(t, d.modes[i], lw=0.3)
        axes[row].set_ylabel(f'IMF{row}, m/s²\n{d.modes_center_hz[i] / 1e3:.1f} kHz',
                             rotation=0, ha='right', va='center', fontsize=7)
    for ax in axes:
        ax.tick_params(labelsize=6)
    axes[0].set_title(f'VMD (K = {d.modes.shape[0]}, alpha = {alpha:g}, tau = 0) of the H = 0 '
                      f'record plus {_record_title(main, MAIN)}\n(cf. Fig. 19); IMFs '
                      'numbered by centre frequency', fontsize=9)
    axes[-1].set_xlabel('time (s)')
    _save(ctx, fig, 'vmd_modes.png')

    fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.4))
    thr = _diag_config('vmd-fk').corr_threshold
    for ax, method in zip(axes, ('vmd-fk', 'emd-fk'), strict=True):
        for off, (key, rec), color in zip((-0.2, 0.2), pairs, ('tab:blue', 'tab:orange'),
                                          strict=True):
            a = rec.methods[method]
            rr = np.asarray(a.d.imf_correlations)[a.order]
            sel = set(a.selected_1based)
            xs = np.arange(1, rr.shape[0] + 1) + off
            ax.bar(xs, rr, 0.4, color=color, label=f'{_record_title(rec, key)}: summed '
                   f'{sorted(sel)}', edgecolor=['k' if i + 1 in sel else color
                                                for i in range(rr.shape[0])], linewidth=1.5)
        ax.axhline(thr, color='k', ls='--', lw=0.8)
        ax.set_xlabel('IMF' + (' (by centre frequency)' if method == 'vmd-fk' else
                               ' (extraction order)'))
        ax.set_ylabel('correlation with the signal')
        ax.set_ylim(0, 1.15)
        ax.set_title(f'{method.upper()}: black edge = IMFs summed, dashed = {thr:g}'
                     + (' (cf. Fig. 20)' if method == 'vmd-fk' else ''), fontsize=9)
        ax.legend(fontsize=6.5, loc='upper right')
    _save(ctx, fig, 'imf_correlations.png')

    span = analysis_span_hz(_sim_config())
    fig, axes = plt.subplots(2, 1, figsize=(8.5, 7.2))
    for ax, (key, rec) in zip(axes, pairs, strict=True):
        dd = rec.methods['vmd-fk'].d
        kg = dd.kurtogram
        min_bw = _diag_config('vmd-fk').fk_min_bandwidth_hz
        min_bw = dd.mesh_hz if min_bw is None else min_bw
        nrow = kg.kurtogram.shape[0]
        im = ax.imshow(kg.kurtogram, aspect='auto', origin='upper', cmap='viridis',
                       extent=(0, FS_HZ / 2e3, nrow - 0.5, -0.5), interpolation='nearest')
        for r_i, bw in enumerate(kg.bandwidths_hz):
            if bw < min_bw:
                ax.axhspan(r_i - 0.5, r_i + 0.5, color='white', alpha=0.55, lw=0)
        ax.axvline(span / 1e3, color='white', ls='--', lw=1.0)
        ax.text(span / 1e3, -0.4, f' span {span / 1e3:.1f} kHz', color='white', fontsize=7,
                va='top')
        r_b = kg.best_row
        c, bw = kg.center_hz / 1e3, kg.bandwidth_hz / 1e3
        ax.add_patch(plt.Rectangle((c - bw / 2, r_b - 0.5), bw, 1.0, fill=False, ec='red',
                                   lw=1.5))
        r_p = int(np.argmin(np.abs(kg.bandwidths_hz - PAPER['fk_bandwidth_hz'])))
        cp, bwp = PAPER['fk_center_hz'] / 1e3, PAPER['fk_bandwidth_hz'] / 1e3
        ax.add_patch(plt.Rectangle((cp - bwp / 2, r_p - 0.5), bwp, 1.0, fill=False,
                                   ec='orange', lw=1.5, ls='--'))
        ax.set_yticks(np.arange(kg.levels.shape[0]))
        ax.set_yticklabels([f'{lv:.1f}' for lv in kg.levels], fontsize=6)
        ax.set_xlabel('frequency (kHz)', fontsize=8)
        ax.set_ylabel('level', fontsize=8)
        ax.set_title(f'VMD reconstruction, {_record_title(rec, key)}: selected (red) '
                     f'{kg.center_hz:.0f} Hz, {kg.bandwidth_hz:.0f} Hz wide, SK '
                     f'{kg.kurtosis:.2f};\npaper (orange, Fig. 21) {PAPER["fk_center_hz"]:.0f} '
                     f'Hz, {PAPER["fk_bandwidth_hz"]:.0f} Hz; pale rows: narrower than '
                     f'{min_bw:.0f} Hz, not allowed', fontsize=8)
        cb = fig.colorbar(im, ax=ax)
        cb.set_label('spectral kurtosis', fontsize=8)
    _save(ctx, fig, 'kurtogram.png')

    fig, axes = plt.subplots(2, 1, figsize=(8.5, 5.8))
    t_rev = 1.0 / d.shaft_hz
    for ax, (key, rec) in zip(axes, pairs, strict=True):
        a = rec.methods['vmd-fk']
        dd = a.d
        i0 = int(round(min(0.1, 0.4 * ctx.diag_duration_s) * FS_HZ))
        n = int(round(2 * t_rev * FS_HZ))
        tt = t[i0:i0 + n] * 1e3
        ax.plot(tt, dd.filtered[i0:i0 + n], lw=0.4, label='band-passed')
        ax.plot(tt, dd.envelope[i0:i0 + n], lw=0.7, color='tab:red', label='envelope')
        top = float(np.max(np.abs(dd.filtered[i0:i0 + n])))
        for x_ms in _pitch_times_ms(ctx, 'H0', float(t[i0 + n - 1])):
            if x_ms >= tt[0]:
                ax.plot(x_ms, 1.1 * top, 'v', color='k', ms=4)
        ax.set_ylim(-1.25 * top, 1.25 * top)
        imp = a.imp
        ax.set_title(f'VMD-FK, {_record_title(rec, key)}: band {dd.band_center_hz:.0f} ± '
                     f'{dd.band_width_hz / 2:.0f} Hz; envelope period {a.env_period_s:.4f} s;'
                     f' impulses per revolution: {imp.kind}'
                     + (f', {imp.impulse_interval_s * 1e3:.2f} ms apart'
                        if imp.kind == 'double' else '') + '\n▼ spalled tooth at the pitch '
                     'point (cf. Fig. 22a)', fontsize=8)
        ax.set_ylabel('m/s²', fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, loc='lower right')
    axes[-1].set_xlabel('time (ms)')
    _save(ctx, fig, 'vmd_fk.png')

    fig, axes = plt.subplots(3, 2, figsize=(11, 7.8))
    for col, (key, rec) in enumerate(pairs):
        for row, method in enumerate(('vmd-fk', 'fk', 'emd-fk')):
            _envelope_panel(axes[row, col], rec.methods[method], d.shaft_hz,
                            f'{method.upper()} (cf. {METHOD_FIG[method]}), '
                            f'{_record_title(rec, key)}')
    _save(ctx, fig, 'envelope_spectra.png')


def _envelope_panel(ax: Any, a: dict[str, Any], shaft_hz: float, title: str) -> None:
    d = a.d
    f, amp = d.spectrum.freqs_hz, d.spectrum.amplitude
    f_max = PAPER['envelope_range_hz']
    sel = (f > 0) & (f <= f_max)
    ax.plot(f[sel], amp[sel], lw=0.7)
    scale = sel & (f >= 0.5 * shaft_hz)  # the DC remainder of the envelope would set the scale
    top = float(amp[scale].max()) if scale.any() else 1.0
    for k in range(1, int(f_max / shaft_hz) + 1):
        found = k in a.found
        ax.axvline(k * shaft_hz, color='tab:red', ls='--', lw=0.6 if found else 0.4,
                   alpha=0.9 if found else 0.15)
        if found:
            ax.plot(k * shaft_hz, 1.08 * top, 'v', color='tab:red', ms=4)
    ax.set_ylim(0, 1.18 * top)
    ax.set_title(f'{title}\nband {d.band_center_hz:.0f} / {d.band_width_hz:.0f} Hz; '
                 f'▼ pinion harmonics >= {_diag_config(d.method).min_line_snr:g}x floor: '
                 f'{len(a.found)}; detected: {"yes" if d.fault_detected else "no"}'
                 + (f', H = {d.h_estimate}' if d.h_estimate is not None else ''), fontsize=7.5)
    ax.set_xlabel('frequency (Hz)', fontsize=7)
    ax.set_ylabel('envelope (m/s²)', fontsize=7)
    ax.tick_params(labelsize=6.5)
