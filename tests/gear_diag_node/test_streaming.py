import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gear_diag_node.dsp.errors import StreamError
from gear_diag_node.streaming import Level, LevelHysteresis, SlidingWindow
from gear_msgs_py.codec import Continuity, FrameStamper

sys.path.insert(0, str(Path(__file__).parent))
from gear_signals import gear_signal

FS = 1024.0


def feed(sw, stamper, signal, sizes):
    windows, pos = [], 0
    for n in sizes:
        if pos >= signal.shape[0]:
            break
        _, out = sw.push(stamper.frame(signal[pos:pos + n]))
        windows.extend(out)
        pos += n
    return windows


@settings(max_examples=60, deadline=None)
@given(sizes=st.lists(st.integers(1, 700), min_size=5, max_size=60),
       window_s=st.sampled_from([1.0, 0.5]), hop_s=st.sampled_from([0.25, 0.5, 0.125]))
def test_windows_are_exact_slices_of_the_stream_whatever_the_frame_sizes(sizes, window_s, hop_s):
    hop_s = min(hop_s, window_s)
    signal = np.arange(sum(sizes), dtype=np.float32)
    stamper = FrameStamper(FS, 10**12)
    sw = SlidingWindow(window_s, hop_s)
    windows = feed(sw, stamper, signal, sizes)
    n_win, hop = round(window_s * FS), round(hop_s * FS)
    expected = max(0, (signal.shape[0] - n_win) // hop + 1)
    assert len(windows) == expected
    for k, w in enumerate(windows):
        np.testing.assert_array_equal(w.samples, signal[k * hop:k * hop + n_win])
        assert w.stamp_ns == stamper.stamp_of(k * hop)
        assert w.index == k


def test_a_gap_restarts_the_window_instead_of_splicing():
    stamper = FrameStamper(FS, 0)
    sw = SlidingWindow(1.0, 0.25)
    for _ in range(4):
        sw.push(stamper.frame(np.ones(256)))  # exactly one window's worth
    stamper.sample_index += 10  # 10 samples lost
    kind, out = sw.push(stamper.frame(np.full(256, 2.0)))
    assert kind is Continuity.GAP and out == []
    assert sw.counters.gaps == 1 and sw.counters.missing_samples == 10
    windows = []
    for _ in range(3):
        windows += sw.push(stamper.frame(np.full(256, 2.0)))[1]
    assert len(windows) == 1
    assert np.all(windows[0].samples == 2.0)  # no sample from before the gap
    assert windows[0].index == 0 and sw.counters.restarts == 1


def test_duplicates_and_reordering_restart_and_are_counted():
    stamper = FrameStamper(FS, 0)
    frames = [stamper.frame(np.zeros(128)) for _ in range(4)]
    sw = SlidingWindow(0.5, 0.25)
    kinds = [sw.push(f)[0] for f in (frames[0], frames[1], frames[1], frames[3], frames[2])]
    assert kinds == [Continuity.FIRST, Continuity.CONTIGUOUS, Continuity.DUPLICATE,
                     Continuity.GAP, Continuity.REORDERED]
    c = sw.counters
    assert (c.duplicates, c.gaps, c.reordered, c.restarts) == (1, 1, 1, 3)


@pytest.mark.parametrize(('window_s', 'hop_s', 'match'), [
    (0.0, 0.1, r'window_s=0.0 must be > 0 s'),
    (1.0, 0.0, r'hop_s=0.0 must be in \(0, window_s=1.0\]'),
    (1.0, 2.0, r'hop_s=2.0 must be in'),
])
def test_bad_window_parameters_are_rejected(window_s, hop_s, match):
    with pytest.raises(StreamError, match=match):
        SlidingWindow(window_s, hop_s)


def test_one_noisy_window_does_not_flip_the_state():
    h = LevelHysteresis(raise_after=2, clear_after=3)
    seq = [Level.OK, Level.ERROR, Level.OK, Level.OK]
    assert [h.update(x) for x in seq] == [Level.OK] * 4
    assert [h.update(x) for x in [Level.ERROR, Level.ERROR]] == [Level.OK, Level.ERROR]
    assert [h.update(x) for x in [Level.OK, Level.ERROR, Level.OK, Level.OK]] == [Level.ERROR] * 4
    assert h.update(Level.OK) == Level.OK


def test_warn_then_error_escalates_through_the_lowest_common_level():
    h = LevelHysteresis(raise_after=2, clear_after=2)
    assert [h.update(x) for x in [Level.WARN, Level.ERROR, Level.ERROR]] == [
        Level.OK, Level.WARN, Level.ERROR]
    assert [h.update(x) for x in [Level.WARN, Level.WARN]] == [Level.ERROR, Level.WARN]
    assert h.mark_stale() is Level.STALE


@pytest.mark.parametrize('after, expected', [
    ([Level.OK, Level.OK], Level.OK),
    ([Level.ERROR, Level.ERROR], Level.ERROR),
    ([Level.ERROR, Level.OK], Level.OK),
    ([Level.WARN, Level.ERROR], Level.WARN),
])
def test_after_stale_one_window_gives_neither_an_all_clear_nor_an_alarm(after, expected):
    h = LevelHysteresis(raise_after=2, clear_after=3)
    for raw in (Level.ERROR, Level.ERROR):
        h.update(raw)
    h.mark_stale()
    assert h.update(after[0]) is Level.STALE
    assert h.update(after[1]) is expected


def test_bad_hysteresis_parameters_are_rejected():
    with pytest.raises(StreamError, match=r'raise_after=0 must be an integer >= 1'):
        LevelHysteresis(raise_after=0)
    with pytest.raises(StreamError, match=r'STALE is set by the node'):
        LevelHysteresis().update(Level.STALE)


def bearing_like_signal(order: float, *, rpm: float = 1500.0, seed: int = 0) -> np.ndarray:
    """The healthy gear signal plus 5 kHz resonance impulses at ``order`` x the pinion rate."""
    fs = 65536.0
    x = gear_signal(noise_std=0.3, seed=seed, rpm=rpm)
    rng = np.random.default_rng(seed + 100)
    tt = np.arange(400) / fs
    ir = np.exp(-0.04 * 2 * np.pi * 5000.0 * tt) * np.sin(2 * np.pi * 5000.0 * tt)
    period = 60.0 / (rpm * order)
    for t0 in np.arange(0.0013, x.size / fs - 400 / fs, period):
        i = int(round(t0 * fs))
        x[i:i + ir.size] += 3.0 * rng.uniform(0.9, 1.1) * ir
    return x


@pytest.fixture(scope='module')
def diagnoses():
    """Real :func:`diagnose` results: healthy, one spalled pinion tooth, a BPFO-like fault."""
    from gear_diag_node.dsp.config import DiagnosisConfig
    from gear_diag_node.dsp.pipeline import diagnose

    cfg = DiagnosisConfig(fs_hz=65536.0, rpm=1500.0, method='fk',
                          families=('pinion=1@pinion', 'gear=1@gear', 'BPFO=3.57@pinion'))
    return {
        'healthy': diagnose(gear_signal(noise_std=0.3, seed=1), cfg),
        'tooth': diagnose(gear_signal(spalled=(3,), noise_std=0.3, seed=2), cfg),
        'double': diagnose(gear_signal(spalled=(3, 5), noise_std=0.3, seed=4), cfg),
        'bearing': diagnose(bearing_like_signal(3.57, seed=3), cfg),
    }


def test_a_configured_non_tooth_family_on_the_pinion_warns_and_a_tooth_fault_is_an_error(
        diagnoses):
    from gear_diag_node.streaming import classify_window

    bearing = diagnoses['bearing']
    # The case that read as a tooth fault: a family of the pinion shaft at order 3.57.
    assert bearing.fault_detected and bearing.fault_kind == 'non_tooth'
    assert bearing.fault_family == 'BPFO' and bearing.faulty_shaft == 'pinion'
    assert classify_window(bearing.to_dict()) is Level.WARN
    assert diagnoses['tooth'].fault_kind == 'single_tooth'
    assert classify_window(diagnoses['tooth'].to_dict()) is Level.ERROR
    assert diagnoses['double'].fault_kind == 'double_tooth'
    assert classify_window(diagnoses['double'].to_dict()) is Level.ERROR
    assert not diagnoses['healthy'].fault_detected
    assert classify_window(diagnoses['healthy'].to_dict()) is Level.OK


@pytest.mark.parametrize(('kurtosis', 'level'), [
    (8.0, Level.WARN), (3.1, Level.OK), (float('nan'), Level.OK)])
def test_an_impulsive_window_without_a_family_warns_above_the_kurtosis_threshold(
        diagnoses, kurtosis, level):
    import dataclasses

    from gear_diag_node.streaming import classify_window

    healthy = dataclasses.replace(diagnoses['healthy'], kurtosis=kurtosis)
    assert classify_window(healthy.to_dict(), kurtosis_warn=4.0) is level
    # A matched family decides whatever the kurtosis.
    tooth = dataclasses.replace(diagnoses['tooth'], kurtosis=kurtosis)
    assert classify_window(tooth.to_dict(), kurtosis_warn=4.0) is Level.ERROR


def test_windows_carry_their_run_and_start_sample():
    from gear_msgs_py.codec import Frame

    stamper = FrameStamper(FS, 10**12)
    sw = SlidingWindow(1.0, 0.25)
    windows = feed(sw, stamper, np.zeros(3000, np.float32), [100] * 30)
    assert [w.start_sample for w in windows] == [256 * k for k in range(len(windows))]
    assert {w.run for w in windows} == {0}
    later = stamper.stamp_of(5000)  # a gap: the next run starts counting again
    _, out = sw.push(Frame(samples=np.zeros(1100, np.float32), stamp_ns=later, fs_hz=FS))
    assert [(w.run, w.start_sample) for w in out] == [(1, 0)]


def test_queue_never_blocks_the_producer_and_keeps_the_latest_window():
    import threading
    import time

    from gear_diag_node.streaming import FairWindowQueue

    queue = FairWindowQueue(['s'])
    release = threading.Event()
    taken = []

    def slow_consumer():
        while True:
            got = queue.get(timeout_s=1.0)
            if got is None:
                if queue.closed:
                    return
                continue
            taken.append(got[1])
            release.wait(5.0)  # a window that takes long to diagnose
            queue.done(got[0])

    worker = threading.Thread(target=slow_consumer)
    worker.start()
    t0 = time.perf_counter()
    queue.put('s', 0)
    deadline = time.monotonic() + 5.0
    while not taken and time.monotonic() < deadline:
        time.sleep(0.001)
    for k in range(1, 1001):  # the consumer is stuck on window 0 meanwhile
        queue.put('s', k)
    put_time = time.perf_counter() - t0
    release.set()
    deadline = time.monotonic() + 5.0
    while len(taken) < 2 and time.monotonic() < deadline:
        time.sleep(0.001)
    queue.close()
    worker.join(5.0)
    assert taken == [0, 1000]  # the newest window, not a backlog
    assert queue.skipped == {'s': 999} and queue.taken == 2
    assert put_time < 1.0  # 1000 puts while the consumer was busy: none waited for it
    assert queue.get(timeout_s=0.0) is None


def _drain(queue):
    out = []
    while (got := queue.get(timeout_s=0.0)) is not None:
        out.append(got)
        queue.done(got[0])
    return out


def test_a_backlog_delays_windows_instead_of_skipping_them_and_drops_the_oldest():
    from gear_diag_node.dsp.errors import StreamError
    from gear_diag_node.streaming import FairWindowQueue

    queue = FairWindowQueue(['s'], backlog=3)
    for k in range(3):  # the diagnosis is busy: three windows wait, none is lost
        queue.put('s', k)
    assert queue.skipped['s'] == 0
    assert [item for _, item in _drain(queue)] == [0, 1, 2]  # oldest first
    for k in range(3, 1001):  # the diagnosis stays slower than the hop
        queue.put('s', k)
    assert queue.skipped['s'] == 1001 - 3 - 3
    assert [item for _, item in _drain(queue)] == [998, 999, 1000]
    queue.put('s', 'a')
    queue.clear('s')  # a restart drops what waits, without counting it as skipped
    assert queue.get(timeout_s=0.0) is None and queue.skipped['s'] == 995
    assert queue.waiting() == 0
    with pytest.raises(StreamError, match='backlog=0 must be >= 1'):
        FairWindowQueue(['s'], backlog=0)
    with pytest.raises(StreamError, match='each once'):
        FairWindowQueue(['s', 's'])


def test_the_queue_serves_streams_oldest_first_and_one_window_of_a_stream_at_a_time():
    from gear_diag_node.streaming import FairWindowQueue

    queue = FairWindowQueue(['a', 'b', 'c'], backlog=2)
    for stream, item in [('a', 'a0'), ('b', 'b0'), ('a', 'a1'), ('c', 'c0'), ('b', 'b1')]:
        queue.put(stream, item)
    assert queue.get(timeout_s=0.0) == ('a', 'a0')  # the oldest, and 'a' is now held
    # a1 is older than c0 and b1, but 'a' is held: another worker gets the next stream's
    assert queue.get(timeout_s=0.0) == ('b', 'b0')
    assert queue.get(timeout_s=0.0) == ('c', 'c0')
    assert queue.get(timeout_s=0.0) is None  # everything left belongs to a held stream
    queue.done('b')
    assert queue.get(timeout_s=0.0) == ('b', 'b1')
    queue.done('a')
    assert queue.get(timeout_s=0.0) == ('a', 'a1')  # in order, after a0 was done
    assert queue.waiting() == 0 and queue.skipped == {'a': 0, 'b': 0, 'c': 0}


def test_beyond_the_shared_backlog_the_stream_with_most_waiting_loses_its_oldest():
    from gear_diag_node.streaming import FairWindowQueue

    queue = FairWindowQueue(['a', 'b'], backlog=2)  # 4 windows in all
    queue.put('b', 'b0')
    for k in range(4):  # 'a' falls behind: it may use the room 'b' does not need...
        queue.put('a', f'a{k}')
    # ...until the total is exceeded: then 'a' (3 waiting against 1) loses its oldest, not b
    assert queue.skipped == {'a': 1, 'b': 0} and queue.waiting() == 4
    queue.put('b', 'b1')
    assert queue.skipped == {'a': 2, 'b': 0}
    queue.put('b', 'b2')  # now 'b' has the most waiting (3 against 2): it loses b0
    assert queue.skipped == {'a': 2, 'b': 1}
    # b has waited since b0 arrived (a dropped window does not reset a stream's wait), a
    # since a0: b first, then round robin
    assert [item for _, item in _drain(queue)] == ['b1', 'a2', 'b2', 'a3']
    # a tie between the longest: the one whose oldest window is oldest loses it
    queue = FairWindowQueue(['a', 'b', 'c'], backlog=1)
    for stream, item in [('a', 'a0'), ('b', 'b0'), ('a', 'a1'), ('b', 'b1')]:
        queue.put(stream, item)
    assert queue.skipped == {'a': 1, 'b': 0, 'c': 0}
    assert [item for _, item in _drain(queue)] == ['a1', 'b0', 'b1']


@pytest.mark.parametrize('served_after', [(0, 3, 5), (2, 6), (1,)])
def test_an_overloaded_queue_shares_the_diagnosis_equally_whatever_the_phases(served_after):
    """Eight periodic streams, windows due in a fixed order, a diagnosis that takes 3, 2 or
    1 of every 8: each stream gets the same share. (Oldest window first with the drops
    alone locked onto the phases: the streams due right after a hand-out lost 393-396 of
    400 windows, the others none.)"""
    from gear_diag_node.streaming import FairWindowQueue

    queue = FairWindowQueue(range(8), backlog=4)
    served = [0] * 8
    for k in range(400):
        for stream in range(8):
            queue.put(stream, (k, stream))
            if stream in served_after:
                got = queue.get(timeout_s=0.0)
                served[got[0]] += 1
                queue.done(got[0])
    share = 400 * len(served_after) // 8
    assert all(abs(n - share) <= 1 for n in served), served
    assert max(queue.skipped.values()) - min(queue.skipped.values()) <= 1, queue.skipped
    assert sum(served) + sum(queue.skipped.values()) + queue.waiting() == 3200


def test_a_waiting_worker_wakes_when_the_stream_it_needs_is_done():
    import threading

    from gear_diag_node.streaming import FairWindowQueue

    queue = FairWindowQueue(['a'])
    queue.put('a', 0)
    assert queue.get(timeout_s=0.0) == ('a', 0)
    queue.put('a', 1)
    got = []
    second = threading.Thread(target=lambda: got.append(queue.get(timeout_s=10.0)))
    second.start()
    second.join(0.2)
    assert second.is_alive() and not got  # window 1 waits for window 0 to be done
    queue.done('a')
    second.join(5.0)
    assert got == [('a', 1)]


def test_stream_namespaces_are_checked_with_the_parameter_and_the_form_named():
    from gear_diag_node.streaming import stream_namespaces

    assert stream_namespaces(['']) == () and stream_namespaces(None) == ()
    assert stream_namespaces(['/gearbox_1', '', '/plant/gearbox_2']) == (
        '/gearbox_1', '/plant/gearbox_2')
    for bad in ('gearbox_1', '/gearbox_1/', '/gear box', '/1st', '//a', '/a-b'):
        with pytest.raises(StreamError, match=r"streams\[1\]=.* is not a namespace: "
                                              r"expected an absolute ROS namespace such as "
                                              r"'/gearbox_0'"):
            stream_namespaces(['/ok', bad])
    with pytest.raises(StreamError, match=r"streams\[2\]='/a' is listed twice"):
        stream_namespaces(['/a', '/b', '/a'])


def test_the_shipped_backlog_holds_one_window_length_of_signal():
    from gear_diag_node.parameters import default_config_path, read_parameter_file

    p = read_parameter_file(default_config_path())
    assert p['window_backlog'] * p['hop_s'] == pytest.approx(p['window_s'])


def test_the_raw_kurtosis_warning_is_off_by_default(diagnoses):
    import dataclasses

    from gear_diag_node.streaming import classify_window

    # A healthy model gear reads 9.9, healthy SpectraQuest records 4-7: no WARN from that.
    healthy = dataclasses.replace(diagnoses['healthy'], kurtosis=9.9)
    assert classify_window(healthy.to_dict()) is Level.OK


def _windows(x, win=65536, hop=16384):
    from gear_diag_node.streaming import Window

    for i, start in enumerate(range(0, x.size - win + 1, hop)):
        yield Window(samples=x[start:start + win], stamp_ns=0, fs_hz=65536.0, index=i,
                     start_sample=start)


def test_window_integration_accumulates_across_windows_and_refreshes_once_per_second():
    from gear_diag_node.dsp.tsa import IntegrationConfig
    from gear_diag_node.streaming import WindowIntegration, integrated_values

    x = gear_signal(duration_s=4.0, spalled=(3, 5), noise_std=3.0, seed=8)
    integ = WindowIntegration()
    cfg = IntegrationConfig(evaluate_every_s=1.0)
    results = [integ.update(w, 25.0, cfg) for w in _windows(x)]
    revs = [r.revolutions for r in results]
    # The last result is of the averages up to 1 s + EVALUATION_STEPS - 1 hops (44
    # revolutions) before the last window (about 95 revolutions averaged by then).
    assert revs == sorted(revs) and revs[-1] > 50
    # Re-evaluated at most once per second of new signal: results repeat in between.
    assert len({id(r) for r in results}) <= 1 + 4
    values = integrated_values(results[-1])
    assert values['integrated_fault_detected'] is True and values['integrated_h_estimate'] == 1
    assert values['integrated_revolutions'] == revs[-1]


def test_window_integration_drops_the_averages_without_a_speed():
    from gear_diag_node.dsp.tsa import IntegrationConfig
    from gear_diag_node.streaming import WindowIntegration, integrated_values

    x = gear_signal(duration_s=2.0, spalled=(3, 5), noise_std=0.3, seed=8)
    integ = WindowIntegration()
    windows = list(_windows(x))
    assert integ.update(windows[0], 25.0, IntegrationConfig()) is not None
    assert integ.update(windows[1], None, IntegrationConfig()) is None
    values = integrated_values(None)
    assert values['integrated_fault_detected'] is False
    assert values['integrated_revolutions'] == 0
    assert np.isnan(values['integrated_h_estimate'])


def test_an_integrated_spall_raises_the_window_level_to_error():
    from gear_diag_node.streaming import classify_window

    quiet = {'fault_detected': False, 'fault_kind': 'healthy', 'kurtosis': 3.0}
    assert classify_window(quiet) is Level.OK
    assert classify_window({**quiet, 'integrated_fault_detected': True}) is Level.ERROR
    assert classify_window({**quiet, 'integrated_fault_detected': False}) is Level.OK
