"""A bag being written is never left unreadable: SIGINT/SIGTERM remove it, kill -9 is salvaged."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow
GEAR_SIM = Path(sys.executable).parent / 'gear-sim'
DURATION_S = 150


def _default_sigint() -> None:
    # A job started in the background (``cmd &``) inherits SIGINT ignored, and Python then
    # installs no KeyboardInterrupt handler: the writer would not see the signal at all.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start_synth(out: Path) -> subprocess.Popen:
    return subprocess.Popen([str(GEAR_SIM), 'synth', '--out', str(out), '--rpm', '1500',
                             '--spalled-teeth', '0,2', '--duration', str(DURATION_S),
                             '--format', 'bag', '--quiet'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)


def _wait_for_partial(out: Path, proc: subprocess.Popen, min_bytes: int) -> Path:
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        for partial in out.parent.glob(f'.{out.name}.partial-*'):
            mcaps = list(partial.glob('*.mcap'))
            if mcaps and mcaps[0].stat().st_size >= min_bytes:
                return partial
        time.sleep(0.01)
    pytest.fail(f'no partial bag of {min_bytes} bytes appeared: {proc.communicate()}')


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_an_interrupted_writer_leaves_neither_a_partial_nor_a_half_bag(sig, tmp_path):
    out = tmp_path / 'run'
    proc = _start_synth(out)
    _wait_for_partial(out, proc, 3 << 20)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert 'interrupted' in err and 'Traceback' not in err, err
    assert not out.exists()
    assert not list(tmp_path.glob('.run.partial-*'))


def test_a_killed_writers_complete_chunks_are_recovered_as_a_readable_bag(tmp_path):
    from gear_msgs_py.bag import read_frames_bag
    from gear_msgs_py.bag.recover import find_partial_bags
    from gear_sim_node.model import SimConfig, simulate

    out = tmp_path / 'run'
    proc = _start_synth(out)
    _wait_for_partial(out, proc, 3 << 20)
    proc.kill()
    proc.wait()
    partials = find_partial_bags(tmp_path)
    assert len(partials) == 1 and not out.exists()
    rescued = tmp_path / 'rescued'
    done = subprocess.run([str(GEAR_SIM), 'recover', str(partials[0]), str(rescued)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    bag = read_frames_bag(rescued)
    n = bag.samples.shape[0]
    assert 2 * 65536 < n < DURATION_S * 65536
    assert n % 4096 == 0  # whole frames only
    assert bag.metadata['recovered_from'] == str(partials[0])
    assert bag.metadata['spalled_teeth'] == '0,2'
    reference = simulate(SimConfig(rpm=1500.0, spalled_teeth=(0, 2),
                                   duration_s=n / 65536.0)).a_py.astype(np.float32)
    assert np.array_equal(bag.samples, reference[:n])
