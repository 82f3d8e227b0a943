"""The committed bag catalog: readable by both libraries, described, listed, small enough."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_msgs_py.bag import FRAMES_BAG_TOPIC, METADATA_RECORD_NAME, read_frames_bag

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / 'bags'
MAX_TOTAL_BYTES = 30_000_000

COMMON_KEYS = {'source', 'condition', 'ground_truth_fault', 'fs_hz', 'fs_basis', 'channel',
               'unit', 'sensor_location', 'teeth_pinion', 'teeth_gear', 'nominal_rpm', 'load',
               'provenance', 'assumptions'}
SIMULATED_KEYS = {'spalled_teeth', 'h', 'input_torque_nm', 'load_torque_nm', 'noise_std_ms2',
                  'seed', 'spall_radius_m', 'spall_depth_m', 'spall_count'}
MEASURED_KEYS = {'dataset', 'load_percent', 'source_file', 'source_array', 'source_sha256',
                 'licence', 'unit_basis', 'teeth_basis', 'nominal_rpm_basis'}


def _load_make_bags():
    spec = importlib.util.spec_from_file_location('make_bags', REPO / 'tools' / 'make_bags.py')
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


make_bags = _load_make_bags()
CATALOG = sorted(p.parent.relative_to(BAGS).as_posix() for p in BAGS.glob('*/*/metadata.yaml'))


def test_the_catalog_holds_the_measured_and_simulated_bags():
    measured = [b for b in CATALOG if b.startswith('measured/')]
    assert len(measured) == 32  # 8 recordings x 4 sensors
    simulated = {b.removeprefix('simulated/') for b in CATALOG if b.startswith('simulated/')}
    assert simulated == {name for name, *_ in make_bags.SIMULATED}


@pytest.mark.parametrize('rel', CATALOG)
def test_catalog_bag_reads_back_through_rosbags_and_mcap_with_its_metadata(rel):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    rec = read_frames_bag(BAGS / rel)  # rosbags reader, contiguity and checksum checks
    kind = rec.metadata['source']
    assert rel.startswith(f'{kind}/')
    required = COMMON_KEYS | (SIMULATED_KEYS if kind == 'simulated' else MEASURED_KEYS)
    assert required <= set(rec.metadata), sorted(required - set(rec.metadata))
    assert all(rec.metadata[k].strip() for k in COMMON_KEYS)
    if kind == 'measured':
        assert 'ASSUMED fs' in rec.metadata['assumptions'] and rec.fs_hz == 12800.0
        assert 'assumed' in rec.metadata['fs_basis']
    else:
        assert rec.fs_hz == 65536.0 and rec.metadata['fs_basis'] == 'exact (simulation)'
    (mcap_path,) = (BAGS / rel).glob('*.mcap')
    with mcap_path.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        ranges = [np.asarray(m.ranges, dtype=np.float32) for _s, _c, _m, m in
                  reader.iter_decoded_messages(topics=[FRAMES_BAG_TOPIC])]
        records = {r.name: r.metadata for r in reader.iter_metadata()}
    assert np.array_equal(np.concatenate(ranges), rec.samples)
    assert records[METADATA_RECORD_NAME] == rec.metadata


def test_readme_table_lists_every_bag_with_its_duration_and_size():
    rows = make_bags.read_rows()
    assert sorted(rows) == CATALOG
    for rel, (_file, content, duration, size, truth) in rows.items():
        meta_duration = float(read_frames_bag(BAGS / rel).metadata['duration_s'])
        assert duration == make_bags.format_duration(meta_duration), rel
        assert size == make_bags.format_size(make_bags.bag_size_bytes(BAGS / rel)), rel
        assert content and truth


def test_the_whole_catalog_stays_under_30_mb():
    total = sum(p.stat().st_size for p in BAGS.rglob('*') if p.is_file())
    assert total < MAX_TOTAL_BYTES, f'bags/ holds {total / 1e6:.1f} MB'


SHARED = make_bags.DEFAULT_SHARED / 'data' / make_bags.MEASURED_DIR


@pytest.mark.skipif(not SHARED.is_dir(), reason='shared/ is not beside the repository')
def test_make_bags_regenerates_a_measured_bag_byte_for_byte(tmp_path):
    spec, x, fs_hz, channel, meta = next(make_bags.measured_bags(make_bags.DEFAULT_SHARED))
    rel = f'measured/{spec.name}'
    out = make_bags.write_frames_bag(tmp_path / spec.name, x, fs_hz=fs_hz,
                                     start_ns=make_bags.CATALOG_START_NS, channel=channel,
                                     frame_size=make_bags.FRAME_SIZE, metadata=meta,
                                     summary=spec.content)
    for name in ('metadata.yaml', f'{spec.name}_0.mcap'):
        assert (out / name).read_bytes() == (BAGS / rel / name).read_bytes(), name
    source = np.load(SHARED / f'{meta["source_file"].split("/")[-1]}')[meta['source_array']]
    assert np.array_equal(read_frames_bag(BAGS / rel).samples, source)  # values unchanged


SIMULATED = [b for b in CATALOG if b.startswith('simulated/')]


@pytest.mark.parametrize('bag', SIMULATED)
def test_gear_diag_analyze_finds_the_ground_truth_of_every_simulated_bag(bag, capsys):
    """The README's diagnosis table: gear-diag analyze on each simulated bag vs its truth."""
    import json

    from gear_diag_node.cli import main

    meta = read_frames_bag(BAGS / bag).metadata
    with pytest.raises(SystemExit) as done:
        main(['analyze', str(BAGS / bag), '--json'])
    assert done.value.code == 0
    d = json.loads(capsys.readouterr().out)
    teeth = [t for t in meta['spalled_teeth'].split(',') if t]
    if not teeth:
        assert not d['fault_detected'] and d['fault_kind'] == 'healthy'
        return
    shaft_hz = float(meta['nominal_rpm']) / 60.0
    assert d['fault_detected'] and d['faulty_shaft'] == 'pinion'
    assert d['fault_frequency_hz'] == pytest.approx(shaft_hz, rel=0.01)
    if len(teeth) == 1:
        assert d['fault_kind'] == 'single_tooth'
    else:
        assert d['fault_kind'] == 'double_tooth' and d['h_estimate'] == int(meta['h'])


@pytest.mark.parametrize('bag', ['simulated/sim_healthy_1500rpm',
                                 'simulated/sim_double_h1_1500rpm'])
def test_simulated_bags_hold_exactly_what_the_current_model_computes(bag):
    """`make bags` is deterministic: a model change that alters the output must regenerate.

    Exact to the bag's float32 samples up to their last bit: the compiled kernels
    (numba, ``fastmath`` reassociation) vectorise for the CPU they run on, so the float64
    output differs between CPUs by rounding (AVX2 here against the AVX-512 machine that wrote
    the bags: 34 of 131,072 samples one float32 ulp apart, 9e-8 relative); any change of the
    model moves samples by orders of magnitude more.
    """
    from gear_sim_node.model import SimConfig, simulate

    rec = read_frames_bag(BAGS / bag)
    m = rec.metadata
    teeth = tuple(int(t) for t in m['spalled_teeth'].split(',') if t)
    cfg = SimConfig(rpm=float(m['nominal_rpm']), spalled_teeth=teeth,
                    duration_s=float(m['duration_s']), seed=int(m['seed']),
                    noise_std_ms2=float(m['noise_std_ms2']))
    model = simulate(cfg).a_py.astype(np.float32)
    # One float32 ulp of each sample (2**-23 relative) is the rounding of a float64 that
    # moved in its last bits; two are allowed, and 1e-12 of the scale near zero crossings.
    np.testing.assert_allclose(model, rec.samples, rtol=2.0**-22,
                               atol=1e-12 * float(np.abs(rec.samples).max()))
