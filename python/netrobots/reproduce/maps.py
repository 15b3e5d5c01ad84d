"""The stability maps ``netrobots reproduce`` draws: sweeps with an analytic bound over them.

:data:`MAPS` maps a map name to a :class:`MapSpec`. Each runs a sweep over two quantities
(``netrobots.sweep``), and :func:`netrobots.stability.stability_map` marks which runs are stable
and overlays the bound's region; the report gives the share of the bound's region that is
stable (1 when the sufficient condition holds) and the share of the stable region the bound
misses (how conservative it is).

- ``map.thm_5_3``: Theorem 5.3, ``K2 < K1/T_M``, over (T_M, K2) on ``ch5.position_feedback``
  with B_n = 0, the delays (5.40) scaled together.
- ``map.cor_5_1``: Corollary 5.1, ``K2 < (K1 + B_n)/T_M``, the same grid with B_n = 40.
- ``map.thm_4_2``: Theorem 4.2, ``Λ(k_d, k_r, T̄) > λ > k_d/(2k_r)``, over (λ, T̄) on
  ``ch4.teleop_damping``.
- ``map.eq_3_21``: (3.21), ``d² ≤ 1 − max dT/dt``, over (max dT/dt, d) on ``ch3.planar4_tv``.

The grids are module constants (``_C_540``, ``_K2``, ...) read when a map runs, so a test can
shrink them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from netrobots import stability as st

__all__ = ["MAPS", "MapSpec", "draw", "spec"]


@dataclass(frozen=True)
class MapSpec:
    """A stability map: ``table()`` runs its sweep(s) and returns the table with the ``x`` and
    ``y`` columns; ``bound(x, y)`` is the analytic region. ``panels``: metrics to colour by, one
    panel each (empty: one panel of the stability categories); ``summary(table)``: the measured
    figures in words (the report's "measured" line)."""

    title: str
    bound_label: str
    x: str
    y: str
    settings: str
    table: Callable[[], Any]
    bound: Callable[[Any, Any], Any]
    panels: tuple[str, ...] = ()
    summary: Callable[[Any], str] | None = None


def _sweep_along(scenario: Any, column: str, values: Sequence[float], changes: Callable[[float], Mapping[str, Any]],
                 space: Mapping[str, Any]) -> Any:
    """``netrobots.sweep`` of ``space`` once per value of a derived quantity (``column``) that
    changes several fields together (``changes(value)``), concatenated with ``column`` added."""
    import netrobots
    import pandas as pd

    parts = []
    for v in values:
        df = netrobots.sweep(scenario.update(dict(changes(v))), space, workers=1, verbose=False)
        df.insert(1, column, float(v))
        parts.append(df)
    out = pd.concat(parts, ignore_index=True)
    out["run"] = np.arange(len(out))
    out.attrs["sweep"] = parts[0].attrs.get("sweep", {}) | {"along": column}
    return out


# --- Chapter 5: Theorem 5.3 and Corollary 5.1 over (T_M, K2) -----------------------------------

# (5.40) scaled by c: T1 = c (0.15 + 0.10 sin(2πt/3)), T2 = c (0.15 − 0.10 sin(2πt/3)); T1 + T2 = 0.3 c
_C_540 = [0.1, 0.2, 0.35, 0.5, 0.7, 0.85, 1.0, 1.25, 1.5, 2.0]
_K2 = [40.0, 60.0, 90.0, 130.0, 180.0, 250.0, 370.0, 550.0, 800.0, 1200.0]
_MAP5_T = 20.0


def _ch5_changes(t_m: float) -> dict[str, Any]:
    """The delays (5.40) scaled so that T_M = max(T1 + T2) = ``t_m``."""
    c = t_m / 0.3
    return {"setpoint.delay_forward.mean": 0.15 * c, "setpoint.delay_forward.amplitude": 0.10 * c,
            "setpoint.delay_backward.mean": 0.15 * c, "setpoint.delay_backward.amplitude": -0.10 * c}


def _ch5_table(b_n: float) -> Callable[[], Any]:
    """The (T_M, K2) sweep of ``ch5.position_feedback`` with natural damping ``b_n``."""

    def run() -> Any:
        import netrobots

        sc = netrobots.preset("ch5.position_feedback").update({"t_final": _MAP5_T, "record_every": 100,
                                                               "setpoint.B_n": b_n})
        return _sweep_along(sc, "T_M", [0.3 * c for c in _C_540], _ch5_changes, {"setpoint.K2": _K2})

    return run


# --- Chapter 4: Theorem 4.2 over (λ, T̄) ----------------------------------------------------------

# ch4.teleop_damping with T1 = 0.3 c, T2 = 0.4 c, T̄ = 0.7 c
_TBAR = [0.1, 0.3, 0.7, 1.2, 1.9, 2.8]
_LAMBDA = [0.1, 0.2, 0.4, 0.8, 1.2, 1.7, 2.4, 3.4]
_MAP4_T, _MAP4_DT = 12.0, 1e-3


def _ch4_table() -> Any:
    """The (λ, T̄) sweep of ``ch4.teleop_damping``."""
    import netrobots

    sc = netrobots.preset("ch4.teleop_damping").update({"t_final": _MAP4_T, "dt": _MAP4_DT, "record_every": 100})
    return _sweep_along(
        sc, "T_bar", _TBAR,
        lambda tb: {"teleop.delay_master_to_slave.value": 0.3 * tb / 0.7, "teleop.delay_slave_to_master.value": 0.4 * tb / 0.7},
        {"teleop.lambda": _LAMBDA},
    )


# --- Chapter 3: (3.21) over (max dT/dt, d) -------------------------------------------------------

# ch3.planar4_tv: every edge's delay frequency ω (max dT/dt = 0.5 ω on edges 1->2, 2->3) and one d
_OMEGA = [0.2, 0.8, 1.4, 1.8, 1.96]
_D = [0.3, 0.6, 0.85, 1.0, 1.15, 1.4]
_MAP3_T, _MAP3_TRANSIENT, _MAP3_DT = 8.0, 4.0, 2e-3


def _ch3_table() -> Any:
    """The (ω, d) sweep of ``ch3.planar4_tv``, with the column ``max dT/dt`` each ω gives."""
    import netrobots

    sc = netrobots.preset("ch3.planar4_tv").update({"t_final": _MAP3_T, "transient": _MAP3_TRANSIENT, "dt": _MAP3_DT,
                                                    "record_every": 50,
                                                    "coupling.allow_d_violation": True})
    df = netrobots.sweep(sc, {"edges.*.delay.omega": _OMEGA, "edges.*.d": _D}, workers=1, verbose=False)
    delays = [sc.get(p.rsplit(".", 1)[0]) for p in df.attrs["sweep"]["paths"]["edges.*.delay.omega"]]
    rates = {w: max(st.max_delay_rate(d | {"omega": w}) for d in delays) for w in _OMEGA}
    df.insert(1, "max dT/dt", df["edges.*.delay.omega"].map(rates).astype(float))
    return df


MAPS: dict[str, MapSpec] = {
    "map.thm_5_3": MapSpec(
        "Theorem 5.3 over (T_M, K2): ch5.position_feedback, B_n = 0", "Theorem 5.3: K2 < K1/T_M", "T_M", "setpoint.K2",
        f"ch5.position_feedback with B_n = 0, t_final = {_MAP5_T:g} s; delays (5.40) scaled by c: T1 = c(0.15 + 0.10 sin 2πt/3), "
        f"T2 = c(0.15 − 0.10 sin 2πt/3), so T_M = max(T1 + T2) = 0.3c ∈ [{0.3 * _C_540[0]:.2g}, {0.3 * _C_540[-1]:.2g}] s "
        f"({len(_C_540)} values); K2 the same on all three joints, {len(_K2)} values in [{_K2[0]:g}, {_K2[-1]:g}] mN·m/rad; "
        "K1 = b = 50.",
        _ch5_table(0.0), lambda tm, k2: st.theorem_5_3(50.0, k2, tm)),
    "map.cor_5_1": MapSpec(
        "Corollary 5.1 over (T_M, K2): ch5.position_feedback, B_n = 40", "Corollary 5.1: K2 < (K1 + B_n)/T_M", "T_M",
        "setpoint.K2",
        "as map.thm_5_3 with the preset's natural damping B_n = 40 mN·m·s/rad.",
        _ch5_table(40.0), lambda tm, k2: st.corollary_5_1(50.0, k2, tm, 40.0)),
    "map.thm_4_2": MapSpec(
        "Theorem 4.2 over (λ, T̄): ch4.teleop_damping", "Theorem 4.2: Λ(k_d, k_r, T̄) > λ > k_d/(2k_r)", "teleop.lambda", "T_bar",
        f"ch4.teleop_damping (k_d = 12, k_r = 8), t_final = {_MAP4_T:g} s, dt = {_MAP4_DT:g} s (the preset's 2 ms "
        "diverges within 3 steps from λ ≈ 2.4: a step-size limit); T1 = 0.3c, T2 = 0.4c so T̄ = T1 + T2 = 0.7c ∈ "
        f"[{_TBAR[0]:g}, {_TBAR[-1]:g}] s ({len(_TBAR)} values); λ: {len(_LAMBDA)} values in [{_LAMBDA[0]:g}, {_LAMBDA[-1]:g}].",
        _ch4_table, lambda lam, tb: st.theorem_4_2(lam, 12.0, 8.0, tb)),
    "map.eq_3_21": MapSpec(
        "(3.21) over (max dT/dt, d): ch3.planar4_tv", "(3.21): d² ≤ 1 − max dT/dt", "max dT/dt", "edges.*.d",
        f"ch3.planar4_tv with coupling.allow_d_violation = true, t_final = {_MAP3_T:g} s, transient = {_MAP3_TRANSIENT:g} s, "
        f"dt = {_MAP3_DT:g} s; "
        f"every edge's delay frequency ω ∈ {_OMEGA} (max dT/dt = 0.5ω, edges 1->2 and 2->3), one d on every edge ∈ {_D}.",
        _ch3_table, lambda rate, d: st.condition_3_21(d, rate)),
}
"""Map name → its sweep and bound."""


def spec(key: str) -> MapSpec:
    """The map named ``key``: one of :data:`MAPS`, of the beyond section's
    (:data:`netrobots.reproduce.beyond.MAPS`), of the sampled controllers'
    (:data:`netrobots.reproduce.sampled.MAPS`) or of Chapter 5 over packet links
    (:data:`netrobots.reproduce.lossy.MAPS`)."""
    from netrobots.reproduce import beyond, lossy, sampled

    for maps in (MAPS, beyond.MAPS, sampled.MAPS):
        if key in maps:
            return maps[key]
    return lossy.MAPS[key]


def _panels(spec: MapSpec, table: Any, png: Path) -> Any:
    """One panel per metric of ``spec.panels``, the bound over each; the shares of the first."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(spec.panels), figsize=(8.6 * len(spec.panels), 4.8), squeeze=False)
    shares = None
    for ax, metric in zip(axes[0], spec.panels):
        got = st.stability_map(table, spec.x, spec.y, metric=metric, bound=spec.bound, bound_label=spec.bound_label,
                               ax=ax, title=metric)
        shares = shares or got
    fig.suptitle(spec.title)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return shares


def draw(key: str, table: Any, out: Path) -> dict[str, Any]:
    """Draw map ``key`` from its sweep ``table`` (``MAPS[key].table()``): write
    ``out/maps/{key}.png`` and ``.csv``; return the report's figures (``bound_stable``,
    ``stable_missed``, ``runs``, ``counts`` per category of :func:`netrobots.stability.classify`,
    ``inside`` the bound, and ``plots``: the picture and the table, relative to ``out``)."""
    spec_of_key = spec(key)
    folder = out / "maps"
    folder.mkdir(parents=True, exist_ok=True)
    png = folder / f"{key}.png"
    if spec_of_key.panels:
        shares = _panels(spec_of_key, table, png)
    else:
        shares = st.stability_map(table, spec_of_key.x, spec_of_key.y, bound=spec_of_key.bound, bound_label=spec_of_key.bound_label, out=png,
                                  title=spec_of_key.title)
    keep = [c for c in table.columns if c not in ("seed", "warnings")]
    table[keep].to_csv(folder / f"{key}.csv", index=False)
    cats = st.classify(table)
    return dict(
        bound_stable=shares.bound_stable, stable_missed=shares.stable_missed, runs=len(table),
        counts={str(k): int(v) for k, v in cats.value_counts().items()},
        inside=int(np.sum(np.asarray(spec_of_key.bound(table[spec_of_key.x].to_numpy(float), table[spec_of_key.y].to_numpy(float)), bool))),
        plots=[str(png.relative_to(out)), str((folder / f"{key}.csv").relative_to(out))],
        measured=spec_of_key.summary(table) if spec_of_key.summary is not None else "",
    )
