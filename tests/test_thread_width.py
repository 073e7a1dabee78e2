"""How many threads a streamed recompute evaluates chunks on (parallel.WidthControl, issue 23 target 4):
the model that decides it, the ordered map that follows it chunk by chunk, and a recompute that changes
its width mid-run and still writes the file of one thread, bit for bit."""
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from phantomeos_cli import parallel
from phantomeos_cli.pipeline import recompute_to_file

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from make_big_dump import make  # noqa: E402


# ------------------------------------------------------------------ the model
def test_a_write_bound_recompute_gets_one_thread():
    # ieos 2 at 1e8 on two cores (bench_scale at fd6699e, seconds for the whole dump): compute 1.37
    # thread-seconds (read 0.43, density 0.22, EOS 0.72), write 1.69: a second compute thread cannot
    # shorten the write and would take CPU from it
    assert parallel.best_width(1.37, 0.05, 1.69, max_width=2, cores=2) == 1


def test_a_compute_bound_recompute_gets_every_thread():
    # ieos 20 at 1e8: compute 66.5 thread-seconds, write 6.8
    assert parallel.best_width(66.5, 0.5, 6.8, max_width=2, cores=2) == 2
    # on eight cores with a small write every thread counts
    assert parallel.best_width(66.5, 0.1, 0.5, max_width=8, cores=8) == 8
    # the caller and the writer share the eight cores: a seventh thread is within GAIN of an eighth
    assert parallel.best_width(66.5, 0.5, 6.8, max_width=8, cores=8) == 7


def test_a_near_tie_stays_at_fewer_threads():
    # ieos 12 at 1e8: compute 3.96, write 3.58: two threads would save under GAIN of the wall time
    one = parallel.predicted_seconds(1, 3.96, 0.1, 3.58, cores=2)
    two = parallel.predicted_seconds(2, 3.96, 0.1, 3.58, cores=2)
    assert two < one <= (1 + parallel.GAIN) * two
    assert parallel.best_width(3.96, 0.1, 3.58, max_width=2, cores=2) == 1


def test_threads_are_added_only_while_they_shorten_the_run():
    # compute 3 s, write 1 s, 8 cores: three compute threads bring the compute to the write, a fourth
    # cannot help
    assert parallel.best_width(3.0, 0.0, 1.0, max_width=8, cores=8) == 3
    # the caller's own work bounds it too
    assert parallel.best_width(3.0, 2.0, 0.1, max_width=8, cores=8) == 2


def test_one_core_never_gets_more_than_one_thread():
    assert parallel.best_width(100.0, 0.1, 1.0, max_width=4, cores=1) == 1


def test_the_prediction_is_bounded_by_the_cpu_the_threads_share():
    # two compute threads plus the caller and the writer on two cores: every second of CPU counts
    assert parallel.predicted_seconds(2, 4.0, 0.0, 1.0, cores=2) == pytest.approx(2.5)
    assert parallel.predicted_seconds(2, 4.0, 0.0, 1.0, cores=4) == pytest.approx(2.0)
    assert parallel.predicted_seconds(1, 4.0, 0.5, 1.0, cores=4) == pytest.approx(4.5)


# ------------------------------------------------------------------ the controller
def _chunk(ctl, compute, caller, write=None):
    ctl._add("compute", compute)  # as timed() reports it from a compute thread
    ctl.handled(caller)
    if write is not None:
        ctl.written(write)


def test_the_controller_waits_for_measurements_and_leaves_out_the_first_chunk():
    ctl = parallel.WidthControl(2, start=2, cores=2)
    assert ctl.width() == 2  # nothing measured yet: the start
    # the first chunk pays the kernels' loading and the first write lays out the file: left out
    _chunk(ctl, 100.0, 0.0, 50.0)
    for _ in range(2):
        _chunk(ctl, 0.5, 0.01, 1.0)
    assert ctl.width() == 1  # write-bound on what was measured after the first chunk
    for _ in range(8):  # the window moves: compute-bound now
        _chunk(ctl, 5.0, 0.01, 1.0)
    assert ctl.width() == 2
    assert ctl.chunks == {2: 2, 1: 1}


def test_the_first_chunk_does_not_count_towards_the_window():
    ctl = parallel.WidthControl(2, start=1, cores=2)
    _chunk(ctl, 100.0, 0.0, 1.0)  # counted, the medians of two chunks would be compute-bound: two threads
    _chunk(ctl, 0.5, 0.01, 1.0)
    ctl.written(1.0)
    assert ctl.width() == 1  # one chunk measured: the start stands


def test_the_first_write_does_not_count_towards_the_window():
    ctl = parallel.WidthControl(2, start=2, cores=2)
    for _ in range(4):
        _chunk(ctl, 5.0, 0.01)
    ctl.written(50.0)  # counted, the medians would be write-bound: one thread
    ctl.written(1.0)
    assert ctl.width() == 2  # one write measured: the start stands


def test_the_controller_keeps_its_start_until_every_stage_is_measured():
    ctl = parallel.WidthControl(2, start=1, cores=2)
    for _ in range(5):
        _chunk(ctl, 10.0, 0.0)
    assert ctl.width() == 1  # no write measured: the start stands
    for _ in range(3):
        ctl.written(1.0)
    assert ctl.width() == 2


def test_more_threads_only_for_a_clear_gain_fewer_at_a_near_tie():
    # compute 1.6, write 1.0 on two cores: two threads are predicted 0.8 of one (1.3 against 1.6)
    one = parallel.predicted_seconds(1, 1.6, 0.0, 1.0, cores=2)
    two = parallel.predicted_seconds(2, 1.6, 0.0, 1.0, cores=2)
    assert two < (1 - parallel.GAIN) * one and two > (1 - parallel.GAIN_UP) * one
    assert parallel.best_width(1.6, 0.0, 1.0, max_width=2, cores=2) == 2
    up = parallel.WidthControl(2, start=1, cores=2)
    down = parallel.WidthControl(2, start=2, cores=2)
    for ctl in (up, down):
        for _ in range(4):
            _chunk(ctl, 1.6, 0.0, 1.0)
    assert up.width() == 1  # not worth the move up
    assert down.width() == 2  # and not a reason to move down


def test_compute_is_measured_in_cpu_time_of_the_thread_that_ran_it():
    import time

    ctl = parallel.WidthControl(2, start=1, cores=2)

    def sleepy(x):
        time.sleep(0.05)  # a wait is not work
        return x

    def busy(x):
        t = time.thread_time()
        while time.thread_time() - t < 0.05:
            pass
        return x

    run_sleepy, run_busy = ctl.timed(sleepy), ctl.timed(busy)
    assert run_sleepy(1) == 1  # the first: left out
    assert run_sleepy(2) == 2 and run_busy(3) == 3
    got = list(ctl._window["compute"])
    assert len(got) == 2
    assert got[0] < 0.02 and got[1] >= 0.05


# ------------------------------------------------------------------ the ordered map
def test_the_map_follows_its_width_item_by_item_and_keeps_the_order():
    widths = iter([2, 2, 1, 1, 2, 2, 2, 1, 2, 1])
    seen = []
    caller = threading.get_ident()

    def func(x):
        seen.append((x, threading.get_ident() == caller))
        return x * x

    out = list(parallel.imap_ordered(func, range(10), 2, width=lambda: next(widths)))
    assert out == [x * x for x in range(10)]
    in_caller = {x for x, here in seen if here}
    assert in_caller == {2, 3, 7, 9}  # width 1: in the caller's thread, as with one thread


def test_the_map_at_width_one_finishes_the_items_in_flight_first():
    order = []
    release = threading.Event()

    def func(x):
        if x == 0:
            release.wait(5)  # the pool's item is slow: the caller's must still come after it
        order.append(x)
        return x

    widths = iter([2, 1])
    gen = parallel.imap_ordered(func, range(2), 2, width=lambda: next(widths))
    threading.Timer(0.2, release.set).start()
    assert list(gen) == [0, 1]
    assert order == [0, 1]


def _counting(result):
    """A 20 ms task returning result(x), and the record of how many such tasks ran at once at most."""
    lock, state = threading.Lock(), {"now": 0, "peak": 0}

    def func(x):
        with lock:
            state["now"] += 1
            state["peak"] = max(state["peak"], state["now"])
        time.sleep(0.02)
        with lock:
            state["now"] -= 1
        return result(x)

    return func, state


def _peak_concurrency(threads, width, n=16, ahead=None):
    func, state = _counting(lambda x: x)
    out = list(parallel.imap_ordered(func, range(n), threads, ahead=ahead, width=lambda: width))
    assert out == list(range(n))
    return state["peak"]


def test_a_width_bounds_the_items_running_at_once_whatever_the_pool_size():
    list(parallel.imap_ordered(lambda x: x, range(8), 6))  # the shared pool now has six threads
    assert _peak_concurrency(4, 2) == 2  # an item queued ahead waits for a free slot, it does not run
    assert _peak_concurrency(3, 3) == 3
    assert _peak_concurrency(2, 2) == 2  # a pool larger than the call's threads runs no more than them
    assert _peak_concurrency(2, 2, ahead=5) == 2


def test_map_ordered_runs_no_more_than_its_threads_in_a_larger_pool():
    list(parallel.imap_ordered(lambda x: x, range(8), 6))
    func, state = _counting(lambda x: -x)
    assert parallel.map_ordered(func, list(range(8)), 2) == [-x for x in range(8)]
    assert state["peak"] == 2


def test_items_not_started_when_the_caller_stops_are_skipped():
    started = []

    def func(x):
        started.append(x)
        time.sleep(0.01 if x == 0 else 0.3)  # 0 frees its slot at once, the others hold theirs
        return x

    gen = parallel.imap_ordered(func, range(10), 4, ahead=6, width=lambda: 2)
    assert next(gen) == 0  # six submitted, two running, the others waiting for a slot
    gen.close()
    time.sleep(0.5)
    assert len(started) <= 3, started  # 0, 1 and at most the one that took 0's slot before the close


def test_nan_timings_give_one_thread():
    nan = float("nan")
    assert parallel.best_width(nan, 0.0, 1.0, max_width=2, cores=2) == 1
    assert parallel.best_width(1.0, nan, nan, max_width=4, cores=4) == 1


# ------------------------------------------------------------------ a recompute that changes width
@pytest.mark.parametrize("ieos", [2, 20])
def test_a_recompute_that_changes_width_writes_the_file_of_one_thread(tmp_path, monkeypatch, ieos):
    dump = make(tmp_path, 3001, ieos)
    ref = tmp_path / "one.h5"
    recompute_to_file(dump, ref, chunk=256, threads=1)  # 12 chunks
    pattern = iter([1, 2, 2, 1, 2, 1, 1, 2, 2, 2, 1, 2] * 4)
    monkeypatch.setattr(parallel, "best_width", lambda *a, **k: next(pattern))
    monkeypatch.setattr(parallel, "GAIN_UP", -1e9)  # every move up taken
    monkeypatch.setattr(parallel.WidthControl, "WINDOW_MIN", 1)  # decide as soon as each stage is measured
    threads = set()
    real = parallel.imap_ordered

    def spy(func, items, n, ahead=None, width=None):
        def f(x):
            threads.add(threading.current_thread().name.startswith("phantom-eos"))
            return func(x)
        return real(f, items, n, ahead, width)

    monkeypatch.setattr(parallel, "imap_ordered", spy)
    out = tmp_path / "mixed.h5"
    s = recompute_to_file(dump, out, chunk=256, threads=2)
    assert threads == {True, False}  # chunks ran on the pool and in the caller
    assert sum(s.widths.values()) == 12 and set(s.widths) == {1, 2}
    assert "chunks" in s.profile_line() and "on 2 threads" in s.profile_line()
    with h5py.File(ref, "r") as fa, h5py.File(out, "r") as fb:
        names = [k for k in fa if isinstance(fa[k], h5py.Dataset)]
        assert "pressure" in names
        for k in names:
            x, y = fa[k][()], fb[k][()]
            assert x.shape == y.shape == (3001,), k
            assert np.array_equal(x.view(np.uint8), y.view(np.uint8)), k


def test_ieos_2_starts_on_one_thread_and_ieos_20_on_every_thread(tmp_path):
    # the registry's thread_split is the start, before anything is measured (3 chunks: too few to change)
    got = {}
    for ieos in (2, 20):
        dump = make(tmp_path, 700, ieos)
        s = recompute_to_file(dump, tmp_path / f"{ieos}.h5", chunk=256, threads=2)
        got[ieos] = s.widths
    assert got[2] == {1: 3}
    assert got[20] == {2: 3}


def test_one_thread_and_one_chunk_use_no_controller(tmp_path):
    dump = make(tmp_path, 700, 20)
    assert recompute_to_file(dump, tmp_path / "a.h5", chunk=256, threads=1).widths == {}
    assert recompute_to_file(dump, tmp_path / "b.h5", chunk=1000, threads=2).widths == {}


def test_profile_counts_the_chunks_on_each_thread_count(tmp_path):
    from click.testing import CliRunner

    from phantomeos_cli.cli import cli

    dump = make(tmp_path, 700, 2)
    res = CliRunner().invoke(cli, ["recompute", str(dump), "-o", str(tmp_path / "o.h5"), "--chunk", "256",
                                   "--threads", "2", "--profile", "-j", "1", "--no-history"])
    assert res.exit_code == 0, res.output
    line = next(x for x in res.output.splitlines() if "particles/s" in x)
    assert line.endswith("; chunks 3 on 1 thread"), line
