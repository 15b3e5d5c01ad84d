"""The Chapter 4 presets run and show their "must show" column of SCENARIOS.md, in numbers.

Truths come from the text (Theorems 4.1–4.3, the gain interval of Theorem 4.2 computed by hand)
and from geometry recomputed here from the recorded joint angles, not from the engine's metrics.
Each preset runs once per session (cached); the free-motion and literal-base variants are
shortened where the claim allows (stated next to each test). Robots are counted from 0: the master
is robot 0, the slave robot 1.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest

import netrobots
from netrobots.cli import main

CH4 = ["ch4.teleop_damping", "ch4.teleop_damping_1khz", "ch4.teleop_joint_limits", "ch4.teleop_obstacle_off",
       "ch4.teleop_obstacle", "ch4.teleop_wall"]  # fmt: skip
SIGNALS = ("q", "qd", "X", "tau", "F", "e", "ed", "theta_hat", "manipulability")
MASTER, SLAVE = 0, 1


@functools.cache
def run(name: str) -> netrobots.Result:
    return netrobots.simulate(netrobots.preset(name))


@functools.cache
def run_wall_without_subtask() -> netrobots.Result:
    return netrobots.simulate(netrobots.preset("ch4.teleop_wall").set("robots.1.subtasks", []))


def norms(res: netrobots.Result, name: str, robot: int) -> np.ndarray:
    return np.linalg.norm(res.signal(name, robot=robot), axis=1)


ERRORS = [("e", MASTER), ("e", SLAVE), ("ed", MASTER), ("ed", SLAVE)]  # e1, e2, ė1, ė2 of (4.3)


def all_finite(res: netrobots.Result) -> bool:
    return all(np.isfinite(res.signal(s, robot=i)).all() for s in SIGNALS for i in (MASTER, SLAVE)) and all(
        np.isfinite(res.signal(f"storage.thm_4_{k}")).all() for k in (1, 2, 3)
    )


def clearance(res: netrobots.Result, scenario: netrobots.Scenario) -> np.ndarray:
    """min over the protected points of ch4.teleop_obstacle (the far ends of slave links 1 and 2)
    of |X_k − X_o| − r, recomputed from the slave's q with its forward kinematics."""
    model = scenario.model(1)
    centre, r = np.array([0.1, 0.9]), 0.35
    q2 = res.signal("q", robot=SLAVE)
    out = np.empty(q2.shape[0])
    for i, q in enumerate(q2):
        pts = [np.asarray(model.fk(q, link=k, at=model.link_lengths[k])) for k in (0, 1)]
        out[i] = min(np.linalg.norm(p - centre) for p in pts) - r
    return out


@pytest.mark.parametrize("name", CH4)
def test_runs_to_the_end_with_finite_data(name: str) -> None:
    res = run(name)
    assert res.status == "finished", (res.diverged_at, res.reason)
    assert res.t[-1] == pytest.approx(res.scenario.get("t_final"))
    assert all_finite(res)
    # the engine's metrics agree with the norms recomputed from the recorded errors
    for sig, robot in ERRORS:
        metric = f"{sig}{robot + 1}"  # the metrics keep the text's names e1, e2, ed1, ed2
        assert res.metrics[f"{metric}_final"] == pytest.approx(norms(res, sig, robot)[-1], rel=1e-9, abs=1e-15)
        assert res.metrics[f"{metric}_peak"] == pytest.approx(norms(res, sig, robot).max(), rel=1e-9)


def test_damping_tracks_and_storage_stays_below_initial() -> None:
    """Fig 4.3a, 4.4a / Theorem 4.2: |e_i|, |ė_i| < 1e-3 at 40 s and V(t) ≤ V(0) (not monotone)."""
    res = run("ch4.teleop_damping")
    assert norms(res, "e", MASTER)[0] > 2.0  # the arms start apart
    for sig, robot in ERRORS:
        final = norms(res, sig, robot)[-1]
        print(f"|{sig}{robot + 1}|(40) = {final:.3e}")
        assert final < 1e-3, (sig, robot, final)
    assert res.storage_name == "thm_4_2"
    v = res.signal("storage")
    print(f"V(0) = {v[0]:.6f}, max V = {v.max():.6f}, V(40) = {v[-1]:.3e}")
    assert v.max() <= v[0] * (1 + 1e-9)
    assert res.metrics["storage_max_over_initial"] <= 1 + 1e-9


def test_free_motion_storage_never_increases() -> None:
    """Theorem 4.1 (F1 = F2 = 0): V̇ ≤ 0, so V never rises between samples (15 s suffice: the
    claim holds at every t)."""
    sc = netrobots.preset("ch4.teleop_damping").update({"teleop.human": {"kind": "none"}, "t_final": 15.0})
    res = netrobots.simulate(sc)
    assert res.status == "finished" and res.storage_name == "thm_4_1"
    v = res.signal("storage")
    worst = float(np.max(np.diff(v)))
    print(f"V(0) = {v[0]:.6f}, V(15) = {v[-1]:.4e}, largest step increase {worst:.3e}")
    assert worst <= 1e-9 * v[0]
    assert v[-1] < 0.5 * v[0]  # and it does dissipate
    rise = float(np.max(v - np.minimum.accumulate(v)))  # the largest rise over any earlier value
    assert res.metrics["storage_max_increase"] == pytest.approx(rise, abs=1e-12)


def test_joint_limits_hold_after_transient_and_tracking_converges() -> None:
    """Fig 4.3b, c, 4.4b: q_21 ∈ [−0.5, 0.5], q_22 ∈ [−1, 0.5] for t ≥ 5 s (the transient), and
    the tracking error still converges."""
    res = run("ch4.teleop_joint_limits")
    late = res.window(5.0)
    q2 = res.signal("q", robot=SLAVE)[late]
    lo, hi = q2.min(axis=0), q2.max(axis=0)
    print(f"t >= 5: q21 in [{lo[0]:.4f}, {hi[0]:.4f}], q22 in [{lo[1]:.4f}, {hi[1]:.4f}]")
    assert -0.5 < lo[0] and hi[0] < 0.5
    assert -1.0 < lo[1] and hi[1] < 0.5
    finals = {f"{sig}{robot + 1}": norms(res, sig, robot)[-1] for sig, robot in ERRORS}
    print("final errors:", {k: f"{v:.2e}" for k, v in finals.items()})
    assert all(v < 1e-3 for v in finals.values())
    # the preset's ranges happen to hold without the sub-task too; a limit that the free run
    # breaks (q_22 ≤ 0.2) shows the sub-task at work: inside with it, outside at the end without
    base = netrobots.preset("ch4.teleop_joint_limits")
    tight = [{"kind": "joint_limits", "limits": [{"joint": 1, "min": -1.0, "max": 0.2}]}]
    with_sub = netrobots.simulate(base.set("robots.1.subtasks", tight))
    free = netrobots.simulate(base.set("robots.1.subtasks", []))
    q22 = with_sub.signal("q", robot=SLAVE)[with_sub.window(5.0), 1]
    free_end = free.signal("q", robot=SLAVE)[-1, 1]
    print(f"q22 <= 0.2: with the sub-task q22 in [{q22.min():.4f}, {q22.max():.4f}] (t >= 5), "
          f"without it ends at {free_end:.4f}")  # fmt: skip
    assert -1.0 < q22.min() and q22.max() < 0.2
    assert free_end > 0.2
    assert norms(with_sub, "e", SLAVE)[-1] < 1e-3


def test_obstacle_avoidance_keeps_points_outside_r_and_without_one_enters() -> None:
    """Figs 4.5, 4.6: with (4.41)–(4.43) every protected point stays farther than r from X_o; without
    the sub-task one enters the safe circle; tracking kept in both."""
    on, off = run("ch4.teleop_obstacle"), run("ch4.teleop_obstacle_off")
    c_on, c_off = clearance(on, on.scenario), clearance(off, off.scenario)
    print(f"min d - r: avoidance on {c_on.min():.4f} m (t = {on.t[c_on.argmin()]:.2f}), "
          f"off {c_off.min():.4f} m (t = {off.t[c_off.argmin()]:.2f})")  # fmt: skip
    assert c_on.min() > 0.0
    assert c_off.min() < 0.0
    # the engine's clearance agrees with the recomputed one
    assert on.metrics["min_clearance_minus_r"] == pytest.approx(c_on.min(), abs=1e-9)
    assert np.all(on.signal("min_clearance", robot=SLAVE) > 0.0)
    assert any("safe circle" in w for w in on.warnings) is False
    for res in (on, off):
        e_end = max(norms(res, "e", MASTER)[-1], norms(res, "e", SLAVE)[-1])
        print(f"{res.scenario.name}: |e|(50) = {e_end:.3e}")
        assert e_end < 0.1


def test_wall_contact_force_reflection_bounded_errors_and_manipulability() -> None:
    """Fig 4.7 / Theorem 4.3: contact near t = 19 s; while the human pulls towards x = −0.5 the
    master is held back by the reflected wall force; errors stay bounded; the slave's
    manipulability is higher with (4.39) than without."""
    res = run("ch4.teleop_wall")
    x2 = res.signal("X", robot=SLAVE)
    contact = float(res.t[np.argmax(x2[:, 0] < 0.0)])
    print(f"first contact at t = {contact:.2f} s (metric {res.metrics['contact_time']:.2f})")
    assert x2[:, 0].min() < 0.0 and 18.0 <= contact <= 20.5
    assert res.metrics["contact_time"] == pytest.approx(contact)
    pull = res.window(22.0, 29.98)
    x1 = res.signal("X", robot=MASTER)[pull]
    f1, f2 = res.signal("F", robot=MASTER)[pull], res.signal("F", robot=SLAVE)[pull]
    print(f"t in [22, 30): master x1 >= {x1[:, 0].min():.4f} (target -0.5), "
          f"F1_x <= {f1[:, 0].max():.3f} N, F2_x <= {f2[:, 0].max():.3f} N")  # fmt: skip
    assert x1[:, 0].min() > -0.42  # held back, well short of the set-point
    assert f1[:, 0].max() < -3.0  # the human keeps pushing into the wall ...
    assert f2[:, 0].max() < -2.0  # ... and the wall pushes the slave back (F2 = −f)
    e1, e2 = norms(res, "e", MASTER), norms(res, "e", SLAVE)
    emax = max(e1.max(), e2.max())
    print(f"max |e_i| = {emax:.3f} (|e(0)| = {e1[0]:.3f}), |e1|(45) = {e1[-1]:.2e}")
    assert emax <= e1[0] * (1 + 1e-9)
    assert e1[-1] < 5e-3 and e2[-1] < 5e-3
    assert res.storage_name == "thm_4_3" and res.metrics["storage_max_over_initial"] <= 1 + 1e-9
    off = run_wall_without_subtask()
    after = res.window(15.0)
    w_on, w_off = res.signal("manipulability", robot=SLAVE), off.signal("manipulability", robot=SLAVE)
    m_on, m_off = float(w_on[after].mean()), float(w_off[off.window(15.0)].mean())
    print(f"mean slave manipulability t >= 15: with (4.39) {m_on:.4f}, without {m_off:.4f}")
    assert m_on > m_off + 0.05
    assert w_on[-1] > w_off[-1] + 0.1


def test_gain_checks_are_reported() -> None:
    """Theorem 4.2: Λ = (sqrt(k_d² + 16 k_r² T̄² + 16 k_r k_d T̄²) − k_d) / (4 k_r T̄²) with k_d = 12,
    k_r = 8, T̄ = 0.7 gives Λ = 1.61959 > λ = 0.8 > k_d/(2 k_r) = 0.75; Theorem 4.3:
    1/(2(1 − 0.8·0.7)) = 1.13636 < k_r = 8. A λ outside the interval gives a warning."""
    lam_up = (math.sqrt(144 + 16 * 64 * 0.49 + 16 * 8 * 12 * 0.49) - 12) / (4 * 8 * 0.49)
    res = run("ch4.teleop_damping")
    g = res.gains
    assert g["theorem_4_2"]["lambda_upper"] == pytest.approx(lam_up, rel=1e-12)
    assert lam_up == pytest.approx(1.619591, abs=1e-6)
    assert g["theorem_4_2"]["lambda_lower"] == pytest.approx(0.75)
    assert g["theorem_4_2"]["satisfied"] and g["inequality_4_29"]["satisfied"]
    assert g["theorem_4_3"]["k_r_lower"] == pytest.approx(1 / (2 * (1 - 0.56)))
    assert g["t_bar"] == pytest.approx(0.7)
    assert g["warnings"] == [] and res.warnings == []
    wall = run("ch4.teleop_wall").gains
    assert wall["theorem_4_2"] is None and wall["theorem_4_3"]["satisfied"]
    # λ = 0.7 < k_d/(2 k_r) = 0.75 breaks Theorem 4.2: reported as a warning (0.2 s are enough)
    bad = netrobots.simulate(netrobots.preset("ch4.teleop_damping").update({"teleop.lambda": 0.7, "t_final": 0.2}))
    print("λ = 0.7:", bad.warnings)
    assert not bad.gains["theorem_4_2"]["satisfied"]
    assert any(w.startswith("Theorem 4.2 not satisfied") for w in bad.warnings)


def test_literal_bases_singularity_is_detected_and_reported() -> None:
    """SCENARIOS.md "Not given": with both bases at the origin the set-point [−0.3, 2] and the
    slave's initial tip lie beyond the master's 2.0 m reach; the run reports it (warnings, a
    near-singular master) with finite data, and an operator who keeps pulling the master out of
    reach ends the run as a singular stop, not NaN. (30 s and 10 s: past the first set-point.)"""
    sc = netrobots.preset("ch4.teleop_obstacle_off").update({"robots.0.base": [0.0, 0.0], "t_final": 30.0})
    res = netrobots.simulate(sc)
    print("literal bases:", res.status, res.warnings)
    assert all_finite(res)
    assert any("set-point 0" in w and "singularity" in w for w in res.warnings)
    assert any("slave's initial tip" in w and "beyond the master's reach" in w for w in res.warnings)
    assert any(w.startswith("master near its kinematic singularity") for w in res.warnings)
    assert res.signal("manipulability", robot=MASTER).min() < 0.2
    pulled = netrobots.preset("ch4.teleop_damping").update({
        "robots.0.base": [0.0, 0.0], "t_final": 10.0, "teleop.min_manipulability": 0.05,
        "robots.0.adapt": False, "robots.1.adapt": False,
        "robots.0.theta0": netrobots.preset("ch4.teleop_damping").model(0).params().tolist(),
        "robots.1.theta0": netrobots.preset("ch4.teleop_damping").model(1).params().tolist(),
        "robots.1.theta0_convention": "canonical",
        "teleop.human": {"kind": "non_passive", "K_f": [0.0, 300.0], "k_h": 1.0},
    })  # fmt: skip
    res = netrobots.simulate(pulled)
    print("pulled out of reach:", res.status, res.diverged_at, res.reason)
    assert res.status == "diverged" and res.diverged_at is not None and res.reason is not None
    assert 0.0 < res.diverged_at < 10.0
    assert "master reached its kinematic singularity" in res.reason
    assert all_finite(res)


def test_errors_name_their_paths() -> None:
    sc = netrobots.preset("ch4.teleop_wall")
    for path, value in [
        ("teleop.human.damping", -1.0),
        ("robots.1.subtasks", [{"kind": "joint_limits", "limits": [{"joint": 5, "min": -1.0, "max": 1.0}]}]),
        ("teleop.environment.walls.0.normal", [0.0, 0.0]),
        ("teleop.delay_slave_to_master", {"kind": "constant", "value": 1e-4}),
    ]:
        with pytest.raises(netrobots.InvalidInput) as err:
            sc.set(path, value)
        print(err.value)
        want = path if path != "robots.1.subtasks" else "robots.1.subtasks.0.limits.0.joint"
        assert err.value.path.startswith(want) and str(err.value).startswith(want), (path, str(err.value))


def test_cli_runs_the_wall_preset(tmp_path: Path) -> None:
    """``netrobots run ch4.teleop_wall --out DIR``: writes result, metrics and the Fig 4.7 plots
    (shortened to 20 s, past the contact)."""
    out = tmp_path / "wall"
    assert main(["run", "ch4.teleop_wall", "--out", str(out), "--t-final", "20"]) == 0
    names = {p.name for p in out.iterdir()}
    print(sorted(names))
    assert {"result.npz", "metrics.json", "scenario.toml", "paths.png", "errors.png", "joints.png",
            "manipulability.png", "forces.png", "storage.png"} <= names  # fmt: skip
    again = netrobots.Scenario.from_toml(out / "scenario.toml")
    assert again.get("teleop.environment.walls.0.stiffness") == 80.0 and again.get("t_final") == 20.0


def test_a_step_too_long_for_the_local_loop_is_named() -> None:
    """A large λ makes each arm's own loop stiff: at dt = 2 ms the run blows up within steps,
    long before any delayed signal arrives, and the warning says so; a 1 ms step runs."""
    sc = netrobots.preset("ch4.teleop_damping").update({"teleop.lambda": 2.4, "t_final": 0.2})
    res = netrobots.simulate(sc)
    assert res.status == "diverged" and res.diverged_at is not None and res.diverged_at < 0.3
    assert any("before the first delayed signal arrived" in w and "smaller dt" in w for w in res.warnings)
    assert netrobots.simulate(sc.set("dt", 1e-3)).status == "finished"


def test_sampled_arms_through_the_scenario() -> None:
    """Issue 16: ``robots.<i>.controller`` from Python. A sample period under dt is refused naming
    its path; the master's torque at 2 ms is exactly constant between its ticks (recorded every 1 ms
    step), and with ``kind = "builtin"`` and no period it is the continuous law, bit for bit."""
    sc = netrobots.preset("ch4.teleop_damping_1khz")
    with pytest.raises(netrobots.InvalidInput) as err:
        sc.set("robots.1.controller.sample_period", 5e-4)
    assert err.value.path == "robots.1.controller.sample_period" and "at most one sample per step" in str(err.value)
    two = netrobots.simulate(sc.update({"t_final": 0.2, "record_every": 1, "robots.0.controller.sample_period": 2e-3}))
    tau = two.signal("tau", robot=0)  # t = 0, 1, 2, … ms: pairs (2k, 2k + 1) ms share a tick
    assert np.array_equal(tau[0::2][:100], tau[1::2][:100])
    assert not (tau[1::2][:99] == tau[2::2][:99]).all(axis=1).any()
    data = sc.update({"t_final": 1.0}).to_dict()
    for robot in data["robots"]:
        robot["controller"] = {"kind": "builtin"}
    builtin = netrobots.simulate(netrobots.Scenario(data))
    cont = netrobots.simulate(netrobots.preset("ch4.teleop_damping").update({"t_final": 1.0, "dt": 1e-3,
                                                                              "record_every": 20}))
    for name in SIGNALS:
        for i in (MASTER, SLAVE):
            assert np.array_equal(builtin.signal(name, robot=i), cont.signal(name, robot=i)), name
