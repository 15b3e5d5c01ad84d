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


def test_recording_times_a_step_passes_hold_that_times_state_torque_and_channels() -> None:
    # The steps pass the 0.01 s recording times (docs/scenario.md "Recording"): each row is the
    # step's interpolant and an evaluation there. Against a fine fixed-step reference the
    # torques and the storage (a channel) agree as well as q does; taken from the step's end
    # instead, they would be off by |dτ/dt| (1e3–7e3 N·m/s after the first second: the
    # coupling is stiff) times up to a step: about 1 N·m, a thousand times the bound.
    sc = short()
    ref = netrobots.simulate(sc.set("dt", 1.25e-4).set("record_every", 80))
    res = netrobots.simulate(sc.set("integrator", {"rtol": 1e-6}))
    np.testing.assert_array_equal(res.t, ref.t)
    assert res.steps < ref.steps / 4
    late = res.t > 1.0
    for i in range(res.n_robots):
        np.testing.assert_allclose(res.signal("q", robot=i)[late], ref.signal("q", robot=i)[late], rtol=0, atol=1e-6)
        tau, tau_ref = res.signal("tau", robot=i)[late], ref.signal("tau", robot=i)[late]
        assert np.max(np.abs(tau - tau_ref)) < 1e-5 * max(1.0, np.max(np.abs(tau_ref)))
    np.testing.assert_allclose(res.storage[late], ref.storage[late], rtol=0, atol=1e-6 * np.max(np.abs(ref.storage)))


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
