"""Sweeps (issue 7): determinism across threads and chunking, resume after SIGKILL, invalid
samples reported per row, Dask equality, a thousand-run sweep with progress, the CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import netrobots
from netrobots import _native

sweep_mod = sys.modules["netrobots.sweep"]  # `netrobots.sweep` is the function


def _short(t_final: float = 0.3) -> netrobots.Scenario:
    return netrobots.preset("ch2.planar5_sync_delay").set("t_final", t_final)


SPACE = {
    "edges.*.delay.value": netrobots.grid([0.05, 0.2, 0.4]),
    "robots.0.controller.K_s": netrobots.uniform(0.2, 3.0),
    "robots.1.q0.0": netrobots.normal(0.0, 0.3),
}


def _det(df: pd.DataFrame) -> pd.DataFrame:
    """Everything but the wall time (the one column that may differ between runs)."""
    return df.drop(columns=["wall_time"])


def test_determinism_across_threads_and_chunks() -> None:
    sc = _short()
    a = netrobots.sweep(sc, SPACE, n=4, seed=11, workers=1, chunk_size=5, verbose=False)
    b = netrobots.sweep(sc, SPACE, n=4, seed=11, workers=2, chunk_size=12, verbose=False)
    c = netrobots.sweep(sc, SPACE, n=4, seed=11, workers=2, chunk_size=7, verbose=False)
    assert len(a) == 12 and (a["status"] == "finished").all()
    pd.testing.assert_frame_equal(_det(a), _det(b), check_exact=True)
    pd.testing.assert_frame_equal(_det(a), _det(c), check_exact=True)
    # bitwise, not merely equal as floats
    metric = a["tracking_error_final"].to_numpy()
    assert metric.tobytes() == b["tracking_error_final"].to_numpy().tobytes()
    # every run's seed depends on (seed, run) only; another sweep seed changes samples and seeds
    d = netrobots.sweep(sc, SPACE, n=4, seed=12, workers=2, verbose=False)
    assert not np.array_equal(d["seed"], a["seed"])
    assert not np.array_equal(d["robots.0.controller.K_s"], a["robots.0.controller.K_s"])
    # the columns: run, swept paths, sample, seed, metrics, status, ...
    assert list(a.columns[:5]) == ["run", "edges.*.delay.value", "robots.0.controller.K_s", "robots.1.q0.0", "sample"]
    assert a.attrs["sweep"]["paths"]["edges.*.delay.value"][0] == "edges.1->2.delay.value"
    # a row agrees with a single simulate call of the same scenario
    row = a.iloc[7]
    single = netrobots.simulate(
        sc.update({p: row["edges.*.delay.value"] for p in a.attrs["sweep"]["paths"]["edges.*.delay.value"]}
                  | {"robots.0.controller.K_s": row["robots.0.controller.K_s"], "robots.1.q0.0": row["robots.1.q0.0"]})
    )
    assert single.metrics["tracking_error_final"] == row["tracking_error_final"]


def test_native_chunk_reports_each_run() -> None:
    base = _short(0.1).to_dict(filled=True)
    runs = [
        [("robots.0.controller.K_s", 1.5)],
        [("robots.9.controller.K_s", 1.5)],  # no such robot
        [("edges.1->2.delay.value", float("nan"))],
        [("edges.1->2.delay.value", "soon")],
        [],
    ]
    seen: list[int] = []
    out = _native.sweep_chunk(base, runs, 2, seed=5, indices=[10, 11, 12, 13, 14], progress=seen.append)
    assert [r["index"] for r in out] == [10, 11, 12, 13, 14]
    status = [sweep_mod._status(r) for r in out]  # (word, reason), whichever way the engine writes it
    assert status[0] == ("finished", "") and status[4] == ("finished", "")
    assert status[1][0] == "invalid" and status[1][1].startswith("path robots.9.controller.K_s does not exist")
    assert status[2] == ("invalid", "edges.1->2.delay.value: NaN: must be finite")
    assert status[3][0] == "invalid" and status[3][1].startswith("edges.1->2.delay") and "soon" in status[3][1]
    assert sum(seen) == 4  # the engine's runs (the NaN one is answered before)
    again = _native.sweep_chunk(base, runs[4:], 1, seed=5, indices=[14])
    assert again[0]["seed"] == out[4]["seed"] and again[0]["metrics"] == out[4]["metrics"]
    with_trace = _native.sweep_chunk(base, runs[:1], None, trace_every=10)
    tr = with_trace[0]["trace"]
    assert tr["t"].shape == tr["storage"].shape and len(tr["q"]) == 5
    assert out[0]["trace"] is None


def test_invalid_samples_reported_per_row() -> None:
    sc = netrobots.preset("ch3.planar4_tv").set("t_final", 0.2)
    space = {"edges.*.d": [0.5, 0.9], "edges.*.delay.mean": [0.6, -0.6]}
    df = netrobots.sweep(sc, space, verbose=False)
    by = {(r["edges.*.d"], r["edges.*.delay.mean"]): (r["status"], r["reason"]) for _, r in df.iterrows()}
    assert by[(0.5, 0.6)] == ("finished", "")
    assert by[(0.9, 0.6)][0] == "invalid"
    assert by[(0.9, 0.6)][1].startswith("edges.") and "(3.21)" in by[(0.9, 0.6)][1]
    assert by[(0.5, -0.6)][0] == "invalid"
    assert by[(0.5, -0.6)][1].startswith("edges.") and ".delay" in by[(0.5, -0.6)][1]
    assert set(df["status"]) <= set(sweep_mod.STATUSES)
    assert df.loc[df["status"] != "finished", "tracking_error_final"].isna().all()
    assert np.isfinite(df.loc[df["status"] == "finished", "tracking_error_final"]).all()


def test_space_errors() -> None:
    sc = _short(0.1)
    with pytest.raises(netrobots.InvalidInput, match="give the number of samples n"):
        netrobots.sweep(sc, {"dt": netrobots.uniform(1e-4, 2e-4)}, verbose=False)
    with pytest.raises(netrobots.InvalidInput, match="has no field 'nope'"):
        netrobots.sweep(sc, {"edges.*.nope": [1.0]}, verbose=False)
    with pytest.raises(netrobots.InvalidInput, match="needs lo < hi"):
        netrobots.uniform(2.0, 1.0)
    with pytest.raises(netrobots.InvalidInput, match="0 < lo < hi"):
        netrobots.log_uniform(0.0, 1.0)
    x = netrobots.truncated_normal(0.0, 1.0, -0.5, 0.2).sample(np.random.default_rng(0), 2000)
    assert x.min() >= -0.5 and x.max() <= 0.2
    y = netrobots.log_uniform(1e-3, 1e-1).sample(np.random.default_rng(0), 2000)
    assert 1e-3 <= y.min() and y.max() < 1e-1


def test_to_xarray_over_grids() -> None:
    df = netrobots.sweep(_short(0.1), {"robots.0.controller.K_s": [0.5, 1.0], "edges.*.delay.value": [0.1, 0.2, 0.3]},
                         verbose=False)
    ds = sweep_mod.to_xarray(df)
    assert dict(ds.sizes) == {"robots.0.controller.K_s": 2, "edges.*.delay.value": 3}
    assert ds["tracking_error_final"].sel({"robots.0.controller.K_s": 1.0, "edges.*.delay.value": 0.2}).item() == \
        df.query("`robots.0.controller.K_s` == 1.0 and `edges.*.delay.value` == 0.2")["tracking_error_final"].item()


_KILL_SCRIPT = """
import sys, netrobots
sc = netrobots.preset("ch2.planar5_sync_delay").set("t_final", {t_final})
netrobots.sweep(sc, {{"edges.*.delay.value": netrobots.uniform(0.05, 0.4)}}, n={n}, seed=3,
                out=sys.argv[1], chunk_size={chunk}, workers=1, verbose=False)
"""


def _resume_args(out: Path) -> dict:
    return dict(n=48, seed=3, out=out, chunk_size=4, workers=1, verbose=False)


def test_resume_deletes_a_part_left_half_written(tmp_path: Path) -> None:
    """A process killed while writing a part leaves it under its temporary name (the rename had
    not happened): the resumed sweep runs those runs again and deletes the partial file."""
    sc, space = _short(0.2), {"edges.*.delay.value": netrobots.uniform(0.05, 0.4)}
    args = dict(n=6, seed=3, chunk_size=2, workers=1, verbose=False)
    whole = netrobots.sweep(sc, space, out=tmp_path / "whole", **args)
    out = tmp_path / "killed"
    netrobots.sweep(sc, space, out=out, **args)
    last = out / "part-0000000004-0000000006.parquet"
    partial = out / ".part-0000000004-0000000006.parquet.k1ll3d.tmp"
    partial.write_bytes(last.read_bytes()[:100])
    last.unlink()
    resumed = netrobots.sweep(sc, space, out=out, **args)
    assert not partial.exists() and last.exists()
    pd.testing.assert_frame_equal(_det(resumed), _det(whole), check_exact=True)


def test_resume_after_sigkill(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "killed"
    script = _KILL_SCRIPT.format(t_final=0.4, n=48, chunk=4)
    proc = subprocess.Popen([sys.executable, "-c", script, str(out)])
    try:
        deadline = time.monotonic() + 60
        while len(list(out.glob("part-*.parquet"))) < 3:
            assert proc.poll() is None, "the sweep finished (or failed) before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    parts = {p.name: (p.stat().st_mtime_ns, p.stat().st_ino) for p in out.glob("part-*.parquet")}
    finished = sum(4 for _ in parts)
    assert 3 <= len(parts) < 12
    # rerun the same call, counting what the native engine is asked to run
    asked: list[int] = []
    real = sweep_mod._run_chunk

    def counting(base, runs, indices, seed, threads, *rest):
        asked.extend(indices)
        return real(base, runs, indices, seed, threads, *rest)

    monkeypatch.setattr(sweep_mod, "_run_chunk", counting)
    sc = _short(0.4)
    space = {"edges.*.delay.value": netrobots.uniform(0.05, 0.4)}
    resumed = netrobots.sweep(sc, space, **_resume_args(out))
    assert len(asked) == 48 - finished and len(set(asked)) == len(asked)
    for name, stamp in parts.items():  # nothing finished was rewritten
        p = out / name
        assert (p.stat().st_mtime_ns, p.stat().st_ino) == stamp
    assert not list(out.glob("*.tmp"))
    monkeypatch.setattr(sweep_mod, "_run_chunk", real)
    whole = netrobots.sweep(sc, space, **_resume_args(tmp_path / "whole"))
    pd.testing.assert_frame_equal(_det(resumed), _det(whole), check_exact=True)
    assert resumed["run"].tolist() == list(range(48))
    # an in-memory sweep gives the same table; a third call recomputes nothing
    mem = netrobots.sweep(sc, space, n=48, seed=3, chunk_size=9, verbose=False)
    pd.testing.assert_frame_equal(_det(mem), _det(whole), check_exact=True)
    asked.clear()
    monkeypatch.setattr(sweep_mod, "_run_chunk", counting)
    netrobots.sweep(sc, space, **_resume_args(out))
    assert asked == []
    # the same directory refuses a different sweep
    with pytest.raises(netrobots.InvalidInput, match="holds a different sweep"):
        netrobots.sweep(sc, space, **(_resume_args(out) | {"seed": 4}))


def test_ctrl_c_raises_keyboard_interrupt() -> None:
    """SIGINT once the chunk is known to be running (a short first run reports progress), while
    long runs remain (600 simulated s each: seconds of wall time on any machine)."""
    script = textwrap.dedent("""
        import sys
        import netrobots
        from netrobots import _native
        base = netrobots.preset("ch2.planar5_sync_delay").update({"t_final": 600.0, "record_every": 100})
        runs = [[("t_final", 0.05)]] + [[]] * 8
        def progress(k):
            print("running", flush=True)
        try:
            _native.sweep_chunk(base.to_dict(filled=True), runs, 1, progress=progress)
            print("finished", flush=True)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    try:
        assert proc.stdout.readline().strip() == "running"
        started = time.monotonic()
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "interrupted" in rest and "finished" not in rest
    assert time.monotonic() - started < 30.0  # stops at the next 0.5 s check, not after 8 × 600 s


def test_thousand_runs_with_progress(capsys: pytest.CaptureFixture[str]) -> None:
    sc = _short(0.02)
    start = time.monotonic()
    df = netrobots.sweep(sc, {"robots.*.controller.K_s": netrobots.uniform(0.1, 5.0),
                              "edges.*.delay.value": netrobots.uniform(0.002, 0.3)}, n=1000, seed=1)
    wall = time.monotonic() - start
    err = capsys.readouterr().err
    assert "1000/1000" in err and "run/s" in err
    assert len(df) == 1000
    # large K_s × the preset's weights (45) is too stiff for dt: those runs diverge, the rest finish
    counts = df["status"].value_counts().to_dict()
    assert set(counts) == {"finished", "diverged"} and counts["finished"] > 300
    diverged = df[df["status"] == "diverged"]
    assert np.isfinite(diverged["diverged_at"]).all() and (diverged["reason"] != "").all()
    assert df.loc[df["status"] == "finished", "diverged_at"].isna().all()
    assert df["run"].tolist() == list(range(1000))
    print(f"1000 runs of ch2.planar5_sync_delay (t_final 0.02 s): {wall:.2f} s")


def test_dask_local_cluster_gives_the_same_table() -> None:
    distributed = pytest.importorskip("distributed")
    sc = _short(0.2)
    local = netrobots.sweep(sc, SPACE, n=3, seed=2, chunk_size=2, verbose=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            remote = netrobots.sweep(sc, SPACE, n=3, seed=2, chunk_size=2, client=client, verbose=False)
    pd.testing.assert_frame_equal(_det(local), _det(remote), check_exact=True)


def test_cli_sweep(tmp_path: Path) -> None:
    from netrobots.cli import main

    spec = tmp_path / "spec.toml"
    spec.write_text(textwrap.dedent("""
        scenario = "ch2.planar5_sync_delay"
        n = 3
        seed = 5
        [set]
        t_final = 0.1
        [space]
        "edges.*.delay.value" = { grid = [0.1, -0.2] }
        "robots.0.controller.K_s" = { log_uniform = [0.1, 10.0] }
    """))
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 0
    table = pd.read_parquet(out / "sweep.parquet")
    assert len(table) == 6
    assert (table["status"] == "finished").sum() == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 6 and summary["status"] == {"finished": 3, "invalid": 3}
    assert "tracking_error_final" in summary["metrics"]
    # the same command resumes (here: nothing left) and gives the same table
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 0
    pd.testing.assert_frame_equal(_det(pd.read_parquet(out / "sweep.parquet")), _det(table))
    bad = tmp_path / "bad.toml"
    bad.write_text('scenario = "ch2.planar5_sync_delay"\n[space]\ndt = { poisson = [1] }\n')
    assert main(["sweep", str(bad), "--out", str(out / "x")]) == 2
    assert os.path.isdir(out / "runs")


def test_decimated_trace_is_every_kth_recorded_sample(tmp_path: Path) -> None:
    """trace_every = k keeps every k-th recorded sample: the same numbers as a full run, and
    they survive the Parquet round trip."""
    sc = _short(0.2)
    df = netrobots.sweep(sc, {"robots.0.controller.K_s": [0.5, 2.0]}, trace_every=4, verbose=False,
                         out=tmp_path / "runs")
    full = netrobots.simulate(sc.set("robots.0.controller.K_s", 2.0))
    row = df[df["robots.0.controller.K_s"] == 2.0].iloc[0]
    np.testing.assert_array_equal(np.asarray(row["trace_t"]), full.t[::4])
    np.testing.assert_array_equal(np.asarray(row["trace_storage"]), full.storage[::4])
    q0 = np.asarray(row["trace_q"][0]).reshape(-1, 2)
    np.testing.assert_array_equal(q0, full.signal("q", robot=0)[::4])
    assert "trace_t" not in netrobots.sweep(sc, {"robots.0.controller.K_s": [0.5]}, verbose=False).columns
