"""Accuracy of the synchronous averages over many revolutions: SNR x integration time.

Test matrix (per dataset): 5 gear states (healthy, single spall, double spall H = 0, 1, 2)
x 3 pinion speeds (1500, 3000, 4500 rpm) x SNR levels x noise seeds. Each (state, speed) is
computed once, noise-free, 60 s long; white Gaussian noise of ``rms(clean) / 10**(SNR/20)``
is added per realisation, and the record is streamed through
:class:`gear_diag_node.dsp.tsa.SynchronousIntegrator` with the node's settings (1 s windows,
each sample averaged once), the integrated result being read after 1, 5, 10, 30 and 60 s.
Healthy records are streamed at the node's 0.25 s hop and decided after every window, as
diag_node decides, to count false alarms per hour (rising edges of the decision); faulty ones
at a 0.9 s hop (the same samples averaged, fewer band-pass passes).

Datasets:

* ``sim``: :func:`gear_sim_node.model.simulate` (spalled pinion teeth 3 and 3 + H + 1);
* ``synthetic``: ``tests/gear_diag_node/gear_signals.py`` (mesh harmonics with 25 Hz AM,
  resonance impulses at 5 kHz locked to the shaft angle);
* ``jitter``: the same with every impulse shifted by N(0, 0.2 ms), more than the resonance's
  period, so that only the average of the squared envelope keeps them.

``python tools/accuracy_study.py --integrated [--quick]`` runs it; it writes
``docs/accuracy/integrated_<dataset>.csv``, ``docs/accuracy/integrated_*.png`` and the
generated section of ``docs/accuracy.md``. :func:`section5_integrated` is the paper page's
entry point (the kurtosis-matched noise level of Section 5).
"""

from __future__ import annotations

import csv
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
# The per-window study's cases and statistics, shared (one definition of each).
from accuracy_study import DOCS, FS, OUT, REPO, RPMS, STATES, TRUE_H, wilson  # noqa: E402

DURATIONS_S = (1.0, 5.0, 10.0, 30.0, 60.0)
SNRS_DB = (-20.0, -15.0, -10.0, -5.0, 0.0, 10.0, 30.0)
WINDOW_S, HOP_S, FAST_HOP_S = 1.0, 0.25, 0.9
BEGIN = '<!-- BEGIN GENERATED: tools/accuracy_study.py --integrated -->'
END = '<!-- END GENERATED INTEGRATED -->'


def clean_sim(state: str, rpm: float, duration_s: float) -> np.ndarray:
    """Noise-free simulator output."""
    from gear_sim_node.model import SimConfig, simulate

    cfg = SimConfig(rpm=rpm, spalled_teeth=STATES[state], duration_s=duration_s, fs_hz=FS)
    return np.asarray(simulate(cfg).a_py, dtype=np.float64)


def _gear_signal() -> Callable[..., np.ndarray]:
    sys.path.insert(0, str(REPO / 'tests' / 'gear_diag_node'))
    from gear_signals import gear_signal

    return gear_signal


def clean_synthetic(state: str, rpm: float, duration_s: float) -> np.ndarray:
    """Noise-free synthetic gear signal, impulses locked to the angle."""
    return _gear_signal()(fs_hz=FS, rpm=rpm, spalled=STATES[state], noise_std=0.0, seed=99,
                          duration_s=duration_s)


def clean_jitter(state: str, rpm: float, duration_s: float) -> np.ndarray:
    """Synthetic gear signal whose impulses jitter by N(0, 0.2 ms) from turn to turn."""
    return _gear_signal()(fs_hz=FS, rpm=rpm, spalled=STATES[state], noise_std=0.0, seed=99,
                          duration_s=duration_s, jitter_s=2e-4)


DATASETS: dict[str, Callable[[str, float, float], np.ndarray]] = {
    'sim': clean_sim, 'synthetic': clean_synthetic, 'jitter': clean_jitter}


@dataclass(frozen=True)
class Outcome:
    """The integrated result of one realisation read after ``duration_s``."""

    dataset: str
    state: str
    rpm: float
    snr_db: float
    seed: int
    duration_s: float
    detected: bool
    faulty_shaft: str
    kind: str
    h_estimate: int
    revolutions: int
    score: float
    method: str


@dataclass(frozen=True)
class HealthyRun:
    """Every-window decisions on one healthy realisation."""

    dataset: str
    rpm: float
    snr_db: float
    seed: int
    duration_s: float
    decisions: int
    alarm_windows: int
    alarm_events: int


def stream(x: np.ndarray, shaft_hz: float, checkpoints_s: Sequence[float], *,
           every_window: bool = False, hop_s: float = HOP_S
           ) -> tuple[dict[float, object], int, int, int]:
    """Feed ``x`` window by window; results at the checkpoints (and per-window alarms)."""
    from gear_diag_node.dsp.tsa import SynchronousIntegrator

    integ = SynchronousIntegrator(FS)
    win, hop = int(WINDOW_S * FS), int(hop_s * FS)
    results: dict[float, object] = {}
    due = sorted(checkpoints_s)
    decisions = alarm_windows = events = 0
    alarmed = False
    for start in range(0, x.size - win + 1, hop):
        end_s = (start + win) / FS
        want = bool(due) and end_s >= due[0] - 1e-9
        r = integ.update(x[start:start + win], shaft_hz, start_sample=start,
                         evaluate=every_window or want)
        if r is not None and every_window:
            decisions += 1
            alarm_windows += int(r.fault_detected)
            events += int(r.fault_detected and not alarmed)
            alarmed = r.fault_detected
        while due and end_s >= due[0] - 1e-9:
            results[due.pop(0)] = r
    if due:
        # The hop overshot the end: one more window ending with the record.
        start = x.size - win
        r = integ.update(x[start:], shaft_hz, start_sample=start, evaluate=True)
        for d in due:
            results[d] = r
    return results, decisions, alarm_windows, events


def run_dataset(name: str, snrs: Iterable[float], seeds: int, rpms: Sequence[float],
                durations: Sequence[float], states: Sequence[str],
                progress: Callable[[float], None] | None = None
                ) -> tuple[list[Outcome], list[HealthyRun]]:
    """Every realisation of one dataset."""
    snrs = list(snrs)
    outcomes: list[Outcome] = []
    healthy: list[HealthyRun] = []
    cells = [(s, r) for s in states for r in rpms]
    longest = max(durations)
    done, total = 0, len(cells) * len(snrs) * seeds
    for state, rpm in cells:
        clean = DATASETS[name](state, rpm, longest + 0.01)
        power = float(np.std(clean))
        for snr in snrs:
            for seed in range(seeds):
                rng = np.random.default_rng([seed, int(rpm), int(snr * 10) + 1000,
                                             list(STATES).index(state), 9])
                x = clean + rng.standard_normal(clean.size) * power / 10 ** (snr / 20)
                # Healthy records are decided at the node's hop (false alarms per hour); on
                # faulty ones only the read-outs matter, and a longer hop averages the same
                # samples (each once) at a third of the cost.
                every = state == 'healthy'
                res, decisions, alarm_windows, events = stream(
                    x, rpm / 60.0, durations, every_window=every,
                    hop_s=HOP_S if every else FAST_HOP_S)
                for d in durations:
                    r = res[d]
                    outcomes.append(Outcome(
                        dataset=name, state=state, rpm=rpm, snr_db=snr, seed=seed,
                        duration_s=d, detected=bool(r.fault_detected),
                        faulty_shaft=r.faulty_shaft or '', kind=r.kind,
                        h_estimate=-1 if r.h_estimate is None else int(r.h_estimate),
                        revolutions=int(r.revolutions), score=float(r.best.detection.score),
                        method=r.best.detection.method))
                if state == 'healthy':
                    healthy.append(HealthyRun(
                        dataset=name, rpm=rpm, snr_db=snr, seed=seed, duration_s=longest,
                        decisions=decisions, alarm_windows=alarm_windows, alarm_events=events))
                done += 1
                if progress is not None:
                    progress(done / total)
    return outcomes, healthy


@dataclass(frozen=True)
class Rate:
    """Hits out of trials."""

    hits: int
    trials: int

    def text(self) -> str:
        """``rate [low, high]`` with the 95 % Wilson interval."""
        if not self.trials:
            return 'n/a'
        lo, hi = wilson(self.hits, self.trials)
        return f'{self.hits / self.trials:.2f} [{lo:.2f}, {hi:.2f}]'


def rates(outcomes: Sequence[Outcome], metric: str) -> dict[tuple[str, float, float], Rate]:
    """(dataset, snr, duration) -> rate of ``metric``: detection, h, false_alarm."""
    acc: dict[tuple[str, float, float], list[int]] = defaultdict(lambda: [0, 0])
    for o in outcomes:
        key = (o.dataset, o.snr_db, o.duration_s)
        if metric == 'false_alarm':
            if o.state == 'healthy':
                acc[key][0] += int(o.detected)
                acc[key][1] += 1
        elif metric == 'detection':
            if o.state != 'healthy':
                acc[key][0] += int(o.detected and o.faulty_shaft == 'pinion')
                acc[key][1] += 1
        elif metric == 'h' and o.state in TRUE_H:
            acc[key][0] += int(o.kind == 'double' and o.h_estimate == TRUE_H[o.state]
                               and o.faulty_shaft == 'pinion')
            acc[key][1] += 1
    return {k: Rate(v[0], v[1]) for k, v in acc.items()}


def h_precision(outcomes: Sequence[Outcome]) -> str:
    """How often a reported H is right: every read-out that names a double spall."""
    given = [o for o in outcomes if o.kind == 'double']
    wrong = [o for o in given if not (o.state in TRUE_H and o.h_estimate == TRUE_H[o.state]
                                      and o.faulty_shaft == 'pinion')]
    right = len(given) - len(wrong)
    text = (f'When an H is reported (every state, SNR and read-out time), it is right in '
            f'{right} of {len(given)}: {Rate(right, len(given)).text()}')
    if wrong:
        cells: dict[str, int] = defaultdict(int)
        for o in wrong:
            named = f'{o.faulty_shaft} H = {o.h_estimate}'
            cells[f'{o.state} at {o.rpm:g} rpm read as {named}'] += 1
        text += '; wrong: ' + ', '.join(f'{k} ({v})' for k, v in sorted(cells.items()))
    return text + '.'


def tables(outcomes: Sequence[Outcome], healthy: Sequence[HealthyRun], datasets: Sequence[str],
           snrs: Sequence[float], durations: Sequence[float], seeds: int, rpms: Sequence[float],
           elapsed_s: float) -> str:
    """Markdown section: rates per SNR (rows) and integration time (columns)."""
    lines = [BEGIN, '',
             f'Generated by `python tools/accuracy_study.py --integrated` in '
             f'{elapsed_s / 60:.1f} min (one process): {seeds} noise seeds, 5 states x '
             f'{len(rpms)} speeds ({", ".join(f"{r:g}" for r in rpms)} rpm), the integrated '
             f'result read after each integration time of one streamed record; rates with 95 % '
             'Wilson intervals; false-alarm probability per decision set to 1e-6 '
             '(`integration_false_alarm`).', '']
    for ds in datasets:
        lines += [f'### Dataset `{ds}`', '']
        for metric, title in (('h', 'H exact (double spalls, pinion named)'),
                              ('detection', 'detection (faulty, pinion named)'),
                              ('false_alarm', 'false alarms (healthy, at the read-out time)')):
            r = rates([o for o in outcomes if o.dataset == ds], metric)
            lines += [f'**{title}**', '',
                      '| SNR (dB) | ' + ' | '.join(f'{d:g} s' for d in durations) + ' |',
                      '|---:|' + '---|' * len(durations)]
            for snr in snrs:
                cells = [r.get((ds, snr, d), Rate(0, 0)).text() for d in durations]
                lines.append(f'| {snr:g} | ' + ' | '.join(cells) + ' |')
            lines.append('')
        lines += [h_precision([o for o in outcomes if o.dataset == ds]), '']
        runs = [h for h in healthy if h.dataset == ds]
        hours = sum(h.duration_s for h in runs) / 3600.0
        events = sum(h.alarm_events for h in runs)
        windows = sum(h.alarm_windows for h in runs)
        decisions = sum(h.decisions for h in runs)
        bound = (3.0 if events == 0 else float('nan')) / hours if hours else float('nan')
        lines += [f'False alarms on healthy records, every window decided as diag_node '
                  f'does: {events} alarm events ({windows} of {decisions} window decisions) '
                  f'in {hours:.2f} h of healthy signal'
                  + (f' (95 % upper bound {bound:.1f} per hour)' if events == 0 else
                     f' = {events / hours:.1f} per hour'), '']
    lines.append(END)
    return '\n'.join(lines)


def plot(outcomes: Sequence[Outcome], datasets: Sequence[str], snrs: Sequence[float],
         durations: Sequence[float]) -> list[Path]:
    """H-exact and detection rate versus SNR, one line per integration time."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    OUT.mkdir(parents=True, exist_ok=True)
    written = []
    cmap = plt.get_cmap('viridis')
    for metric, fname, ylabel in (('h', 'integrated_h_vs_snr.png', 'H exact (double spalls)'),
                                  ('detection', 'integrated_detection_vs_snr.png',
                                   'detection rate (faulty)')):
        fig, axes = plt.subplots(1, len(datasets), figsize=(5.0 * len(datasets), 3.6),
                                 squeeze=False)
        for ax, ds in zip(axes[0], datasets, strict=True):
            r = rates([o for o in outcomes if o.dataset == ds], metric)
            for i, d in enumerate(durations):
                ks = [r.get((ds, s, d), Rate(0, 0)) for s in snrs]
                p = [k.hits / k.trials if k.trials else np.nan for k in ks]
                color = cmap(i / max(1, len(durations) - 1))
                ax.plot(snrs, p, 'o-', color=color, label=f'{d:g} s')
            ax.axhline(0.95, color='k', lw=0.6, ls=':')
            ax.set_title(f'dataset: {ds}')
            ax.set_xlabel('SNR (dB)')
            ax.set_ylabel(ylabel)
            ax.set_ylim(-0.03, 1.03)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, title='integration')
        fig.tight_layout()
        path = OUT / fname
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def write_markdown(generated: str, path: Path | None = None) -> Path:
    """Replace (or append) the generated integrated section of docs/accuracy.md."""
    path = path or DOCS / 'accuracy.md'
    text = path.read_text() if path.is_file() else '# Diagnosis accuracy\n'
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        text = head + generated + rest.split(END, 1)[1]
    else:
        text = text.rstrip() + '\n\n## Synchronous averaging over many revolutions\n\n' + \
            generated + '\n'
    path.write_text(text)
    return path


@dataclass(frozen=True)
class Section5Result:
    """The paper's Section 5 case with the integrated method (for docs/paper)."""

    snr_db: float
    duration_s: float
    h_true: int
    h_estimate: int | None
    kind: str
    detected: bool
    revolutions: int
    score: float
    method: str
    kurtosis: float


def section5_integrated(*, snr_db: float = -7.0, duration_s: float = 30.0, seed: int = 0,
                        state: str = 'H0') -> Section5Result:
    """The paper's Section 5 record (H = 0 at 1500 rpm) with noise at ``snr_db``.

    The default -7 dB is the level at which the simulated record's kurtosis matches the
    paper's measured one (docs/paper); the record is streamed through the node's integrator.
    ``state`` is a key of ``STATES`` with a true H (``H0``, ``H1``, ``H2``).
    """
    from gear_diag_node.dsp.stats import kurtosis

    clean = clean_sim(state, 1500.0, duration_s + 0.01)
    rng = np.random.default_rng(seed)
    x = clean + rng.standard_normal(clean.size) * np.std(clean) / 10 ** (snr_db / 20)
    res, *_ = stream(x, 25.0, [duration_s])
    r = res[duration_s]
    return Section5Result(snr_db=snr_db, duration_s=duration_s, h_true=TRUE_H[state],
                          h_estimate=r.h_estimate, kind=r.kind, detected=r.fault_detected,
                          revolutions=r.revolutions, score=float(r.best.detection.score),
                          method=r.best.detection.method, kurtosis=kurtosis(x[:65536]))


def main(*, quick: bool = False, seeds: int = 3, datasets: Sequence[str] = ('sim', 'synthetic',
         'jitter'), snrs: Sequence[float] = SNRS_DB, progress: bool = True,
         out_md: Path | None = None) -> int:
    """Run the study, write the CSVs, figures and the markdown section; return 0."""
    rpms: Sequence[float] = RPMS
    durations: Sequence[float] = DURATIONS_S
    states: Sequence[str] = tuple(STATES)
    if quick:
        rpms, durations, seeds, snrs = (1500.0,), (1.0, 5.0), 1, (-10.0, 10.0)
    t0 = time.perf_counter()
    outcomes: list[Outcome] = []
    healthy: list[HealthyRun] = []
    OUT.mkdir(parents=True, exist_ok=True)
    for ds in datasets:
        def report(f: float, ds: str = ds) -> None:
            if progress:
                print(f'\r{ds}: {100 * f:5.1f} %', end='', file=sys.stderr, flush=True)

        o, h = run_dataset(ds, snrs, seeds, rpms, durations, states, report)
        if progress:
            print(file=sys.stderr)
        outcomes += o
        healthy += h
        if not quick:
            with (OUT / f'integrated_{ds}.csv').open('w', newline='') as fh:
                w = csv.DictWriter(fh, fieldnames=list(asdict(o[0])))
                w.writeheader()
                w.writerows(asdict(x) for x in o)
    elapsed = time.perf_counter() - t0
    generated = tables(outcomes, healthy, datasets, snrs, durations, seeds, rpms, elapsed)
    if not quick:
        plot(outcomes, datasets, snrs, durations)
    path = write_markdown(generated, out_md)
    print(generated)
    print(f'wrote {path} in {elapsed:.0f} s', file=sys.stderr)
    return 0
