"""Cold VMD solvers compared on the accuracy study's noisy simulator realisations.

Diagnoses each realisation of ``tools/accuracy_study.py``'s ``sim`` dataset (healthy, single
spall, H = 0, 1, 2 at 1500/3000/4500 rpm, the same noise seeds) at the SNRs where VMD-FK
loses detections (20 and 10 dB by default) with ``vmd_solver='admm'`` (the reference codes'
sweeps, up to 500) and ``'anderson'`` (their fixed point, the default), and prints how many
verdicts (detected, shaft, kind, H) are identical, every one that differs with the truth,
and the CPU time of each solver's diagnoses.

    .venv/bin/python bench/bench_solver_verdicts.py [--snr 20,10] [--seeds 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tools'))

from accuracy_study import FS, RPMS, STATES, clean_sim  # noqa: E402

from gear_diag_node.dsp.config import DiagnosisConfig  # noqa: E402
from gear_diag_node.dsp.pipeline import diagnose  # noqa: E402

SOLVERS = ('admm', 'anderson')


def main(argv: list[str] | None = None) -> int:
    """Run the comparison and print it."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--snr', default='20,10', help='SNR levels, dB')
    parser.add_argument('--seeds', type=int, default=3)
    args = parser.parse_args(argv)
    snrs = [float(s) for s in args.snr.split(',')]
    same = total = 0
    cpu = dict.fromkeys(SOLVERS, 0.0)
    diffs = []
    for state in STATES:
        for rpm in RPMS:
            clean = clean_sim(state, rpm)
            power = float(np.std(clean))
            for snr in snrs:
                for seed in range(args.seeds):
                    # the accuracy study's noise for this realisation
                    rng = np.random.default_rng([seed, int(rpm), int(snr * 10) + 1000,
                                                 list(STATES).index(state)])
                    x = clean + rng.standard_normal(clean.size) * power / 10 ** (snr / 20)
                    verdict = {}
                    for solver in SOLVERS:
                        c0 = time.process_time()
                        d = diagnose(x, DiagnosisConfig(fs_hz=FS, rpm=rpm, vmd_solver=solver))
                        cpu[solver] += time.process_time() - c0
                        verdict[solver] = (d.fault_detected, d.faulty_shaft, d.fault_kind,
                                           d.h_estimate)
                    total += 1
                    same += verdict['admm'] == verdict['anderson']
                    if verdict['admm'] != verdict['anderson']:
                        diffs.append((state, rpm, snr, seed, verdict))
    print(f'{same} of {total} verdicts identical (SNR {args.snr} dB, {args.seeds} seeds); '
          f'CPU s of the diagnoses: admm {cpu["admm"]:.1f}, anderson {cpu["anderson"]:.1f}')
    for state, rpm, snr, seed, verdict in diffs:
        print(f'  differs: truth {state} at {rpm:g} rpm, {snr:g} dB, seed {seed}: '
              f'admm {verdict["admm"]}, anderson {verdict["anderson"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
