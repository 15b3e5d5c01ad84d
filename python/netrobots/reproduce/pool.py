"""The jobs of ``netrobots reproduce`` and the processes that run them.

A job is one map, one preset, or a group of presets whose claims compare with each other's runs
(:data:`_GROUPS`: one process runs the whole group, so its :class:`~netrobots.reproduce.claims.Context`
simulates each run once). :func:`_jobs` lists them longest first (:data:`_COST`); :func:`run`
runs them in this process (one worker) or in a pool of spawned processes and hands every row
to a callback as it arrives.

Every job returns report rows (dicts, the entries of ``summary.json``). Failures are captured,
never raised: an exception in a preset or a map becomes that row's ``error`` (a traceback), and
a worker process that dies (e.g. a segfault) becomes one error row per preset or map it was
running (:func:`_lost`).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from netrobots.reproduce import maps as _maps
from netrobots.reproduce.claims import CLAIMS, Context

__all__ = ["run"]

Row = dict[str, Any]
Job = tuple[str, Any]  # ("map", name) | ("preset", name) | ("group", (name, ...))

# presets whose criteria use each other's runs: one job each group, so nothing runs twice
_GROUPS = [("ch2.omni_sync", "ch2.omni_sync_delay"), ("ch2.planar5_nosync", "ch2.planar5_sync"),
           ("ch2.planar5_sync_delay", "ch2.planar5_sync_delay_1khz", "ch2.planar5_sync_packets"),
           ("ch2.planar5_sync_wifi", "ch2.planar5_sync_wifi_bernoulli"), ("ch3.planar4_nosync", "ch3.planar4_sync"),
           ("ch3.planar4_tv", "ch3.planar4_tv_naive", "ch3.planar4_tv_1khz", "ch3.planar4_tv_packets"),
           ("ch4.teleop_wall", "ch4.teleop_wall_packets"), ("ch5.position_feedback", "ch5.scaled")]  # fmt: skip
# (ch5.scattering_lossy and ch5.position_feedback_lossy run alone: their claims rerun themselves)
# rough CPU cost of each job in seconds (for scheduling the longest first)
_COST = {"map.thm_4_2": 14, "map.thm_5_3": 9, "map.cor_5_1": 9, "map.eq_3_21": 9, "ch3.planar4_nosync": 22,
         "ch3.planar4_tv": 18, "ch2.planar5_nosync": 14, "ch2.omni_sync": 11, "map.beyond_tracking": 8,
         "map.beyond_teleop_tv": 4, "map.beyond_teleop_tv_packets": 8, "map.sampled_ch5": 12, "map.lossy_ch5": 10, "map.packets_ch5": 12,
         "ch2.ring_shared_uplink": 14}  # fmt: skip (the ring's claim also runs N = 2, 4, 8)


def _jobs(presets: Sequence[str], maps: Sequence[str]) -> list[Job]:
    """The jobs for the selected presets and maps: a group only when two or more of its members
    are selected; the most expensive first."""
    jobs: list[Job] = [("map", k) for k in maps]
    left = list(presets)
    for group in _GROUPS:
        members = tuple(n for n in group if n in left)
        if len(members) > 1:
            jobs.append(("group", members))
            left = [n for n in left if n not in members]
    jobs += [("preset", n) for n in left]
    jobs.sort(key=lambda j: -_COST.get(j[1] if j[0] != "group" else j[1][0], 6))
    return jobs


# --- the jobs (run in worker processes) -----------------------------------------------------------


def _preset_job(name: str, out: str) -> Row:
    """Simulate preset ``name``, check its claim, draw its plots under ``out/presets/{name}``."""
    t0, c0 = time.perf_counter(), time.process_time()
    row: Row = {"kind": "preset", "name": name, "figure": "", "claim": "", "measured": "", "passed": None,
                "plots": [], "error": None}
    try:
        import netrobots
        from netrobots.plotting import plot_result

        sc = netrobots.preset(name)
        row["figure"] = sc.figure
        claim = CLAIMS.get(name)
        row["claim"] = claim.text if claim else "(no criterion for this preset in netrobots/reproduce/claims.py)"
        res = Context.cached(name)  # a grouped partner's criterion may have run it
        if res is None:
            res = netrobots.simulate(sc)
        row["sim_time"] = float(res.wall_time)
        row["status"] = res.status
        row["warnings"] = list(res.warnings)
        if claim is not None:
            t1 = time.perf_counter()
            measured, passed = claim.check(res, Context(name, res))
            row.update(measured=measured, passed=bool(passed), check_time=time.perf_counter() - t1)
        folder = Path(out) / "presets" / name
        row["plots"] = [str(p.relative_to(out)) for p in plot_result(res, folder)]
    except Exception:  # noqa: BLE001 - reported as a crash of this preset
        row["error"] = traceback.format_exc()
    row["time"], row["cpu_time"] = time.perf_counter() - t0, time.process_time() - c0
    return row


def _group_job(names: Sequence[str], out: str) -> list[Row]:
    """Presets whose criteria compare with each other, run in one process (their runs are shared)."""
    return [_preset_job(n, out) for n in names]


def _map_job(key: str, out: str) -> Row:
    """Run map ``key``'s sweep and draw it under ``out/maps``."""
    t0, c0 = time.perf_counter(), time.process_time()
    spec = _maps.spec(key)
    row: Row = {"kind": "map", "name": key, "title": spec.title, "bound_label": spec.bound_label,
                "settings": spec.settings, "plots": [], "error": None}
    try:
        table = spec.table()
        row["sweep_time"] = time.perf_counter() - t0
        row.update(_maps.draw(key, table, Path(out)))
    except Exception:  # noqa: BLE001 - reported as a crash of this map
        row["error"] = traceback.format_exc()
    row["time"], row["cpu_time"] = time.perf_counter() - t0, time.process_time() - c0
    return row


def _lost(kind: str, what: Any, why: str) -> list[Row]:
    """Rows for a job whose worker process failed."""
    names = [what] if isinstance(what, str) else list(what)
    return [{"kind": "map" if kind == "map" else "preset", "name": n, "figure": "", "claim": "", "measured": "",
             "passed": None, "plots": [], "title": n, "bound_label": "", "settings": "", "time": 0.0, "cpu_time": 0.0,
             "error": f"the worker process running {', '.join(names)} failed: {why}"} for n in names]


def _call(kind: str, what: Any, out: str) -> list[Row]:
    """Run one job (in a worker process): its rows."""
    if kind == "map":
        return [_map_job(what, out)]
    if kind == "group":
        return _group_job(what, out)
    return [_preset_job(what, out)]


# --- the driver -----------------------------------------------------------------------------------


def run(jobs: Sequence[Job], out: Path, nproc: int, done: Callable[[Row], None],
        note: Callable[[str], None] | None = None) -> None:
    """Run ``jobs`` writing under ``out``: in this process when ``nproc`` is 1, else in a pool of
    ``nproc`` spawned processes. ``done(row)`` gets every row as its job ends (in completion
    order); ``note(text)`` hears what is running (for a progress bar)."""
    if nproc == 1:
        for kind, what in jobs:
            if note is not None:
                note(f"running {what if isinstance(what, str) else ', '.join(what)}")
            for row in _call(kind, what, str(out)):
                done(row)
        return
    ctx = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(max_workers=nproc, mp_context=ctx)
    try:
        futs = {pool.submit(_call, kind, what, str(out)): (kind, what) for kind, what in jobs}
        if note is not None:
            note(f"running {len(futs)} jobs on {nproc} processes")
        for fut in cf.as_completed(futs):
            try:
                got = fut.result()
            except Exception as err:  # noqa: BLE001 - a worker died (e.g. a segfault): report it
                got = _lost(*futs[fut], f"{type(err).__name__}: {err}")
            for row in got:
                done(row)
    except KeyboardInterrupt:
        # Ctrl-C: stop now, not when the running jobs end (shutdown(wait=True) would wait for
        # them): drop the queued jobs and end the workers (CPython's executor keeps them in
        # `_processes`; nothing of theirs is kept, the finished rows already went to `done`).
        workers = list((getattr(pool, "_processes", None) or {}).values())
        for proc in workers:
            proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
