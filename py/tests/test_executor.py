"""Sampling on an executor: a ProcessPoolExecutor and a Dask LocalCluster of two worker processes
give the in-process transformation; failed chunks are retried, then reported with their points;
the on-disk cache lets a rerun skip finished chunks; Ctrl-C stops a waiting transformation."""
import concurrent.futures as cf
import os
import signal
import threading
import time

import numpy as np
import pytest

import tpkit
from tpkit.executor import ExecutorSampler, InlineExecutor

DOMAIN = [(-1.0, 1.0), (0.0, 1.5), (-2.0, 2.0)]
SIZES = [9, 10, 11]


def model3(P):
    """The suite's 3-parameter 2 x 3 model, vectorised (module level: picklable by reference)."""
    x, y, z = P.T
    return np.stack([np.stack([np.ones_like(x), x * x, np.exp(y) * x], -1),
                     np.stack([np.sin(z), 2.0 - x * y * z, 0.5 * (z * z + y)], -1)], 1)


class Flaky:
    """The model, failing the first ``fails`` attempts at every chunk (a marker file per chunk,
    named by its first point, counts the attempts across processes)."""

    def __init__(self, folder, fails):
        self.folder, self.fails = folder, fails

    def __call__(self, P):
        if len(P) == 1:  # the transformation's dtype probe at the centre of Omega
            return model3(P)
        key = os.path.join(self.folder, f"{P[0, 0]:+.6f}{P[0, 1]:+.6f}{P[0, 2]:+.6f}")
        tries = open(key).read().count("x") if os.path.exists(key) else 0
        with open(key, "a") as fh:
            fh.write("x")
        if tries < self.fails:
            raise RuntimeError(f"worker lost (attempt {tries + 1})")
        return model3(P)


def assert_same_model(a, b):
    assert a.ranks == b.ranks
    for sa, sb in zip(a.singular_values, b.singular_values):
        np.testing.assert_allclose(sa[: len(sb)], sb[: len(sa)], rtol=1e-12)
    np.testing.assert_allclose(a.core, b.core, rtol=0, atol=1e-12 * np.max(np.abs(b.core)))


@pytest.mark.parametrize("sampling", ["full", "cross"])
def test_a_process_pool_gives_the_in_process_transformation(sampling):
    local = tpkit.transform(model3, DOMAIN, SIZES, vectorized=True, mask="none", sampling=sampling, accuracy_points=0)
    with cf.ProcessPoolExecutor(2) as ex:
        pooled = tpkit.transform(model3, DOMAIN, SIZES, vectorized=True, mask="none", sampling=sampling, accuracy_points=0,
                                 executor=ex, chunk=64)
    assert_same_model(pooled, local)


def test_a_dask_local_cluster_gives_the_in_process_transformation():
    distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed")
    local = tpkit.transform(model3, DOMAIN, SIZES, vectorized=True, mask="none", accuracy_points=0)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        on_dask = tpkit.transform(model3, DOMAIN, SIZES, vectorized=True, mask="none", accuracy_points=0,
                                  executor=client.get_executor(), chunk=100)
    assert_same_model(on_dask, local)


def test_failed_chunks_are_retried_then_reported_with_their_points(tmp_path):
    os.makedirs(tmp_path / "a")
    ok = tpkit.transform(Flaky(str(tmp_path / "a"), 1), DOMAIN, SIZES, shape=(2, 3), vectorized=True, mask="none",
                         accuracy_points=0, executor=InlineExecutor(), chunk=50, retries=1)
    assert_same_model(ok, tpkit.transform(model3, DOMAIN, SIZES, vectorized=True, mask="none", accuracy_points=0))
    os.makedirs(tmp_path / "b")
    with pytest.raises(tpkit.ModelEvaluationError, match=r"failed 2 times \(retries=1\).*from \[") as info:
        tpkit.transform(Flaky(str(tmp_path / "b"), 5), DOMAIN, SIZES, shape=(2, 3), vectorized=True, mask="none",
                        accuracy_points=0, executor=InlineExecutor(), chunk=50, retries=1)
    assert "worker lost" in str(info.value)


def test_the_cache_lets_a_rerun_skip_finished_chunks(tmp_path):
    calls = []

    def counted(P):
        calls.append(len(P))
        return model3(P)

    a = tpkit.transform(counted, DOMAIN, SIZES, vectorized=True, mask="none", accuracy_points=0, cache=tmp_path, chunk=128)
    first = sum(calls[1:])  # after the shape probe
    assert first >= np.prod(SIZES) and len(list(tmp_path.glob("*.npy"))) > 0
    calls.clear()
    b = tpkit.transform(counted, DOMAIN, SIZES, vectorized=True, mask="none", accuracy_points=0, cache=tmp_path, chunk=128)
    assert sum(calls[1:]) == 0, "every chunk came from the cache"
    np.testing.assert_array_equal(a.core, b.core)


def test_progress_is_reported(capsys):
    tpkit.transform(model3, DOMAIN, SIZES, vectorized=True, mask="none", accuracy_points=0, progress=True)
    err = capsys.readouterr().err
    assert "points" in err


def test_ctrl_c_stops_a_transformation_waiting_on_its_executor():
    def slow(P):
        time.sleep(30)
        return model3(P)

    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    with cf.ThreadPoolExecutor(2) as ex:
        t0 = time.monotonic()
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            tpkit.transform(slow, DOMAIN, SIZES, shape=(2, 3), vectorized=True, mask="none", accuracy_points=0, executor=ex)
        stopped = time.monotonic() - t0
        print(f"Ctrl-C at 0.5 s: KeyboardInterrupt {stopped - 0.5:.3f} s later")
        assert stopped < 2.5
        ex.shutdown(wait=False, cancel_futures=True)


def test_built_in_models_run_natively():
    with pytest.raises(tpkit.InvalidInputError, match="built-in"):
        tpkit.transform(tpkit.models.coulomb(), [(-1, 1)], 20, executor=InlineExecutor())


def test_a_built_in_model_reports_its_stream():
    import io

    from tpkit.progress import ProgressReporter

    out = io.StringIO()
    rep = ProgressReporter(stream=out)
    rep.tqdm = False  # the plain line, whatever is installed (set before the first report)
    calls = []

    def spy(stage, done, total, unit):
        calls.append((stage, done, total, unit))
        rep(stage, done, total, unit)

    wing = tpkit.models.aeroelastic_wing()
    tp = tpkit.core._transform_native(wing, [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)],
                                       [list(np.linspace(a, b, 20)) for a, b in [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]],
                                       (4, 5), 4, False, None, None, "none", 0, 1, None, "full", 500, spy)
    rep.close()
    assert tp.ranks == [3, 2, 2, 2]
    ends = [c for c in calls if c[0] == "sampling the grid" and c[1] == c[2]]
    assert ends and all(c[2] == 20**4 and c[3] == "points" for c in ends)
    assert "of 160000 points" in out.getvalue()


def test_batches_and_searches_report_progress(wing_design, wing_cno, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "tqdm", None)  # the plain line, whatever is installed
    A, B, C, design = wing_design
    x0s = [[0.01 * k, 0.05, 0.0, 0.0] for k in range(4)]
    b = tpkit.simulate_batch(tpkit.wing_plant(20.0, model=wing_cno), wing_cno, design, x0s, t_final=0.05,
                             schedule_states=(1, 2, 3), fixed_params={0: 20.0}, C=np.eye(2, 4), progress=True)
    assert b.success.all()
    assert "simulating: 4 of 4 runs" in capsys.readouterr().err
    r = tpkit.max_decay_rate(A, B, tol=1e-2, max_rate=8.0, progress=True)
    assert r.success
    assert f"decay-rate search: {r.solves}" in capsys.readouterr().err
