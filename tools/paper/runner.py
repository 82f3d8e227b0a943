"""Run every step and write the page; the command line of ``make paper``."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from paper.claims import build_claims
from paper.compute import (
    Context,
    step_diagnosis,
    step_integrated,
    step_signals,
    step_table2,
    step_tvms,
)
from paper.constants import DEFAULT_OUT
from paper.figures import fig_diagnosis, fig_sidebands, fig_signals, fig_table2, fig_tvms
from paper.page import write_page


def run(out: Path, *, quick: bool = False, progress: bool = True) -> Context:
    """Compute everything, write the figures and the page into ``out``."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    show = progress and sys.stderr.isatty()
    duration = 0.2 if quick else 1.0  # whole revolutions at every speed (5, 10, 15 in 0.2 s)
    ctx = Context(quick=quick, progress=show, duration_s=duration, diag_duration_s=duration,
                  out=out)
    steps = [('TVMS', step_tvms), ('signals', step_signals), ('Table 2', step_table2),
             ('diagnosis (VMD/FK/EMD)', step_diagnosis),
             ('synchronous averaging', step_integrated), ('claims', build_claims),
             ('figures', lambda c: (fig_tvms(c), fig_signals(c), fig_sidebands(c),
                                    fig_table2(c), fig_diagnosis(c)))]
    bar = tqdm(total=len(steps), desc='make paper', file=sys.stderr, unit='step',
               disable=not show)
    with bar:
        for name, fn in steps:
            bar.set_postfix_str(name)
            fn(ctx)
            bar.update(1)
    write_page(ctx, time.perf_counter() - t0)
    return ctx


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--out', type=Path, default=DEFAULT_OUT, help='output directory')
    ap.add_argument('--quick', action='store_true',
                    help='0.2 s records, short SNR sweep (for the test)')
    ap.add_argument('--no-progress', action='store_true', help='no progress bar')
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    ctx = run(args.out, quick=args.quick, progress=not args.no_progress)
    counts: dict[str, int] = {}
    for c in ctx.claims:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    print(f'wrote {args.out / "README.md"} and {len(ctx.figures)} figures in '
          f'{time.perf_counter() - t0:.1f} s; claims: {counts}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
