"""Per-packet traces of a scenario's channels from an ns-3 network (issue 19).

netrobots' ``kind = "trace"`` link replays a CSV trace (``sequence,send_time,arrival_time``,
arrival empty when lost; ``crates/links/src/trace.rs``). This module makes such traces from a real
packet-level network simulator, ns-3 (Debian/Ubuntu: ``apt-get install libns3-dev``, ns-3.37):

1. :func:`channels` lists the scenario's channels — Chapters 2–3 every edge ``"j->i"`` (robot j
   sends to robot i), Chapter 4 ``master_to_slave`` / ``slave_to_master``, Chapter 5
   ``forward`` (robot → controller) / ``backward`` — with each one's sample period (its ``link``
   table's ``sample_period``, else the ``sample_period`` argument), packet size and duration;
2. :func:`build` compiles ``_ns3/netrobots_ns3.cc`` (shipped in the package) once into a cache
   directory (``$NETROBOTS_CACHE`` or ``~/.cache/netrobots``), or raises :class:`NetRobotsError`
   saying how to install ns-3;
3. :func:`generate` runs it on a topology — ``"p2p"`` (each channel its own point-to-point link
   with a DropTail queue and optional cross traffic), ``"csma"`` (one shared bus), ``"wifi"`` (an
   802.11 cell, one station per robot, more stations sending cross traffic) — and writes
   ``OUT/<channel>.csv`` per channel, plus ``channels.csv`` (what was simulated) and
   ``ns3.json`` (the options and per-channel statistics: :func:`trace_stats`).

The command line: ``netrobots network ns3 SCENARIO --topology wifi --out traces/``.

The trace link refuses a packet delivered less than one integration step ``dt`` after it was
sent; a LAN or Wi-Fi delivers in well under a millisecond, so give ``extra_delay`` (a fixed
propagation delay added to every arrival) or ``keep_delay=True`` (add each channel's own constant
``delay`` of the scenario, so the trace is the scenario's delay plus the network's). Same inputs
and ``seed``, same traces (ns-3's ``RngSeedManager::SetRun(seed)``).
"""

from __future__ import annotations

import csv
import glob
import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from importlib.resources import files
from pathlib import Path
from typing import Any

from netrobots.errors import InvalidInput, NetRobotsError

__all__ = ["Channel", "TOPOLOGIES", "build", "channels", "generate", "trace_stats", "link_changes"]

TOPOLOGIES = ("p2p", "csma", "wifi")

#: ns-3 modules the program links (Debian names them libns3-<module>.so).
MODULES = ("core", "network", "internet", "point-to-point", "csma", "wifi", "mobility",
           "propagation", "traffic-control")

#: Options passed to the program as ``--name=value`` (see the comment at the top of its source).
OPTIONS = ("rate", "delay", "queue", "cross_rate", "cross_size", "standard", "wifi_rate",
           "wifi_mode", "radius", "max_delay", "warmup", "drain", "decimals")

_INSTALL = ("ns-3 is not installed: apt-get install libns3-dev (Debian/Ubuntu, ns-3.37) and a C++17 "
            "compiler (g++); or set NETROBOTS_NS3_INCLUDE / NETROBOTS_NS3_LIBDIR to an ns-3 build")

_LIB_DIRS = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib",
             "/usr/local/lib", "/usr/local/lib64")
_INCLUDE_DIRS = ("/usr/include", "/usr/local/include")


@dataclass(frozen=True)
class Channel:
    """One directed channel of a scenario, as the ns-3 program simulates it."""

    name: str           # trace file name without .csv, e.g. "edge_3_to_1"
    path: str           # the scenario path of its link table, e.g. "edges.3->1.link"
    sender: str         # node label: robot number (1-based), "master", "slave", "robot", "controller"
    receiver: str
    sample_period: float  # s
    packet_size: int    # bytes of UDP payload (>= 16: sequence number and send time)
    offset: float       # s, first sample
    duration: float     # s, last sample at or before
    extra_delay: float  # s added to every arrival


def source() -> Path:
    """The program's C++ source, shipped in the package."""
    return Path(str(files("netrobots") / "_ns3" / "netrobots_ns3.cc"))


def _cache_dir() -> Path:
    root = os.environ.get("NETROBOTS_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "netrobots")
    return Path(root) / "ns3"


def _find_ns3() -> tuple[list[str], list[str]]:
    """(include flags, library flags) of an installed ns-3, or NetRobotsError."""
    inc_env, lib_env = os.environ.get("NETROBOTS_NS3_INCLUDE"), os.environ.get("NETROBOTS_NS3_LIBDIR")
    includes = [inc_env] if inc_env else [*_INCLUDE_DIRS, *sorted(glob.glob("/usr/local/include/ns3.*"))]
    include = next((d for d in includes if os.path.isfile(os.path.join(d, "ns3", "core-module.h"))), None)
    libdirs = [lib_env] if lib_env else list(_LIB_DIRS)
    # Debian: libns3-core.so; an ns-3 build: libns3.37-core-default.so or libns3.37-core.so
    found: tuple[str, str] | None = None
    for d in libdirs:
        for candidate in sorted(glob.glob(os.path.join(d, "libns3*core*.so"))):
            stem = os.path.basename(candidate)[3:-3]  # ns3-core, ns3.37-core-default
            if "core" in stem and "-core" in stem:
                found = (d, stem)
                break
        if found:
            break
    if include is None or found is None:
        raise NetRobotsError(_INSTALL)
    libdir, core = found
    libs = [f"-l{core.replace('core', m, 1)}" for m in MODULES]
    return [f"-I{include}"], [f"-L{libdir}", f"-Wl,-rpath,{libdir}", *libs]


def build(*, force: bool = False, verbose: bool = False) -> Path:
    """Compile the ns-3 program (once: cached by the hash of its source and flags) and return
    the executable's path. Raises :class:`NetRobotsError` when ns-3 or a compiler is missing."""
    cxx = os.environ.get("CXX", "g++")
    if shutil.which(cxx) is None:
        raise NetRobotsError(f"no C++ compiler {cxx!r} to build the ns-3 program: " + _INSTALL)
    inc, libs = _find_ns3()
    src = source()
    text = src.read_bytes()
    flags = ["-std=c++17", "-O2", *inc]
    key = hashlib.sha256(text + "\0".join([cxx, *flags, *libs]).encode()).hexdigest()[:16]
    exe = _cache_dir() / f"netrobots_ns3-{key}"
    if exe.is_file() and not force:
        return exe
    exe.parent.mkdir(parents=True, exist_ok=True)
    tmp = exe.with_name(f"{exe.name}.{os.getpid()}.tmp")
    cmd = [cxx, *flags, str(src), "-o", str(tmp), *libs]
    if verbose:
        print("building the ns-3 program: " + " ".join(cmd), file=sys.stderr, flush=True)
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        tmp.unlink(missing_ok=True)
        tail = "\n".join(done.stderr.strip().splitlines()[-15:])
        raise NetRobotsError(f"building the ns-3 program failed ({' '.join(cmd)}):\n{tail}")
    os.replace(tmp, exe)
    return exe


def _constant_delay(delay: Any, path: str) -> float:
    """A delay table's constant value, s (``none`` = 0); refused for a time-varying delay."""
    if delay is None:
        return 0.0
    kind = delay.get("kind", "constant") if isinstance(delay, Mapping) else None
    if kind == "none":
        return 0.0
    if kind == "constant":
        return float(delay["value"])
    raise InvalidInput(path=path, value=str(kind),
                       reason="keep_delay adds a constant delay to the trace; this delay varies in time "
                              "(give extra_delay instead)")


def _positive(value: float | None, name: str) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise InvalidInput(path=name, value=repr(value), reason="must be a finite number > 0")


def channels(scenario: Any, *, sample_period: float | None = None, packet_size: int | None = None,
             duration: float | None = None, extra_delay: float = 0.0, keep_delay: bool = False) -> list[Channel]:
    """The scenario's directed channels with what ns-3 needs of each.

    ``sample_period`` (s) is used for a channel whose ``link`` table gives none; ``packet_size``
    (bytes, default ``16 + 16·dof`` of the sender: sequence number and send time, then a double
    for each joint's position and velocity); ``duration`` (s, default ``t_final``);
    ``extra_delay`` (s) is added to every arrival, and with ``keep_delay`` each channel's own
    constant ``delay`` too."""
    from netrobots.scenario import Scenario

    if not isinstance(scenario, Scenario):
        scenario = Scenario(scenario)
    _positive(sample_period, "sample_period")
    _positive(duration, "duration")
    if packet_size is not None and not (16 <= packet_size <= 65000):
        raise InvalidInput(path="packet_size", value=str(packet_size), reason="must be in [16, 65000] bytes")
    if not (math.isfinite(extra_delay) and extra_delay >= 0):
        raise InvalidInput(path="extra_delay", value=repr(extra_delay), reason="must be a finite number >= 0 (s)")
    doc = scenario.to_dict(filled=True)
    t_final = float(duration if duration is not None else doc["t_final"])
    # (name, link path, delay path, sender label, receiver label, sender robot index, link, delay)
    rows: list[tuple[str, str, str, str, str, int, Any, Any]] = []
    if scenario.kind == "network":
        edges = scenario._network().get("edges", {})
        for key, edge in edges.items():
            j, i = key.split("->")
            rows.append((f"edge_{j}_to_{i}", f"edges.{key}.link", f"edges.{key}.delay", j, i, int(j) - 1,
                         edge.get("link"), edge.get("delay")))
    elif scenario.kind == "teleop":
        t = doc["teleop"]
        for name, a, b, k in (("master_to_slave", "master", "slave", 0), ("slave_to_master", "slave", "master", 1)):
            rows.append((name, f"teleop.link_{name}", f"teleop.delay_{name}", a, b, k,
                         t.get(f"link_{name}"), t.get(f"delay_{name}")))
    else:
        s = doc["setpoint"]
        for name, a, b in (("forward", "robot", "controller"), ("backward", "controller", "robot")):
            rows.append((name, f"setpoint.link_{name}", f"setpoint.delay_{name}", a, b, 0,
                         s.get(f"link_{name}"), s.get(f"delay_{name}")))
    if not rows:
        raise InvalidInput(f"scenario {scenario.name!r} has no channel (no edges)")
    out = []
    for name, link_path, delay_path, a, b, robot, link, delay in rows:
        link = link if isinstance(link, Mapping) else {}
        period = float(link.get("sample_period") or 0.0) or sample_period
        if period is None:
            raise InvalidInput(path=f"{link_path}.sample_period", value="missing",
                               reason="the channel is continuous: give a sample period (--sample-period)")
        size = packet_size if packet_size is not None else 16 + 16 * int(scenario.model(robot).dof)
        offset = float(link.get("offset") or 0.0)
        extra = extra_delay + (_constant_delay(delay, delay_path) if keep_delay else 0.0)
        out.append(Channel(name, link_path, a, b, period, size, offset, t_final, extra))
    return out


def _write_channels(chans: Sequence[Channel], path: Path) -> None:
    with path.open("w", encoding="utf-8", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["name", "sender", "receiver", "sample_period", "packet_size", "offset", "duration",
                    "extra_delay"])
        for c in chans:
            w.writerow([c.name, c.sender, c.receiver, repr(c.sample_period), c.packet_size, repr(c.offset),
                        repr(c.duration), repr(c.extra_delay)])


def trace_stats(path: str | os.PathLike[str]) -> dict[str, float]:
    """Statistics of a trace file: ``sent``, ``lost``, ``loss_rate``, ``p_loss_after_loss``
    (P(lost | the previous packet lost), = ``loss_rate`` for independent losses),
    ``mean_burst`` (mean run of consecutive losses, packets), ``latency_min/mean/max`` and
    ``latency_p50/p90/p99`` (s, over delivered packets), ``latency_lag1`` (the correlation of
    consecutive packets' latencies: 0 for independent jitter)."""
    lost: list[bool] = []
    lat: list[float] = []
    with open(path, encoding="utf-8") as f:
        for row in csv.reader(f):
            if not row or row[0].startswith("#") or not row[0].strip().isdigit():
                continue
            arrival = row[2].strip() if len(row) > 2 else ""
            lost.append(arrival == "")
            if arrival:
                lat.append(float(arrival) - float(row[1]))
    n, n_lost = len(lost), sum(lost)
    after = sum(1 for a in lost[:-1] if a)
    both = sum(1 for a, b in zip(lost, lost[1:]) if a and b)
    bursts = sum(1 for k, x in enumerate(lost) if x and (k == 0 or not lost[k - 1]))
    s = sorted(lat)

    def q(p: float) -> float:
        return s[min(len(s) - 1, int(p * len(s)))] if s else math.nan

    mean = sum(lat) / len(lat) if lat else math.nan
    lag1 = math.nan
    if len(lat) > 2:
        x, y = lat[:-1], lat[1:]
        mx, my = sum(x) / len(x), sum(y) / len(y)
        sxy = sum((a - mx) * (b - my) for a, b in zip(x, y))
        sxx, syy = sum((a - mx) ** 2 for a in x), sum((b - my) ** 2 for b in y)
        lag1 = sxy / math.sqrt(sxx * syy) if sxx > 0 and syy > 0 else math.nan
    return {
        "sent": float(n), "lost": float(n_lost), "loss_rate": n_lost / n if n else math.nan,
        "p_loss_after_loss": both / after if after else math.nan,
        "mean_burst": n_lost / bursts if bursts else 0.0,
        "latency_min": s[0] if s else math.nan, "latency_mean": mean, "latency_max": s[-1] if s else math.nan,
        "latency_p50": q(0.5), "latency_p90": q(0.9), "latency_p99": q(0.99), "latency_lag1": lag1,
    }


def generate(scenario: Any, topology: str, out: str | os.PathLike[str], *, stations: int | None = None,
             seed: int = 1, duration: float | None = None, sample_period: float | None = None,
             packet_size: int | None = None, extra_delay: float = 0.0, keep_delay: bool = False,
             verbose: bool = False, **options: Any) -> dict[str, Path]:
    """Simulate the scenario's channels on ``topology`` (``"p2p"``, ``"csma"``, ``"wifi"``) and
    write one trace per channel into ``out``; returns ``{link path: trace file}``
    (``"edges.3->1.link": out/edge_3_to_1.csv``). ``stations``: csma/wifi nodes in all (default:
    one per robot; extra stations send cross traffic at ``cross_rate``). ``options``: the
    program's (``rate="1Mbps"``, ``delay="50ms"``, ``queue=100``, ``cross_rate=5e5`` bit/s,
    ``cross_size=1000`` bytes, ``standard="n"``, ``wifi_rate="HtMcs7"``, ``wifi_mode="infra"``,
    ``radius=10`` m, ``max_delay=0.5`` s, ``warmup``, ``drain``, ``decimals``; see
    ``_ns3/netrobots_ns3.cc``). The others as in :func:`channels`. ``out/ns3.json`` records the
    inputs and :func:`trace_stats` of every trace."""
    if topology not in TOPOLOGIES:
        raise InvalidInput(path="topology", value=repr(topology), reason=f"expected one of {', '.join(TOPOLOGIES)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidInput(path="seed", value=repr(seed), reason="must be an integer >= 0")
    if stations is not None and (isinstance(stations, bool) or not isinstance(stations, int) or stations < 1):
        raise InvalidInput(path="stations", value=repr(stations), reason="must be an integer >= 1")
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise InvalidInput(path=unknown[0], value=repr(options[unknown[0]]),
                           reason=f"not an option of the ns-3 program ({', '.join(OPTIONS)})")
    chans = channels(scenario, sample_period=sample_period, packet_size=packet_size, duration=duration,
                     extra_delay=extra_delay, keep_delay=keep_delay)
    nodes = {c.sender for c in chans} | {c.receiver for c in chans}
    if stations is not None and topology != "p2p" and stations < len(nodes):
        raise InvalidInput(path="stations", value=str(stations),
                           reason=f"fewer than the {len(nodes)} nodes the channels connect")
    exe = build(verbose=verbose)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    _write_channels(chans, folder / "channels.csv")
    args = [str(exe), f"--channels={folder / 'channels.csv'}", f"--topology={topology}", f"--out={folder}",
            f"--seed={seed}"]
    if stations is not None:
        args.append(f"--stations={stations}")
    for key, value in options.items():
        if value is not None and value != "":
            args.append(f"--{key.replace('_', '-')}={value}")
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        msg = done.stderr.strip().splitlines()
        raise InvalidInput(f"ns-3 program failed: {msg[-1] if msg else done.returncode}")
    paths = {c.path: folder / f"{c.name}.csv" for c in chans}
    record = {
        "topology": topology, "seed": seed, "stations": stations, "options": options,
        "ns3": " ".join(_find_ns3()[0]),
        "network": [line[2:] for line in done.stdout.splitlines() if line.startswith("# ")],
        "channels": [asdict(c) for c in chans],
        "stats": {c.name: trace_stats(paths[c.path]) for c in chans},
    }
    (folder / "ns3.json").write_text(json.dumps(record, indent=2, allow_nan=True) + "\n", encoding="utf-8")
    return paths


def link_changes(traces: Mapping[str, str | os.PathLike[str]], **fields: Any) -> dict[str, Any]:
    """``Scenario.update`` changes that replay ``traces`` (from :func:`generate`) on their
    channels: ``{"edges.3->1.link": {"kind": "trace", "file": "/abs/edge_3_to_1.csv", **fields}}``
    (``fields``: the receiver's ``order`` / ``hold``)."""
    return {path: {"kind": "trace", "file": str(Path(file).resolve()), **fields} for path, file in traces.items()}


# --- the command line: ``netrobots network ns3 SCENARIO ...`` (cli.py calls these) --------------

def _cli_add(sub: Any) -> None:
    net = sub.add_parser("network", help="traces of a scenario's channels from a network simulator")
    tools = net.add_subparsers(dest="network_tool", required=True)
    p = tools.add_parser("ns3", help="simulate the channels on an ns-3 network (needs libns3-dev) and "
                                     "write one trace per channel for kind = \"trace\" links")
    p.add_argument("scenario", metavar="PRESET_OR_FILE")
    p.add_argument("--topology", required=True, choices=TOPOLOGIES)
    p.add_argument("--out", required=True, metavar="DIR", help="directory of the traces (created)")
    p.add_argument("--stations", type=int, help="csma/wifi: nodes in all (extras send cross traffic)")
    p.add_argument("--seed", type=int, default=1, help="ns-3 run number (default 1)")
    p.add_argument("--duration", type=float, metavar="T", help="s of traffic (default t_final)")
    p.add_argument("--sample-period", type=float, metavar="T", help="s, for channels without link.sample_period")
    p.add_argument("--packet-size", type=int, metavar="B", help="bytes of UDP payload (default 16 + 16 dof)")
    p.add_argument("--extra-delay", type=float, default=0.0, metavar="S", help="s added to every arrival")
    p.add_argument("--keep-delay", action="store_true", help="add each channel's constant delay to its trace")
    for name in OPTIONS:
        p.add_argument(f"--{name.replace('_', '-')}", metavar="V", help="ns-3 program option (netrobots_ns3.cc)")


def _cli_run(args: Any) -> int:
    from netrobots.cli import _load

    scenario = _load(args.scenario)
    options = {name: getattr(args, name) for name in OPTIONS if getattr(args, name) is not None}
    paths = generate(scenario, args.topology, args.out, stations=args.stations, seed=args.seed,
                     duration=args.duration, sample_period=args.sample_period, packet_size=args.packet_size,
                     extra_delay=args.extra_delay, keep_delay=args.keep_delay, verbose=True, **options)
    dt = float(scenario.get("dt"))
    print(f"{'channel':<22} {'sent':>7} {'loss %':>7} {'P(l|l)':>7} {'lat p50 ms':>10} {'p99 ms':>9} {'max ms':>9}")
    short = []
    for path, file in paths.items():
        st = trace_stats(file)
        print(f"{path:<22} {st['sent']:>7.0f} {100 * st['loss_rate']:>7.2f} {st['p_loss_after_loss']:>7.3f} "
              f"{1e3 * st['latency_p50']:>10.3f} {1e3 * st['latency_p99']:>9.3f} {1e3 * st['latency_max']:>9.3f}")
        if st["latency_min"] < dt:
            short.append(path)
    if short:
        print(f"netrobots: warning: {len(short)} trace(s) deliver sooner than dt = {dt:g} s, which the trace "
              f"link refuses ({short[0]}, ...): add --extra-delay or --keep-delay", file=sys.stderr)
    print(f"wrote {len(paths)} traces, channels.csv and ns3.json to {args.out}")
    return 0
