"""Naming, checking and writing per-stream baselines (commissioning from diag_node)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from gear_diag_node.dsp.errors import DiagnosisError
from gear_diag_node.dsp.tsa import IntegrationConfig, record_baseline
from gear_diag_node.streaming import (
    BaselineFiles,
    Window,
    WindowIntegration,
    baseline_path,
    check_baseline_template,
    stream_label,
)
from gear_sim_node.model import SimConfig, simulate

FS = 65536.0


def test_every_namespace_gets_its_own_file_name():
    names = ['/', '', '/gearbox_1', '/plant/box_3', '/plant_box_3', '/a/b/c', '/a_b/c']
    labels = [stream_label(n) for n in names[1:]]
    assert stream_label('/') == 'root' and stream_label('') == 'root'
    assert stream_label('/plant/box_3') == 'plant-box_3'
    assert len(set(labels)) == len(labels)  # '-' is not a ROS name character: no collision
    assert baseline_path('/var/gear/{stream}.npz', '/plant/box_3') == '/var/gear/plant-box_3.npz'
    assert baseline_path('', '/gearbox_1') == ''
    assert baseline_path('/var/gear/one.npz', '/gearbox_1') == '/var/gear/one.npz'


@pytest.mark.parametrize(('template', 'streams', 'match'), [
    ('/tmp/base', 1, 'ending in .npz'),
    ('/tmp/base.npy', 0, 'ending in .npz'),
    ('/tmp/base.npz', 2, r'must hold \{stream\} when the node diagnoses 2 streams'),
])
def test_a_path_that_cannot_name_every_file_is_refused_naming_the_parameter(template, streams,
                                                                           match):
    with pytest.raises(DiagnosisError, match=match) as info:
        check_baseline_template('integration_baseline_save_path', template, streams=streams)
    assert 'integration_baseline_save_path=' in str(info.value)


def test_paths_that_can_are_accepted():
    check_baseline_template('x', '', streams=8)
    check_baseline_template('x', '/tmp/{stream}.npz', streams=8)
    check_baseline_template('x', '/tmp/one.npz', streams=1)
    check_baseline_template('x', '/tmp/shared.npz', streams=0)  # read: identical gearboxes


def _windows(x: np.ndarray, n: int):
    win, hop = int(FS), int(FS) // 4
    for w in range(n):
        yield Window(samples=x[w * hop:w * hop + win], stamp_ns=0, fs_hz=FS, index=w,
                     start_sample=w * hop)


def test_the_running_averages_become_the_baseline_an_offline_record_gives(tmp_path):
    x = simulate(SimConfig(rpm=1500.0, spalled_teeth=(), duration_s=4.0)).a_py
    cfg = IntegrationConfig()
    integration = WindowIntegration()
    with pytest.raises(DiagnosisError, match='no synchronous averages yet'):
        integration.baseline()
    for window in _windows(x, 13):
        integration.update(window, 25.0, cfg)
    live = integration.baseline()
    assert live.pinion.raw_revolutions > 60 and live.gear.raw_revolutions > 40
    offline = record_baseline(x[:int(FS) + 12 * int(FS) // 4], FS, 25.0)
    # The same samples averaged (the node's guard leaves the window ends out): alike.
    assert abs(live.pinion.raw_revolutions - offline.pinion.raw_revolutions) <= 3
    c = np.corrcoef(live.pinion.raw_mean, offline.pinion.raw_mean)[0, 1]
    assert c > 0.999, c

    path = tmp_path / 'site' / 'box.npz'
    assert live.save(path) == path
    assert sorted(os.listdir(path.parent)) == ['box.npz']  # no partial file left behind
    files = BaselineFiles()
    loaded = files.get(str(path))
    np.testing.assert_array_equal(loaded.pinion.raw_mean, live.pinion.raw_mean)
    # Rewritten (a new commissioning): read again, not the cached one.
    later = WindowIntegration()
    for window in _windows(x[int(FS):], 9):
        later.update(window, 25.0, cfg)
    os.utime(path, (1, 1))  # the rewrite below must change the mtime the cache keys on
    later.baseline().save(path)
    assert files.get(str(path)).pinion.raw_revolutions == later.baseline().pinion.raw_revolutions


def test_a_failed_write_leaves_the_old_baseline_and_no_partial_file(tmp_path, monkeypatch):
    x = simulate(SimConfig(rpm=1500.0, spalled_teeth=(), duration_s=2.0)).a_py
    integration = WindowIntegration()
    for window in _windows(x, 5):
        integration.update(window, 25.0, IntegrationConfig())
    base = integration.baseline()
    path = tmp_path / 'box.npz'
    base.save(path)
    before = path.read_bytes()

    def broken_savez(*args, **kwargs):
        raise OSError(28, 'No space left on device')

    monkeypatch.setattr(np, 'savez_compressed', broken_savez)
    with pytest.raises(OSError, match='No space left'):
        base.save(path)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ['box.npz']
