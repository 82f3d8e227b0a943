"""Regenerate the bag catalog in bags/ and its table in bags/README.md (``make bags``).

Measured bags are converted from the recordings in ``../shared/data`` (the ``shared/``
directory beside the repository; ``--shared`` overrides it). Simulated bags come from
``gear_sim_node.model.simulate``. Everything is deterministic: the same inputs and package
versions give byte-identical bags, so regenerating does not churn git.

Usage::

    .venv/bin/python tools/make_bags.py [--only measured|simulated] [--shared DIR]
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gear_msgs_py.bag import open_frames_bag, write_frames_bag
from gear_msgs_py.cli_progress import progress_bar

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / 'bags'
DEFAULT_SHARED = REPO.parent / 'shared'
#: Acquisition time of sample 0 of every catalog bag: 2024-01-01T00:00:00Z, in ns. Fixed so
#: that the bags are reproducible; replay re-stamps to the present by default.
CATALOG_START_NS = 1_704_067_200_000_000_000
FRAME_SIZE = 4096

# ---------------------------------------------------------------------------- measured data

MEASURED_DIR = 'spectraquest_broken_tooth'
#: Assumed sample rate of the SpectraQuest recordings (not documented by the source).
SPECTRAQUEST_FS_HZ = 12800.0
SPECTRAQUEST_PROVENANCE = (
    'SpectraQuest Gearbox Fault Diagnostics Simulator, healthy vs. broken tooth; published by '
    'NREL/OpenEI (submission 623, "Gearbox Fault Diagnosis Data"; also Kaggle '
    'brjapon/gearbox-fault-diagnosis). Converted from the byte-identical public CSV mirrors '
    'to float32 .npz in shared/data/spectraquest_broken_tooth, values unchanged, then to this '
    'bag by tools/make_bags.py, values unchanged.')
SPECTRAQUEST_DOCUMENTED = (
    'Documented by the source: recorded under load varying from 0 to 90 percent with 4 sensors '
    'in four directions (attributes a1..a4); "30hz" stands for recording frequency.')


def mesh_line_cycles_per_sample(x: np.ndarray) -> float:
    """Frequency of the strongest line in 0.070..0.078 cycles/sample (the 32-tooth mesh).

    Hann window, 4x zero padding, parabolic interpolation on the log magnitude.
    """
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[0]
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(n), 4 * n))
    freqs = np.fft.rfftfreq(4 * n)
    band = np.flatnonzero((freqs > 0.070) & (freqs < 0.078))
    k = int(band[np.argmax(spec[band])])
    a, b, c = np.log(spec[k - 1:k + 2])
    return float((k + 0.5 * (a - c) / (a - 2 * b + c)) * freqs[1])


@dataclass(frozen=True)
class BagSpec:
    """One catalog entry: where it goes, what it holds, and how to make its samples."""

    name: str
    kind: str  # 'measured' or 'simulated'
    content: str
    ground_truth: str


def measured_bags(shared: Path) -> Iterator[tuple[BagSpec, np.ndarray, float, str, dict]]:
    """Yield one bag per (recording, sensor) of the SpectraQuest data."""
    data_dir = shared / 'data' / MEASURED_DIR
    files = sorted(data_dir.glob('*.npz'))
    if not files:
        msg = (f'no recordings in {data_dir}: expected shared/ beside the repository '
               f'(or pass --shared); use --only simulated to skip the measured bags')
        raise SystemExit(msg)
    for path in files:
        stem = path.stem  # e.g. 'b30hz60'
        healthy = stem.startswith('h')
        load = int(stem.split('hz')[1])
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        arrays = np.load(path)
        mesh = mesh_line_cycles_per_sample(arrays['a1'])
        shaft_hz = mesh / 32.0 * SPECTRAQUEST_FS_HZ
        rpm = round(shaft_hz * 60.0, 1)
        for sensor in ('a1', 'a2', 'a3', 'a4'):
            x = np.asarray(arrays[sensor], dtype=np.float32)
            condition = 'healthy' if healthy else 'broken tooth'
            name = f'spectraquest_{"healthy" if healthy else "broken"}_load{load}_{sensor}'
            fault = 'none' if healthy else 'broken tooth (which gear is not documented)'
            assumptions = '; '.join([
                f'ASSUMED fs = {SPECTRAQUEST_FS_HZ:g} Hz: the sample rate is not documented '
                f'(if "30hz" were the input-shaft speed, fs would be about 12.9 kHz)',
                'ASSUMED unit m/s^2: the units are not documented; values are stored '
                'unchanged, without any scaling, so amplitudes are in unknown units',
                'INFERRED teeth 32/80 -> 48/64: strongest line at 32 x the shaft-rate family '
                'f1 (mesh of a 32-tooth pinion), lines at 0.4 f1 and 0.3 f1; teeth_pinion/'
                'teeth_gear give the first stage only',
                f'INFERRED nominal_rpm = {rpm}: 32-tooth mesh line at {mesh:.6f} '
                f'cycles/sample measured in a1 of this file, times the assumed fs, / 32',
                f'UNDOCUMENTED sensor position: {sensor} is one of 4 sensors in four directions',
                'UNDOCUMENTED which gear carries the broken tooth; no licence is stated',
            ])
            meta = {
                'source': 'measured',
                'dataset': 'spectraquest_broken_tooth',
                'condition': condition,
                'ground_truth_fault': fault,
                'load_percent': load,
                'load': f'{load} % of rated load (documented); torque not documented',
                'fs_basis': 'assumed (not documented by the source)',
                'sensor_location': f'undocumented: sensor {sensor} of 4, one per direction',
                'teeth_pinion': 32,
                'teeth_gear': 80,
                'teeth_basis': 'inferred from the spectrum (first stage of 32/80 -> 48/64)',
                'nominal_rpm': rpm,
                'nominal_rpm_basis': 'inferred from the 32-tooth mesh line and the assumed fs',
                'unit_basis': 'assumed; values unchanged from the source',
                'source_file': f'{MEASURED_DIR}/{path.name}',
                'source_array': sensor,
                'source_sha256': digest,
                'licence': 'none stated by the source',
                'provenance': SPECTRAQUEST_PROVENANCE + ' ' + SPECTRAQUEST_DOCUMENTED,
                'assumptions': assumptions,
            }
            content = (f'SpectraQuest {condition}, {load} % load, sensor {sensor} '
                       f'(fs assumed {SPECTRAQUEST_FS_HZ / 1000:g} kHz)')
            spec = BagSpec(name=name, kind='measured', content=content,
                           ground_truth=('healthy' if healthy else
                                         'broken tooth (gear undocumented)'))
            yield spec, x, SPECTRAQUEST_FS_HZ, sensor, meta


# --------------------------------------------------------------------------- simulated data

#: (name, spalled pinion teeth, H, rpm, content)
SIMULATED = [
    ('sim_healthy_1500rpm', (), None, 1500.0, 'healthy pinion'),
    ('sim_single_spall_1500rpm', (0,), None, 1500.0, 'one spalled pinion tooth'),
    ('sim_double_h0_1500rpm', (0, 1), 0, 1500.0, 'two adjacent spalled teeth (H = 0)'),
    ('sim_double_h1_1500rpm', (0, 2), 1, 1500.0, 'two spalled teeth, one healthy between'),
    ('sim_double_h2_1500rpm', (0, 3), 2, 1500.0, 'two spalled teeth, two healthy between'),
    ('sim_double_h0_3000rpm', (0, 1), 0, 3000.0, 'two adjacent spalled teeth (H = 0)'),
    ('sim_double_h0_4500rpm', (0, 1), 0, 4500.0, 'two adjacent spalled teeth (H = 0)'),
]
SIM_DURATION_S = 2.0
SIM_NOISE_STD_MS2 = 0.0
SIM_SEED = 20240101


def simulated_bags() -> Iterator[tuple[BagSpec, np.ndarray, float, str, dict]]:
    """Yield the simulated catalog (needs gear_sim_node.model.simulate)."""
    try:
        from gear_sim_node.model import SimConfig, simulate
        from gear_sim_node.model.ground_truth import metadata_for
    except ImportError as exc:
        msg = (f'the simulator is not available ({exc}); use --only measured, or run again '
               f'once gear_sim_node.model.simulate exists')
        raise SystemExit(msg) from None

    for name, teeth, h, rpm, content in SIMULATED:
        config = SimConfig(rpm=rpm, spalled_teeth=teeth, duration_s=SIM_DURATION_S,
                           noise_std_ms2=SIM_NOISE_STD_MS2, seed=SIM_SEED)
        result = simulate(config)
        x = np.asarray(result.a_py, dtype=np.float32)
        fault = ('none' if not teeth else
                 f'spall on pinion tooth {teeth[0]}' if len(teeth) == 1 else
                 f'spalls on pinion teeth {teeth[0]} and {teeth[1]}, H = {h}')
        meta = {
            **metadata_for(config),
            'condition': content,
            'ground_truth_fault': fault,
            'fs_basis': 'exact (simulation)',
            'sensor_location': 'pinion centre, along the line of action (a_py of Eq. 11)',
            'load': f'T_M = {config.input_torque_nm} N m, T_L = {config.load_torque_nm} N m',
            'provenance': ('gear_sim_node.model.simulate (6-DOF model of Shi et al., Eq. 11, '
                           'Table 1 parameters) via tools/make_bags.py; '
                           f'config: {config!r}'),
            'assumptions': ('model assumptions of the paper: rigid casing, identical bearings, '
                            'parallel shafts, circular spalls near the pitch line'),
        }
        truth = ('healthy' if not teeth else
                 f'spalled tooth {teeth[0]}' if len(teeth) == 1 else
                 f'spalled teeth {teeth[0]},{teeth[1]}; H = {h}')
        spec = BagSpec(name=name, kind='simulated',
                       content=f'simulated {content}, {rpm:g} rpm', ground_truth=truth)
        yield spec, x, result.fs_hz, 'a_py', meta


# ---------------------------------------------------------------------------- README table


def bag_size_bytes(path: Path) -> int:
    """Size of a bag directory: the sum of its files, bytes."""
    return sum(p.stat().st_size for p in path.iterdir() if p.is_file())


def format_size(n_bytes: int) -> str:
    """Size as printed in bags/README.md."""
    return f'{n_bytes / 1e6:.2f} MB' if n_bytes >= 1e6 else f'{n_bytes / 1e3:.1f} kB'


def format_duration(duration_s: float) -> str:
    """Duration as printed in bags/README.md."""
    return f'{duration_s:.3f} s'


README_HEAD = """# Bag catalog

rosbag2 bags (Jazzy layout: `metadata.yaml` version 9 + one zstd-chunked `.mcap`, CDR) of
accelerometer frames on `/vibration/frames` (`sensor_msgs/msg/LaserScan`, 4,096 samples per
frame, float32, m/s^2) with their description on the latched `/vibration/metadata`
(`diagnostic_msgs/msg/DiagnosticStatus`, one KeyValue per metadata key; the same keys are in the
MCAP metadata record `gear_monitoring` and in `custom_data` of `metadata.yaml`).
See `gear_msgs_py.bag` for the layout and `gear_msgs_py.bag.read_frames_bag` to load one.

Regenerate with `make bags` (`tools/make_bags.py`; measured bags need `shared/` beside the
repository). Replay with `ros2 run gear_sim_node replay_node --ros-args -p bag_path:=bags/...`.

**Measured bags carry assumptions.** The SpectraQuest recordings document neither the sample rate,
the units, the tooth counts, the sensor positions nor which gear has the broken tooth. The bags
assume fs = 12.8 kHz and store the values unchanged (unit labelled m/s^2 because the contract
requires it; the true scale is unknown); tooth counts (32/80 first stage) and the nominal speed
are inferred from the spectrum. Every assumption is spelt out in the `assumptions`, `fs_basis`,
`unit_basis`, `teeth_basis` and `nominal_rpm_basis` keys of each bag. No licence is stated by
the source.

Simulated bags: 65,536 Hz, no added noise, pinion teeth numbered from 0; H is the number of
healthy teeth between the two spalled ones, so the two impulses per pinion revolution are
(H + 1) t_m apart.

"""

TABLE_HEADER = ('| file | content | duration | size | ground truth |\n'
                '|---|---|---|---|---|\n')


def write_readme(rows: list[tuple[str, str, str, str, str]]) -> None:
    """Write bags/README.md with one table row per bag."""
    lines = [f'| `{f}` | {c} | {d} | {s} | {g} |' for f, c, d, s, g in rows]
    total = sum(bag_size_bytes(BAGS / f) for f, *_ in rows)
    text = (README_HEAD + TABLE_HEADER + '\n'.join(lines) + '\n\n'
            + f'Total: {len(rows)} bags, {format_size(total)}.\n')
    (BAGS / 'README.md').write_text(text, encoding='utf-8')


def read_rows() -> dict[str, tuple[str, str, str, str, str]]:
    """The existing table rows of bags/README.md, by file."""
    readme = BAGS / 'README.md'
    rows: dict[str, tuple[str, str, str, str, str]] = {}
    if not readme.is_file():
        return rows
    for line in readme.read_text(encoding='utf-8').splitlines():
        if line.startswith('| `'):
            cells = [c.strip() for c in line.strip().strip('|').split('|')]
            cells[0] = cells[0].strip('`')
            rows[cells[0]] = tuple(cells)  # type: ignore[assignment]
    return rows


def main(argv: list[str] | None = None) -> int:
    """Regenerate the catalog; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--only', choices=('measured', 'simulated'))
    parser.add_argument('--shared', type=Path, default=DEFAULT_SHARED,
                        help='the shared/ directory (default: ../shared from the repo root)')
    parser.add_argument('--no-progress', action='store_true')
    args = parser.parse_args(argv)
    rows = read_rows()
    sources = []
    if args.only in (None, 'measured'):
        sources.append(measured_bags(args.shared))
    if args.only in (None, 'simulated'):
        sources.append(simulated_bags())
    for source in sources:
        for spec, x, fs_hz, channel, meta in source:
            rel = f'{spec.kind}/{spec.name}'
            with progress_bar(f'writing {spec.name}', enabled=not args.no_progress) as bar:
                path = write_frames_bag(BAGS / rel, x, fs_hz=fs_hz, start_ns=CATALOG_START_NS,
                                        channel=channel, frame_size=FRAME_SIZE, metadata=meta,
                                        overwrite=True, progress=bar, summary=spec.content)
            info = open_frames_bag(path)
            rows[rel] = (rel, spec.content, format_duration(info.duration_s),
                         format_size(bag_size_bytes(path)), spec.ground_truth)
            print(f'{rel}: {rows[rel][2]}, {rows[rel][3]}', file=sys.stderr)
    write_readme([rows[k] for k in sorted(rows, key=lambda r: (not r.startswith('sim'), r))])
    return 0


if __name__ == '__main__':
    sys.exit(main())
