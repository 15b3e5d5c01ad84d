"""Sweeps: many runs of one scenario over a space of field values, in Rust, on every core.

``netrobots.sweep(scenario, space, n=...)`` builds one run per point of the space (grids form a
Cartesian product; distributions are sampled ``n`` times with ``numpy.random.default_rng(seed)``;
with both, every grid point is combined with every sample), sends the runs in chunks to the
native engine (``_native.sweep_chunk``: rayon, the GIL released, only metrics kept), and returns
one pandas DataFrame with a row per run:

``run`` (index), a column per swept path, ``sample`` (the sample number, with ``n``), ``seed``
(the run's own seed), every metric, ``status`` (one word of ``STATUSES``: ``"finished"``,
``"diverged"``, ``"invalid"``, ``"cancelled"``, ``"error"``), ``diverged_at``, ``reason`` (why
it diverged, was invalid or failed), ``steps``, ``warnings`` and ``wall_time``.
``df.attrs["sweep"]`` holds the spec; ``df.attrs["units"]`` the unit of each numeric column
(``{column: unit}``: a swept path's from :func:`netrobots.units.field_unit`, a metric's from a
20-step probe run's ``Result.metric_units``, ``diverged_at`` and ``wall_time`` in s; ``""``
where none is known, ``"1"`` a ratio).

Checked before the first run: every path of the space exists in the scenario (``Scenario.paths()``
lists them) and takes values of its kind (a number, a string, a table...), no value is nested
deeper than ``netrobots._files.MAX_DEPTH``, the metric names exist, ``workers`` is at most
``4 × os.cpu_count()``. One :class:`~netrobots.InvalidInput` names what is wrong.

With ``out=DIR`` every finished chunk is written as a Parquet file (``part-<first>-<end>.parquet``,
written to a temporary name and renamed, mode 0644 under the usual umask) next to
``_manifest.json`` (a leading underscore, so ``pandas.read_parquet(DIR)`` reads the table as it
is); calling the same sweep again resumes, recomputing nothing finished (and deleting a part
that a killed process left half-written under its temporary name). Ctrl-C raises
``KeyboardInterrupt`` with ``.kept`` (runs finished and kept), ``.total`` and ``.result`` (the
table of the kept runs). ``client=`` (a ``distributed.Client``) runs the chunks as Dask tasks.

>>> import netrobots
>>> sc = netrobots.preset("ch2.planar5_sync_delay").set("t_final", 0.2)
>>> df = netrobots.sweep(sc, {"robots.0.controller.K_s": netrobots.grid([0.5, 1.0])}, verbose=False)
>>> df["status"].tolist()
['finished', 'finished']
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import os
import pickle
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from netrobots import _native
from netrobots._files import MAX_DEPTH, check_depth, invalid, out_dir, read_toml
from netrobots.errors import InvalidInput, MissingDependency, NetRobotsError
from netrobots.scenario import Scenario

__all__ = [
    "Distribution",
    "Grid",
    "grid",
    "log_uniform",
    "normal",
    "sweep",
    "to_xarray",
    "truncated_normal",
    "uniform",
]

_FORMAT = 1
STATUSES = ("finished", "diverged", "invalid", "cancelled", "error")
MANIFEST = "_manifest.json"  # pyarrow skips files starting with "_" or "." when reading a directory
WORKERS_PER_CORE = 4
_TAIL = ["seed", "status", "diverged_at", "reason", "steps", "warnings", "wall_time"]
# With trace_every = k: every k-th recorded sample of time, storage and each robot's flattened
# q (samples × n, row-major), as list columns (Chapter 2–3 runs; empty for the others).
_TRACE = ["trace_t", "trace_storage", "trace_q"]


# --- the space -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Grid:
    """A list of values; grids of a space form a Cartesian product."""

    values: tuple[Any, ...]

    def spec(self) -> dict[str, Any]:
        return {"grid": [_jsonable(v) for v in self.values]}


@dataclass(frozen=True)
class Distribution:
    """A distribution sampled ``n`` times with the sweep's seed."""

    kind: str
    params: tuple[float, ...]

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        p = self.params
        if self.kind == "uniform":
            return rng.uniform(p[0], p[1], n)
        if self.kind == "log_uniform":
            return np.exp(rng.uniform(math.log(p[0]), math.log(p[1]), n))
        if self.kind == "normal":
            return rng.normal(p[0], p[1], n)
        if self.kind == "truncated_normal":
            # Inverse-CDF sampling on [lo, hi]: exactly n draws, no rejection loop.
            from statistics import NormalDist

            mu, sigma, lo, hi = p
            dist = NormalDist(mu, sigma)
            a, b = dist.cdf(lo), dist.cdf(hi)
            u = rng.uniform(a, b, n)
            drawn = np.array([dist.inv_cdf(min(max(x, 1e-300), 1 - 1e-16)) for x in u])
            return np.asarray(np.clip(drawn, lo, hi), dtype=float)
        raise NetRobotsError(f"unknown distribution {self.kind!r}")  # pragma: no cover

    def spec(self) -> dict[str, Any]:
        return {self.kind: list(self.params)}


def _finite(name: str, *xs: float) -> tuple[float, ...]:
    out = []
    for x in xs:
        try:
            f = float(x)
        except (TypeError, ValueError):
            raise InvalidInput(f"{name}: {x!r}: expected a number") from None
        if not math.isfinite(f):
            raise InvalidInput(f"{name}: {x!r}: must be finite")
        out.append(f)
    return tuple(out)


def grid(*values: Any) -> Grid:
    """A grid axis: ``grid([0.1, 0.2])``, ``grid(0.1, 0.2)`` or ``grid(np.linspace(...))``."""
    if len(values) == 1 and isinstance(values[0], (list, tuple, np.ndarray, range)):
        items = list(values[0])
    else:
        items = list(values)
    if not items:
        raise InvalidInput("grid: needs at least one value")
    return Grid(tuple(_plain_if_shallow(v) for v in items))


def _plain_if_shallow(v: Any) -> Any:
    """``_plain_value(v)``, unless ``v`` is nested too deep to walk: then ``v`` as it is, for the
    sweep to refuse with the path it is swept over (``_check_space``)."""
    try:
        check_depth(v)
    except InvalidInput:
        return v
    return _plain_value(v)


def uniform(lo: float, hi: float) -> Distribution:
    """Uniform on [lo, hi)."""
    lo, hi = _finite("uniform", lo, hi)
    if not lo < hi:
        raise InvalidInput(f"uniform({lo}, {hi}): needs lo < hi")
    return Distribution("uniform", (lo, hi))


def log_uniform(lo: float, hi: float) -> Distribution:
    """``exp`` of a uniform on [log lo, log hi); needs 0 < lo < hi."""
    lo, hi = _finite("log_uniform", lo, hi)
    if not 0 < lo < hi:
        raise InvalidInput(f"log_uniform({lo}, {hi}): needs 0 < lo < hi")
    return Distribution("log_uniform", (lo, hi))


def normal(mu: float, sigma: float) -> Distribution:
    """Normal with mean ``mu`` and standard deviation ``sigma`` > 0."""
    mu, sigma = _finite("normal", mu, sigma)
    if not sigma > 0:
        raise InvalidInput(f"normal({mu}, {sigma}): needs sigma > 0")
    return Distribution("normal", (mu, sigma))


def truncated_normal(mu: float, sigma: float, lo: float, hi: float) -> Distribution:
    """Normal(mu, sigma) conditioned on [lo, hi]."""
    mu, sigma, lo, hi = _finite("truncated_normal", mu, sigma, lo, hi)
    if not sigma > 0 or not lo < hi:
        raise InvalidInput(f"truncated_normal({mu}, {sigma}, {lo}, {hi}): needs sigma > 0 and lo < hi")
    return Distribution("truncated_normal", (mu, sigma, lo, hi))


def _plain_value(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return [_plain_value(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_plain_value(x) for x in v]
    return v


def _jsonable(v: Any) -> Any:
    v = _plain_value(v)
    if isinstance(v, float) and not math.isfinite(v):
        return repr(v)
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    return v


def _axis(path: str, spec: Any) -> Grid | Distribution:
    if isinstance(spec, (Grid, Distribution)):
        return spec
    if isinstance(spec, (list, tuple, np.ndarray, range)):
        try:
            return grid(spec)
        except InvalidInput as err:
            raise InvalidInput(f"space[{path!r}]: {err}") from None
    raise InvalidInput(
        f"space[{path!r}]: {spec!r:.60}: expected a list, netrobots.grid(...) or a distribution "
        "(netrobots.uniform, log_uniform, normal, truncated_normal)"
    )


def _exists(node: Any, parts: Sequence[str]) -> bool:
    for part in parts:
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return False
    return True


def _expand(path: str, base: Mapping[str, Any]) -> list[str]:
    """Concrete paths of ``path``; a ``*`` segment stands for every key or index at that level."""
    if not isinstance(path, str) or not path or any(p == "" for p in path.split(".")):
        raise InvalidInput(f"space: {path!r}: expected a dotted field path such as 'edges.1->2.delay.mean'")
    parts = path.split(".")
    if "*" not in parts:
        return [path]
    found: list[list[str]] = [[]]
    for part in parts:
        nxt: list[list[str]] = []
        for prefix in found:
            node: Any = base
            for p in prefix:
                node = node[int(p)] if isinstance(node, list) else node[p]
            if part == "*":
                keys = list(node) if isinstance(node, dict) else [str(i) for i in range(len(node))] if isinstance(node, list) else []
                nxt += [prefix + [k] for k in keys]
            elif _exists(node, [part]):
                nxt.append(prefix + [part])
            else:
                where = ".".join(prefix) or "the scenario"
                raise InvalidInput(f"space: {path}: {where} has no field {part!r}")
        found = nxt
    if not found:
        raise InvalidInput(f"space: {path}: the wildcard matches no field")
    return [".".join(p) for p in found]


def check_workers(workers: Any, where: str = "workers") -> int | None:
    """``workers`` as an int (None stays None): a positive integer of at most
    ``WORKERS_PER_CORE × os.cpu_count()`` threads, else InvalidInput naming ``where``."""
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)):
        raise invalid(where, repr(workers), "expected a positive integer (threads) or none")
    if workers < 1:
        raise invalid(where, str(workers), "expected a positive integer (threads): at least 1")
    cores = os.cpu_count() or 1
    cap = min(WORKERS_PER_CORE * cores, int(getattr(_native, "MAX_THREADS", WORKERS_PER_CORE * cores)))
    if workers > cap:
        raise invalid(where, str(workers),
                      f"at most {cap} threads ({WORKERS_PER_CORE} × the {cores} cores of this machine); "
                      "more only slows the runs down (leave it out for one thread per core)")
    return int(workers)


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float, np.number)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, (list, tuple)):
        return "an array"
    return f"a {type(value).__name__}"


def _kind_mismatch(existing: Any, value: Any) -> str | None:
    """Why ``value`` cannot replace ``existing`` (None when it can). Numbers and arrays stand for
    each other (a gain is a number or one per joint; the engine checks the lengths)."""
    if existing is None:
        return None
    have, want = _kind(value), _kind(existing)
    if have == want or {have, want} <= {"a number", "an array"}:
        return None
    return f"expected {want} like the scenario's {_short_repr(existing)}, got {have}"


def _short_repr(value: Any, width: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= width else text[: width - 1] + "…"


def _lookup_path(node: Any, parts: Sequence[str]) -> Any:
    for part in parts:
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def _check_space(sc: Scenario, base: Mapping[str, Any], axes: Mapping[str, Grid | Distribution],
                 targets: Mapping[str, list[str]]) -> None:
    """Every path exists in the scenario and every value is of its field's kind and not nested
    too deep: one InvalidInput naming the first wrong path, before any run."""
    for path, axis in axes.items():
        for target in targets[path]:
            parts = target.split(".")
            if not _exists(base, parts):
                import difflib

                close = difflib.get_close_matches(target, sc.paths(), n=3, cutoff=0.6)
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise invalid(target, None, f"no such field in scenario {sc.name!r}{hint}; a swept path must "
                                            "exist (Scenario.paths() lists them)")
            existing = _lookup_path(base, parts)
            values = axis.values if isinstance(axis, Grid) else (0.0,)
            for k, value in enumerate(values):
                try:
                    check_depth(value, target, limit=max(1, MAX_DEPTH - len(parts)))
                except InvalidInput as err:  # the limit counts the field's own levels too
                    raise invalid(getattr(err, "path", target) or target, getattr(err, "value", ""),
                                  f"nested more than {MAX_DEPTH} levels deep in the scenario (the limit; "
                                  "NETROBOTS_MAX_DEPTH changes it)") from None
                why = _kind_mismatch(existing, value)
                if why is not None:
                    where = f" (value {k} of the axis {path})" if len(values) > 1 else f" (swept as {path})"
                    raise invalid(target, _short_repr(value), why + where)


def _probe(sc: Scenario, controllers: Mapping[int, Any] | None = None) -> dict[str, str] | None:
    """``{metric: unit}`` of the metrics runs of ``sc`` report, from a run of 20 steps (None when
    it fails; with copies of the controllers)."""
    from netrobots.result import simulate

    try:
        dt = float(sc.get("dt"))
        short = sc.set("t_final", min(float(sc.get("t_final")), 20 * dt))
        copies = None if controllers is None else {i: copy.deepcopy(c) for i, c in controllers.items()}
        return simulate(short, controllers=copies).metric_units
    except (NetRobotsError, TypeError, ValueError):
        return None


def _metric_names(sc: Scenario) -> set[str] | None:
    """The metric names runs of ``sc`` report, from a run of 20 steps (None when it fails)."""
    units = _probe(sc)
    return None if units is None else set(units)


def _units(sc: Scenario, columns: Sequence[str], metric_units: Mapping[str, str] | None) -> dict[str, str]:
    """The ``df.attrs["units"]`` of a sweep of ``sc`` over ``columns``."""
    from netrobots.units import field_unit

    return ({c: field_unit(c, sc) for c in columns} | dict(metric_units or {})
            | {"diverged_at": "s", "wall_time": "s"})  # fmt: skip


def _check_metrics(sc: Scenario, metrics: Any, known: set[str] | None = None) -> list[str] | None:
    if metrics is None:
        return None
    if isinstance(metrics, str) or not isinstance(metrics, Iterable):
        raise invalid("metrics", repr(metrics), "expected a list of metric names")
    names = list(metrics)
    if not names or not all(isinstance(m, str) for m in names):
        raise invalid("metrics", repr(names), "expected a non-empty list of metric names (strings)")
    if known is None:
        known = _metric_names(sc)
    if known is not None:
        unknown = [m for m in names if m not in known]
        if unknown:
            raise invalid("metrics", ", ".join(unknown),
                          f"no such metric in runs of {sc.name!r} (known: {', '.join(sorted(known))})")
    return names


@dataclass
class _Plan:
    base: dict[str, Any]
    columns: list[str]
    targets: dict[str, list[str]]
    values: list[tuple[Any, ...]]  # per run, one value per column
    samples: list[int | None]
    spec: dict[str, Any]
    units: dict[str, str] = field(default_factory=dict)  # df.attrs["units"]; not part of the spec

    def assignments(self, run: int) -> list[tuple[str, Any]]:
        return [(p, v) for col, v in zip(self.columns, self.values[run]) for p in self.targets[col]]


def _as_scenario(scenario: Any) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, Mapping):
        return Scenario(scenario)
    if isinstance(scenario, (str, os.PathLike)):
        from netrobots._presets import list_presets, preset

        if isinstance(scenario, str) and scenario in list_presets():
            return preset(scenario)
        if Path(scenario).exists():
            return Scenario.from_toml(scenario)
        raise InvalidInput(f"scenario: {scenario!r}: neither a preset (netrobots list) nor a scenario file")
    raise InvalidInput(f"scenario: expected a Scenario, a dict, a preset name or a TOML file, got {type(scenario).__name__}")


def check_controllers(controllers: Any, *, pickled: bool = False) -> dict[int, Any] | None:
    """``controllers`` of a sweep checked: ``{robot index: object}``, each object a callable
    instance (not a class) that ``copy.deepcopy`` copies (every run gets its own copy) and, with
    ``pickled`` (Dask), that ``pickle.dumps`` takes. Errors name ``controllers[i]``."""
    if controllers is None:
        return None
    if not isinstance(controllers, Mapping):
        raise InvalidInput(f"controllers: {type(controllers).__name__}: expected a dict {{robot index: object}}",
                           path="controllers", value=type(controllers).__name__,
                           reason="expected a dict {robot index: object}, e.g. controllers={0: MyLaw()}")
    out: dict[int, Any] = {}
    for key, obj in controllers.items():
        if isinstance(key, bool) or not isinstance(key, (int, np.integer)) or key < 0:
            raise invalid(f"controllers[{key!r}]", _short_repr(key), "keys are robot indices (integers from 0)")
        where = f"controllers[{int(key)}]"
        if isinstance(obj, type):
            raise invalid(where, f"the class {obj.__name__}",
                          f"is a class, not an object: pass an instance, controllers={{{int(key)}: {obj.__name__}()}}")
        if not callable(obj):
            raise invalid(where, _short_repr(obj), f"is not callable (type {type(obj).__name__}): a controller object has "
                                                   "__call__(self, t, q, qd, received) returning its output")
        try:
            copy.deepcopy(obj)
        except Exception as err:
            raise invalid(where, _short_repr(obj), f"copy.deepcopy fails ({type(err).__name__}: {err}): every run of "
                                                   "a sweep gets its own copy") from err
        if pickled:
            try:
                pickle.dumps(obj)
            except Exception as err:
                raise invalid(where, _short_repr(obj), f"not picklable ({type(err).__name__}: {err}): a Dask sweep "
                                                       "sends it to the workers (define its class at module level)") from err
        out[int(key)] = obj
    return out


def _plan(scenario: Any, space: Mapping[str, Any], n: int | None, seed: int, metrics: Sequence[str] | None,
          trace_every: int | None = None, controllers: Mapping[int, Any] | None = None) -> _Plan:
    sc = _as_scenario(scenario)
    if trace_every is not None and (isinstance(trace_every, bool) or not isinstance(trace_every, (int, np.integer))
                                    or trace_every < 1):
        raise InvalidInput(f"trace_every: {trace_every!r}: expected a positive integer or None")
    if not isinstance(space, Mapping) or not space:
        raise InvalidInput("space: expected a non-empty dict of field path → grid or distribution")
    if n is not None and (isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1):
        raise InvalidInput(f"n: {n!r}: expected a positive integer")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64:
        raise InvalidInput(f"seed: {seed!r}: expected an integer in [0, 2^64)")
    base = sc.to_dict(filled=True)
    axes = {str(path): _axis(str(path), spec) for path, spec in space.items()}
    targets = {path: _expand(path, base) for path in axes}
    _check_space(sc, base, axes, targets)
    probe = _probe(sc, controllers)
    metrics = _check_metrics(sc, metrics, None if probe is None else set(probe))
    grids = [p for p, a in axes.items() if isinstance(a, Grid)]
    dists = [p for p, a in axes.items() if isinstance(a, Distribution)]
    if dists and n is None:
        raise InvalidInput(f"n: the space samples {', '.join(dists)}: give the number of samples n")
    rng = np.random.default_rng(int(seed))
    drawn = {p: axes[p].sample(rng, int(n)) for p in dists} if n else {}  # type: ignore[union-attr]
    columns = grids + dists
    values: list[tuple[Any, ...]] = []
    samples: list[int | None] = []
    grid_points = itertools.product(*(axes[p].values for p in grids))  # type: ignore[union-attr]
    for point in grid_points:
        for s in range(int(n) if n else 1):
            values.append(tuple(point) + tuple(float(drawn[p][s]) for p in dists))
            samples.append(s if n else None)
    spec = {
        "format": _FORMAT,
        "scenario": base,
        "space": {p: axes[p].spec() for p in axes},
        "n": None if n is None else int(n),
        "seed": int(seed),
        "metrics": None if metrics is None else list(metrics),
        "runs": len(values),
    }
    if trace_every is not None:  # only then, so that older datasets' manifests still match
        spec["trace_every"] = int(trace_every)
    if controllers:  # likewise; the classes only (a resumed sweep must use the same ones)
        spec["controllers"] = {str(i): f"{type(c).__module__}.{type(c).__qualname__}" for i, c in controllers.items()}
    return _Plan(base, columns, targets, values, samples, spec, _units(sc, columns, probe))


# --- running -------------------------------------------------------------------------------


def _run_chunk(base: dict[str, Any], runs: list[list[tuple[str, Any]]], indices: list[int], seed: int,
               threads: int | None, trace_every: int | None = None,
               progress: Callable[[int], object] | None = None,
               controllers: dict[int, Any] | None = None) -> list[dict[str, Any]]:
    """One chunk through the native engine (also what a Dask worker runs); ``progress(k)`` is
    called as runs finish (k runs each time); every run gets its own ``copy.deepcopy`` of each
    of ``controllers``."""
    if progress is None:
        out = _native.sweep_chunk(base, runs, threads, seed=seed, indices=indices, trace_every=trace_every,
                                  controllers=controllers)
    else:
        out = _native.sweep_chunk(base, runs, threads, seed=seed, indices=indices, trace_every=trace_every,
                                  progress=progress, controllers=controllers)
    return [dict(o) for o in out]


def _status(raw: Mapping[str, Any]) -> tuple[str, str]:
    """(status word, reason) of a native outcome: the status is one of STATUSES, the message
    in ``reason``."""
    status = str(raw["status"])
    if status not in STATUSES:  # pragma: no cover - a native bug
        raise NetRobotsError(f"sweep_chunk returned the status {status!r}")
    return status, "" if raw.get("reason") is None else str(raw["reason"])


def _rows(plan: _Plan, indices: Sequence[int], raw: Sequence[Mapping[str, Any]],
          metrics: Sequence[str] | None) -> list[dict[str, Any]]:
    rows = []
    for i, r in zip(indices, raw):
        if int(r["index"]) != i:  # pragma: no cover - a native bug
            raise NetRobotsError(f"sweep_chunk returned run {r['index']} for run {i}")
        row: dict[str, Any] = {"run": i}
        row.update(zip(plan.columns, plan.values[i]))
        if plan.spec["n"] is not None:
            row["sample"] = plan.samples[i]
        m = r["metrics"]
        for k in (metrics if metrics is not None else m):
            row[k] = float(m.get(k, math.nan))
        row["seed"] = int(r["seed"])
        row["status"], row["reason"] = _status(r)
        row["diverged_at"] = math.nan if r["diverged_at"] is None else float(r["diverged_at"])
        row["steps"] = int(r["steps"])
        row["warnings"] = "; ".join(r["warnings"])
        row["wall_time"] = float(r["wall_time"])
        if "trace_every" in plan.spec:
            tr = r.get("trace")
            row["trace_t"] = [] if tr is None else [float(v) for v in tr["t"]]
            row["trace_storage"] = [] if tr is None else [float(v) for v in tr["storage"]]
            # (S, n_i) per robot from the engine, flattened row-major (samples × n) in the table
            row["trace_q"] = [] if tr is None else [np.asarray(q, dtype=float).ravel().tolist() for q in tr["q"]]
        rows.append(row)
    return rows


def _frame(rows: list[dict[str, Any]] | Any, plan: _Plan) -> Any:
    """The table in its one canonical shape (column order, dtypes, sorted by run)."""
    import pandas as pd

    df = rows if isinstance(rows, pd.DataFrame) else pd.DataFrame(rows)
    if len(df) == 0:
        df = pd.DataFrame({"run": pd.Series([], dtype="int64")})
    lead = ["run"] + plan.columns + (["sample"] if plan.spec["n"] is not None else [])
    tail = _TAIL + (_TRACE if "trace_every" in plan.spec else [])
    mcols = sorted(str(c) for c in df.columns if c not in lead and c not in tail)
    if plan.spec["metrics"] is not None:
        mcols = list(plan.spec["metrics"])
    for c in lead + mcols + tail:
        if c not in df.columns:
            df[c] = [[] for _ in range(len(df))] if c in _TRACE else math.nan
    df = df[lead + mcols + tail].sort_values("run", kind="stable").reset_index(drop=True)
    df["run"] = df["run"].astype("int64")
    if "sample" in df:
        df["sample"] = df["sample"].astype("int64")
    for c in mcols + ["diverged_at", "wall_time"]:
        df[c] = df[c].astype("float64")
    df["seed"] = df["seed"].astype("uint64")
    df["steps"] = df["steps"].astype("int64")
    for c in ("status", "reason", "warnings"):
        df[c] = df[c].astype(object)
    for c in plan.columns:
        if all(isinstance(v, (int, float, np.number)) and not isinstance(v, bool) for v in df[c]):
            df[c] = df[c].astype("float64")
        else:
            df[c] = [_plain_value(v) for v in df[c]]
    df.attrs["sweep"] = {k: v for k, v in plan.spec.items() if k != "scenario"} | {
        "scenario": plan.spec["scenario"].get("name", ""),
        "paths": plan.targets,
    }
    df.attrs["units"] = {c: u for c, u in plan.units.items() if c in df.columns}
    return df


def _chunks(todo: Sequence[int], size: int) -> Iterator[list[int]]:
    """Consecutive runs in chunks of at most ``size``, never spanning a gap in ``todo``."""
    chunk: list[int] = []
    for i in todo:
        if chunk and (len(chunk) >= size or i != chunk[-1] + 1):
            yield chunk
            chunk = []
        chunk.append(i)
    if chunk:
        yield chunk


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class _Store:
    """The Parquet dataset of a sweep: ``_manifest.json`` and one ``part-A-B.parquet`` per chunk
    (``pandas.read_parquet(dir)`` skips the manifest and the ``.tmp`` files for its leading
    ``_`` / ``.``). A directory of an older version (``manifest.json``) is renamed on resume."""

    def __init__(self, out: str | os.PathLike[str], plan: _Plan) -> None:
        try:
            import pyarrow  # noqa: F401
        except ImportError:  # pragma: no cover
            raise MissingDependency("sweep(out=...) needs pyarrow: pip install pyarrow") from None
        self.dir = Path(out)
        if self.dir.exists() and not self.dir.is_dir():
            raise invalid("out", os.fspath(out), "exists and is not a directory")
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise invalid("out", os.fspath(out), f"cannot create the directory: {err.strerror or err}") from None
        if not os.access(self.dir, os.W_OK | os.X_OK):
            raise invalid("out", os.fspath(out), "the directory is not writable")
        manifest = self.dir / MANIFEST
        legacy = self.dir / "manifest.json"
        if legacy.exists() and not manifest.exists():
            os.replace(legacy, manifest)
        spec = json.loads(json.dumps(plan.spec, default=_jsonable))
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text(encoding="utf-8"))
            except (OSError, ValueError) as err:
                raise InvalidInput(f"out: {manifest}: unreadable manifest: {err}") from None
            if old != spec:
                diff = sorted(k for k in set(old) | set(spec) if old.get(k) != spec.get(k))
                raise InvalidInput(
                    f"out: {self.dir} holds a different sweep (differs in {', '.join(diff)}): "
                    "choose another directory or delete it"
                )
            # A part whose writer was killed before its rename: its runs are not finished and
            # run again, so the partial file is only litter (one sweep writes a directory).
            for stale in self.dir.glob(".part-*.parquet.*.tmp"):
                stale.unlink(missing_ok=True)
        else:
            self._atomic_write(manifest, json.dumps(spec, indent=1, sort_keys=True).encode())

    def _atomic_write(self, path: Path, data: bytes) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.dir, prefix=f".{path.name}.", suffix=".tmp")
        try:
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs are readable like any file
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def parts(self) -> list[Path]:
        return sorted(self.dir.glob("part-*.parquet"))

    def finished(self) -> set[int]:
        done: set[int] = set()
        for p in self.parts():
            a, b = p.stem.split("-")[1:3]
            done.update(range(int(a), int(b)))
        return done

    def write(self, df: Any) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        first, last = int(df["run"].iloc[0]), int(df["run"].iloc[-1])
        name = self.dir / f"part-{first:010d}-{last + 1:010d}.parquet"
        table = pa.Table.from_pandas(df, preserve_index=False)
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        self._atomic_write(name, sink.getvalue().to_pybytes())

    def read(self) -> Any:
        import pandas as pd

        frames = [pd.read_parquet(p) for p in self.parts()]
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _progress(total: int, initial: int, verbose: bool) -> Any:
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover
        if verbose:
            raise MissingDependency("sweep progress needs tqdm: pip install tqdm (or verbose=False)") from None
        tqdm = None
    if tqdm is None:  # pragma: no cover
        return None
    return tqdm(total=total, initial=initial, disable=not verbose, unit="run", desc="sweep", smoothing=0.1)


def sweep(
    scenario: Scenario | Mapping[str, Any] | str | os.PathLike[str],
    space: Mapping[str, Any],
    *,
    n: int | None = None,
    seed: int = 0,
    metrics: Sequence[str] | None = None,
    workers: int | None = None,
    out: str | os.PathLike[str] | None = None,
    verbose: bool = True,
    chunk_size: int | None = None,
    client: Any = None,
    trace_every: int | None = None,
    controllers: Mapping[int, Any] | None = None,
) -> Any:
    """Run ``scenario`` over ``space``; returns a pandas DataFrame with one row per run.

    - ``space``: field path (``robots.0.controller.K_s``; ``*`` for every key at a level, as in
      ``edges.*.delay.mean``) → a list / :func:`grid` (Cartesian product) or a distribution
      (:func:`uniform`, :func:`log_uniform`, :func:`normal`, :func:`truncated_normal`,
      sampled ``n`` times with ``numpy.random.default_rng(seed)``).
    - ``metrics``: the metric columns to keep (default: all).
    - ``workers``: threads per native call (default: one per core); with ``client``, threads per
      Dask task (default 1).
    - ``out``: a directory for the Parquet dataset; rerunning the same call resumes.
    - ``chunk_size``: runs per native call / Parquet file / Dask task.
    - ``trace_every``: keep every k-th recorded sample of each run (``trace_t``,
      ``trace_storage``, ``trace_q`` list columns; Chapter 2–3 scenarios), default none: a run
      keeps only its metrics.
    - ``controllers``: ``{robot index: object}`` for the scenario's ``kind = "python"``
      controllers (as in :func:`netrobots.simulate`); every run gets its own
      ``copy.deepcopy`` of each, so the same seed gives the same numbers on any thread count;
      a controller that fails makes its run's status ``"error"`` (the message in ``reason``).
      With ``client`` they must be picklable (checked first).
    """
    import pandas as pd  # noqa: F401  (a dependency; fail early if missing)

    workers = check_workers(workers)  # first: workers=10**6 is refused at once
    laws = check_controllers(controllers, pickled=client is not None)
    plan = _plan(scenario, space, n, seed, metrics, trace_every, laws)
    metrics = plan.spec["metrics"]
    total = len(plan.values)
    threads = workers if workers is not None else (1 if client is not None else None)
    ncpu = workers or os.cpu_count() or 1
    if chunk_size is None:
        chunk_size = max(16 * ncpu, -(-total // 100))
        chunk_size = min(chunk_size, 2000)
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise InvalidInput(f"chunk_size: {chunk_size!r}: expected a positive integer")
    store = _Store(out, plan) if out is not None else None
    done = store.finished() if store is not None else set()
    todo = [i for i in range(total) if i not in done]
    rows: list[dict[str, Any]] = []
    bar = _progress(total, total - len(todo), verbose)
    counted = [0]  # runs of the current chunk the bar has already counted

    def tick(k: int) -> None:
        counted[0] += int(k)
        if bar is not None:
            bar.update(int(k))

    def finish(chunk: list[int], raw: Sequence[Mapping[str, Any]]) -> None:
        chunk_rows = _rows(plan, chunk, raw, metrics)
        if store is not None:
            store.write(_frame(chunk_rows, plan))
        else:
            rows.extend(chunk_rows)
        if bar is not None:
            bar.update(max(0, len(chunk) - counted[0]))
        counted[0] = 0

    try:
        chunks = list(_chunks(todo, chunk_size))
        if client is None:
            for chunk in chunks:
                finish(chunk, _run_chunk(plan.base, [plan.assignments(i) for i in chunk], chunk, plan.spec["seed"],
                                         threads, trace_every, tick if bar is not None else None, laws))
        else:
            _dask_run(client, plan, chunks, threads, finish, laws)
    except KeyboardInterrupt as stop:
        # keep what is finished: the parts on disk (the same call resumes) or the rows in memory
        kept = store.read() if store is not None else rows
        stop.kept = len(kept)  # type: ignore[attr-defined]
        stop.total = total  # type: ignore[attr-defined]
        stop.result = _frame(kept, plan)  # type: ignore[attr-defined]
        raise
    finally:
        if bar is not None:
            bar.close()
    table = store.read() if store is not None else rows
    return _frame(table, plan)


def _dask_run(client: Any, plan: _Plan, chunks: list[list[int]], threads: int | None,
              finish: Callable[[list[int], Sequence[Mapping[str, Any]]], None],
              controllers: dict[int, Any] | None = None) -> None:
    try:
        from distributed import as_completed
    except ImportError:  # pragma: no cover
        raise MissingDependency("sweep(client=...) needs distributed: pip install 'netrobots[cluster]'") from None
    base = client.scatter(plan.base, broadcast=True)
    futures = {}
    for chunk in chunks:
        fut = client.submit(_run_chunk, base, [plan.assignments(i) for i in chunk], chunk, plan.spec["seed"],
                            threads, plan.spec.get("trace_every"), None, controllers, pure=False)
        futures[fut] = chunk
    for fut in as_completed(futures):  # type: ignore[no-untyped-call]  # distributed ships no types
        finish(futures[fut], fut.result())


def to_xarray(table: Any, metric: str | Iterable[str] | None = None) -> Any:
    """A grid sweep's table as an ``xarray.Dataset`` over the swept paths (one dimension each;
    with ``n`` samples, a ``sample`` dimension too). ``metric``: the variables to keep (default:
    every numeric column)."""
    spec = table.attrs.get("sweep", {})
    if not spec:
        raise InvalidInput("to_xarray: the table has no sweep spec (df.attrs['sweep'])")
    dims = [p for p, axis in spec.get("space", {}).items() if "grid" in axis]
    if spec.get("n") is not None:
        dims.append("sample")
    if metric is None:
        keep = [c for c in table.columns if c not in dims and c != "run" and table[c].dtype.kind in "fiub"]
    else:
        keep = [metric] if isinstance(metric, str) else list(metric)
    ds = table.set_index(dims)[keep + ["status"]].to_xarray()
    ds.attrs = {"sweep": json.dumps(spec, default=_jsonable)}
    return ds


# --- the command line: ``netrobots sweep SPEC.toml --out DIR`` ------------------------------

_SPEC_KEYS = {"scenario", "space", "n", "seed", "metrics", "set", "chunk_size", "workers"}


def _axis_from_toml(path: str, spec: Any, where: str) -> Grid | Distribution:
    if isinstance(spec, list):
        return grid(spec)
    if not isinstance(spec, dict) or len(spec) != 1:
        raise InvalidInput(
            f"{where}: space.{path!r}: expected a list or one of {{grid = [...]}}, {{uniform = [lo, hi]}}, "
            "{log_uniform = [lo, hi]}, {normal = [mu, sigma]}, {truncated_normal = [mu, sigma, lo, hi]}"
        )
    ((kind, args),) = spec.items()
    makers: dict[str, Callable[..., Grid | Distribution]] = {
        "grid": grid, "uniform": uniform, "log_uniform": log_uniform, "normal": normal,
        "truncated_normal": truncated_normal,
    }  # fmt: skip
    if kind not in makers or not isinstance(args, list):
        raise InvalidInput(f"{where}: space.{path!r}: unknown axis {kind!r} (grid, uniform, log_uniform, normal, truncated_normal)")
    try:
        return makers[kind](args) if kind == "grid" else makers[kind](*args)
    except TypeError as err:
        raise InvalidInput(f"{where}: space.{path!r}: {kind} = {args!r}: {err}") from None


def load_spec(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a sweep spec TOML file into keyword arguments of :func:`sweep` (plus ``scenario``)."""
    name = os.fspath(path)
    data = read_toml(name, "sweep spec")
    unknown = sorted(set(data) - _SPEC_KEYS)
    if unknown:
        raise InvalidInput(f"{name}: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(_SPEC_KEYS))})")
    if "scenario" not in data or "space" not in data:
        raise InvalidInput(f"{name}: needs scenario = \"<preset or file>\" and a [space] table")
    if not isinstance(data["scenario"], str) or not data["scenario"]:
        raise invalid(f"{name}: scenario", repr(data["scenario"]), "expected a preset name or a scenario file (a string)")
    if not isinstance(data["space"], dict) or not data["space"]:
        raise invalid(f"{name}: space", _short_repr(data["space"]), "expected a table of field path = axis")
    if "set" in data and not isinstance(data["set"], dict):
        raise invalid(f"{name}: set", _short_repr(data["set"]), "expected a table of field path = value")
    try:
        check_workers(data.get("workers"), "workers")
    except InvalidInput as err:
        raise InvalidInput(f"{name}: {err}") from None
    scenario: Any = data["scenario"]
    from netrobots._presets import list_presets, preset

    if scenario in list_presets():
        sc = preset(scenario)
    else:
        file = Path(scenario)
        if not file.is_absolute():
            file = Path(name).parent / file
        if not file.exists():
            raise InvalidInput(f"{name}: scenario = {scenario!r}: neither a preset (netrobots list) nor a scenario file")
        sc = Scenario.from_toml(file)
    if data.get("set"):
        try:
            sc = sc.update(data["set"])
        except InvalidInput as err:
            raise InvalidInput(f"{name}: set: {err}") from None
    space = {str(p): _axis_from_toml(str(p), s, name) for p, s in data["space"].items()}
    kwargs: dict[str, Any] = {k: data[k] for k in ("n", "seed", "metrics", "chunk_size", "workers") if k in data}
    return {"scenario": sc, "space": space, **kwargs}


def _positive_int(text: str) -> int:
    """argparse type of ``--workers``: the message of a bad value is one line, exit code 2."""
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a positive integer") from None
    try:
        return check_workers(value, "--workers") or value
    except InvalidInput as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix("--workers: ")) from None


def _cli_add(sub: Any) -> None:
    p = sub.add_parser("sweep", help="run a sweep spec (TOML) over a preset or scenario file")
    p.add_argument("spec", metavar="SPEC.toml")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory: runs/ (Parquet parts, resumable), sweep.parquet, summary.json; "
                        "the same command resumes there, a different sweep is refused")
    p.add_argument("--workers", type=_positive_int,
                   help=f"threads (default: one per core; at most {WORKERS_PER_CORE} × the cores)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _cli_run(args: Any) -> int:
    import sys

    spec = load_spec(args.spec)
    if args.workers is not None:
        spec["workers"] = args.workers
    out = out_dir(args.out)
    try:
        table = sweep(spec.pop("scenario"), spec.pop("space"), out=out / "runs", verbose=not args.quiet, **spec)
    except KeyboardInterrupt as stop:
        kept, total = getattr(stop, "kept", 0), getattr(stop, "total", 0)
        print(f"netrobots: interrupted: {kept} of {total} runs kept in {out / 'runs'}; "
              "rerun the same command to resume", file=sys.stderr)
        return 130
    table.to_parquet(out / "sweep.parquet", index=False)
    counts = table["status"].value_counts().to_dict()
    ok = table[table["status"] == "finished"]
    fixed = set(["run", "sample", "seed", "steps", "diverged_at", "wall_time"]) | set(table.attrs["sweep"]["space"])
    warned = table.loc[table["warnings"] != "", "warnings"]
    summary = {
        "spec": os.fspath(args.spec),
        "scenario": table.attrs["sweep"]["scenario"],
        "runs": len(table),
        "status": {str(k): int(v) for k, v in counts.items()},
        "wall_time_total": float(table["wall_time"].sum()),
        "metrics": {
            c: {"min": float(ok[c].min()), "median": float(ok[c].median()), "max": float(ok[c].max())}
            for c in table.columns
            if c not in fixed and table[c].dtype.kind == "f" and len(ok)
        },
        "warnings": {str(k): int(v) for k, v in warned.value_counts().items()},
        "units": dict(table.attrs.get("units", {})),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=True) + "\n", encoding="utf-8")
    print(f"{summary['scenario']}: {len(table)} runs: " + ", ".join(f"{v} {k}" for k, v in summary["status"].items()))
    for text, count in list(summary["warnings"].items())[:5]:
        print(f"  warning ({count} runs): {text}", file=sys.stderr)
    bad = table[table["status"].isin(["invalid", "error"])]
    for reason, count in bad["reason"].value_counts().head(3).items():
        print(f"  {count} runs failed: {reason}", file=sys.stderr)
    print(f"wrote {out / 'sweep.parquet'}, {out / 'summary.json'} and the parts in {out / 'runs'}")
    return 0
