"""Property test for the Chapter 4 (``[teleop]``) and Chapter 5 (``[setpoint]``) formats: broken
documents either run to a status or raise ``InvalidInput`` naming a field.

Hypothesis takes the presets ``ch4.teleop_wall``, ``ch4.teleop_obstacle``, ``ch4.teleop_joint_limits``,
``ch5.scattering``, ``ch5.scaled`` and ``ch5.position_feedback`` (shortened to a few steps) and applies one
to three defects each: a field set to junk (wrong types, NaN and infinite numbers, zero, negative,
huge and tiny values, wrong-length vectors), a field deleted, or a delay shorter than a step. Each
must raise ``netrobots.InvalidInput`` whose message starts with a field path of the format, or run
to ``"finished"`` with finite signals, or to ``"diverged"`` with a time — never another
exception, a crash, a hang, or NaN reported as finished.
"""

from __future__ import annotations

import copy
import math
import re
from typing import Any

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from test_property import _delete, _set, _walk, junk

import netrobots
from netrobots import InvalidInput, Scenario

BASE_NAMES = [
    "ch4.teleop_wall", "ch4.teleop_obstacle", "ch4.teleop_joint_limits",
    "ch5.scattering", "ch5.scaled", "ch5.position_feedback",
]  # fmt: skip
TOP_LEVEL = {
    "name", "description", "figure", "t_final", "dt", "record_every", "divergence_limit", "history", "robots", "teleop",
    "setpoint",
    "edges", "coupling", "trajectory", "(scenario)",
}  # fmt: skip
PATH_HEAD = re.compile(r"^([A-Za-z_()][\w()]*)((\.[^\s.:]+)*)(: |$)")


def _base(name: str) -> dict[str, Any]:
    d = netrobots.preset(name).to_dict()
    d["t_final"] = 0.04 if name.startswith("ch4") else 0.02
    return d


BASES = {name: _base(name) for name in BASE_NAMES}

mutation = st.one_of(
    st.tuples(st.just("set"), st.integers(0, 10**6), junk),
    st.tuples(st.just("delete"), st.integers(0, 10**6), st.none()),
    st.tuples(st.just("short_delay"), st.integers(0, 1), st.floats(0.0, 0.99)),
)


def _short_delay(d: dict[str, Any], which: int, frac: float) -> None:
    """A constant delay of a fraction of one step on one of the two channels."""
    table = d.get("teleop", d.get("setpoint"))
    dt = d.get("dt")
    if not isinstance(table, dict) or not isinstance(dt, float) or not math.isfinite(dt):
        return  # an earlier mutation broke what this one edits
    keys = sorted(k for k in table if k.startswith("delay"))
    if keys:
        table[keys[which % len(keys)]] = {"kind": "constant", "value": frac * dt}


def _names_a_field(msg: str) -> bool:
    m = PATH_HEAD.match(msg)
    return m is not None and m.group(1) in TOP_LEVEL


def _check(res: netrobots.Result) -> None:
    assert res.status in ("finished", "diverged"), res.status
    if res.status == "finished":
        assert res.diverged_at is None
        assert np.isfinite(res.t).all()
        for robot in range(res.n_robots):
            assert np.isfinite(res.signal("q", robot=robot)).all()
        assert np.isfinite(res.storage).all()
    else:
        assert res.diverged_at is not None and math.isfinite(res.diverged_at)
        assert res.reason


@settings(max_examples=5000, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])  # fmt: skip
@given(base=st.sampled_from(BASE_NAMES), mutations=st.lists(mutation, min_size=1, max_size=3))
def test_broken_teleop_and_setpoint_documents_raise_or_run(base: str, mutations: list[tuple[str, int, Any]]) -> None:
    d = copy.deepcopy(BASES[base])
    for op, index, value in mutations:
        if op == "short_delay":
            _short_delay(d, index, value)
            continue
        paths = list(_walk(d, ""))
        path = paths[index % len(paths)]
        try:
            if op == "set":
                _set(d, path, copy.deepcopy(value))
            else:
                _delete(d, path)
        except (KeyError, IndexError, TypeError, ValueError):
            pass
    try:
        res = netrobots.simulate(Scenario(d))
    except InvalidInput as err:
        assert _names_a_field(str(err)), str(err)
        event("invalid")
        return
    _check(res)
    event(res.status)


def test_the_bases_run() -> None:
    for name, d in BASES.items():
        res = netrobots.simulate(Scenario(copy.deepcopy(d)))
        assert res.status == "finished", name
        _check(res)
