"""Write a model-gap result: ``report.md``, ``report.json`` and PNG plots in one directory."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gear_model_gap.workflow import GapResult

__all__ = ['write_report']

_VIEWS = ('line', 'bandmean', 'bandmed', 'sb', 'am', 'pm', 'env', 'stat')


def _plots(result: GapResult, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    names = []
    m = result.measured
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.semilogy(m.freq_hz, m.psd / m.psd.max(), lw=0.7, color='k', label='measured')
    for i, f in enumerate(result.stage_features):
        label = 'model' if i == 0 else f'+ {result.steps[i - 1].effect}'
        ax.semilogy(f.freq_hz, f.psd / f.psd.max(), lw=0.6, alpha=0.8, label=label)
    ax.set_xlabel('frequency, Hz')
    ax.set_ylabel('PSD re its maximum')
    ax.set_title('Spectra: measured and the model after each step')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / 'spectra.png', dpi=110)
    plt.close(fig)
    names.append('spectra.png')

    fig, axes = plt.subplots(len(_VIEWS), 1, figsize=(9, 11))
    for ax, view in zip(axes, _VIEWS, strict=True):
        idx = [i for i, n in enumerate(m.names) if n.split('_')[0] == view]
        ax.bar(np.arange(len(idx)) - 0.2, result.z_initial[idx], width=0.4, label='before')
        ax.bar(np.arange(len(idx)) + 0.2, result.z_final[idx], width=0.4, label='after')
        ax.axhline(3, color='grey', lw=0.5)
        ax.axhline(-3, color='grey', lw=0.5)
        ax.set_ylabel(view, fontsize=8)
        ax.set_xticks(np.arange(len(idx)))
        ax.set_xticklabels([m.names[i].split('_', 1)[-1] for i in idx], fontsize=6)
    axes[0].legend(fontsize=8)
    axes[0].set_title('z = (model - measured) / noise, per view, before and after the steps')
    fig.tight_layout()
    fig.savefig(out / 'views.png', dpi=100)
    plt.close(fig)
    names.append('views.png')

    fig, ax = plt.subplots(figsize=(6, 3.5))
    gaps = [result.gap_initial] + [s.gap_after for s in result.steps]
    labels = ['model'] + [f'+ {s.effect}' for s in result.steps]
    ax.plot(range(len(gaps)), np.maximum(gaps, 1e-3), 'o-')
    ax.set_xticks(range(len(gaps)))
    ax.set_xticklabels(labels, rotation=20, fontsize=8)
    ax.set_yscale('log')
    ax.axhline(1.0, color='grey', lw=0.5)
    ax.set_ylabel('gap (1 = noise of the features)')
    ax.set_title('Gap per step')
    fig.tight_layout()
    fig.savefig(out / 'gap.png', dpi=110)
    plt.close(fig)
    names.append('gap.png')
    return names


def write_report(result: GapResult, out_dir: str | Path, *, title: str = '') -> Path:
    """Write ``report.md``, ``report.json``, ``spectra.png``, ``views.png``, ``gap.png``.

    Returns the path of ``report.md``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    obj = result.to_dict()
    (out / 'report.json').write_text(json.dumps(obj, indent=1) + '\n', encoding='utf-8')
    pngs = _plots(result, out)
    lines = [f'# Model gap{": " + title if title else ""}', '',
             f'**Verdict:** {result.verdict}', '',
             f'Gap {result.gap_text()} (sqrt of the mean squared z over the compared '
             'features; z = model minus measured in units of the noise of the features; '
             'about 1 = at the noise).', '',
             '## Steps', '']
    if result.steps:
        lines += ['| # | effect | fitted values (+- 1 sigma) | gap before -> after | '
                  'BIC decrease |', '|---|---|---|---|---|']
        for i, s in enumerate(result.steps, 1):
            vals = ', '.join(f'{k} = {v:.4g} +- {s.uncertainty.get(k, float("nan")):.2g}'
                             for k, v in s.params.items()) or '-'
            name = s.effect + (f' ({s.variant})' if s.variant else '')
            gaps = f'{s.gap_before:.2f} -> {s.gap_after:.2f}'
            if s.gap_fitted is not None:
                gaps = (f'{s.gap_before:.2f} -> {s.gap_fitted:.2f}, with '
                        f'{", ".join(s.refitted) or "it"} refitted {s.gap_after:.2f}')
            lines.append(f'| {i} | {name} | {vals} | {gaps} | {s.score:.1f} |')
        lines += ['', 'The fitted values are those of the final model (a later step refits '
                  'the earlier effects with it); the gaps are those after each step.']
    elif result.features_compared == 0:
        lines.append('No feature could be compared, so no effect was fitted.')
    else:
        lines.append('No effect of the library lowers the BIC by more than the evidence '
                     'threshold.')
    lines += ['', '## Unexplained residual', '']
    if result.unexplained:
        lines += ['| feature | z | where | sense |', '|---|---|---|---|']
        for u in result.unexplained[:20]:
            lines.append(f'| {u["feature"]} | {float(u["z"]):.1f} | {u["where"]} | '
                         f'{u["sense"]} |')
        if result.revolution:
            r = result.revolution
            lines += ['', f'Largest envelope excess over the model at pinion angle '
                          f'{r["angle_deg_from"]:.0f}-{r["angle_deg_to"]:.0f} deg (profiles '
                          'aligned by circular correlation).']
    else:
        lines.append(f'None (every feature within 3 noise units); '
                     f'{result.simulations} simulations.')
    lines += ['', '## Model', ''] + [f'- {s}' for s in result.sources]
    lines += ['', '## Plots', ''] + [f'![{p}]({p})' for p in pngs]
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path
