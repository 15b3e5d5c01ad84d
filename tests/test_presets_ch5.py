"""The Chapter 5 presets run and show their "must show" column of SCENARIOS.md, in numbers.

Truth comes from the dissertation (Theorems 5.1–5.3, Corollary 5.1, (5.8), (5.22), (5.24), the
delays (5.40)/(5.41)), not from the engine: the final offset is recomputed here from (5.22), the
bounds from the printed formulas, the energy balance from the recorded storage terms. Each preset
runs once per session (cached). The robot is robot 0; the controller's and the channel's signals
(``x_c``, the waves) and the storage functional with its terms (``storage.kinetic``, …) belong to
the whole run.
"""

from __future__ import annotations

import functools
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import netrobots
from netrobots import InvalidInput, Result, Scenario

CH5 = ["ch5.direct", "ch5.scattering", "ch5.scaled", "ch5.position_feedback", "ch5.position_feedback_fast"]
FIGURES = {"ch5.scattering": "Fig 5.7", "ch5.scaled": "Fig 5.8", "ch5.position_feedback": "Fig 5.9",
           "ch5.position_feedback_fast": "Fig 5.10"}  # fmt: skip
Q_D = np.array([0.4, 0.5, 0.3])


def simulate(sc: Scenario) -> Result:
    res = netrobots.simulate(sc)
    assert res.kind == "setpoint"
    return res


@functools.cache
def run(name: str, **changes: float) -> Result:
    sc = netrobots.preset(name)
    if changes:
        sc = sc.update({k.replace("__", "."): v for k, v in changes.items()})
    return simulate(sc)


def rise(v: np.ndarray) -> float:
    """Largest rise of v over any earlier value."""
    return float(np.max(v - np.minimum.accumulate(v)))


def q(res: Result) -> np.ndarray:
    return res.signal("q", robot=0)


def final_error(res: Result) -> float:
    return float(np.max(np.abs(q(res)[-1] - Q_D)))


def test_presets_are_shipped_with_their_figures() -> None:
    assert set(CH5) <= set(netrobots.list_presets())
    for name in CH5:
        sc = netrobots.preset(name)
        assert sc.is_setpoint and sc.name == name
        assert sc.figure.startswith(FIGURES.get(name, "Fig 5.7"))
        assert np.allclose(sc.get("setpoint.q_d"), Q_D)
    # the position-feedback presets carry the chosen natural damping
    assert netrobots.preset("ch5.position_feedback").get("setpoint.B_n") == 40.0
    assert netrobots.preset("ch5.position_feedback_fast").get("setpoint.B_n") == 40.0


def test_direct_diverges_while_scattering_with_the_same_gains_converges() -> None:
    direct, scat = netrobots.preset("ch5.direct"), netrobots.preset("ch5.scattering")
    for path in ("setpoint.K1", "setpoint.K2", "setpoint.delay_forward", "setpoint.delay_backward", "setpoint.q_d"):
        assert direct.get(path) == scat.get(path), path
    rd = run("ch5.direct")
    print(f"ch5.direct: {rd.status} at {rd.diverged_at} s ({rd.reason}); peak error {rd.metrics['peak_error']:.3g}")
    assert rd.status == "diverged" and rd.diverged_at is not None and rd.diverged_at < 5.0
    assert "no scattering" in " ".join(rd.bounds["violations"])
    rs = run("ch5.scattering")
    err = final_error(rs)
    print(f"ch5.scattering: {rs.status}, t_final {rs.t[-1]}, final max_j |q_j - q_dj| = {err:.3e}")
    assert rs.status == "finished" and rs.t[-1] == pytest.approx(50.0)
    assert err < 1e-3
    assert rs.metrics["final_error"] == pytest.approx(np.linalg.norm(q(rs)[-1] - Q_D), rel=1e-9)
    assert not rs.warnings and not rs.bounds["violations"]


def test_controller_offset_gives_the_final_q_of_5_22() -> None:
    x_c0 = [0.1, -0.1, 0.2]
    res = simulate(netrobots.preset("ch5.scattering").update({"setpoint.x_c0": x_c0, "t_final": 80.0,
                                                             "record_every": 100}))  # fmt: skip
    # (5.22): 2b q_d − 2b x_c(0) = 2b lim q − 2b q(0)  ⇒  lim q = q(0) + q_d − x_c(0)
    want = np.zeros(3) + Q_D - np.array(x_c0)
    assert np.allclose(res.bounds["predicted_final_q"], want, atol=1e-15)
    assert np.allclose(res.bounds["predicted_final_offset"], -np.array(x_c0), atol=1e-15)
    dev = float(np.max(np.abs(q(res)[-1] - want)))
    xc_dev = float(np.max(np.abs(res.signal("x_c")[-1] - Q_D)))
    print(f"(5.22): final q {q(res)[-1]}, predicted {want}, deviation {dev:.3e}; |x_c - q_d| {xc_dev:.3e}")
    assert res.status == "finished"
    assert dev < 1e-4
    assert xc_dev < 1e-4  # Theorem 5.1: x_c -> q_d


def test_scaled_stays_bounded_with_an_error_well_above_position_feedback() -> None:
    rs, rp = run("ch5.scaled"), run("ch5.position_feedback")
    b = rs.bounds
    # (5.24) under (5.40): max dT/dt = 0.1 · 2π/3 = 0.2094, d_max = sqrt(1 − 0.2094) = 0.889 > 0.8
    assert b["max_rate"][0] == pytest.approx(0.2 * math.pi / 3, rel=1e-12)
    assert b["d_max_5_24"][0] == pytest.approx(math.sqrt(1 - 0.2 * math.pi / 3), rel=1e-12)
    assert b["d_satisfy_5_24"] is True
    err_s, err_p = final_error(rs), final_error(rp)
    peak = float(np.max(np.abs(q(rs) - Q_D)))
    print(f"ch5.scaled: final error {err_s:.3e}, peak {peak:.3f}, peak |qd| {np.abs(rs.signal('qd', robot=0)).max():.3f}; "
          f"ch5.position_feedback: final error {err_p:.3e}")
    assert rs.status == "finished" and peak < 1.0  # bounded
    assert err_s > 1e-2  # not regulated to q_d (Fig 5.8)
    assert err_s > 100 * err_p


@pytest.mark.parametrize("name", ["ch5.position_feedback", "ch5.position_feedback_fast"])
def test_position_feedback_regulates(name: str) -> None:
    res = run(name)
    err = final_error(res)
    tail = float(np.max(np.abs(q(res)[res.window(res.t[-1] - 2.0)] - Q_D)))
    print(f"{name}: {res.status}, final error {err:.3e}, over the last 2 s {tail:.3e}; warnings {res.warnings}")
    assert res.status == "finished"
    assert err < 1e-3 and tail < 2e-3
    # with B_n = 40 < K2 T_M − K1 the corollary's sufficient bound is reported broken
    assert any("Corollary 5.1" in v for v in res.bounds["violations"])


@pytest.mark.parametrize("name", ["ch5.position_feedback", "ch5.position_feedback_fast"])
def test_position_feedback_without_natural_damping_diverges(name: str) -> None:
    res = simulate(netrobots.preset(name).set("setpoint.B_n", 0.0))
    print(f"{name} with B_n = 0: {res.status} at {res.diverged_at} s ({res.reason})")
    assert res.status == "diverged"


@pytest.mark.parametrize("name", ["ch5.scattering", "ch5.scaled"])
def test_storage_of_theorems_5_1_and_5_2_never_increases(name: str) -> None:
    res = run(name)
    s, terms = res.signal("storage"), res.storage_terms
    assert np.allclose(s, terms["kinetic"] + terms["potential"] + terms["channel"], rtol=1e-12)
    r = rise(s)
    print(f"{name} ({res.storage_name}): S(0) = {s[0]:.4g}, largest rise {r:.3e}, "
          f"metric {res.metrics['storage_max_increase']:.3e}, balance max {res.metrics['energy_balance_max']:.3e}")
    assert r <= 1e-6 * s[0]
    assert res.metrics["storage_max_increase"] == pytest.approx(r, rel=1e-9, abs=1e-15)
    # (5.27): S(t) − S(0) ≤ −∫K1|u_c|² (equality for Theorem 5.1)
    assert res.metrics["energy_balance_max"] <= 1e-6


def test_theorem_5_1_dissipation_equals_the_decrease_of_the_storage() -> None:
    """(5.8) with τ_e ≡ 0: S(t) − S(0) = −∫K1|u_c|² dt, recomputed from the recorded terms."""
    residuals = {}
    for dt, rec in [(1e-3, 20), (5e-4, 40)]:
        res = simulate(netrobots.preset("ch5.scattering").update({"dt": dt, "record_every": rec, "t_final": 20.0}))
        s, dc = res.signal("storage"), res.signal("storage.dissipated_control")
        rel = float(np.max(np.abs(s - s[0] + dc)) / dc[-1])
        residuals[dt] = rel
        print(f"dt = {dt}: decrease {s[0] - s[-1]:.6f}, ∫K1|u_c|² {dc[-1]:.6f}, relative residual {rel:.3e}, "
              f"metric {res.metrics['energy_balance_residual']:.3e}")
        assert res.metrics["energy_balance_residual"] == pytest.approx(rel, rel=1e-6)
    assert residuals[1e-3] < 1e-3
    assert residuals[5e-4] < residuals[1e-3]


def test_bounds_have_the_scenarios_md_values() -> None:
    pf = netrobots.preset("ch5.position_feedback")
    b = simulate(pf.set("t_final", 1.0)).bounds  # the bounds sample the delays over t_final + 1 s
    print(f"(5.40): {b}")
    assert b["T_M"] == pytest.approx(0.3, abs=1e-9)
    assert b["round_trip"] == pytest.approx(0.340, abs=5e-4)
    assert np.allclose(b["K2_max_thm_5_3"], 50 / 0.3)  # K2 < K1/T_M (Theorem 5.3)
    assert np.allclose(b["K2_max_cor_5_1"], (50 + 40) / 0.3)  # K2 < (K1 + B_n)/T_M (Corollary 5.1)
    assert np.allclose(b["B_n_min_cor_5_1"], np.array([250, 330, 370]) * 0.3 - 50)
    assert b["K1_equals_b"] is True and b["predicted_final_q"] is None
    f = simulate(netrobots.preset("ch5.position_feedback_fast").set("t_final", 1.0)).bounds
    print(f"(5.41): T_M {f['T_M']}, round trip {f['round_trip']}, max rate {f['max_rate']}")
    assert f["T_M"] == pytest.approx(0.47, abs=1e-6)
    assert f["round_trip"] == pytest.approx(0.639, abs=5e-4)
    assert f["max_rate"][1] == pytest.approx(0.19 * 5 * math.pi / 3, rel=1e-12)  # 0.9948
    assert np.allclose(f["K2_max_cor_5_1"], 90 / 0.47, rtol=1e-5)
    assert np.allclose(f["B_n_min_cor_5_1"], np.array([200, 270, 310]) * 0.47 - 50, rtol=1e-5)
    c = run("ch5.scattering").bounds
    assert c["T_M"] == pytest.approx(0.5) and c["round_trip"] == pytest.approx(0.5)
    assert np.allclose(c["predicted_final_q"], Q_D)


PLANAR = {
    "name": "planar arm over scattering", "figure": "Fig 5.7 (planar arm)", "t_final": 40.0, "dt": 1e-3,
    "record_every": 20,
    "robots": [{"q0": [0.2, -0.1], "model": {"kind": "planar", "lengths": [1.0, 0.8], "masses": [1.0, 0.8],
                                             "inertias": [0.05, 0.03]}}],
    "setpoint": {"architecture": "scattering", "K1": 4.0, "K2": [10.0, 6.0], "b": 4.0, "q_d": [0.8, 0.4],
                 "delay_forward": {"kind": "constant", "value": 0.25},
                 "delay_backward": {"kind": "constant", "value": 0.15}},
}  # fmt: skip


def test_a_planar_arm_over_scattering_converges_to_5_22() -> None:
    """Any robot model: a two-link planar arm (SI units) under Theorem 5.1, x_c(0) = q(0) by default."""
    sc = Scenario(PLANAR)
    assert sc.get("setpoint.x_c0") == [0.2, -0.1]  # the default x_c(0) = q(0), written out
    res = simulate(sc)
    err = float(np.max(np.abs(q(res)[-1] - np.array([0.8, 0.4]))))
    dc = res.signal("storage.dissipated_control")
    s = res.storage
    print(f"planar: {res.status}, final error {err:.3e}, rise {rise(s):.3e}, residual "
          f"{res.metrics['energy_balance_residual']:.3e}")
    assert res.status == "finished" and q(res).shape == (res.t.size, 2)
    assert err < 1e-3
    assert rise(s) <= 1e-6 * s[0]
    assert float(np.max(np.abs(s - s[0] + dc))) < 1e-3 * dc[-1]
    # position feedback on the same arm, inside Theorem 5.3's bound K2 < K1/T_M = 10
    pf = simulate(sc.update({"setpoint.architecture": "position_feedback", "setpoint.K2": 5.0}))
    assert pf.status == "finished" and not pf.warnings
    assert float(np.max(np.abs(q(pf)[-1] - np.array([0.8, 0.4])))) < 1e-3


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        ("setpoint.K2", [400.0, -600.0, 600.0], r"^setpoint\.K2\.1: -600: must be positive"),
        ("setpoint.K2", [400.0, 600.0], r"^setpoint\.K2: .*3 entries"),
        ("setpoint.delay_forward", {"kind": "sinusoid", "mean": -0.1, "amplitude": 0.0, "omega": 1.0},
         r"^setpoint\.delay_forward\.mean: -0\.1: must be positive"),
        ("setpoint.delay_backward", {"kind": "constant", "value": 5e-4}, r"^setpoint\.delay_backward: .*dt"),
        ("setpoint.delay_backward", {"kind": "none"}, r"^setpoint\.delay_backward: .*needs a delay"),
        ("setpoint.architecture", "wavy", r"^setpoint\.architecture: \"wavy\": unknown variant"),
        ("setpoint.d", [0.8, 0.8], r"^setpoint\.d: .*rate_scaled"),
        ("setpoint.B_n", -1.0, r"^setpoint\.B_n: -1: must be non-negative"),
        ("setpoint.gain", 1.0, r"^setpoint\.gain: \(unknown field\)"),
        ("coupling", {"law": "2.20"}, r"^coupling: \(unknown field\)"),
        ("robots.0.model.masses", [1.0, -1.0], r"^robots\.0\.model"),
    ],
)  # fmt: skip
def test_errors_name_the_field(path: str, value: object, match: str) -> None:
    base = PLANAR if path.startswith("robots.0.model") else netrobots.preset("ch5.scattering").to_dict()
    data = json.loads(json.dumps(base))
    node = data
    parts = path.split(".")
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node[part]
    node[parts[-1]] = value
    with pytest.raises(InvalidInput, match=match):
        Scenario(data)


def test_rate_scaled_needs_d_and_one_robot() -> None:
    data = netrobots.preset("ch5.scaled").to_dict()
    del data["setpoint"]["d"]
    with pytest.raises(InvalidInput, match=r"^setpoint\.d: \(missing\)"):
        Scenario(data)
    two = netrobots.preset("ch5.scaled").to_dict()
    two["robots"] = two["robots"] * 2
    with pytest.raises(InvalidInput, match=r"^robots: 2 robots"):
        Scenario(two)


def test_result_views() -> None:
    res = run("ch5.scattering")
    for name in ("q", "qd", "tau"):
        assert res.signal(name, robot=0).shape == (res.t.size, 3) and np.isfinite(res.signal(name, robot=0)).all()
        assert res.signal(name).shape == (1, res.t.size, 3)
    for name in ("x_c", "u_c", "y_c", "v1", "z1", "z2", "v2"):
        assert res.signal(name).shape == (res.t.size, 3) and np.isfinite(res.signal(name)).all()
    for name in ("kinetic", "potential", "channel", "dissipated_control", "balance"):
        assert res.signal(f"storage.{name}").shape == (res.t.size,)
    assert res.storage.shape == (res.t.size,)
    with pytest.raises(InvalidInput, match="'X'"):
        res.signal("X")
    # the waves (5.4) as recorded: v1 = z1 + sqrt(2b) q̇ on the robot's side
    b = 40.0
    assert np.allclose(res.signal("v1"), res.signal("z1") + math.sqrt(2 * b) * res.signal("qd", robot=0), atol=1e-9)
    pd = pytest.importorskip("pandas")
    wide = res.to_pandas("wide")
    assert isinstance(wide, pd.DataFrame) and {"q.0.2", "x_c.2", "storage", "storage.kinetic"} <= set(wide.columns)
    long = res.to_pandas()
    assert list(long.columns) == ["t", "signal", "robot", "index", "value"]
    assert res.metrics["final_error"] == pytest.approx(float(res.error()[-1]))


def test_cli_runs_a_ch5_preset_and_draws_its_figure(tmp_path: Path) -> None:
    out_dir = tmp_path / "out"
    out = subprocess.run(
        [sys.executable, "-m", "netrobots.cli", "run", "ch5.scattering", "--out", str(out_dir), "--t-final", "3"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    metrics = json.loads((out_dir / "metrics.json").read_text())
    assert metrics["status"] == "finished" and metrics["figure"] == "Fig 5.7"
    assert "energy_balance_residual" in metrics["metrics"]
    data = np.load(out_dir / "result.npz")
    assert data["q.0"].shape == (data["t"].size, 3) and data["t"][-1] == 3.0
    pngs = {p.name for p in out_dir.glob("*.png")}
    assert {"configuration.png", "torque.png", "storage.png"} <= pngs
    assert Scenario.from_toml(out_dir / "scenario.toml") == netrobots.preset("ch5.scattering").set("t_final", 3.0)
