"""Every writer of measurement metadata speaks the contract: what it writes replays with the
tachometer speed, the tooth counts and the sample rate (gear_msgs_py.metadata)."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_diag_node.dsp.io import settings_from_metadata
from gear_msgs_py import metadata as md
from gear_msgs_py.bag import read_frames_bag, write_frames_bag

REPO = Path(__file__).resolve().parents[1]


def replay_view(metadata: dict[str, str]) -> tuple[float | None, int | None, int | None]:
    """What the replay node (tacho) and the diagnosis (teeth) take from a source's metadata."""
    return (md.nominal_rpm(metadata), md.value_of(metadata, md.TEETH_PINION),
            md.value_of(metadata, md.TEETH_GEAR))


def live(metadata: dict[str, object]) -> dict[str, str]:
    """A live source's metadata as a subscriber receives it."""
    return md.status_to_metadata(md.metadata_to_status(metadata))


def test_a_gear_sim_synth_bag_replays_with_its_speed_teeth_and_rate(tmp_path):
    from gear_sim_node.cli import build_parser

    out = tmp_path / 'synth'
    args = build_parser().parse_args(['synth', '--out', str(out), '--rpm', '3000',
                                      '--duration', '0.05', '--quiet'])
    assert args.func(args) == 0
    rec = read_frames_bag(out)
    assert replay_view(rec.metadata) == (3000.0, 16, 24)
    # Written under the current names, no legacy spelling.
    assert rec.metadata[md.NOMINAL_RPM] == '3000.0' and 'rpm' not in rec.metadata
    assert md.metadata_text(rec.metadata) == rec.metadata
    assert rec.fs_hz == 65536.0 and md.value_of(rec.metadata, md.FS_HZ) == 65536.0
    assert settings_from_metadata(rec.metadata, out) == {
        'rpm': 3000.0, 'teeth_pinion': 16, 'teeth_gear': 24}


def gear_sim_import(tmp_path: Path, *flags: str) -> dict[str, str]:
    """Run ``gear-sim import`` on a CSV at 25.6 kHz; return the bag's metadata."""
    from gear_sim_node import import_cli

    csv = tmp_path / 'run.csv'
    np.savetxt(csv, np.sin(np.arange(2000) / 7.0)[:, None], header='acc', comments='')
    parser = argparse.ArgumentParser()
    import_cli.add_parser(parser.add_subparsers(dest='command'))
    args = parser.parse_args(['import', str(csv), str(tmp_path / 'bag'), '--fs', '25600',
                              '--no-progress', *flags])
    assert import_cli.run(args) == 0
    rec = read_frames_bag(tmp_path / 'bag')
    assert rec.fs_hz == 25600.0
    return rec.metadata


def test_a_gear_sim_import_bag_replays_with_the_stated_speed_teeth_and_rate(tmp_path):
    meta = gear_sim_import(tmp_path, '--rpm', '1200', '--teeth-pinion', '20',
                           '--teeth-gear', '31')
    assert replay_view(meta) == (1200.0, 20, 31)


def test_an_import_without_speed_or_teeth_replays_without_a_tachometer(tmp_path):
    assert replay_view(gear_sim_import(tmp_path)) == (None, None, None)


def test_the_make_bags_simulated_catalog_replays_with_its_speed_teeth_and_rate(
        tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location('make_bags', REPO / 'tools' / 'make_bags.py')
    make_bags = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, make_bags)
    spec.loader.exec_module(make_bags)
    monkeypatch.setattr(make_bags, 'SIM_DURATION_S', 0.05)
    bag_spec, x, fs_hz, channel, meta = next(make_bags.simulated_bags())
    path = write_frames_bag(tmp_path / bag_spec.name, x, fs_hz=fs_hz, start_ns=0,
                            channel=channel, frame_size=4096, metadata=meta)
    rec = read_frames_bag(path)
    assert replay_view(rec.metadata) == (1500.0, 16, 24) and rec.fs_hz == 65536.0
    assert md.metadata_text(rec.metadata) == rec.metadata  # every known key of its kind


@pytest.mark.parametrize('bag', ['simulated/sim_double_h0_3000rpm',
                                 'measured/spectraquest_healthy_load0_a1'])
def test_the_committed_catalog_bags_replay_with_their_speed_and_teeth(bag):
    path = REPO / 'bags' / bag
    if not (path / 'metadata.yaml').is_file():
        pytest.skip(f'{bag} is not in this checkout')
    rpm, z_p, z_g = replay_view(read_frames_bag(path).metadata)
    assert rpm is not None and rpm > 0 and z_p in (16, 32) and z_g in (24, 80)


def test_the_file_bridge_publishes_speed_rate_and_source_in_the_contract_keys(tmp_path):
    from gear_msgs_py.contract import UNIT
    from gear_msgs_py.file_bridge import bridge_metadata
    from gear_msgs_py.recording import load_recording

    csv = tmp_path / 'run.csv'
    np.savetxt(csv, np.sin(np.arange(2000) / 7.0)[:, None], header='acc', comments='')
    rec = load_recording(csv, fs_hz=25600.0)
    # FramePublisher adds rate, channel and unit to what the bridge gives it.
    meta = live({md.FS_HZ: rec.fs_hz, md.CHANNEL: 'a_py', md.UNIT_KEY: UNIT,
                 **bridge_metadata(rec, nominal_rpm=1500.0, unit='g')})
    assert md.nominal_rpm(meta) == 1500.0 and md.value_of(meta, md.FS_HZ) == 25600.0
    assert meta['source'] == 'measured' and meta['source_unit'] == 'g'
    assert md.nominal_rpm(live(bridge_metadata(rec, nominal_rpm=None, unit='g'))) is None


def test_the_sim_node_stream_metadata_carries_speed_teeth_rate_and_start():
    from gear_sim_node.model import SimConfig
    from gear_sim_node.model.ground_truth import stream_metadata

    config = SimConfig(rpm=4500.0, spalled_teeth=(0, 2))
    meta = live(stream_metadata(config, channel='a_py', start_ns=123))
    assert replay_view(meta) == (4500.0, 16, 24)
    assert md.value_of(meta, md.FS_HZ) == config.fs_hz
    assert md.value_of(meta, md.START_NS) == 123 and md.value_of(meta, md.H) == 1
    assert settings_from_metadata(meta, 'vibration/metadata')['rpm'] == 4500.0


def test_a_bag_of_an_older_gear_sim_synth_still_gives_its_speed():
    # Before the keys were unified, gear-sim synth wrote the speed as 'rpm'.
    old = {'rpm': '3000.0', 'teeth_pinion': '16', 'teeth_gear': '24', 'h': '-1'}
    assert replay_view(old) == (3000.0, 16, 24)
    assert md.metadata_text(old, legacy=True) == old  # the replay republishes it unchanged
