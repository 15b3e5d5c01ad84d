"""Error control from Python (the `[integrator]` table, issue 15, docs/scenario.md "Error
control"): the same recording grid as the fixed step, an error that follows rtol against a
fine fixed-step reference, fewer steps, rejections reported, bad values naming their field."""

from __future__ import annotations

import numpy as np
import pytest

import netrobots
from netrobots import InvalidInput


def short() -> netrobots.Scenario:
    """ch2.planar5_sync_delay cut to 3 s (past the first arrivals of every delay)."""
    return netrobots.preset("ch2.planar5_sync_delay").set("t_final", 3.0)


def q_all(res: netrobots.Result) -> np.ndarray:
    return np.concatenate([res.signal("q", robot=i) for i in range(res.n_robots)], axis=1)


def test_error_control_follows_rtol_on_the_fixed_steps_grid() -> None:
    sc = short()
    fixed = netrobots.simulate(sc)
    ref = netrobots.simulate(sc.set("dt", 1.25e-4).set("record_every", 80))
    err_fixed = float(np.max(np.abs(q_all(fixed) - q_all(ref))))
    errs = []
    for rtol in (1e-4, 1e-6):
        res = netrobots.simulate(sc.set("integrator", {"rtol": rtol}))
        assert res.status == "finished"
        np.testing.assert_array_equal(res.t, fixed.t)
        assert res.info["steps_rejected"] >= 0
        errs.append(float(np.max(np.abs(q_all(res) - q_all(ref)))))
        if rtol == 1e-4:
            # The fixed step's accuracy (within a factor 2) in well under half its steps.
            assert errs[-1] < 2 * err_fixed and res.steps < fixed.steps / 2, (errs[-1], err_fixed, res.steps)
    # Two decades of rtol: the error falls by more than one.
    assert errs[1] < errs[0] / 10, errs
    assert "steps_rejected" not in fixed.info


@pytest.mark.parametrize(
    ("table", "path"),
    [
        ({"rtol": 0.0}, "integrator.rtol"),
        ({"rtol": 1e-6, "atol": -1.0}, "integrator.atol"),
        ({"rtol": 1e-6, "max_step": 0.0}, "integrator.max_step"),
        ({"atol": 1e-6}, "integrator.atol"),
        ({"rtol": 1e-6, "tolerance": 1e-6}, "integrator.tolerance"),
    ],
)
def test_bad_tolerances_name_their_field(table: dict[str, float], path: str) -> None:
    with pytest.raises(InvalidInput) as err:
        netrobots.simulate(short().set("integrator", table))
    assert err.value.path == path
