"""Hostile, huge and careless input (issue 18): one regression test per row of the issue's table
(the Python side; rows that need the native engine say so), and a bounded fuzz of the file
reader and of Scenario construction (hypothesis, fixed seed, no deadline surprises)."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import netrobots
from netrobots import _files, _native

sweep_mod = sys.modules["netrobots.sweep"]
NEW_NATIVE = hasattr(_native, "validate")
needs_native = pytest.mark.skipif(not NEW_NATIVE, reason="needs the one-pipeline native module (_native.validate)")


def cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "netrobots.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def one_line_error(out: subprocess.CompletedProcess[str]) -> str:
    """The CLI's error: exit code 2, one line `netrobots: error: ...`, no traceback."""
    assert out.returncode == 2, (out.returncode, out.stderr)
    assert "Traceback" not in out.stderr
    lines = [line for line in out.stderr.splitlines() if line.startswith("netrobots: error: ")]
    assert len(lines) == 1, out.stderr
    return lines[0]


def _short(t_final: float = 0.1) -> netrobots.Scenario:
    return netrobots.preset("ch2.planar5_sync_delay").set("t_final", t_final)


def _nested_dict(depth: int) -> dict:
    d: dict = {}
    node = d
    for _ in range(depth):
        node["a"] = {}
        node = node["a"]
    return d


def _spec(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(textwrap.dedent(body))
    return path


# --- row: a value nested 10 000 deep (segfault in the binding) ------------------------------


def test_deep_sweep_value_is_invalid_input_naming_the_path() -> None:
    deep = _nested_dict(10_000)
    with pytest.raises(netrobots.InvalidInput, match=r"description.*nested more than 64 levels") as err:
        netrobots.sweep(_short(), {"description": netrobots.grid([deep, "ok"])}, verbose=False)
    assert "description" in err.value.path
    deep_list: list = []
    for _ in range(10_000):
        deep_list = [deep_list]
    with pytest.raises(netrobots.InvalidInput, match="robots.0.q0"):
        netrobots.sweep(_short(), {"robots.0.q0": [deep_list]}, verbose=False)


def test_deep_document_is_invalid_input() -> None:
    with pytest.raises(netrobots.InvalidInput, match="nested more than"):
        _files.check_depth({"robots": [_nested_dict(10_000)]}, "")
    data = _short().to_dict() | {"description": _nested_dict(200)}
    # a Scenario of a deep dict: an error (not a crash), whichever layer refuses it first
    with pytest.raises((netrobots.InvalidInput, RecursionError)):
        netrobots.Scenario(data)


# --- row: workers = 10**6 (23 813 threads) ---------------------------------------------------


def test_workers_capped_and_validated_at_once(tmp_path: Path) -> None:
    calls: list[int] = []
    sc = _short()
    start = time.monotonic()
    for bad in (10**6, 0, -5, 2.5, True, "4"):
        with pytest.raises(netrobots.InvalidInput, match="workers"):
            netrobots.sweep(sc, {"dt": [1e-3]}, workers=bad, verbose=False)  # type: ignore[arg-type]
    assert time.monotonic() - start < 30 and not calls  # no run was made (a loose bound: not a timing test)
    with pytest.raises(netrobots.InvalidInput, match=r"at most \d+ threads"):
        sweep_mod.check_workers(4 * (os.cpu_count() or 1) + 1)
    assert sweep_mod.check_workers(1) == 1
    spec = _spec(tmp_path, """
        scenario = "ch2.planar5_sync_delay"
        [set]
        t_final = 0.1
        [space]
        "robots.0.controller.K_s" = [1.0, 2.0]
    """)
    assert "--workers" in one_line_error(cli("sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "20000"))
    one_line_error(cli("sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "0"))
    in_spec = _spec(tmp_path, spec.read_text() + "\nworkers = 20000\n")
    text = in_spec.read_text().replace("\nworkers = 20000\n", "")
    in_spec.write_text("workers = 20000\n" + text)
    assert "workers" in one_line_error(cli("sweep", str(in_spec), "--out", str(tmp_path / "o")))


# --- row: 1 000 arms in a ring: plots 9.5 minutes, 770 × 176 088 px ------------------------


def _ring(n: int, t_final: float, record_every: int = 1) -> netrobots.Scenario:
    model = {"kind": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 1.0], "inertias": [0.01, 0.01]}
    ctrl = {"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 2.0, "adapt": True, "Gamma_inv": 0.05}
    return netrobots.Scenario({
        "name": f"ring of {n} arms", "t_final": t_final, "dt": 1e-3, "coupling": {"law": "2.20"},
        "record_every": record_every,
        "trajectory": {"space": "joint", "offset": [0.2, 0.3],
                       "terms": [{"amplitude": [0.3, 0.2], "omega": [1.0, 0.5]}]},
        "robots": [{"q0": [0.1 * (i % 7), -0.1 * (i % 5)], "model": model, "controller": ctrl} for i in range(n)],
        "edges": {f"{i + 1}->{(i + 1) % n + 1}": {"delay": {"kind": "constant", "value": 0.1 + 0.1 * (i % 3)}}
                  for i in range(n)},
    })


def test_large_network_plots_are_summaries_of_bounded_size(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from PIL import Image

    from netrobots.plotting import BIG, MAX_FIGSIZE, plot_result

    n = 3 * BIG
    result = netrobots.simulate(_ring(n, 0.5))
    files = plot_result(result, tmp_path)
    names = sorted(p.name for p in files)
    assert names == sorted(["joints.png", "tracking.png", "sync.png", "estimates.png", "torques.png", "storage.png"])
    cap = (MAX_FIGSIZE[0] * 110 + 1, MAX_FIGSIZE[1] * 110 + 1)
    for p in files:
        w, h = Image.open(p).size
        assert w <= cap[0] and h <= cap[1], (p.name, w, h)


def test_cli_run_of_a_large_network(tmp_path: Path) -> None:
    path = tmp_path / "ring.toml"
    _ring(40, 0.3).to_toml(path)
    out = cli("run", str(path), "--out", str(tmp_path / "o"))
    assert out.returncode == 0, out.stderr
    assert "plotting 40 robots" in out.stderr
    assert len(list((tmp_path / "o").glob("*.png"))) == 6


# --- row: a sweep path that does not exist (100 invalid runs, exit 0) ----------------------


def test_space_paths_and_kinds_checked_before_the_first_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    asked: list[int] = []
    monkeypatch.setattr(sweep_mod, "_run_chunk", lambda base, runs, indices, *rest: asked.extend(indices) or [])
    sc = _short()
    with pytest.raises(netrobots.InvalidInput, match=r"robots\.0\.controller\.K_z: no such field.*did you mean"):
        netrobots.sweep(sc, {"robots.0.controller.K_z": [1.0, 2.0]}, verbose=False)
    with pytest.raises(netrobots.InvalidInput, match=r"robots\.9\.controller\.K_s: no such field"):
        netrobots.sweep(sc, {"robots.9.controller.K_s": netrobots.uniform(1, 2)}, n=100, verbose=False)
    with pytest.raises(netrobots.InvalidInput, match=r"coupling\.law.*expected a string.*got a number"):
        netrobots.sweep(sc, {"coupling.law": [2.20]}, verbose=False)
    with pytest.raises(netrobots.InvalidInput, match=r"dt.*expected a number.*got a string"):
        netrobots.sweep(sc, {"dt": ["soon"]}, verbose=False)
    assert asked == []
    monkeypatch.undo()
    spec = _spec(tmp_path, """
        scenario = "ch2.planar5_sync_delay"
        n = 100
        [space]
        "robots.0.controler.K_s" = { uniform = [1.0, 2.0] }
    """)
    assert "robots.0.controler.K_s" in one_line_error(cli("sweep", str(spec), "--out", str(tmp_path / "o")))
    assert not (tmp_path / "o" / "runs").exists() or not list((tmp_path / "o" / "runs").glob("part-*"))


def test_metric_names_validated() -> None:
    with pytest.raises(netrobots.InvalidInput, match=r"metrics: nope: no such metric.*tracking_error_final"):
        netrobots.sweep(_short(), {"dt": [1e-3]}, metrics=["nope"], verbose=False)
    df = netrobots.sweep(_short(), {"dt": [1e-3]}, metrics=["tracking_error_final"], verbose=False)
    assert "tracking_error_final" in df.columns


# --- row: status "invalid: <message>" with an empty reason ----------------------------------


def test_status_is_one_word_with_the_message_in_reason() -> None:
    df = netrobots.sweep(_short(), {"edges.*.delay.value": [0.1, -0.2]}, verbose=False)
    assert set(df["status"]) <= set(sweep_mod.STATUSES)
    bad = df[df["status"] == "invalid"]
    assert len(bad) == 1 and bad["reason"].iloc[0].startswith("edges.")
    assert (df.loc[df["status"] == "finished", "reason"] == "").all()


# --- rows: 10 MB of binary garbage, bad encodings, TOML nested 100 000 deep ------------------


@pytest.mark.parametrize("content, words", [
    (np.random.default_rng(0).integers(0, 256, 10 * 2**20, dtype=np.uint8).tobytes(), "binary"),
    ('name = "caf\xe9"\n'.encode("latin-1"), "not UTF-8"),
    (("a = " + "[" * 100_000 + "]" * 100_000).encode(), "nested"),
    (("a = " + "{b = " * 100_000 + "1" + "}" * 100_000).encode(), "nested"),
    (("[" + ".".join(["a"] * 100_000) + "]\nx = 1\n").encode(), "dotted key"),
    (("a" + ".b" * 1000 + " = 1\n").encode(), "dotted key"),
    (("x = " + "[" * 200 + "1" + "]" * 200).encode(), "nested"),
    (b"\xef\xbb\xbfdt = [\n", "syntax"),
])  # fmt: skip
def test_bad_files_are_invalid_input_naming_the_file(tmp_path: Path, content: bytes, words: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(netrobots.InvalidInput, match=words) as err:
        netrobots.Scenario.from_toml(path)
    assert str(path) in str(err.value)
    spec = tmp_path / "spec.toml"
    spec.write_bytes(content)
    with pytest.raises(netrobots.InvalidInput, match=words):
        sweep_mod.load_spec(spec)


def test_bad_files_from_the_cli(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.toml"
    garbage.write_bytes(os.urandom(2**20))
    assert "garbage.toml" in one_line_error(cli("run", str(garbage), "--out", str(tmp_path / "o")))
    assert "garbage.toml" in one_line_error(cli("sweep", str(garbage), "--out", str(tmp_path / "o")))
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 100_000 + "]" * 100_000)
    assert "deep.toml" in one_line_error(cli("run", str(deep), "--out", str(tmp_path / "o")))
    one_line_error(cli("run", str(tmp_path), "--out", str(tmp_path / "o")))  # a directory
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(_files.MAX_FILE_BYTES + 1)  # sparse: no 16 MiB written
    assert "larger than" in one_line_error(cli("run", str(big), "--out", str(tmp_path / "o")))
    deep_set = "[" * 5000 + "]" * 5000
    one_line_error(cli("run", "ch2.omni_sync", "--out", str(tmp_path / "o"), "--set", f"dt={deep_set}"))


# --- rows: Ctrl-C during run, sweep, reproduce -----------------------------------------------


def _wait_for(proc: subprocess.Popen[str], stream: str, needle: str, limit: float = 120) -> str:
    """Read ``stream`` of ``proc`` character by character until ``needle`` shows."""
    pipe = proc.stderr if stream == "stderr" else proc.stdout
    assert pipe is not None
    seen = ""
    deadline = time.monotonic() + limit
    while needle not in seen:
        ch = pipe.read(1)
        assert ch, f"the process ended before {needle!r}: {seen[-500:]}"
        seen += ch
        assert time.monotonic() < deadline, seen[-500:]
    return seen


@needs_native
def test_ctrl_c_during_run_saves_the_partial_result(tmp_path: Path) -> None:
    path = tmp_path / "long.toml"
    # long on any machine: 200 arms for 1000 s, recorded sparsely; the progress bar is the sign it runs
    _ring(200, 1000.0, record_every=1000).to_toml(path)
    proc = subprocess.Popen([sys.executable, "-m", "netrobots.cli", "run", str(path), "--out", str(tmp_path / "o")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(proc, "stderr", "simulating")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted at t =" in err
    saved = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert saved["status"] == "cancelled"
    data = np.load(tmp_path / "o" / "result.npz")
    assert 0 < data["t"][-1] < 1000.0


_SWEEP_SPEC = """
    scenario = "ch2.planar5_sync_delay"
    n = {n}
    seed = 3
    chunk_size = 1
    workers = 1
    [set]
    t_final = {t_final}
    record_every = 100
    [space]
    "robots.0.controller.K_s" = {{ uniform = [1.0, 2.0] }}
"""


def test_ctrl_c_during_sweep_keeps_finished_runs(tmp_path: Path) -> None:
    # 40 runs of 200 s each (seconds of wall time apiece); a finished part file is the sign it runs
    spec = _spec(tmp_path, _SWEEP_SPEC.format(n=40, t_final=200.0))
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "netrobots.cli", "sweep", str(spec), "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not list((out / "runs").glob("part-*.parquet")):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    kept = len(list((out / "runs").glob("part-*.parquet")))
    assert f"{kept} of 40 runs kept" in err and "rerun the same command to resume" in err
    assert 1 <= kept < 40


def test_ctrl_c_during_reproduce_exits_130_without_traceback(tmp_path: Path) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "netrobots.cli", "reproduce", "--out", str(tmp_path / "r"),
                             "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)  # started (importing and the first jobs); no sign is needed: any moment is fine
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in (130, 0, 1), err  # 0/1: it finished first on a very fast machine
    assert "Traceback" not in err


# --- row: t_final = 2e4 s (1.18 GB, no progress) ---------------------------------------------


@needs_native
def test_huge_recording_refused_before_allocating() -> None:
    with pytest.raises(netrobots.InvalidInput, match="limit"):
        netrobots.simulate(netrobots.preset("ch5.position_feedback").set("t_final", 2e6))


# --- row: --out an existing file or unwritable; two runs into one --out ---------------------


def test_out_errors_and_two_runs_do_not_mix(tmp_path: Path) -> None:
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert "exists and is not a directory" in one_line_error(cli("run", "ch2.omni_sync", "--out", str(afile),
                                                                 "--t-final", "0.1"))
    one_line_error(cli("run", "ch2.omni_sync", "--out", str(afile / "sub"), "--t-final", "0.1"))
    spec = _spec(tmp_path, _SWEEP_SPEC.format(n=2, t_final=0.1))
    one_line_error(cli("sweep", str(spec), "--out", str(afile)))
    out = tmp_path / "o"
    (out).mkdir()
    (out / "notes.txt").write_text("mine")
    assert cli("run", "ch2.planar5_sync", "--out", str(out), "--t-final", "0.2").returncode == 0
    assert (out / "joints.png").exists()
    assert cli("run", "ch5.direct", "--out", str(out), "--t-final", "0.2").returncode in (0, 3)
    listed = json.loads((out / "metrics.json").read_text())["files"]
    assert sorted(p.name for p in out.iterdir()) == sorted([*listed, "notes.txt"])
    assert not (out / "joints.png").exists()


# --- row: accepted without a word ------------------------------------------------------------


def test_metrics_nope_and_reproduce_workers_refused(tmp_path: Path) -> None:
    spec = _spec(tmp_path, _SWEEP_SPEC.format(n=2, t_final=0.1) + 'metrics = ["nope"]\n')
    text = spec.read_text().replace('metrics = ["nope"]\n', "")
    spec.write_text('metrics = ["nope"]\n' + text)
    assert "nope" in one_line_error(cli("sweep", str(spec), "--out", str(tmp_path / "o")))
    assert "--workers" in one_line_error(cli("reproduce", "--workers", "-5", "--out", str(tmp_path / "r")))


def _warned(changes: dict) -> list[str]:
    return netrobots.simulate(netrobots.preset("ch2.planar5_sync_delay").update(changes)).warnings


@pytest.mark.parametrize(("changes", "said"), [
    ({"t_final": 2.0, "transient": 1.0, "record_every": 1_000_000}, "record_every = 1000000 keeps only 1 samples"),
    ({"t_final": 2.0, "transient": 1.0, "edges.1->2.delay.value": 50.0}, "edges.1->2.delay: the delay reaches 50"),
    ({"t_final": 2.0, "transient": 3.0}, "transient = 3"),
])  # fmt: skip
def test_suspicious_input_warns(changes: dict, said: str) -> None:
    # 2 s at dt = 5e-4 is 4 000 steps: recorded every 1e6 steps, one sample (t = 0) is left;
    # a 50 s delay in a 2 s run never delivers; a transient window past t_final leaves nothing.
    warned = _warned(changes)
    assert any(said in w for w in warned), warned
    assert not any(said in w for w in _warned({"t_final": 2.0, "transient": 1.0}))


# --- rows: diverged exit code 3 documented; the divergence reason ----------------------------


def test_diverged_run_exit_code_3_documented(tmp_path: Path) -> None:
    assert "3    run: the simulation diverged" in cli("--help").stdout
    assert "130" in cli("run", "--help").stdout
    out = cli("run", "ch2.planar5_sync_delay", "--out", str(tmp_path / "o"), "--t-final", "2",
              "--set", "robots.0.controller.K_s=5.0", "--no-plots")
    assert out.returncode == 3, out.stderr
    reason = json.loads((tmp_path / "o" / "metrics.json").read_text())["reason"]
    assert reason and "| = -" not in reason  # an absolute value is never printed negative


# --- row: pd.read_parquet(sweep_dir); part files mode 0600 ----------------------------------


def test_parquet_directory_reads_with_pandas_and_is_group_readable(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        df = netrobots.sweep(_short(), {"robots.0.controller.K_s": [0.5, 1.0, 2.0]}, chunk_size=1, verbose=False,
                             out=tmp_path / "runs")
    finally:
        os.umask(old)
    read = pd.read_parquet(tmp_path / "runs").sort_values("run").reset_index(drop=True)
    assert len(read) == 3 and list(read["run"]) == [0, 1, 2]
    pd.testing.assert_frame_equal(read.drop(columns=["wall_time"]), df.drop(columns=["wall_time"]), check_like=True,
                                  check_dtype=False)
    for p in (tmp_path / "runs").iterdir():
        mode = stat.S_IMODE(p.stat().st_mode)
        assert mode & 0o044 == 0o044, (p.name, oct(mode))
    assert (tmp_path / "runs" / "_manifest.json").exists()


# --- a bounded fuzz of the readers ----------------------------------------------------------

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, seed, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_FUZZ = settings(max_examples=150, deadline=None, database=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow])
_leaves = st.one_of(st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.floats(allow_nan=True),
                    st.text(max_size=20))
_nested = st.recursive(_leaves, lambda kids: st.one_of(st.lists(kids, max_size=4),
                                                       st.dictionaries(st.text(max_size=8), kids, max_size=4)),
                       max_leaves=40)


@seed(18)
@_FUZZ
@given(data=st.binary(max_size=4000))
def test_fuzz_file_reader_random_bytes(data: bytes) -> None:
    try:
        _files.parse_bytes(data, "fuzz.toml")
    except netrobots.InvalidInput as err:
        assert str(err).startswith("fuzz.toml")


@seed(18)
@_FUZZ
@given(text=st.text(alphabet="[]{}=.,\"'ab1 \n#", max_size=3000))
def test_fuzz_file_reader_toml_like_text(text: str) -> None:
    try:
        _files.parse_toml(text, "fuzz.toml")
    except netrobots.InvalidInput as err:
        assert str(err).startswith("fuzz.toml")


@seed(18)
@_FUZZ
@given(doc=st.dictionaries(st.sampled_from(["name", "dt", "t_final", "robots", "edges", "coupling", "teleop",
                                             "setpoint", "x"]), _nested, max_size=6),
       depth=st.integers(0, 120))
def test_fuzz_scenario_construction(doc: dict, depth: int) -> None:
    """Random nested data, optionally buried ``depth`` levels deep: an InvalidInput or a scenario."""
    if depth:
        doc = dict(doc, description=_nested_dict(depth))
    try:
        netrobots.Scenario(doc)
    except (netrobots.InvalidInput, netrobots.NetRobotsError):
        pass
