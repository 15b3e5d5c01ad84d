"""``netrobots reproduce``: every preset run, its figure redrawn, its "must show" claim measured.

``reproduce(out="out/reproduce", only=None)`` runs every preset of ``netrobots.list_presets()``,
redraws its figure (``netrobots.plotting.plot_result``: every plot's title starts with the
preset's ``figure``), evaluates the preset's "must show" claim of ``SCENARIOS.md`` as a measured
criterion (:data:`CLAIMS`: the criteria of ``tests/test_presets_ch*.py``), draws four stability
maps (:data:`MAPS`: sweeps with the analytic bound over them, :mod:`netrobots.stability`) and
writes ``DIR/report.md`` and ``DIR/index.html`` (per preset: the claim, the measured figure,
pass/fail, the plots and the run time; per map: the picture and its two shares), plus
``DIR/summary.json``. Presets and maps run in parallel, one process per core.

A failed claim is reported as ``FAIL`` and is not an error; only a crash (an exception while
running a preset or a map) makes :func:`reproduce` report ``crashed`` and the command exit 1.

``only``: a shell pattern (or several, comma-separated) matched against preset names and the map
names (``map.thm_5_3``, ``map.cor_5_1``, ``map.thm_4_2``, ``map.eq_3_21``, and the beyond
section's ``map.beyond_tracking``, ``map.beyond_teleop_tv``, the sampled controllers'
``map.sampled_ch5``, and Chapter 5 over packet links' ``map.lossy_ch5``, ``map.packets_ch5``), e.g. ``"ch5.*"``,
``"ch5.direct*,map.thm_5_3"``, ``"map.*"``. ``"beyond.*,map.beyond_*"`` runs exactly the section
"beyond the dissertation: measured, no theorem claimed" (:mod:`~netrobots.reproduce.beyond`: the
future work of Chapter 6 as presets and maps); ``"map.sampled_*"`` the sampled-data controllers'
maps (:mod:`~netrobots.reproduce.sampled`); ``"map.lossy_ch5,map.packets_ch5"`` Chapter 5's maps over
packet links (:mod:`~netrobots.reproduce.lossy`). Without ``only`` every preset (the ``beyond.*``
ones included) and the four maps of the dissertation run; the beyond, sampled and packet-link maps
only when named.

The package, one concern per module:

- :mod:`~netrobots.reproduce.claims` — each preset's claim and its check;
- :mod:`~netrobots.reproduce.maps` — the stability maps (sweeps and bounds);
- :mod:`~netrobots.reproduce.beyond` — the section beyond the dissertation (its claims and maps);
- :mod:`~netrobots.reproduce.packets` — the claims of the presets over packet links (issue 19);
- :mod:`~netrobots.reproduce.lossy` — Chapter 5 over lossy packet links: the ``*_lossy`` presets'
  claims (the channel's energy audit under each hold), the ``map.lossy_ch5`` and
  ``map.packets_ch5`` maps;
- :mod:`~netrobots.reproduce.sampled` — the sampled-data controllers (the ``*_1khz`` presets'
  claims, the ``map.sampled_*`` maps);
- :mod:`~netrobots.reproduce.pool` — the job list, the process pool, failures captured as rows;
- :mod:`~netrobots.reproduce.report` — ``report.md``, ``index.html``, ``summary.json``;
- here: :func:`reproduce`, the selection ``only``, and the command line (``_cli_add`` /
  ``_cli_run``, used by :mod:`netrobots.cli`).
"""

from __future__ import annotations

import datetime as _dt
import fnmatch
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from netrobots.errors import InvalidInput
from netrobots.reproduce import beyond, lossy, packets, pool, report, sampled
from netrobots.reproduce.claims import CLAIMS, Claim, Context
from netrobots.reproduce.maps import MAPS, MapSpec

# One registry of claims: the beyond section's join the dissertation's (the pool reads this dict).
CLAIMS.update(beyond.CLAIMS)
CLAIMS.update(packets.CLAIMS)
CLAIMS.update(sampled.CLAIMS)
CLAIMS.update(lossy.CLAIMS)

__all__ = ["CLAIMS", "MAPS", "Claim", "MapSpec", "reproduce"]


def _select(only: str | Sequence[str] | None) -> tuple[list[str], list[str]]:
    """The presets and maps ``only`` names (all of them for None), in their listed order."""
    import netrobots

    presets, names = list(netrobots.list_presets()), list(MAPS)
    if only is None:
        return presets, names
    names += list(beyond.MAPS) + list(sampled.MAPS) + list(lossy.MAPS)  # these run when a pattern names them
    patterns = [p.strip() for p in (only.split(",") if isinstance(only, str) else only) if p.strip()]
    if not patterns:
        raise InvalidInput(f"only: {only!r}: expected a pattern such as 'ch5.*' or 'map.*'")

    def pick(items: list[str]) -> list[str]:
        return [n for n in items if any(fnmatch.fnmatchcase(n, p) for p in patterns)]

    chosen = pick(presets), pick(names)
    if not chosen[0] and not chosen[1]:
        raise InvalidInput(f"only: {only!r} matches no preset (netrobots list) and no map ({', '.join(names)})")
    return chosen


def reproduce(out: str | os.PathLike[str] = "out/reproduce", only: str | Sequence[str] | None = None,
              verbose: bool = True, workers: int | None = None) -> dict[str, Any]:
    """Run the presets and maps (``only``: shell patterns, module docs), write ``out/report.md``,
    ``out/index.html`` and ``out/summary.json``; returns the summary (``presets``, ``maps``,
    ``wall_time``, ``crashed``). ``workers``: processes (default: one per core)."""
    t0 = time.perf_counter()
    presets, map_names = _select(only)
    Context.clear()  # runs of an earlier call in this process (worker processes start empty)
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    jobs = pool._jobs(presets, map_names)
    nproc = max(1, min(workers or os.cpu_count() or 1, len(jobs)))
    bar = _bar(len(presets) + len(map_names), verbose)
    rows: list[dict[str, Any]] = []

    def done(row: dict[str, Any]) -> None:
        rows.append(row)
        if bar is not None:
            mark = "CRASH" if row["error"] else ("map" if row["kind"] == "map" else
                                                 {True: "pass", False: "FAIL", None: "n/a"}[row["passed"]])
            bar.write(f"  {mark:<5} {row['name']:<28} {row['time']:6.1f} s")
            bar.set_postfix_str(f"done {row['name']}")
            bar.update(1)

    interrupted = False
    try:
        pool.run(jobs, root, nproc, done, None if bar is None else bar.set_postfix_str)
    except KeyboardInterrupt:  # Ctrl-C: the report of what finished is still written, then re-raised
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    order = {n: i for i, n in enumerate(presets + map_names)}
    rows.sort(key=lambda r: order[r["name"]])
    summary: dict[str, Any] = {
        "generated": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "wall_time": time.perf_counter() - t0,
        "processes": nproc,
        "cpu_time_jobs": 0.0,
        "presets": [r for r in rows if r["kind"] == "preset"],
        "maps": [r for r in rows if r["kind"] == "map"],
    }
    summary["crashed"] = any(r["error"] for r in rows)
    summary["cpu_time_jobs"] = float(sum(r.get("cpu_time", 0.0) for r in rows))
    summary["interrupted"] = interrupted
    report.write(root, summary)
    summary["wall_time"] = time.perf_counter() - t0
    report.write_summary(root, summary)
    if interrupted:
        total = len(presets) + len(map_names)
        print(f"reproduce: interrupted; {len(rows)} of {total} presets and maps kept in "
              f"{root / 'report.md'}; rerun the same command to check them all", file=sys.stderr)
        raise KeyboardInterrupt
    if verbose:
        p = summary["presets"]
        npass = sum(1 for r in p if r["passed"] is True)
        print(f"reproduce: {npass}/{len(p)} claims pass, {len(summary['maps'])} maps, "
              f"{sum(1 for r in rows if r['error'])} crashed; {summary['wall_time']:.1f} s; wrote {root / 'report.md'}, "
              f"{root / 'index.html'}")
    return summary


def _bar(total: int, verbose: bool) -> Any:
    """A tqdm progress bar over the presets and maps (None when quiet or without tqdm)."""
    if not verbose:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, unit="item", desc="reproduce")


# --- the command line (netrobots.cli) ----------------------------------------------------------


def _cli_add(sub: Any) -> None:
    """Add the ``reproduce`` sub-command to the ``netrobots`` parser's sub-parsers ``sub``."""
    p = sub.add_parser("reproduce", help="run every preset, redraw its figure, check its claim; stability maps; a report")
    p.add_argument("--out", default="out/reproduce", metavar="DIR", help="output directory (default out/reproduce)")
    p.add_argument("--only", metavar="PATTERN",
                   help="shell pattern(s), comma-separated, over preset and map names, e.g. 'ch5.*' or 'map.*'")
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _cli_run(args: Any) -> int:
    """``netrobots reproduce``: exit 0 when nothing crashed (failed claims included), else 1."""
    summary = reproduce(out=args.out, only=args.only, verbose=not args.quiet, workers=args.workers)
    if args.quiet:
        p = summary["presets"]
        print(f"reproduce: {sum(1 for r in p if r['passed'] is True)}/{len(p)} claims pass; "
              f"{summary['wall_time']:.1f} s; wrote {Path(args.out) / 'report.md'}")
    return 1 if summary["crashed"] else 0
