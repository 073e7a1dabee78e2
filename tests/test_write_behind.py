"""A streamed recompute writes each chunk on a thread of its own while the next one is computed
(pipeline._WriteBehind), and a chunk whose rows are all gas is evaluated on views of its columns:
the file is the same bit for bit, errors on either side still leave nothing, and the write in flight
always ends before the file is closed or removed."""
import threading
import time

import h5py
import numpy as np
import pytest
from fault_tools import copy_samples

import phantomeos_cli.io.write_h5 as write_h5
from phantomeos_cli.errors import OutputError
from phantomeos_cli.pipeline import plan, recompute_to_file
from phantomeos_cli.planning import Plan


@pytest.fixture
def star(tmp_path):
    copy_samples(tmp_path, "star_00000", "star.in")
    return tmp_path / "star_00000"


def _tmps(folder):
    return [p.name for p in folder.iterdir() if ".tmp" in p.name]


def _read(path):
    with h5py.File(path, "r") as f:
        return {k: f[k][()] for k in f if isinstance(f[k], h5py.Dataset)}


def test_chunks_are_written_on_another_thread_in_order_and_the_file_is_the_same(star, tmp_path, monkeypatch):
    threads, starts = [], []
    real = write_h5.H5Writer.write

    def spy(self, result, density, index):
        threads.append(threading.current_thread().name)
        starts.append(int(index[0]))
        time.sleep(0.01)  # a slow write: the next chunk is computed meanwhile and must still come after it
        return real(self, result, density, index)

    monkeypatch.setattr(write_h5.H5Writer, "write", spy)
    s = recompute_to_file(star, tmp_path / "many.eos.h5", chunk=400, threads=1)
    assert len(starts) == 8 and starts == sorted(starts)  # 3000 rows in chunks of 400, in file order
    assert set(threads) == {"phantom-eos-write_0"}
    threads.clear()
    recompute_to_file(star, tmp_path / "one.eos.h5")  # one chunk: written on the caller's thread
    assert threads == [threading.current_thread().name]
    many, one = _read(tmp_path / "many.eos.h5"), _read(tmp_path / "one.eos.h5")
    assert sorted(many) == sorted(one) and many["pressure"].shape == (s.n,) == (3000,)
    for k in one:
        assert np.array_equal(many[k].view(np.uint8), one[k].view(np.uint8)), k


def test_a_failed_write_stops_the_run_within_a_chunk_and_leaves_nothing(star, tmp_path, monkeypatch):
    real, written, evaluated = write_h5.H5Writer.write, [], []
    real_eval = Plan.evaluate_range

    def failing(self, result, density, index):
        written.append(int(index[0]))
        if len(written) == 3:
            raise OutputError(f"{self.path}: cannot write (No space left on device); free some space")
        return real(self, result, density, index)

    def counting(self, bounds):
        evaluated.append(bounds[0])
        return real_eval(self, bounds)

    monkeypatch.setattr(write_h5.H5Writer, "write", failing)
    monkeypatch.setattr(Plan, "evaluate_range", counting)
    with pytest.raises(OutputError, match="No space left"):
        recompute_to_file(star, tmp_path / "full.eos.h5", chunk=100, threads=1)
    assert len(written) == 3  # no chunk is written after the failure
    assert len(evaluated) <= 5  # at most the next chunk and the one submitted with it: not the 30 chunks
    assert not list(tmp_path.glob("*.eos.h5")) and not _tmps(tmp_path)


def test_an_error_in_the_next_chunk_waits_for_the_write_in_flight(star, tmp_path, monkeypatch):
    events = []
    real_write, real_abandon = write_h5.H5Writer.write, write_h5.H5Writer._abandon
    real_eval = Plan.evaluate_range

    def slow(self, result, density, index):
        time.sleep(0.2)
        out = real_write(self, result, density, index)
        events.append(("written", int(index[0])))
        return out

    def breaking(self, bounds):
        if bounds[0] == 1000:
            events.append(("error", 1000))
            raise KeyboardInterrupt  # Ctrl-C while the chunk before is being written
        return real_eval(self, bounds)

    def abandon(self):
        events.append(("abandon", None))
        return real_abandon(self)

    monkeypatch.setattr(write_h5.H5Writer, "write", slow)
    monkeypatch.setattr(write_h5.H5Writer, "_abandon", abandon)
    monkeypatch.setattr(Plan, "evaluate_range", breaking)
    with pytest.raises(KeyboardInterrupt):
        recompute_to_file(star, tmp_path / "int.eos.h5", chunk=500, threads=1)
    assert events.index(("written", 501)) < events.index(("abandon", None))  # chunk 2 finished first
    assert ("error", 1000) in events and events[-1] == ("abandon", None)
    assert not list(tmp_path.glob("*.eos.h5")) and not _tmps(tmp_path)
    monkeypatch.undo()
    recompute_to_file(star, tmp_path / "ok.eos.h5", chunk=500)  # libhdf5 and the thread left healthy
    assert _read(tmp_path / "ok.eos.h5")["pressure"].shape == (3000,)


def test_an_all_gas_chunk_is_evaluated_on_views_of_its_columns(star, monkeypatch):
    import phantomeos_cli.api as api

    seen = []
    real = api.evaluate

    def spy(model, state, params, quantities):
        seen.append(state)
        return real(model, state, params, quantities)

    monkeypatch.setattr(api, "evaluate", spy)
    pl = plan(star)
    chunk = pl.read(0, 3000)
    all_gas = pl.evaluate(chunk)
    assert np.shares_memory(seen[-1].u, chunk.columns["u"])  # no gathered copy
    assert np.array_equal(all_gas.rows, np.arange(3000)) and np.array_equal(all_gas.index, np.arange(1, 3001))
    keep = np.ones(3000, dtype=bool)
    keep[[5, 2999]] = False
    some = pl.evaluate(chunk, keep)
    assert not np.shares_memory(seen[-1].u, chunk.columns["u"])
    assert np.array_equal(some.index, np.flatnonzero(keep) + 1)
    for q in all_gas.result:
        assert np.array_equal(some.result[q], all_gas.result[q][keep], equal_nan=True), q
    assert np.array_equal(chunk.columns["u"], pl.read(0, 3000).columns["u"])  # the columns are left as read


@pytest.mark.parametrize("chunk, h5rows, select", [(3000, 64, None), (333, 64, None), (100, 128, None),
                                                   (500, 64, "index in 7:2950 and u > 0"), (250, 1024, None)])
def test_whole_hdf5_chunks_are_written_directly_and_the_file_holds_the_same_values(star, tmp_path, monkeypatch,
                                                                                    chunk, h5rows, select):
    """Whole chunks go to libhdf5 as they are (write_direct_chunk), the partial ones at either end of a
    write through the ordinary path; the file is compared with the in-memory recompute, bit for bit."""
    from phantomeos_cli.pipeline import recompute_dump

    monkeypatch.setattr(write_h5, "H5_CHUNK_ROWS", h5rows)
    direct = []
    real = h5py.h5d.DatasetID.write_direct_chunk

    class Spy:
        def __init__(self, real_id):
            self._id = real_id

        def __getattr__(self, name):
            return getattr(self._id, name)

        def write_direct_chunk(self, offsets, data, *a, **k):
            direct.append((offsets, len(data)))
            return real(self._id, offsets, data, *a, **k)

    real_put = write_h5.put_rows

    def put(ds, a, arr, chunk_rows):
        class D:  # the dataset, its low-level id spied
            id = Spy(ds.id)
            dtype = ds.dtype

            def __setitem__(self, key, value):
                ds[key] = value
        return real_put(D(), a, arr, chunk_rows)

    monkeypatch.setattr(write_h5, "put_rows", put)
    recompute_to_file(star, tmp_path / "out.eos.h5", chunk=chunk, threads=1, select=select)
    ref = recompute_dump(star, select=select)
    got = _read(tmp_path / "out.eos.h5")
    assert bool(direct) == (chunk >= 2 * h5rows)  # writes shorter than two chunks hold no whole aligned one
    assert all(off[0] % h5rows == 0 for off, _ in direct)  # only whole, aligned chunks
    assert np.array_equal(got["index"], ref.index) and got["index"].shape[0] == (2943 if select else 3000)
    assert np.array_equal(got["density"].view(np.uint64), ref.density.view(np.uint64))
    for q in ref.result:
        assert np.array_equal(got[q].view(np.uint64), np.asarray(ref.result[q]).view(np.uint64)), q
