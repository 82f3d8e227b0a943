"""Stationarity of the simulator: a steady state stays steady, at any chunking, for minutes.

At a speed with a whole number of revolutions per second the simulated signal is periodic
with a period of one second; nothing in the physics changes over time, so every 1-s block
must equal the next. Before the fix the output changed by itself after 6.5 s (CLI chunking)
or 31.9 s (sim_node chunking): rounding of the running angle moved a tooth entry across a
step boundary, and two parts of the simulator put it on different sides.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_sim_node.model.params import SimConfig
from gear_sim_node.model.simulator import Simulator

FS = 65536
#: Consecutive 1-s blocks may differ by this relative RMS at most (the issue's bound).
REL_TOL = 1e-6


def _rel_rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2)))


class _BlockChecker:
    """Cuts a stream into 1-s blocks and records the largest change between neighbours."""

    def __init__(self) -> None:
        self.pending: list[np.ndarray] = []
        self.filled = 0
        self.previous: np.ndarray | None = None
        self.worst = 0.0
        self.blocks = 0

    def feed(self, x: np.ndarray) -> None:
        while x.shape[0]:
            take = min(FS - self.filled, x.shape[0])
            self.pending.append(x[:take])
            self.filled += take
            x = x[take:]
            if self.filled == FS:
                block = np.concatenate(self.pending)
                if self.previous is not None:
                    self.worst = max(self.worst, _rel_rms(block, self.previous))
                self.previous = block
                self.pending, self.filled = [], 0
                self.blocks += 1


@pytest.mark.slow
@pytest.mark.parametrize('rpm', [900.0, 1500.0, 3000.0, 4500.0])
def test_every_second_equals_the_next_for_ten_minutes_at_any_chunking(rpm):
    sim = Simulator(SimConfig(rpm=rpm, spalled_teeth=(0, 2)))
    rng = np.random.default_rng(int(rpm))
    checker = _BlockChecker()
    # sim_node's chunk sizes are 64 .. 65536 samples; change them at random as a node whose
    # chunk_size parameter is set at run time would.
    while checker.blocks < 600:
        checker.feed(sim.step(int(rng.integers(64, 65537))))
    assert checker.worst <= REL_TOL


@pytest.mark.parametrize('tol_multiple', [-3.0, -2.0, -1.5, -1.0, -0.5, 0.5, 1.0, 1.5, 2.0, 3.0])
def test_output_is_continuous_while_a_tooth_entry_crosses_a_sample_instant(tol_multiple):
    # At 1500 rpm and 65,536 Hz a tooth enters exactly at every 4096th sample when tooth 0
    # enters at t = 0. Shifting the angle by a few 1e-9 pitch (the simulator's event
    # tolerance) puts those entries just before, at, or just after the sample instants; the
    # signal may move by as little as the shift, not by a step.
    base = SimConfig(rpm=1500.0, spalled_teeth=(0, 2), duration_s=0.25)
    pitch = 2.0 * math.pi / base.pair.pinion.teeth
    ref = Simulator(base).step(int(0.25 * FS))
    shifted = Simulator(base.replace(initial_angle_rad=tol_multiple * 1e-9 * pitch))
    assert _rel_rms(shifted.step(int(0.25 * FS)), ref) <= REL_TOL


def _steady_block(sim: Simulator, n: int = FS) -> np.ndarray:
    return sim.step(n)


@pytest.mark.parametrize('change', [{'rpm': 3000.0}, {'spalled_teeth': (0, 1)},
                                    {'input_torque_nm': 30.0, 'load_torque_nm': 45.0}])
def test_a_parameter_change_settles_to_the_steady_state_of_a_fresh_start(change):
    cfg = SimConfig(rpm=1500.0, spalled_teeth=(0, 2))
    sim = Simulator(cfg)
    sim.step(FS // 2)
    sim.update(**change)
    sim.step(FS)  # ramp (0.2 s) and decay of the transient
    angle = sim.pinion_angle_rad
    fresh = Simulator(cfg.replace(initial_angle_rad=angle, **change))
    assert _rel_rms(_steady_block(sim), _steady_block(fresh)) <= REL_TOL


@pytest.mark.slow
def test_gear_sim_synth_output_repeats_every_second_for_forty_seconds(tmp_path):
    out = tmp_path / 'run'
    gear_sim = Path(sys.executable).parent / 'gear-sim'
    subprocess.run([str(gear_sim), 'synth', '--out', str(out), '--rpm', '1500',
                    '--spalled-teeth', '0,2', '--duration', '40', '--format', 'npy'],
                   check=True, capture_output=True)
    x = np.load(out / 'a_py.npy')
    assert x.shape[0] == 40 * FS
    blocks = x.reshape(40, FS)
    worst = max(_rel_rms(blocks[i], blocks[i - 1]) for i in range(1, 40))
    assert worst <= REL_TOL
