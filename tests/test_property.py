"""Property test: broken scenarios either run to a status or raise InvalidInput naming a field.

Hypothesis generates at least 10 000 scenarios from a small valid one (two or three planar arms or
Omni devices, t_final ≤ 0.05 s) with one to three defects each: wrong types, NaN and infinite
numbers, negative or zero delays, masses and steps, delays shorter than a step, empty or
disconnected graphs, DOF mismatches between robot, controller and trajectory, absurd gains. Each
must raise ``netrobots.InvalidInput`` whose message starts with a field path, or run to
``"finished"`` with finite data, or to ``"diverged"`` with a time — never another exception, a
crash, a hang, or NaN reported as finished.
"""

from __future__ import annotations

import copy
import math
import re
from typing import Any

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import netrobots
from netrobots import InvalidInput, Scenario

TOP_LEVEL = {
    "name", "description", "figure", "t_final", "dt", "record_every", "divergence_limit",
    "transient", "history", "coupling", "trajectory", "robots", "edges",
}  # fmt: skip
PATH_HEAD = re.compile(r"^([A-Za-z_()][\w()]*)((\.[^\s.:]+)*)(: |$)")


def _planar(n: int) -> dict[str, Any]:
    return {
        "q0": [0.3] * n,
        "model": {"kind": "planar", "lengths": [1.0] * n, "masses": [1.0] * n, "inertias": [0.05] * n},
        "controller": {"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 1.0, "adapt": True,
                       "Gamma_inv": 0.05},
    }  # fmt: skip


def base_joint() -> dict[str, Any]:
    return {
        "name": "prop.joint",
        "t_final": 0.03,
        "dt": 1e-3,
        "record_every": 5,
        "coupling": {"law": "2.20"},
        "trajectory": {"space": "joint", "offset": [0.1, 0.2],
                       "terms": [{"amplitude": [0.2, 0.1], "omega": [1.0, 2.0], "phase": [0.0, 0.5]}]},
        "robots": [_planar(2), _planar(2)],
        "edges": {"1->2": {"delay": {"kind": "constant", "value": 0.01}},
                  "2->1": {"delay": {"kind": "constant", "value": 0.02}}},
    }  # fmt: skip


def base_task() -> dict[str, Any]:
    robots = []
    for n in (3, 2, 2):
        r = _planar(n)
        r["q0"] = [0.5, 0.8, 0.3][:n]
        r["controller"] = {"kind": "task", "Lambda": [10.0, 10.0], "K_t": 5.0, "K_J": [2.0, 2.0],
                           "K_s": 10.0, "adapt": True, "Gamma_inv": 0.05}  # fmt: skip
        robots.append(r)
    robots[0]["controller"]["subtask"] = {"kind": "joint_target", "gain": 20.0, "joints": [0], "target": [1.0]}
    return {
        "name": "prop.task",
        "t_final": 0.03,
        "dt": 1e-3,
        "coupling": {"law": "3.22"},
        "trajectory": {"space": "task", "offset": [1.2, 1.0],
                       "terms": [{"amplitude": [0.5, 0.3], "omega": [1.0, 1.0], "phase": [0.0, 1.57]}]},
        "robots": robots,
        "edges": {
            "1->2": {"d": 0.5, "delay": {"kind": "sinusoid", "mean": 0.02, "amplitude": 0.01, "omega": 0.5}},
            "2->3": {"d": 0.5, "delay": {"kind": "constant", "value": 0.01}},
            "3->1": {"d": 0.5, "delay": {"kind": "table", "times": [0.0, 0.02], "values": [0.01, 0.015]}},
        },
    }  # fmt: skip


def base_omni() -> dict[str, Any]:
    ctl = {"kind": "joint", "Lambda": [20.0, 26.0, 22.0], "K_t": [55.0, 60.0, 55.0], "K_s": 5.0,
           "adapt": True, "Gamma_inv": [0.02] * 6 + [0.5, 0.5], "theta0": [0.1] * 6 + [80.0, 70.0]}  # fmt: skip
    return {
        "name": "prop.omni",
        "t_final": 0.03,
        "dt": 1e-3,
        "coupling": {"law": "2.14"},
        "trajectory": {"space": "joint", "offset": [0.0, 0.3, 0.2]},
        "robots": [{"model": {"kind": "omni"}, "controller": copy.deepcopy(ctl)} for _ in range(2)],
        "edges": {"1->2": {}, "2->1": {}},
    }


BASES = [base_joint, base_task, base_omni]

# --- values that break a field -----------------------------------------------------------------
bad_numbers = st.sampled_from(
    [math.nan, math.inf, -math.inf, -1.0, 0.0, -1e-9, 1e-300, 1e300, -1e300, 1e12, 1e-12, 5e-5]
)
junk = st.one_of(
    bad_numbers,
    st.sampled_from(["", "abc", "nan", True, False, None, [], {}, [[1.0]], {"x": 1}, [math.nan],
                     [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], [-1.0, -1.0], [math.inf, 0.0], -3, 0, 10**30]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**20), max_value=10**20),
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), max_size=4),
    st.text(max_size=5),
)  # fmt: skip


def _walk(value: Any, prefix: str) -> Any:
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _walk(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(value, list) and any(isinstance(v, dict) for v in value):
        for i, v in enumerate(value):
            yield from _walk(v, f"{prefix}.{i}")
    else:
        yield prefix
        if isinstance(value, list):
            for i in range(len(value)):
                yield f"{prefix}.{i}"


def _set(d: dict[str, Any], path: str, value: Any) -> None:
    parts = path.split(".")
    node: Any = d
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


def _delete(d: dict[str, Any], path: str) -> None:
    parts = path.split(".")
    node: Any = d
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    if isinstance(node, list):
        del node[int(parts[-1])]
    else:
        node.pop(parts[-1], None)


# --- structural defects ------------------------------------------------------------------------
def _structural(d: dict[str, Any], kind: int, x: float) -> None:
    robots, edges = d["robots"], d["edges"]
    n = len(robots)
    if kind == 0:
        d["robots"] = []  # no robots
    elif kind == 1:
        d["edges"] = {}  # empty graph (with a coupling law)
    elif kind == 2:  # disconnected: an extra robot nobody talks to
        robots.append(copy.deepcopy(robots[-1]))
    elif kind == 3:  # drop one edge: not strongly connected / unbalanced
        edges.pop(next(iter(edges)))
    elif kind == 4:  # DOF mismatch robot/controller
        robots[0]["controller"]["K_t"] = [3.0] * 7
    elif kind == 5:  # DOF mismatch robot/trajectory
        d["trajectory"]["offset"] = d["trajectory"]["offset"] + [0.0]
    elif kind == 6:  # wrong q0 length
        robots[-1]["q0"] = [0.0] * 5
    elif kind == 7:  # theta0 of the wrong length
        robots[0]["controller"]["theta0"] = [1.0, 2.0]
    elif kind == 8:  # delay shorter than a step
        for e in edges.values():
            e["delay"] = {"kind": "constant", "value": d["dt"] * 0.3}
    elif kind == 9:  # negative / zero delay
        for e in edges.values():
            e["delay"] = {"kind": "constant", "value": -abs(x)}
    elif kind == 10:  # sinusoid going negative
        for e in edges.values():
            e["delay"] = {"kind": "sinusoid", "mean": 0.01, "amplitude": 0.02, "omega": 1.0}
    elif kind == 11:  # absurd gains
        for r in robots:
            r["controller"]["K_t"] = 1e9 * (1 + abs(x))
            r["controller"]["K_s"] = 1e9
    elif kind == 12:  # negative mass / zero length
        robots[0]["model"] = {"kind": "planar", "lengths": [1.0, 0.0], "masses": [-1.0, 1.0], "inertias": [0.1, 0.1]}
    elif kind == 13:  # edges naming missing or self agents
        edges[f"{n + 3}->1"] = {}
        edges["1->1"] = {}
    elif kind == 14:  # malformed edge keys
        edges["1-2"] = {}
        edges["a->b"] = {}
    elif kind == 15:  # a law of the other space
        d["coupling"]["law"] = "3.15" if d["trajectory"]["space"] == "joint" else "2.14"
    elif kind == 16:  # a controller of the other kind
        robots[0]["controller"]["kind"] = "task" if robots[0]["controller"]["kind"] == "joint" else "joint"
    elif kind == 17:  # unknown model / subtask / delay kinds
        robots[0]["model"]["kind"] = "hexapod"
    elif kind == 18:  # human input with bad times or rows
        robots[0]["human"] = {"times": [0.0, 0.01, 0.005], "values": [[1.0, 0.0], [2.0], [0.0, 0.0]]}
    elif kind == 19:  # (3.21) violated
        for e in edges.values():
            e["d"] = 5.0
            e["delay"] = {"kind": "sinusoid", "mean": 0.5, "amplitude": 0.4, "omega": 10.0}
    elif kind == 20:  # subtask on a non-redundant arm / bad joint index
        robots[-1]["controller"]["subtask"] = {"kind": "joint_target", "gain": 1.0, "joints": [9], "target": [1.0]}
    elif kind == 21:  # huge initial state: diverges or refused
        robots[0]["qd0"] = [1e7] * len(robots[0].get("q0", [0.0, 0.0, 0.0]))
        d["divergence_limit"] = 1e3
    elif kind == 22:  # delay table not increasing / sum without terms
        for e in edges.values():
            e["delay"] = {"kind": "sum", "terms": []}
    elif kind == 23:  # dt larger than t_final, record_every zero
        d["dt"] = 1.0
        d["record_every"] = 0
    elif kind == 24:  # adaptation on without a gain
        robots[0]["controller"].pop("Gamma_inv", None)
    elif kind == 25:  # huge delay (history far beyond the run)
        for e in edges.values():
            e["delay"] = {"kind": "constant", "value": 1e9}
    elif kind == 26:  # valid but absurd: feather-light links (very stiff)
        for r in robots:
            if r["model"]["kind"] == "planar":
                r["model"]["masses"] = [1e-9] * len(r["model"]["masses"])
                r["model"]["inertias"] = [1e-12] * len(r["model"]["inertias"])
    elif kind == 27:  # fewer samples than one record
        d["record_every"] = 10**6
    elif kind == 28:  # transient beyond the run
        d["transient"] = 1e6
    elif kind == 29:  # a divergence bound the initial state already breaks
        d["divergence_limit"] = 1e-6
    elif kind == 30:  # an absurd human torque
        n0 = len(robots[0].get("q0", [0.0, 0.0, 0.0]))
        robots[0]["human"] = {"times": [0.0, 0.01], "values": [[0.0] * n0, [1e12] * n0]}
    elif kind == 31:  # absurd but finite trajectory
        d["trajectory"]["terms"] = [{"amplitude": [1e6] * len(d["trajectory"]["offset"]),
                                     "omega": [1e4] * len(d["trajectory"]["offset"])}]  # fmt: skip


N_STRUCTURAL = 32

mutation = st.one_of(
    st.tuples(st.just("set"), st.integers(0, 10**6), junk),
    st.tuples(st.just("delete"), st.integers(0, 10**6), st.none()),
    st.tuples(st.just("structural"), st.integers(0, N_STRUCTURAL - 1), st.floats(0.0, 1.0)),
)


def _message_names_a_field(msg: str) -> bool:
    # the message must begin with a dotted field path whose head is a field of the format
    m = PATH_HEAD.match(msg)
    return m is not None and m.group(1) in TOP_LEVEL


def _check_result(res: netrobots.Result) -> None:
    assert res.status in ("finished", "diverged"), res.status
    if res.status == "finished":
        assert res.diverged_at is None
        for i in range(res.n_robots):
            for name in ("q", "qd", "X", "tau", "theta_hat", res.signal_name):
                assert np.isfinite(res.signal(name, robot=i)).all(), (name, i)
        assert np.isfinite(res.storage).all()
        assert np.isfinite(res.t).all()
        for key, value in res.metrics.items():
            assert not math.isnan(value), key
    else:
        assert res.diverged_at is not None and math.isfinite(res.diverged_at)
        assert res.reason


@settings(
    max_examples=10_000,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(base=st.integers(0, len(BASES) - 1), mutations=st.lists(mutation, min_size=1, max_size=3))
def test_broken_scenarios_raise_or_run(base: int, mutations: list[tuple[str, int, Any]]) -> None:
    d = BASES[base]()
    for op, index, value in mutations:
        if op == "structural":
            try:
                _structural(d, index, value)
            except (KeyError, IndexError, StopIteration, TypeError, AttributeError):
                pass  # an earlier mutation removed what this one edits
            continue
        paths = list(_walk(d, ""))
        if not paths:
            continue
        path = paths[index % len(paths)]
        try:
            if op == "set":
                _set(d, path, copy.deepcopy(value))
            else:
                _delete(d, path)
        except (KeyError, IndexError, TypeError, ValueError):
            pass
    try:
        sc = Scenario(d)
    except InvalidInput as err:
        assert _message_names_a_field(str(err)), str(err)
        event("invalid")
        return
    try:
        res = netrobots.simulate(sc)
    except InvalidInput as err:  # a run-time refusal must also name a field
        assert _message_names_a_field(str(err)), str(err)
        event("invalid")
        return
    _check_result(res)
    event(res.status)


def test_the_bases_are_valid_and_run() -> None:
    for make in BASES:
        res = netrobots.simulate(Scenario(make()))
        assert res.status == "finished", make.__name__
        _check_result(res)
