"""The ``netrobots`` console command: ``info``, ``list``, ``run PRESET_OR_FILE --out DIR``."""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import netrobots
from netrobots.errors import InvalidInput, NetRobotsError
from netrobots.reproduce import _cli_add as _reproduce_cli_add, _cli_run as _reproduce_cli_run
from netrobots.sweep import _cli_add as _sweep_cli_add, _cli_run as _sweep_cli_run


def _info() -> str:
    lines = [f"netrobots {netrobots.__version__}", "", "Robot models:"]
    arm = netrobots.PlanarArm([1.0, 1.0], [1.0, 1.0], [0.01, 0.01])
    omni = netrobots.Omni()
    lines.append(
        f"  PlanarArm  n revolute links in a plane (1..{netrobots.MAX_DOF}), SI units; "
        f"Θ has n(n+1)/2 + n entries, e.g. {arm.n_params} for two links: {', '.join(arm.param_names)}"
    )
    lines.append(
        f"  Omni       PHANToM Omni, 3 actuated joints (Appendix B), g·m·s units (torque mN·m); "
        f"Θ has {omni.n_params} entries: {', '.join(omni.param_names)}"
    )
    lines += ["", f"Presets: {len(netrobots.list_presets())} (netrobots list)"]
    return "\n".join(lines)


def _list() -> str:
    from netrobots._presets import preset_descriptions

    rows = preset_descriptions()
    width = max(len(name) for name in rows)
    return "\n".join(f"{name:<{width}}  [{fig}] {desc}" for name, (fig, desc) in rows.items())


def _parse_value(text: str) -> Any:
    """A ``--set`` value: a TOML value (number, bool, array, inline table, quoted string) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _load(spec: str) -> netrobots.Scenario:
    if spec in netrobots.list_presets():
        return netrobots.preset(spec)
    path = Path(spec)
    if path.exists():
        return netrobots.Scenario.from_toml(path)
    raise InvalidInput(
        f"{spec!r}: neither a preset (netrobots list) nor a scenario file"
    )


def _run(args: argparse.Namespace) -> int:
    scenario = _load(args.scenario)
    changes: dict[str, Any] = {}
    for item in args.set or []:
        if "=" not in item:
            raise InvalidInput(f"--set {item!r}: expected PATH=VALUE")
        path, value = item.split("=", 1)
        changes[path.strip()] = _parse_value(value.strip())
    if args.t_final is not None:
        changes["t_final"] = args.t_final
    if changes:
        scenario = scenario.update(changes)
    result = netrobots.simulate(scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result.save_npz(str(out / "result.npz"))
    scenario.to_toml(out / "scenario.toml")
    summary = {
        "scenario": scenario.name,
        "figure": scenario.figure,
        "status": result.status,
        "diverged_at": result.diverged_at,
        "reason": result.reason,
        "storage_name": result.storage_name,
        "metrics": result.metrics,
        "warnings": result.warnings,
        "wall_time": result.wall_time,
    }
    (out / "metrics.json").write_text(json.dumps(summary, indent=2, allow_nan=True) + "\n", encoding="utf-8")
    plots = []
    if not args.no_plots:
        from netrobots.plotting import plot_result

        plots = plot_result(result, out)
    status = result.status
    if result.diverged_at is not None:
        status += f" at t = {result.diverged_at:.4g} s ({result.reason})"
    print(f"{scenario.name}: {status}; wall {result.wall_time:.3g} s")
    for name, value in result.metrics.items():
        print(f"  {name:<40} {value:.6g}")
    for warning in result.warnings:
        print(f"  warning: {warning}")
    print(f"wrote {out / 'result.npz'}, {out / 'metrics.json'} and {len(plots)} plots to {out}")
    return 0 if result.status == "finished" else 3


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="netrobots", description="Simulator of networked robotic systems with delays."
    )
    parser.add_argument("--version", action="version", version=f"netrobots {netrobots.__version__}")
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("info", help="list the robot models")
    sub.add_parser("list", help="list the presets with their descriptions")
    run = sub.add_parser("run", help="simulate a preset or a scenario TOML file")
    run.add_argument("scenario", metavar="PRESET_OR_FILE")
    run.add_argument("--out", required=True, metavar="DIR", help="output directory (created)")
    run.add_argument(
        "--set", action="append", metavar="PATH=VALUE", help="change a field, e.g. --set dt=1e-4 (repeatable)"
    )
    run.add_argument("--t-final", type=float, help="shorthand for --set t_final=T")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    _sweep_cli_add(sub)
    _reproduce_cli_add(sub)
    args = parser.parse_args(argv)
    try:
        if args.command == "info":
            print(_info())
            return 0
        if args.command == "list":
            print(_list())
            return 0
        if args.command == "run":
            return _run(args)
        if args.command == "sweep":
            return _sweep_cli_run(args)
        if args.command == "reproduce":
            return _reproduce_cli_run(args)
    except NetRobotsError as err:
        print(f"netrobots: error: {err}", file=sys.stderr)
        return 2
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
