"""netrobots.stability: the analytic bounds against the dissertation's numbers, the stability map
against single runs, and the two shares on a table whose answer is known."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import netrobots
from netrobots import stability as st

# (5.40) and (5.41) as printed (Section 5.5)
D540_F = {"kind": "sinusoid", "mean": 0.15, "amplitude": 0.10, "omega": 2 * math.pi / 3}
D540_B = {"kind": "sinusoid", "mean": 0.15, "amplitude": -0.10, "omega": 2 * math.pi / 3}
D541_F = {"kind": "sinusoid", "mean": 0.15, "amplitude": 0.10, "omega": 5 * math.pi / 3}
D541_B = {"kind": "sinusoid", "mean": 0.23, "amplitude": -0.19, "omega": 5 * math.pi / 3}


def test_theorem_5_3_and_corollary_5_1_with_the_printed_gains() -> None:
    """Section 5.5: T_M = 0.3 s, K1 = 50: Theorem 5.3 allows K2 < 166.7, so the printed
    K2 = diag{250, 330, 370} break it; Corollary 5.1 needs B_n > K2 T_M − K1 = [25, 49, 61]."""
    k2 = np.array([250.0, 330.0, 370.0])
    assert st.k2_max_theorem_5_3(50.0, 0.3) == pytest.approx(166.6667, abs=1e-4)
    assert not st.theorem_5_3(50.0, k2, 0.3).any()
    assert st.theorem_5_3(50.0, 150.0, 0.3) is True and st.theorem_5_3(50.0, 170.0, 0.3) is False
    assert st.theorem_5_3(50.0, -1.0, 0.3) is False  # 0 < K2
    # Corollary 5.1 = Theorem 5.3 with K1 + B_n in place of K1
    assert st.corollary_5_1(50.0, k2, 0.3, 61.5).all()
    assert st.corollary_5_1(50.0, k2, 0.3, 60.0).tolist() == [True, True, False]
    assert st.corollary_5_1(50.0, k2, 0.3, 0.0).tolist() == st.theorem_5_3(50.0, k2, 0.3).tolist()
    assert st.k2_max_corollary_5_1(50.0, 0.3, 40.0) == pytest.approx(300.0)
    # (5.41): T_M = 0.47, K2 = diag{200, 270, 310}: "K1 > 0.47 K2 + B_n"
    need = np.array([200.0, 270.0, 310.0]) * 0.47 - 50.0  # [44, 76.9, 95.7]
    assert st.corollary_5_1(50.0, [200.0, 270.0, 310.0], 0.47, need + 0.01).all()
    assert not st.corollary_5_1(50.0, [200.0, 270.0, 310.0], 0.47, need - 0.01).any()


def test_t_m_is_the_printed_max_of_the_sum_and_agrees_with_the_engine() -> None:
    """T_M = max_t T1(t) + T2(t): 0.3 s for (5.40), 0.47 s for (5.41) (as printed); the round trip
    T2(t) + T1(t − T2(t)) is longer: 0.340 s and 0.639 s (SCENARIOS.md)."""
    assert st.t_m(D540_F, D540_B) == pytest.approx(0.3, abs=1e-9)
    assert st.t_m(D541_F, D541_B) == pytest.approx(0.47, abs=1e-6)
    assert st.round_trip(D540_F, D540_B) == pytest.approx(0.340, abs=5e-4)
    assert st.round_trip(D541_F, D541_B) == pytest.approx(0.639, abs=5e-4)
    for name in ("ch5.position_feedback", "ch5.position_feedback_fast"):
        sc = netrobots.preset(name).set("t_final", 1.0)
        b = netrobots.simulate(sc).bounds
        fw, bw = sc.get("setpoint.delay_forward"), sc.get("setpoint.delay_backward")
        assert st.t_m(fw, bw, horizon=1.0) == pytest.approx(b["T_M"], abs=1e-9)
        assert st.round_trip(fw, bw, horizon=1.0) == pytest.approx(b["round_trip"], abs=1e-9)
        k1, k2, bn = (np.broadcast_to(np.asarray(sc.get(f"setpoint.{k}"), float), (3,)) for k in ("K1", "K2", "B_n"))
        assert np.allclose(st.k2_max_theorem_5_3(k1, b["T_M"]), b["K2_max_thm_5_3"])
        assert np.allclose(st.k2_max_corollary_5_1(k1, b["T_M"], bn), b["K2_max_cor_5_1"])
        assert st.corollary_5_1(k1, k2, b["T_M"], bn).all() == (not any("Corollary 5.1" in v for v in b["violations"]))


def test_theorem_4_2_interval_by_hand() -> None:
    """k_d = 12, k_r = 8, T̄ = 0.3 + 0.4: Λ = (sqrt(144 + 16·64·0.49 + 16·8·12·0.49) − 12) / (4·8·0.49)
    = 1.61959 > λ = 0.8 > k_d/(2 k_r) = 0.75 (Section 4.5)."""
    by_hand = (math.sqrt(144 + 16 * 64 * 0.49 + 16 * 8 * 12 * 0.49) - 12) / (4 * 8 * 0.49)
    assert st.lambda_upper(12.0, 8.0, 0.7) == pytest.approx(by_hand, rel=1e-14)
    assert by_hand == pytest.approx(1.619591, abs=1e-6)
    assert st.lambda_lower(12.0, 8.0) == 0.75
    assert st.theorem_4_2(0.8, 12.0, 8.0, 0.7) is True
    assert st.theorem_4_2(0.7, 12.0, 8.0, 0.7) is False  # below k_d/(2 k_r)
    assert st.theorem_4_2(1.7, 12.0, 8.0, 0.7) is False  # above Λ
    # Λ is the positive root of (4.28): λ² k_r T̄² + λ k_d/2 − (k_r + k_d) = 0
    lam = st.lambda_upper(12.0, 8.0, 0.7)
    assert lam**2 * 8 * 0.49 + lam * 6 - 20 == pytest.approx(0.0, abs=1e-12)
    # (4.29): 4 (k_r/k_d)² + 4 k_r/k_d − 1 = 3.444 > T̄²: the interval exists up to T̄ = 1.856
    assert st.inequality_4_29(12.0, 8.0, 0.7) is True
    assert st.inequality_4_29(12.0, 8.0, 1.86) is False and st.inequality_4_29(12.0, 8.0, 1.85) is True
    # ... and (4.29) is exactly "Λ > k_d/(2 k_r)" (Remark 4.2), on a grid of gains and delays
    kd, kr, tb = np.meshgrid([1.0, 5.0, 12.0, 40.0], [0.5, 2.0, 8.0, 20.0], np.linspace(0.05, 3.0, 40))
    assert np.array_equal(st.lambda_upper(kd, kr, tb) > st.lambda_lower(kd, kr), st.inequality_4_29(kd, kr, tb))
    # the engine's Λ (crates/teleop/src/gains.rs lambda_upper) is the same number
    g = netrobots.simulate(netrobots.preset("ch4.teleop_damping").set("t_final", 0.1)).gains["theorem_4_2"]
    assert g["lambda_upper"] == pytest.approx(lam, rel=1e-12) and g["lambda_lower"] == pytest.approx(0.75)


def test_condition_3_21_with_the_printed_delays() -> None:
    """ch3.planar4_tv: T12 = 0.6 + 0.5 sin(t/2): max Ṫ = 0.25, d² ≤ 0.75, d = 0.5 fine;
    T34 = 0.3 + 0.2 sin(t/2): max Ṫ = 0.1. ch3.omni3_tv: T23 = 0.6 + 0.5 sin t: max Ṫ = 0.5,
    d = 0.7 (d² = 0.49 ≤ 0.5) just inside."""
    sc = netrobots.preset("ch3.planar4_tv")
    assert st.max_delay_rate(sc.get("edges.1->2.delay")) == pytest.approx(0.25)
    assert st.max_delay_rate(sc.get("edges.3->4.delay")) == pytest.approx(0.1)
    assert st.d_max_3_21(0.25) == pytest.approx(math.sqrt(0.75))
    assert st.condition_3_21(0.5, 0.25) is True and st.condition_3_21(0.9, 0.25) is False
    omni = netrobots.preset("ch3.omni3_tv")
    rate = st.max_delay_rate(omni.get("edges.2->3.delay"))
    assert rate == pytest.approx(0.5)
    assert st.condition_3_21(0.7, rate) is True and st.condition_3_21(0.71, rate) is False
    assert st.d_max_3_21(1.2) == 0.0
    # other delay models
    assert st.max_delay_rate({"kind": "constant", "value": 0.3}) == 0.0
    assert st.max_delay_rate({"kind": "table", "times": [0, 1, 2], "values": [0.1, 0.5, 0.2]}) == pytest.approx(0.4)
    two = {"kind": "sum", "terms": [sc.get("edges.1->2.delay"), sc.get("edges.3->4.delay")]}
    assert st.max_delay_rate(two) == pytest.approx(0.35)
    # the engine refuses exactly what (3.21) refuses (unless allow_d_violation)
    with pytest.raises(netrobots.InvalidInput):
        sc.set("edges.1->2.d", 0.9)
    assert sc.set("edges.1->2.d", 0.86).get("edges.1->2.d") == 0.86


def test_stability_map_agrees_with_single_runs(tmp_path) -> None:
    """A small delay × K2 sweep of ch5.position_feedback (B_n = 0, 4 s): each row's status and
    metric equal those of a single simulate call, and so does its category."""
    sc = netrobots.preset("ch5.position_feedback").update({"t_final": 4.0, "setpoint.B_n": 0.0, "record_every": 50})
    space = {"setpoint.delay_forward.mean": [0.12, 0.3], "setpoint.K2": [60.0, 200.0, 900.0]}
    table = netrobots.sweep(sc, space, verbose=False)
    table["T_M"] = table["setpoint.delay_forward.mean"] + 0.15  # T1 + T2 = mean_f + 0.15 (the sines cancel)
    png = tmp_path / "map.png"
    bound = lambda tm, k2: st.theorem_5_3(50.0, k2, tm)  # noqa: E731
    shares = st.stability_map(table, "T_M", "setpoint.K2", bound=bound, bound_label="Theorem 5.3", out=png)
    assert png.exists() and png.stat().st_size > 10_000
    cats = st.classify(table)
    assert set(cats) <= {"stable", "not converged", "diverged"} and "stable" in set(cats) and "diverged" in set(cats)
    for i in (0, 2, 3, 5):
        row = table.iloc[i]
        one = sc.update({"setpoint.delay_forward.mean": row["setpoint.delay_forward.mean"], "setpoint.K2": row["setpoint.K2"]})
        res = netrobots.simulate(one)
        assert res.status == row["status"], i
        for m in ("error_after_half", "peak_error", "final_error"):
            assert res.metrics[m] == pytest.approx(row[m], rel=1e-12, abs=1e-15), (i, m)
        assert st.classify({"status": res.status, **res.metrics}) == cats.iloc[i]
        assert st.t_m(one.get("setpoint.delay_forward"), one.get("setpoint.delay_backward"), 4.0) == pytest.approx(row["T_M"])
    # the two numbers, recounted here
    inside = np.array([bound(a, b) for a, b in zip(table["T_M"], table["setpoint.K2"])])
    stable = (cats == "stable").to_numpy()
    assert shares.bound_stable == pytest.approx(stable[inside].mean())
    assert shares.stable_missed == pytest.approx((~inside[stable]).mean())
    # a metric as colour, drawn into given axes
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    again = st.stability_map(table, "T_M", "setpoint.K2", metric="error_after_half", bound=bound, ax=ax)
    plt.close(fig)
    assert again == shares
    with pytest.raises(netrobots.InvalidInput, match="no column"):
        st.stability_map(table, "T_X", "setpoint.K2")


def test_shares_on_a_synthetic_table() -> None:
    """A 4 × 4 grid, bound x + y < 3 (6 points inside, all stable but one diverged), stable
    everywhere with y ≤ 2 except one run whose error grew; two invalid runs; one cancelled run
    (outside the grid's answer: it counts in neither share)."""
    rows = []
    for x in range(4):
        for y in range(4):
            status, late = "finished", 0.01
            if y == 3 or (x, y) == (3, 2):
                status, late = "diverged", 50.0
            if (x, y) == (0, 1):
                status = "diverged"  # inside the bound, unstable
            if (x, y) == (2, 2):
                late = 1.0  # finished, but its error grew to its peak: not stable
            if (x, y) in ((1, 3), (3, 1)):
                status = "invalid"
            rows.append({"x": float(x), "y": float(y), "status": status, "error_after_half": late,
                         "peak_error": max(1.0, late)})
    rows.append({"x": 0.5, "y": 0.5, "status": "cancelled", "error_after_half": 0.01, "peak_error": 1.0})
    table = pd.DataFrame(rows)
    cats = st.classify(table)
    assert cats.iloc[-1] == "cancelled"
    assert cats[(table.x == 2) & (table.y == 2)].item() == "not converged"
    assert (cats == "invalid").sum() == 2
    shares = st.stability_map(table, "x", "y", bound=lambda x, y: x + y < 3)
    # inside: (0,0) (0,1) (0,2) (1,0) (1,1) (2,0); (0,1) diverged -> 5 / 6 stable
    assert shares.bound_stable == pytest.approx(5 / 6)
    # stable (valid): y <= 2 except (0,1), (2,2), (3,2) and the invalid (3,1): 12 - 4 = 8;
    # outside the bound among them: (1,2), (2,1), (3,0) -> 3 / 8 missed
    assert shares.stable_missed == pytest.approx(3 / 8)
    assert tuple(st.shares([True, False], [False, False])) == (pytest.approx(math.nan, nan_ok=True), 1.0)
    # a bound that is not vectorised is evaluated point by point
    scalar = st.stability_map(table, "x", "y", bound=lambda x, y: bool(x + y < 3))
    assert scalar == shares
    # threshold: a finished run's late error under threshold × peak
    assert st.classify({"status": "finished", "error_after_half": 0.1, "peak_error": 1.0}) == "stable"
    assert st.classify({"status": "finished", "error_after_half": 0.1, "peak_error": 1.0}, threshold=0.05) == "not converged"
    # the other kinds of runs
    tele = {"status": "finished", "e1_final": 1e-4, "e2_final": 2e-4, "ed1_final": 0.0, "ed2_final": 0.0,
            "e1_peak": 2.0, "e2_peak": 2.1}  # fmt: skip
    assert st.classify(tele) == "stable"
    sync = {"status": "finished", "sync_error_peak_after_transient": 0.5, "sync_error_peak": 0.5}
    assert st.classify(sync) == "not converged"
    with pytest.raises(netrobots.InvalidInput, match="convergence metrics"):
        st.classify({"status": "finished", "foo": 1.0})
