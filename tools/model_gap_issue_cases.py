"""The new user's cases of issue 10, end to end through the commands.

``gear-sim synth --rpm 1500 --spalled-teeth '' --duration 4 --format npy``, one effect hidden
in the samples by ``tools/model_gap_hidden.py``, ``gear-sim import ... --fs 65536
--teeth-pinion 16 --teeth-gear 24 --rpm 1500``, then ``gear-model-gap BAG --json``. Prints a
Markdown table (hidden effect, what the workflow said, gap before -> after).

    .venv/bin/python tools/model_gap_issue_cases.py [--work DIR]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import model_gap_hidden as hidden  # noqa: E402

FS = 65536.0
CASES = (
    ('nothing (the model\'s own output)', None),
    ('structural resonance 16.1 kHz, zeta 0.055, gain 5',
     lambda x, rng: hidden.structural_mode(x, FS, 16_100.0, 0.055, 5.0)),
    ('once-per-revolution modulation of the gear, depth 0.37',
     lambda x, rng: hidden.eccentric_wheel(x, FS, 25.0 * 16 / 24, 400.0, 0.37, 0.0)),
    ('speed fluctuation 2.8 % at 2.7 Hz',
     lambda x, rng: hidden.speed_variation(x, FS, 2.7, 0.028, 0.0)),
    ('added noise, SNR 6 dB', lambda x, rng: hidden.measurement_noise(x, rng, 6.0, 'white')),
)


def main() -> None:
    """Run the cases through the CLIs; print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--work', default=None, help='working directory (default: a temp dir)')
    args = ap.parse_args()
    work = Path(args.work or tempfile.mkdtemp(prefix='model_gap_issue_'))
    bindir = Path(sys.executable).parent
    subprocess.run([str(bindir / 'gear-sim'), 'synth', '--rpm', '1500', '--spalled-teeth', '',
                    '--duration', '4', '--format', 'npy', '--out', str(work / 'synth'),
                    '--quiet', '--overwrite'], check=True)
    clean = np.load(work / 'synth' / 'a_py.npy')
    rng = np.random.default_rng(10)
    print('| hidden in the data | what the workflow said | gap |')
    print('|---|---|---|')
    for i, (label, make) in enumerate(CASES):
        x = clean if make is None else make(clean, rng)
        npy = work / f'case{i}.npy'
        np.save(npy, x)
        bag = work / f'case{i}_bag'
        subprocess.run([str(bindir / 'gear-sim'), 'import', str(npy), str(bag), '--fs',
                        str(FS), '--teeth-pinion', '16', '--teeth-gear', '24', '--rpm',
                        '1500', '--overwrite', '--no-progress'], check=True,
                       capture_output=True)
        out = subprocess.run([str(bindir / 'gear-model-gap'), str(bag), '--json'],
                             check=True, capture_output=True, text=True).stdout
        obj = json.loads(out)
        said = '; '.join(
            s['effect'] + (f' ({s["variant"]})' if s['variant'] else '') + ' ' +
            ', '.join(f'{k} {v:.3g}' for k, v in s['params'].items()) for s in obj['steps'])
        print(f'| {label} | {said or obj["verdict"]} | {obj["gap_initial"]:.2f} -> '
              f'{obj["gap_final"]:.2f} |', flush=True)


if __name__ == '__main__':
    main()
