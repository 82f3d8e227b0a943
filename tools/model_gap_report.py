#!/usr/bin/env python3
"""Run ``gear-model-gap`` on measured bags and print the Markdown table of docs/model_gap.md.

    .venv/bin/python tools/model_gap_report.py [BAG ...]

Each bag runs through the CLI (``gear-model-gap BAG --model
src/gear_model_gap/config/spectraquest.yaml --out docs/model_gap/BAG --json``), so the
numbers are exactly what the command prints; the report of each bag (report.md, JSON,
PNGs) lands in ``docs/model_gap/BAG/``. Default bags: healthy and broken tooth, 30 % load,
sensor a1.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MODEL = REPO / 'src' / 'gear_model_gap' / 'config' / 'spectraquest.yaml'
DEFAULT = ('spectraquest_healthy_load30_a1', 'spectraquest_broken_load30_a1')


def _run(bag: str) -> tuple[dict, float]:
    exe = Path(sys.executable).parent / 'gear-model-gap'
    out_dir = REPO / 'docs' / 'model_gap' / bag
    cmd = [str(exe), str(REPO / 'bags' / 'measured' / bag), '--model', str(MODEL), '--out',
           str(out_dir), '--json', '--quiet']
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out), time.perf_counter() - t0


def main() -> None:
    """Run the bags, print one table row per bag."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('bags', nargs='*', default=list(DEFAULT))
    args = p.parse_args()
    print('| bag | gap | effects found (fitted) | unexplained (largest) | s |')
    print('|---|---|---|---|---|')
    for bag in args.bags:
        obj, seconds = _run(bag)
        steps = '; '.join(
            s['effect'] + (f' ({s["variant"]})' if s['variant'] else '') + ': ' +
            ', '.join(f'{k} {v:.3g}' for k, v in s['params'].items()) for s in obj['steps'])
        unexplained = '; '.join(f'{u["where"]} (z {u["z"]:+.0f})' for u in obj['unexplained'][:3])
        gap = (f'{obj["gap_initial"]:.2f} -> {obj["gap_final"]:.2f} over '
               f'{obj["features_compared"]}' if obj['features_compared'] else 'none compared')
        print(f'| [{bag}](model_gap/{bag}/report.md) | {gap} | {steps or "-"} | '
              f'{unexplained or "-"} | {seconds:.0f} |')


if __name__ == '__main__':
    main()
