"""The ``netrobots`` console command."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import netrobots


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
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="netrobots", description="Simulator of networked robotic systems with delays."
    )
    parser.add_argument("--version", action="version", version=f"netrobots {netrobots.__version__}")
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("info", help="list the robot models")
    args = parser.parse_args(argv)
    if args.command == "info":
        print(_info())
        return 0
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
