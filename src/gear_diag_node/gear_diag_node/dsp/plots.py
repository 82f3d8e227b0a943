"""PNG figures of one diagnosis (matplotlib, Agg backend): the paper's Figs. 19-22."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gear_diag_node.dsp.result import Diagnosis

__all__ = ['write_plots']


def _figure(rows: int = 1, height: float = 3.2):  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt.subplots(rows, 1, figsize=(8.0, height * rows), squeeze=False)


def write_plots(d: Diagnosis, out_dir: str | Path, *, signal: np.ndarray | None = None,
                corr_threshold: float = 0.6, prefix: str = '') -> list[Path]:
    """Write the figures of ``d`` as PNG files into ``out_dir``.

    Files: ``vmd_modes.png`` and ``imf_correlations.png`` (decomposition methods only),
    ``kurtogram.png``, ``filtered_signal.png``, ``envelope_spectrum.png`` (matched family
    marked) and ``synchronous_envelope.png`` (when an impulse analysis was made).

    Returns
    -------
    list of pathlib.Path
        The files written.

    """
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    fs = d.fs_hz
    t = np.arange(d.n_samples) / fs

    def save(fig, name: str) -> None:  # type: ignore[no-untyped-def]
        path = out / f'{prefix}{name}.png'
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    if d.modes is not None:
        k = d.modes.shape[0]
        fig, axes = _figure(k + (signal is not None), height=1.1)
        rows = [] if signal is None else [('signal', signal)]
        rows += [(f'IMF{i + 1}', m) for i, m in enumerate(d.modes)]
        for ax, (label, y) in zip(axes[:, 0], rows, strict=True):
            ax.plot(t, y, lw=0.4)
            ax.set_ylabel(label, rotation=0, ha='right', fontsize=8)
            ax.tick_params(labelsize=7)
        axes[-1, 0].set_xlabel('time (s)')
        title = 'VMD modes' if d.method == 'vmd-fk' else 'EMD intrinsic mode functions'
        axes[0, 0].set_title(title)
        save(fig, 'vmd_modes' if d.method == 'vmd-fk' else 'emd_modes')

        fig, axes = _figure()
        ax = axes[0, 0]
        r = np.asarray(d.imf_correlations)
        colors = ['tab:red' if i in d.selected_imfs else 'tab:gray' for i in range(r.shape[0])]
        ax.bar(np.arange(1, r.shape[0] + 1), r, color=colors)
        ax.axhline(corr_threshold, color='k', ls='--', lw=0.8, label=f'{corr_threshold:g}')
        ax.legend(fontsize=7)
        ax.set_xlabel('IMF')
        ax.set_ylabel('correlation with signal')
        ax.set_title('IMF correlations (red: summed into the reconstructed signal)')
        save(fig, 'imf_correlations')

    kg = d.kurtogram
    if kg is not None:
        fig, axes = _figure(height=4.0)
        ax = axes[0, 0]
        im = ax.imshow(kg.kurtogram, aspect='auto', origin='upper', cmap='viridis',
                       extent=(0, fs / 2, kg.kurtogram.shape[0] - 0.5, -0.5))
        ax.set_yticks(np.arange(kg.levels.shape[0]))
        ax.set_yticklabels([f'{lv:.1f}' for lv in kg.levels], fontsize=7)
        ax.set_xlabel('frequency (Hz)')
        ax.set_ylabel('level k')
        ax.set_title(f'Fast Kurtogram: K_max = {kg.kurtosis:.2f} at level {kg.best_level:.1f}, '
                     f'Bw = {kg.bandwidth_hz:.0f} Hz, fc = {kg.center_hz:.0f} Hz')
        fig.colorbar(im, ax=ax)
        save(fig, 'kurtogram')

    if d.filtered is not None:
        fig, axes = _figure()
        ax = axes[0, 0]
        ax.plot(t, d.filtered, lw=0.4, label='band-passed')
        if d.envelope is not None:
            ax.plot(t, d.envelope, lw=0.6, color='tab:red', label='envelope')
        ax.set_xlabel('time (s)')
        ax.set_ylabel('acceleration (m/s²)')
        ax.set_title(f'Filtered signal ({d.band_center_hz:.0f} ± {d.band_width_hz / 2:.0f} Hz)')
        ax.legend(fontsize=7, loc='upper right')
        save(fig, 'filtered_signal')

    if d.spectrum is not None:
        fig, axes = _figure()
        ax = axes[0, 0]
        f, a = d.spectrum.freqs_hz, d.spectrum.amplitude
        f_max = min(500.0 if d.shaft_hz < 40 else 12.0 * d.shaft_hz, f[-1])
        sel = f <= f_max
        ax.plot(f[sel], a[sel], lw=0.7)
        if d.fault_detected and d.fault_frequency_hz:
            for k in range(1, int(f_max / d.fault_frequency_hz) + 1):
                ax.axvline(k * d.fault_frequency_hz, color='tab:red', ls='--', lw=0.6,
                           alpha=0.8 if k in d.lines_found else 0.3)
            ax.set_title(f'Envelope spectrum: {d.fault_family} family, '
                         f'{d.fault_frequency_hz:.2f} Hz (lines {list(d.lines_found)})')
        else:
            ax.set_title('Envelope spectrum: no fault family matched')
        ax.set_xlabel('frequency (Hz)')
        ax.set_ylabel('amplitude (m/s²)')
        save(fig, 'envelope_spectrum')

    imp = d.impulses
    if imp is not None:
        fig, axes = _figure()
        ax = axes[0, 0]
        tp = np.arange(imp.residual.shape[0]) * imp.period_s / imp.residual.shape[0]
        ax.plot(tp * 1e3, imp.residual, lw=0.8)
        for tt in imp.peak_times_s:
            ax.axvline(tt * 1e3, color='tab:red', ls='--', lw=0.7)
        h = '' if imp.h_estimate is None else f', H = {imp.h_estimate}'
        ax.set_title(f'Synchronous envelope over {imp.n_revolutions} revolutions: '
                     f'{imp.kind}{h}')
        ax.set_xlabel('time in revolution (ms)')
        ax.set_ylabel('envelope residual')
        save(fig, 'synchronous_envelope')
    return written
