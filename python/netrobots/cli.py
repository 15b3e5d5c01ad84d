"""The ``netrobots`` console command: ``info``, ``list``, ``run PRESET_OR_FILE --out DIR``
(``--animate PATH`` adds a GIF / MP4 of the robots moving, ``--speed`` its time factor)."""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import netrobots
from netrobots.errors import InvalidInput, NetRobotsError
from netrobots.network_ns3 import _cli_add as _ns3_cli_add, _cli_run as _ns3_cli_run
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


_EPILOG = """\
exit codes:
  0    done (for sweep: every run made, whatever its status)
  2    a user error: bad input, a bad file, an unwritable --out (one line on stderr:
       "netrobots: error: ...")
  3    run: the simulation diverged (the result up to then is written)
  130  interrupted (Ctrl-C): run saves the partial result, sweep keeps every finished run
       (rerun the same command to resume)

run --out DIR replaces the files an earlier run wrote there (those listed in its
metrics.json); other files in DIR are left alone.
"""

# Files a run writes besides its plots (the plots are listed in metrics.json under "files").
_RUN_FILES = ("result.npz", "metrics.json", "scenario.toml")


def _parse_value(text: str) -> Any:
    """A ``--set`` value: a TOML value (number, bool, array, inline table, quoted string) or a bare string."""
    from netrobots._files import parse_toml

    try:
        return parse_toml(f"v = {text}", "--set")["v"]
    except InvalidInput as err:
        if "TOML syntax error" in str(err):
            return text
        raise


def _load(spec: str) -> netrobots.Scenario:
    if spec in netrobots.list_presets():
        return netrobots.preset(spec)
    path = Path(spec)
    if path.exists():
        return netrobots.Scenario.from_toml(path)  # reads safely, errors name the file
    raise InvalidInput(
        f"{spec!r}: neither a preset (netrobots list) nor a scenario file"
    )


def _clear_run_files(out: Path) -> None:
    """Remove the files an earlier run wrote into ``out`` (so two runs never mix)."""
    listed: list[str] = []
    try:
        old = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
        listed = [str(f) for f in old.get("files", [])] if isinstance(old, dict) else []
    except (OSError, ValueError):
        pass
    for name in {*_RUN_FILES, *listed}:
        path = out / Path(name).name  # names only: never outside out
        if path.is_file():
            path.unlink()


def _progress_bar(scenario: netrobots.Scenario, quiet: bool) -> Any:
    """A tqdm bar of simulated time on stderr, shown only when a run takes more than a second."""
    if quiet:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover
        return None
    total = float(scenario.get("t_final"))
    return tqdm(total=total, unit="s", desc="simulating", delay=1.0, file=sys.stderr,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}]")


def _write_run(out: Path, scenario: netrobots.Scenario, result: Any, plots: list[Path]) -> None:
    """result.npz, scenario.toml, metrics.json."""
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
        "metric_units": result.metric_units,
        "warnings": result.warnings,
        "wall_time": result.wall_time,
        "files": [*_RUN_FILES, *(p.name for p in plots)],
    }
    (out / "metrics.json").write_text(json.dumps(summary, indent=2, allow_nan=True) + "\n", encoding="utf-8")


def _run(args: argparse.Namespace) -> int:
    from netrobots._files import out_dir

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
    if args.speed is not None and args.animate is None:
        raise InvalidInput(path="--speed", value=repr(args.speed), reason="needs --animate PATH")
    out = out_dir(args.out)
    animation = None
    if args.animate is not None:  # checked before the run: a wrong extension or no ffmpeg fails fast
        from netrobots.plotting.animation import _check_options

        speed = 1.0 if args.speed is None else args.speed
        animation = _check_options(args.animate, speed=speed, out_name="--animate", speed_name="--speed").out
    _clear_run_files(out)
    for warning in getattr(scenario, "warnings", None) or []:
        print(f"netrobots: warning: {warning}", file=sys.stderr)
    bar = _progress_bar(scenario, args.quiet)

    def progress(t: float) -> None:
        if bar is not None:
            bar.update(max(0.0, float(t) - bar.n))

    try:
        try:
            result = netrobots.simulate(scenario, progress=progress)
        finally:
            if bar is not None:
                bar.close()
    except KeyboardInterrupt as stop:
        partial = getattr(stop, "result", None)
        if partial is None:
            print("netrobots: interrupted; nothing was recorded", file=sys.stderr)
            return 130
        _write_run(out, scenario, partial, [])
        print(f"netrobots: interrupted at t = {partial.stopped_at:.4g} s of {scenario.get('t_final'):g} s; "
              f"the partial result is in {out / 'result.npz'} (status cancelled, no plots)", file=sys.stderr)
        return 130
    plots: list[Path] = []
    if not args.no_plots:
        from netrobots.plotting import BIG, plot_result

        def wrote(path: Path) -> None:
            print(f"  plotted {path.name}", file=sys.stderr, flush=True)

        loud = result.n_robots > BIG and not args.quiet
        if loud:
            print(f"plotting {result.n_robots} robots (summaries: median, band, the worst named)...",
                  file=sys.stderr, flush=True)
        plots = plot_result(result, out, progress=wrote if loud else None)
    listed = plots
    if animation is not None and animation.resolve().parent == out.resolve():
        listed = [*plots, animation]  # in metrics.json: the next run into out replaces it
    _write_run(out, scenario, result, listed)  # before animating: Ctrl-C there keeps the result
    if animation is not None:
        _animate(result, animation, args.speed, args.quiet)
    status: str = result.status
    if result.diverged_at is not None:
        status += f" at t = {result.diverged_at:.4g} s ({result.reason})"
    print(f"{scenario.name}: {status}; wall {result.wall_time:.3g} s")
    units = result.metric_units
    for name, value in result.metrics.items():
        print(f"  {name:<40} {value:.6g} {units.get(name, '')}".rstrip())
    for warning in result.warnings:
        print(f"netrobots: warning: {warning}", file=sys.stderr)
    print(f"wrote {out / 'result.npz'}, {out / 'metrics.json'} and {len(plots)} plots to {out}")
    if animation is not None:
        print(f"wrote {animation}")
    return 0 if result.status == "finished" else 3


def _animate(result: Any, path: Path, speed: float | None, quiet: bool) -> None:
    """``netrobots.animate`` with a tqdm bar of frames on stderr (shown after a second)."""
    bar = None
    if not quiet:
        try:
            from tqdm.auto import tqdm

            bar = tqdm(unit="frame", desc="animating", delay=1.0, file=sys.stderr)
        except ImportError:  # pragma: no cover
            bar = None

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.total = total
            bar.update(done - bar.n)

    try:
        netrobots.animate(result, path, speed=1.0 if speed is None else speed, progress=progress)
    finally:
        if bar is not None:
            bar.close()


class _Parser(argparse.ArgumentParser):
    """argparse with the one-line error of every other user error (exit code 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"netrobots: error: {self.prog.removeprefix('netrobots').strip() or 'usage'}: {message} "
                     f"(netrobots {self.prog.removeprefix('netrobots').strip()} --help)\n".replace("  --help", " --help"))


def main(argv: Sequence[str] | None = None) -> int:
    parser = _Parser(
        prog="netrobots", description="Simulator of networked robotic systems with delays.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"netrobots {netrobots.__version__}")
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("info", help="list the robot models")
    sub.add_parser("list", help="list the presets with their descriptions")
    run = sub.add_parser("run", help="simulate a preset or a scenario TOML file", epilog=_EPILOG,
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("scenario", metavar="PRESET_OR_FILE")
    run.add_argument("--out", required=True, metavar="DIR",
                     help="output directory (created; an earlier run's files in it are replaced)")
    run.add_argument(
        "--set", action="append", metavar="PATH=VALUE", help="change a field, e.g. --set dt=1e-4 (repeatable)"
    )
    run.add_argument("--t-final", type=float, help="shorthand for --set t_final=T")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.add_argument("--quiet", action="store_true", help="no progress on stderr")
    run.add_argument("--animate", metavar="PATH",
                     help="also draw the robots moving into PATH (from the working directory): .gif (Pillow) "
                          "or .mp4 (needs ffmpeg)")
    run.add_argument("--speed", type=float, metavar="X",
                     help="with --animate: simulated seconds per second of video (default 1, real time)")
    _sweep_cli_add(sub)
    _reproduce_cli_add(sub)
    _ns3_cli_add(sub)  # netrobots network ns3 ...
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
        if args.command == "network":
            return _ns3_cli_run(args)
        if args.command == "reproduce":
            from netrobots.sweep import check_workers

            check_workers(getattr(args, "workers", None), "--workers")
            return _reproduce_cli_run(args)
    except NetRobotsError as err:
        print(f"netrobots: error: {_one_line(err)}", file=sys.stderr)
        return 2
    except OSError as err:  # the disk, not the input: still one line
        where = f" {err.filename}" if getattr(err, "filename", None) else ""
        print(f"netrobots: error:{where}: {err.strerror or err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # run and sweep say what they kept themselves
        print("netrobots: interrupted", file=sys.stderr)
        return 130
    parser.print_help()
    return 0


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split("\n"))
    return text if len(text) <= 2000 else text[:1999] + "…"


if __name__ == "__main__":
    sys.exit(main())
