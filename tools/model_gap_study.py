"""Study of the model-gap workflow on records with hidden effects -> docs/model_gap_study.md.

Every case: a base rig (Table 1 pair at 1500, 3000 or 4500 rpm, healthy or with a spall on
tooth 0 that the model knows), a measurement noise the model also knows (none, 1 % or 5 % of
the RMS, another seed), a 2.2 s record, and
hidden in it nothing (negative control), one effect, two effects, or a cause outside the
library. The hidden effects are made by ``tools/model_gap_hidden.py``, written from the
physical definitions independently of the effect code the workflow fits.

Usage::

    python tools/model_gap_study.py                 # 210 cases -> docs/model_gap_study.md
    python tools/model_gap_study.py --quick 12 --out /tmp/study   # a smoke run
    python tools/model_gap_study.py --outside 30 --seed 99 --out /tmp/outside  # a fresh draw
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import model_gap_hidden as hidden  # noqa: E402

from gear_model_gap.effects import EFFECT_IDS  # noqa: E402
from gear_model_gap.features import IMPULSIVE_CONTENT, NONSYNCHRONOUS_LINE  # noqa: E402
from gear_model_gap.rig import RigModel  # noqa: E402
from gear_model_gap.workflow import run_model_gap  # noqa: E402
from gear_sim_node.model import SimConfig, simulate  # noqa: E402

FS = 65536.0
DATA_S = 2.2
RPMS = (1500.0, 3000.0, 4500.0)
NOISE_REL = (0.0, 0.01, 0.05)
OUTSIDE = ('bearing_defect', 'interference_line')
#: What the verdict says of each cause outside the library when it is reported as what it is.
OUTSIDE_REPORT = {'bearing_defect': IMPULSIVE_CONTENT, 'interference_line': NONSYNCHRONOUS_LINE}


@dataclass
class Case:
    """One study case: what is hidden and with which parameters."""

    index: int
    kind: str  # negative | single | pair | outside
    rpm: float
    spalled: bool
    noise_rel: float
    hidden: list[str]
    params: dict[str, dict[str, float | str]] = field(default_factory=dict)
    seed: int = 0


def _draw_params(effect: str, rng: np.random.Generator, base: SimConfig
                 ) -> dict[str, float | str]:
    fm = base.mesh_hz
    if effect == 'transfer_path':
        return {'natural_hz': float(np.exp(rng.uniform(math.log(2 * fm), math.log(0.4 * FS)))),
                'damping': float(rng.uniform(0.02, 0.1)), 'gain': float(rng.uniform(2, 10))}
    if effect == 'noise_floor':
        return {'snr_db': float(rng.uniform(0, 20)),
                'colour': str(rng.choice(['white', 'pink', 'red']))}
    if effect == 'eccentricity':
        return {'shaft': str(rng.choice(['pinion', 'gear'])),
                'depth': float(rng.uniform(0.1, 0.5)), 'phase_rad': float(rng.uniform(-3, 3)),
                'pm_index': float(rng.uniform(0.0, 0.2))}
    if effect == 'speed_fluctuation':
        return {'freq_hz': float(np.exp(rng.uniform(math.log(0.5), math.log(10.0)))),
                'depth': float(np.exp(rng.uniform(math.log(0.003), math.log(0.03)))),
                'phase_rad': float(rng.uniform(-3, 3))}
    if effect == 'transmission_error':
        a1 = base.pair.te_amplitude_m
        scale = float(rng.choice([rng.uniform(0.3, 0.6), rng.uniform(1.7, 3.0)]))
        return {'te_scale': scale, 'te_2x_m': float(rng.uniform(0.2, 1.0) * a1),
                'te_3x_m': float(rng.uniform(0.1, 0.6) * a1)}
    if effect == 'extra_spall':
        free = [t for t in range(1, base.pair.pinion.teeth) if t not in base.spalled_teeth]
        return {'tooth': float(rng.choice(free)), 'radius_m': float(rng.uniform(0.5e-3, 1.5e-3))}
    if effect == 'bearing_stiffness':
        return {'scale': float(rng.choice([rng.uniform(0.1, 0.3), rng.uniform(3.0, 10.0)]))}
    if effect == 'mesh_damping':
        return {'damping_ratio': float(rng.choice([rng.uniform(0.02, 0.035),
                                                   rng.uniform(0.14, 0.25)]))}
    if effect == 'bearing_defect':
        return {'order': float(rng.uniform(3.1, 5.3)), 'level': float(rng.uniform(0.3, 1.0))}
    if effect == 'interference_line':
        return {'freq_hz': float(rng.uniform(0.3, 0.9) * fm), 'level': float(rng.uniform(0.1,
                                                                                         0.5))}
    raise KeyError(effect)


DYNAMIC = ('transmission_error', 'extra_spall', 'bearing_stiffness', 'mesh_damping')


def make_cases(n_single: int, n_pair: int, n_negative: int, n_outside: int, seed: int
               ) -> list[Case]:
    """Draw the study cases (reproducible from ``seed``)."""
    rng = np.random.default_rng(seed)
    cases: list[Case] = []

    def base_draw() -> tuple[float, bool, float]:
        return (float(rng.choice(RPMS)), bool(rng.integers(2)), float(rng.choice(NOISE_REL)))

    for i in range(n_single):
        effect = EFFECT_IDS[i % len(EFFECT_IDS)]
        cases.append(Case(len(cases), 'single', *base_draw(), [effect]))
    for _ in range(n_pair):
        pair = sorted(rng.choice(len(EFFECT_IDS), size=2, replace=False))
        names = [EFFECT_IDS[j] for j in pair]
        # At most one model change per pair (each is a separate simulation).
        if sum(n in DYNAMIC for n in names) == 2:
            names[1] = str(rng.choice(['transfer_path', 'noise_floor', 'eccentricity',
                                       'speed_fluctuation']))
            if names[1] == names[0]:  # pragma: no cover - names[0] is dynamic
                names[1] = 'noise_floor'
        cases.append(Case(len(cases), 'pair', *base_draw(), names))
    for _ in range(n_negative):
        cases.append(Case(len(cases), 'negative', *base_draw(), []))
    for i in range(n_outside):
        cases.append(Case(len(cases), 'outside', *base_draw(), [OUTSIDE[i % 2]]))
    for c in cases:
        c.seed = int(rng.integers(1 << 30)) + 2
        base = _base_config(c)
        c.params = {h: _draw_params(h, rng, base) for h in c.hidden}
    return cases


def _base_config(case: Case, noise_std: float = 0.0) -> SimConfig:
    return SimConfig(rpm=case.rpm, fs_hz=FS, spalled_teeth=(0,) if case.spalled else (),
                     duration_s=DATA_S, seed=case.seed, noise_std_ms2=noise_std)


def make_record(case: Case, rms_cache: dict[tuple, float]) -> tuple[np.ndarray, SimConfig]:
    """The "measured" record of a case and the model configuration the workflow gets."""
    key = (case.rpm, case.spalled)
    if key not in rms_cache:
        rms_cache[key] = float(np.std(simulate(_base_config(case)).a_py))
    noise_std = case.noise_rel * rms_cache[key]
    # The measurement noise the model knows: the simulator's own sensor noise, another seed.
    base = _base_config(case, noise_std)
    rng = np.random.default_rng(case.seed)
    changes: dict[str, object] = {}
    for h, p in case.params.items():
        if h == 'transmission_error':
            changes['pair.te_amplitude_m'] = base.pair.te_amplitude_m * p['te_scale']
            changes['extensions.te_harmonics_m'] = (p['te_2x_m'], p['te_3x_m'])
        elif h == 'extra_spall':
            changes['spalled_teeth'] = (*base.spalled_teeth, int(p['tooth']))
            if not base.spalled_teeth:
                changes['spall'] = base.spall.__class__(radius_m=p['radius_m'])
        elif h == 'bearing_stiffness':
            changes['bearing_scale'] = p['scale']
        elif h == 'mesh_damping':
            changes['pair.mesh_damping_ratio'] = p['damping_ratio']
    x = hidden.simulate_changed(base, **changes) if changes else simulate(base).a_py
    fm = base.mesh_hz
    for h in ('speed_fluctuation', 'eccentricity', 'transfer_path', 'bearing_defect',
              'interference_line'):
        if h not in case.params:
            continue
        p = case.params[h]
        if h == 'speed_fluctuation':
            x = hidden.speed_variation(x, FS, p['freq_hz'], p['depth'], p['phase_rad'])
        elif h == 'eccentricity':
            shaft = base.shaft_hz if p['shaft'] == 'pinion' else base.shaft_hz / 1.5
            x = hidden.eccentric_wheel(x, FS, shaft, fm, p['depth'], p['phase_rad'],
                                       p['pm_index'])
        elif h == 'transfer_path':
            x = hidden.structural_mode(x, FS, p['natural_hz'], p['damping'], p['gain'])
        elif h == 'bearing_defect':
            x = hidden.bearing_defect(x, FS, rng, base.shaft_hz, p['order'], p['level'])
        elif h == 'interference_line':
            x = hidden.interference_lines(x, FS, p['freq_hz'], p['level'])
    if 'noise_floor' in case.params:
        p = case.params['noise_floor']
        x = hidden.measurement_noise(x, rng, p['snr_db'], str(p['colour']))
    model = base.replace(noise_std_ms2=noise_std, seed=1)
    return x, model


def run(cases: list[Case], progress) -> list[dict]:
    """Run the workflow on every case; one result dict per case."""
    caches: dict[tuple, dict] = defaultdict(dict)
    rms_cache: dict[tuple, float] = {}
    out = []
    for c in cases:
        t0 = time.perf_counter()
        x, model = make_record(c, rms_cache)
        rig = RigModel(config=model, sources=('study',))
        res = run_model_gap(x, FS, rig, sim_cache=caches[(c.rpm, c.spalled, c.noise_rel)])
        row = {'index': c.index, 'kind': c.kind, 'rpm': c.rpm, 'spalled': c.spalled,
               'noise_rel': c.noise_rel, 'hidden': c.hidden, 'params': c.params,
               'found': list(res.found),
               'variants': [s.variant for s in res.steps],
               'gaps': [s.gap_after for s in res.steps],
               'gap_initial': res.gap_initial, 'gap_final': res.gap_final,
               'unexplained': len(res.unexplained), 'verdict': res.verdict,
               'seconds': time.perf_counter() - t0}
        out.append(row)
        progress(row)
    return out


def summarise(rows: list[dict]) -> dict[str, object]:
    """Success rates and the confusion matrix (hidden effect -> first effect named)."""
    single = [r for r in rows if r['kind'] == 'single']
    pair = [r for r in rows if r['kind'] == 'pair']
    neg = [r for r in rows if r['kind'] == 'negative']
    outside = [r for r in rows if r['kind'] == 'outside']
    first_ok = [bool(r['found']) and r['found'][0] == r['hidden'][0] for r in single]
    ecc = [r for r in single if r['hidden'][0] == 'eccentricity' and r['found']
           and r['found'][0] == 'eccentricity']
    shaft_ok = sum(r['variants'][0] == r['params']['eccentricity']['shaft'] for r in ecc)
    both_ok = [set(r['hidden']) <= set(r['found']) for r in pair]
    found_rows = [r for r in rows if r['found']]
    gap_ok = [r['gap_final'] < r['gap_initial'] / 3.0 for r in found_rows]
    labels = [*EFFECT_IDS, '(none)']
    confusion: dict[str, Counter] = {e: Counter() for e in EFFECT_IDS}
    for r in single:
        confusion[r['hidden'][0]][r['found'][0] if r['found'] else '(none)'] += 1
    per_effect = {e: (sum(1 for r in single if r['hidden'][0] == e and r['found']
                          and r['found'][0] == e),
                      sum(1 for r in single if r['hidden'][0] == e)) for e in EFFECT_IDS}
    return {
        'cases': len(rows),
        'single_first_right': (sum(first_ok), len(single)),
        'eccentricity_shaft_right': (shaft_ok, len(ecc)),
        'pair_both_named': (sum(both_ok), len(pair)),
        'negative_nothing_named': (sum(not r['found'] for r in neg), len(neg)),
        'outside_nothing_named': (sum(not r['found'] for r in outside), len(outside)),
        'outside_unexplained_reported': (sum(r['unexplained'] > 0 for r in outside),
                                         len(outside)),
        'gap_closed_3x_when_found': (sum(gap_ok), len(found_rows)),
        'labels': labels,
        'confusion': {e: [confusion[e][lab] for lab in labels] for e in EFFECT_IDS},
        'per_effect': per_effect,
        'outside_named': dict(Counter(n for r in outside for n in r['found'])),
        'outside_nothing_named_by_cause': {
            cause: (sum(not r['found'] for r in outside if r['hidden'] == [cause]),
                    sum(r['hidden'] == [cause] for r in outside)) for cause in OUTSIDE},
        'outside_reported_as_its_kind': {
            cause: (sum(OUTSIDE_REPORT[cause] in r['verdict'] for r in outside
                        if r['hidden'] == [cause]),
                    sum(r['hidden'] == [cause] for r in outside)) for cause in OUTSIDE},
        'negative_named': dict(Counter(n for r in neg for n in r['found'])),
        'seconds': sum(r['seconds'] for r in rows),
    }


def _pct(pair: tuple[int, int]) -> str:
    k, n = pair
    return f'{k}/{n} ({100.0 * k / n:.0f} %)' if n else '0/0'


def write_page(path: Path, summary: dict[str, object], rows: list[dict], command: str,
               raw: str = 'docs/model_gap/study.json') -> None:
    """The study page: targets, rates, confusion matrix, failures."""
    s = summary
    lines = [
        '# Model-gap study: hidden effects in simulated records',
        '',
        f'Generated by `{command}` ({s["cases"]} cases, {s["seconds"] / 60:.1f} min on one '
        'core). Hidden effects come from `tools/model_gap_hidden.py`, written from the '
        'physical definitions and independent of `gear_model_gap.effects` (other '
        'parametrisation and numerics: a time-domain SDOF mode, pink/red noise, AM plus PM '
        'eccentricity, a time warp read through an FFT-upsampled record by a quintic '
        'spline, with speed-squared amplitude). Each case: Table 1 pair at 1500/3000/4500 '
        'rpm, healthy or with a spall on tooth 0 known to the model, measurement noise '
        'known to the model (0, 1 % or 5 % of the RMS; another seed), a 2.2 s record (the '
        'model is simulated as long, with its own noise seed). '
        f'Raw results: `{raw}`.',
        '',
        '| target | result | target met |',
        '|---|---|---|',
    ]

    def met(pair: tuple[int, int], frac: float) -> str:
        k, n = pair
        return 'yes' if n and k / n >= frac else 'NO'

    targets = [('right effect named first, single effects (>= 90 %)', 'single_first_right',
                0.9),
               ('both named, pairs (>= 75 %)', 'pair_both_named', 0.75),
               ('nothing named, negative controls (all)', 'negative_nothing_named', 1.0),
               ('gap_final < gap_initial / 3 whenever an effect was named (all)',
                'gap_closed_3x_when_found', 1.0),
               ('nothing named, causes outside the library (all)', 'outside_nothing_named',
                1.0)]
    lines += [f'| {text} | {_pct(s[key])} | {met(s[key], frac)} |'
              for text, key, frac in targets if s[key][1]]  # kinds this draw has
    lines += [
        '',
        f'Eccentricity on the right shaft (of those named eccentricity first): '
        f'{_pct(s["eccentricity_shaft_right"])}. Causes outside the library: nothing named in '
        f'{_pct(s["outside_nothing_named"])} ('
        + ', '.join(f'{cause.replace("_", " ")} {_pct(v)}'
                    for cause, v in s['outside_nothing_named_by_cause'].items())
        + '), unexplained residual reported in '
        f'{_pct(s["outside_unexplained_reported"])}, as what it is ('
        + ', '.join(f'{cause.replace("_", " ")}: "{OUTSIDE_REPORT[cause]}" '
                    f'{_pct(tuple(v))}'
                    for cause, v in s.get('outside_reported_as_its_kind', {}).items())
        + '); named instead: '
        f'{s["outside_named"] or "nothing"}. Negative controls named: '
        f'{s["negative_named"] or "nothing"}.',
        '',
    ]
    if s['single_first_right'][1]:
        lines += ['## Confusion matrix (single effects: hidden -> first named)', '',
                  '| hidden \\ named | ' + ' | '.join(s['labels']) + ' | right |',
                  '|---|' + '---|' * (len(s['labels']) + 1)]
        for e, counts in s['confusion'].items():
            k, n = s['per_effect'][e]
            lines.append(f'| {e} | ' + ' | '.join(str(c) for c in counts) + f' | {k}/{n} |')
        lines.append('')
    lines += ['## Cases that missed', '',
              '| # | kind | rpm | spall | noise | hidden | named | gap before -> after |',
              '|---|---|---|---|---|---|---|---|']
    for r in rows:
        if r['kind'] == 'single':
            ok = bool(r['found']) and r['found'][0] == r['hidden'][0]
        elif r['kind'] == 'pair':
            ok = set(r['hidden']) <= set(r['found'])
        else:
            ok = not r['found']
        if not ok:
            lines.append(f'| {r["index"]} | {r["kind"]} | {r["rpm"]:.0f} | '
                         f'{"yes" if r["spalled"] else "no"} | {r["noise_rel"]:g} | '
                         f'{", ".join(r["hidden"]) or "-"} | {", ".join(r["found"]) or "-"} | '
                         f'{r["gap_initial"]:.2f} -> {r["gap_final"]:.2f} |')
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')


def main(argv: list[str] | None = None) -> int:
    """Run the study (``--quick N``: N cases spread over the kinds, to ``--out``)."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--quick', type=int, default=0, help='run only N cases (a smoke test)')
    ap.add_argument('--out', default=None, help='directory for the page and JSON')
    ap.add_argument('--seed', type=int, default=2026)
    ap.add_argument('--outside', type=int, default=0,
                    help='run only N cases outside the library (a fresh draw with --seed; '
                         'needs --out)')
    args = ap.parse_args(argv)
    if args.outside and not args.out:
        ap.error('--outside needs --out (the default page is the 210-case study)')
    if args.outside:
        cases = make_cases(0, 0, 0, int(args.outside), args.seed)
    elif args.quick:
        q = max(int(args.quick), 4)
        cases = make_cases(q // 2, q // 4, max(q // 8, 1), max(q - q // 2 - q // 4 - q // 8, 1),
                           args.seed)
    else:
        cases = make_cases(120, 40, 30, 20, args.seed)
    root = Path(__file__).resolve().parents[1]
    out = Path(args.out) if args.out else root / 'docs'

    def progress(row: dict) -> None:
        print(f'[{row["index"] + 1}/{len(cases)}] {row["kind"]:8s} hidden={row["hidden"]} '
              f'found={row["found"]} gap {row["gap_initial"]:.2f} -> {row["gap_final"]:.2f} '
              f'({row["seconds"]:.1f} s)', file=sys.stderr, flush=True)

    rows = run(cases, progress)
    summary = summarise(rows)
    (out / 'model_gap').mkdir(parents=True, exist_ok=True)
    (out / 'model_gap' / 'study.json').write_text(
        json.dumps({'summary': summary, 'cases': rows}, indent=1, default=str) + '\n',
        encoding='utf-8')
    command = 'python tools/model_gap_study.py' + (
        f' --outside {args.outside} --seed {args.seed}' if args.outside
        else f' --quick {args.quick}' if args.quick else '')
    raw = out / 'model_gap' / 'study.json'
    write_page(out / 'model_gap_study.md', summary, rows, command,
               str(raw.relative_to(root)) if raw.is_relative_to(root) else str(raw))
    print(json.dumps({k: v for k, v in summary.items() if k not in ('confusion', 'labels')},
                     default=str))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
