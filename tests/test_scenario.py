"""Scenarios as values: paths, get/set, immutability, TOML round trips, and errors that name the
file, the field path and the value (docs/scenario.md); the Result surface of a short run."""

from __future__ import annotations

import copy
import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

import netrobots
from netrobots import InvalidInput, NetRobotsError, Scenario

PRESETS = netrobots.list_presets()


def small() -> Scenario:
    """ch2.omni_sync_delay cut to 0.6 s (past both delays)."""
    return netrobots.preset("ch2.omni_sync_delay").update({"t_final": 0.6, "dt": 1e-3, "record_every": 5})


def test_every_scenario_md_preset_is_shipped() -> None:
    expected = {
        "ch2.omni_sync", "ch2.omni_sync_delay", "ch2.omni_human", "ch2.omni_human_delay",
        "ch2.planar5_nosync", "ch2.planar5_sync", "ch2.planar5_sync_delay",
        "ch3.planar4_nosync", "ch3.planar4_sync", "ch3.planar4_tv_naive", "ch3.planar4_tv",
        "ch3.omni3_tv",
    }  # fmt: skip
    assert expected <= set(PRESETS)
    for name in PRESETS:
        sc = netrobots.preset(name)
        assert sc.name == name
        assert sc.figure.startswith("Fig ")
        assert sc.description


@pytest.mark.parametrize("name", PRESETS)
def test_the_kind_is_the_validators_and_matches_the_chapter(name: str) -> None:
    """The native validator decides the kind once; it is the chapter the preset comes from."""
    sc = netrobots.preset(name)
    chapter = {"ch2": "network", "ch3": "network", "ch4": "teleop", "ch5": "setpoint"}
    # the beyond.* presets extend a chapter each (docs: issue 17)
    beyond = {"beyond.teleop_tv_delay": "teleop", "beyond.scattering_tracking": "setpoint",
              "beyond.position_feedback_tracking": "setpoint", "beyond.planar4_pose": "network",
              "beyond.teleop_pose": "teleop",
              **{f"beyond.leader_subset_{k}": "network" for k in (1, 2, 5)}}  # fmt: skip
    want = beyond[name] if name.startswith("beyond.") else chapter[name[:3]]
    assert sc.kind == want == sc.handle.kind
    assert sc.is_setpoint == (want == "setpoint")
    assert Scenario(sc).handle is sc.handle  # a copy shares the validated document
    back = pickle.loads(pickle.dumps(sc))
    assert back == sc and back.kind == want and back.to_dict() == sc.to_dict()
    assert back.handle.kind == want  # re-created on first use


def test_unknown_preset_names_the_choices() -> None:
    with pytest.raises(InvalidInput, match="ch2.planar5_sync"):
        netrobots.preset("ch2.nope")


def test_paths_cover_the_documented_examples() -> None:
    sc = netrobots.preset("ch2.planar5_sync_delay")
    paths = sc.paths()
    for p in ["dt", "t_final", "record_every", "coupling.law", "robots.0.controller.K_s",
              "robots.4.model.masses", "edges.1->2.delay.value", "edges.3->1.weight",
              "trajectory.terms.1.omega"]:  # fmt: skip
        assert p in paths, p
    assert len(paths) == len(set(paths))
    tv = netrobots.preset("ch3.planar4_tv")
    assert "edges.1->2.delay.mean" in tv.paths()
    assert "robots.0.controller.subtask.target" in tv.paths()


@pytest.mark.parametrize("name", ["ch2.planar5_sync_delay", "ch3.planar4_tv", "ch3.omni3_tv"])
def test_every_path_gets_and_sets_back_to_an_equal_scenario(name: str) -> None:
    sc = netrobots.preset(name)
    for path in sc.paths():
        value = sc.get(path)
        assert sc.set(path, value) == sc, path


def test_get_and_set() -> None:
    sc = netrobots.preset("ch2.planar5_sync_delay")
    assert sc.get("edges.3->1.delay.value") == pytest.approx(0.1)
    assert sc.get("robots.1.q0.1") == pytest.approx(0.6)  # element of a vector
    changed = sc.set("edges.3->1.delay.value", 0.25)
    assert changed.get("edges.3->1.delay.value") == 0.25
    assert sc.get("edges.3->1.delay.value") == pytest.approx(0.1)  # unchanged
    assert changed != sc
    assert changed.set("edges.3->1.delay.value", 0.1) == sc
    vec = sc.set("robots.1.q0.1", -0.2)
    assert vec.get("robots.1.q0") == [-0.4, -0.2]
    # a field left to its default is settable too
    assert "divergence_limit" not in sc.to_dict()
    assert sc.get("divergence_limit") == 1e8
    assert sc.set("divergence_limit", 1e6).get("divergence_limit") == 1e6
    both = sc.update({"dt": 2.5e-4, "robots.0.controller.K_t": [3.0, 4.0]})
    assert both.get("dt") == 2.5e-4 and both.get("robots.0.controller.K_t") == [3.0, 4.0]
    # numpy values are accepted and stored as plain data
    arr = sc.set("robots.0.q0", np.array([0.1, 0.2]))
    assert arr.get("robots.0.q0") == [0.1, 0.2]
    json.dumps(arr.to_dict())


def test_bad_paths() -> None:
    sc = netrobots.preset("ch2.omni_sync")
    with pytest.raises(InvalidInput, match="nope"):
        sc.get("nope")
    with pytest.raises(InvalidInput, match="robots.7"):
        sc.get("robots.7.q0")
    with pytest.raises(InvalidInput, match="robots.7"):
        sc.set("robots.7.q0", [0.0, 0.0, 0.0])
    with pytest.raises(InvalidInput):
        sc.get("")
    with pytest.raises(InvalidInput, match=r"robots\.0\.controller\.K_s"):
        sc.set("robots.0.controller.K_s.0", 1.0)
    with pytest.raises(InvalidInput, match="robots.0.controller.K_x"):
        sc.set("robots.0.controller.K_x", 1.0)  # unknown field, refused by the validator


def test_immutability_and_value_semantics() -> None:
    sc = netrobots.preset("ch2.omni_sync")
    with pytest.raises(AttributeError):
        sc.dt = 1.0  # type: ignore[attr-defined]
    d = sc.to_dict()
    d["dt"] = 123.0
    d["robots"][0]["controller"]["K_s"] = 99.0
    assert sc.get("dt") == 1e-3 and sc.get("robots.0.controller.K_s") == 5.0
    got = sc.get("robots.0.controller.Lambda")
    got[0] = -1.0
    assert sc.get("robots.0.controller.Lambda") == [20.0, 26.0, 22.0]
    assert Scenario.from_dict(sc.to_dict()) == sc
    assert Scenario(sc) == sc
    assert hash(Scenario.from_dict(sc.to_dict())) == hash(sc)
    assert copy.deepcopy(sc) == sc
    assert {sc, netrobots.preset("ch2.omni_sync")} == {sc}
    # an explicit default equals the omitted one
    assert sc.set("divergence_limit", 1e8) == sc
    assert "ch2.omni_sync" in repr(sc) and "2.14" in repr(sc)
    filled = sc.to_dict(filled=True)
    assert filled["divergence_limit"] == 1e8


@pytest.mark.parametrize("name", PRESETS)
def test_toml_round_trip(name: str, tmp_path: Path) -> None:
    sc = netrobots.preset(name)
    path = tmp_path / "s.toml"
    sc.to_toml(path)
    back = Scenario.from_toml(path)
    assert back == sc
    assert back.to_dict() == sc.to_dict()
    changed = sc.set("t_final", 1.5)
    changed.to_toml(path)
    assert Scenario.from_toml(path) == changed


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _preset_text(name: str) -> str:
    from netrobots._presets import preset_path

    return preset_path(name).read_text(encoding="utf-8")


@pytest.mark.parametrize(
    ("old", "new", "names"),
    [
        # wrong field
        ("K_s = 5.0\n", "K_S = 5.0\n", ["robots.0.controller.K_S"]),
        ("t_final = 30.0", "t_finale = 30.0", ["t_finale"]),
        # wrong type
        ("K_s = 5.0\n", 'K_s = "five"\n', ["robots.0.controller.K_s", "five"]),
        ("Lambda = [20.0, 26.0, 22.0]", 'Lambda = [20.0, "x", 22.0]', ["robots.0.controller.Lambda", "x"]),
        ("dt = 1e-3", "dt = [1e-3]", ["dt"]),
        # impossible value
        ("dt = 1e-3", "dt = -1e-3", ["dt", "-0.001"]),
        ("dt = 1e-3", "dt = nan", ["dt", "nan"]),
        ("t_final = 30.0", "t_final = 0.0", ["t_final", "0"]),
        ("value = 0.3 }", "value = -0.3 }", ["edges.1->2.delay.value", "-0.3"]),
        ("value = 0.3 }", "value = 1e-4 }", ["edges.1->2.delay", "0.0001"]),  # shorter than dt
        ("K_t = [55.0, 60.0, 55.0]", "K_t = [55.0, 60.0]", ["robots.0.controller.K_t"]),  # DOF mismatch
        ('law = "2.20"', 'law = "2.99"', ["coupling.law", "2.99"]),
    ],
)
def test_toml_errors_name_file_field_and_value(tmp_path: Path, old: str, new: str, names: list[str]) -> None:
    text = _preset_text("ch2.omni_sync_delay")
    assert old in text
    path = _write(tmp_path, text.replace(old, new, 1))
    with pytest.raises(InvalidInput) as err:
        Scenario.from_toml(path)
    msg = str(err.value)
    assert str(path) in msg
    for name in names:
        assert name.lower() in msg.lower(), (name, msg)
    assert err.value.path.startswith(names[0].split(".")[0]) and err.value.reason  # the field's, not the file's
    assert isinstance(err.value, NetRobotsError) and isinstance(err.value, ValueError)


def test_toml_syntax_error_and_missing_file(tmp_path: Path) -> None:
    path = _write(tmp_path, 'name = "x"\ndt = [1,\n')
    with pytest.raises(InvalidInput, match="syntax") as err:
        Scenario.from_toml(path)
    assert str(path) in str(err.value)
    with pytest.raises(InvalidInput, match="nowhere.toml"):
        Scenario.from_toml(tmp_path / "nowhere.toml")
    with pytest.raises(InvalidInput, match="scenario"):
        Scenario([1, 2, 3])  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="1"):
        Scenario({1: 2})  # type: ignore[dict-item]


def test_trajectory_and_delay_helpers() -> None:
    sc = netrobots.preset("ch2.omni_sync")
    t = np.array([0.0, 1.0])
    qd = sc.desired(t)
    expected = np.array([
        [0.0, 0.3, 0.2 + 0.25],
        [0.25 * math.sin(0.5) + 0.1 * math.sin(0.2), 0.3 + 0.15 * math.sin(0.8), 0.2 + 0.25 * math.cos(0.8)],
    ])  # fmt: skip
    np.testing.assert_allclose(qd, expected, atol=1e-12)
    tv = netrobots.preset("ch3.planar4_tv")
    np.testing.assert_allclose(tv.delay(0, 1, np.array([0.0, math.pi])), [0.6, 1.1], atol=1e-12)
    assert tv.edges() == [(0, 1), (1, 2), (2, 3), (3, 0)]
    arm = tv.model(0)
    assert arm.dof == 3


def test_result_surface() -> None:
    sc = small()
    res = netrobots.simulate(sc)
    assert isinstance(res, netrobots.Result)
    assert res.status == "finished" and res.diverged_at is None
    t = res.t
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.6)
    T = t.size
    assert res.signal("q").shape == (2, T, 3)
    assert res.signal("q", robot=1).shape == (T, 3)
    assert res.signal("X", robot=0).shape == (T, 3)
    assert res.signal("theta_hat", robot=0).shape == (T, 8)
    assert res.signal("s").shape == (2, T, 3)
    assert res.signal("storage").shape == (T,)
    np.testing.assert_allclose(res.signal("q", robot=0)[0], sc.get("robots.0.q0"))
    with pytest.raises(InvalidInput, match="'r'"):
        res.signal("r")
    with pytest.raises(InvalidInput, match="robot"):
        res.signal("q", robot=2)
    with pytest.raises(InvalidInput, match="bogus"):
        res.signal("bogus")
    with pytest.raises(ValueError):
        res.signal("q", robot=0)[0, 0] = 1.0  # read-only
    for key in ["tracking_error_final", "tracking_error_peak", "tracking_error_peak_after_transient",
                "sync_error_final", "sync_error_peak", "sync_error_peak_after_transient",
                "time_to_converge", "storage_max_increase"]:  # fmt: skip
        assert key in res.metrics, key
        assert isinstance(res.metrics[key], float)
    # the recorded metrics agree with the errors recomputed from the recorded signals
    assert res.metrics["tracking_error_peak"] == pytest.approx(res.tracking_error().max(), rel=1e-6)
    assert res.metrics["sync_error_final"] == pytest.approx(res.sync_error()[-1], rel=1e-6, abs=1e-12)
    assert isinstance(res.warnings, list)
    assert "ch2.omni_sync_delay" in repr(res)
    # delay-output error (2.18) is NaN before the delay has elapsed
    e = res.sync_error((0, 1), delayed=True)
    assert np.isnan(e[t < 0.3 - 1e-9]).all() and np.isfinite(e[t > 0.31]).all()


def test_result_heterogeneous_robots_and_views() -> None:
    pd = pytest.importorskip("pandas")
    xr = pytest.importorskip("xarray")
    sc = netrobots.preset("ch3.planar4_tv").update({"t_final": 0.2, "record_every": 20})
    res = netrobots.simulate(sc)
    with pytest.raises(InvalidInput, match="differ"):
        res.signal("q")
    assert res.signal("X").shape == (4, res.t.size, 2)
    assert res.signal("r").shape == (4, res.t.size, 2)
    long = res.to_pandas()
    assert list(long.columns) == ["t", "signal", "robot", "index", "value"]
    q0 = long[(long.signal == "q") & (long.robot == 0) & (long["index"] == 2)]
    np.testing.assert_allclose(q0.value.to_numpy(), res.signal("q", robot=0)[:, 2])
    assert set(long.signal) >= {"q", "qd", "X", "tau", "theta_hat", "r", "storage"}
    wide = res.to_pandas("wide")
    assert isinstance(wide, pd.DataFrame) and wide.shape[0] == res.t.size
    np.testing.assert_allclose(wide["X.3.1"].to_numpy(), res.signal("X", robot=3)[:, 1])
    ds = res.to_xarray()
    assert isinstance(ds, xr.Dataset)
    assert ds["X"].shape == (4, res.t.size, 2)  # same size: stacked
    assert ds["q.0"].shape == (res.t.size, 3) and ds["q.1"].shape == (res.t.size, 2)
    assert ds.attrs["status"] == "finished"
    with pytest.raises(InvalidInput):
        res.to_pandas("tall")


def test_simulate_takes_a_dict_and_saves(tmp_path: Path) -> None:
    res = netrobots.simulate(small().to_dict())
    res.save_npz(str(tmp_path / "r.npz"))
    data = np.load(tmp_path / "r.npz")
    np.testing.assert_array_equal(data["t"], res.t)
    np.testing.assert_array_equal(data["s.1"], res.signal("s", robot=1))


def test_io_and_dependency_errors_are_netrobots_errors(tmp_path: Path) -> None:
    sc = small()
    with pytest.raises(InvalidInput, match="nodir"):
        sc.to_toml(tmp_path / "nodir" / "s.toml")
    res = netrobots.simulate(sc)
    with pytest.raises(InvalidInput, match="nodir"):
        res.save_npz(str(tmp_path / "nodir" / "r.npz"))
    from netrobots.errors import require

    with pytest.raises(netrobots.MissingDependency, match="pip install no_such_module_xyz") as err:
        require("no_such_module_xyz.sub", "Result.to_pandas()")
    assert isinstance(err.value, NetRobotsError) and isinstance(err.value, ImportError)


def test_toml_round_trip_of_every_shape(tmp_path: Path) -> None:
    """Sum delays (arrays of inline tables), empty edge tables, human tables, quoted text."""
    sc = netrobots.preset("ch2.omni_human_delay").update({
        "name": 'odd "name" ü\\ #',
        "edges.1->2.delay": {"kind": "sum", "terms": [{"kind": "constant", "value": 0.1},
                                                      {"kind": "sinusoid", "mean": 0.2, "amplitude": 0.1,
                                                       "omega": 1.0}]},
        "edges.2->3": {},
        "edges.3->1.delay": {"kind": "table", "times": [0.0, 1.0], "values": [0.3, 0.4]},
    })  # fmt: skip
    path = tmp_path / "odd.toml"
    sc.to_toml(path)
    text = path.read_text(encoding="utf-8")
    assert "q0 = [0.1, 0.2, 0.35]" in text  # vectors on one line
    back = Scenario.from_toml(path)
    assert back == sc and back.to_dict() == sc.to_dict()


# --- to_toml keeps the comments of the text a scenario was read from (issue 14, item 7) ---------


@pytest.mark.parametrize("name", PRESETS)
def test_an_unchanged_preset_is_written_as_its_file(name: str, tmp_path: Path) -> None:
    pytest.importorskip("tomlkit")
    text = _preset_text(name)
    sc = netrobots.preset(name)
    assert sc.to_toml_string() == text
    path = tmp_path / "s.toml"
    sc.to_toml(path)
    assert path.read_bytes() == text.encode("utf-8")
    # and read back from that file: the file's text again
    again = tmp_path / "again.toml"
    Scenario.from_toml(path).to_toml(again)
    assert again.read_bytes() == path.read_bytes()
    # the text survives copies, pickling and set/update
    assert Scenario(sc).to_toml_string() == text
    assert pickle.loads(pickle.dumps(sc)).to_toml_string() == text
    assert sc.set("t_final", sc.get("t_final")).to_toml_string() == text


def test_a_set_keeps_the_comments_of_the_preset() -> None:
    pytest.importorskip("tomlkit")
    text = _preset_text("ch2.omni_human_delay")
    unit = "dt = 1e-3           # the experiment's 1 kHz sampling rate\n"
    assert unit in text
    sc = netrobots.preset("ch2.omni_human_delay").update({"dt": 5e-4, "robots.2.q0.2": 0.5,
                                                          "edges.3->1.delay.value": 0.45})  # fmt: skip
    out = sc.to_toml_string()
    lines = out.splitlines()
    # the changed values, each with the comment its line had, at the same column
    assert "dt = 0.0005         # the experiment's 1 kHz sampling rate" in lines
    assert "q0 = [0.0, 0.3, 0.5]   # not given: on q_d(0) = [0, 0.3, 0.45]" in lines
    assert 'delay = { kind = "constant", value = 0.45 }' in lines  # inline table kept inline
    assert unit not in out
    # every other line of the file is still there, in order
    changed = {unit.rstrip("\n"), "q0 = [0.0, 0.3, 0.45]   # not given: on q_d(0) = [0, 0.3, 0.45]",
               'delay = { kind = "constant", value = 0.5 }'}  # fmt: skip
    kept = [line for line in text.splitlines() if line not in changed]
    assert [line for line in lines if line in set(kept)] == kept
    assert len(lines) == len(text.splitlines())
    back = Scenario.from_toml_string(out)
    assert back == sc and back.to_dict() == sc.to_dict()
    assert back.get("dt") == 5e-4 and back.get("robots.2.q0") == [0.0, 0.3, 0.5]


ONE_PER_SHAPE = ["ch2.omni_human_delay", "ch2.planar5_sync_delay", "ch3.planar4_tv", "ch3.omni3_tv",
                 "ch4.teleop_wall", "ch4.teleop_obstacle", "ch4.teleop_joint_limits", "ch5.scattering",
                 "ch5.position_feedback"]  # fmt: skip


@pytest.mark.parametrize("name", ONE_PER_SHAPE)
def test_every_field_set_round_trips_with_the_comments(name: str) -> None:
    """Every leaf of a preset of each shape changed (defaults too, which adds the key to its
    table; of the robots the first two), one at a time: the
    written text reads back as the scenario and keeps every comment of the file but the changed
    line's own, which may only move."""
    pytest.importorskip("tomlkit")
    text = _preset_text(name)
    comments = [line.split("#", 1)[1] for line in text.splitlines() if "#" in line and '"' not in line]
    sc = netrobots.preset(name)

    def bump(v: object) -> object:
        if isinstance(v, bool):
            return not v
        if isinstance(v, float):
            return v * 1.5 + 0.25
        if isinstance(v, int):
            return v + 1
        if isinstance(v, list):
            return [bump(x) for x in v]
        return v

    tried = 0
    for path in sc.paths():
        if path.startswith("robots.") and int(path.split(".")[1]) >= 2:
            continue  # robots past the second repeat the shapes of the first two
        try:
            changed = sc.set(path, bump(sc.get(path)))
        except InvalidInput:
            continue  # e.g. a value the validator refuses
        tried += 1
        out = changed.to_toml_string()
        back = Scenario.from_toml_string(out)
        assert back == changed and back.to_dict() == changed.to_dict(), path
        for comment in comments:
            assert comment in out, (path, comment)
    assert tried > 10


def test_structural_edits_round_trip_and_keep_the_comments() -> None:
    """A robot ([[robots]]) added and one table removed, an entry of an array of tables dropped,
    an edge added and one removed, a delay model replaced by a sum (inline, with an inline array of
    tables), an edge emptied, a field removed, a default given."""
    pytest.importorskip("tomlkit")
    sc = netrobots.preset("ch2.omni_human_delay")
    d = sc.to_dict()
    robots = d["robots"] + [copy.deepcopy(d["robots"][0])]
    del robots[2]["human"]
    terms = d["trajectory"]["terms"][:1]
    changed = sc.update({
        "robots": robots,
        "trajectory.terms": terms,
        "edges": {"1->2": {"delay": {"kind": "sum", "terms": [{"kind": "constant", "value": 0.1},
                                                              {"kind": "sinusoid", "mean": 0.2, "amplitude": 0.1,
                                                               "omega": 1.0}]}},
                  "2->3": {}, "3->4": {"delay": {"kind": "constant", "value": 0.1}},
                  "4->1": {"delay": {"kind": "constant", "value": 0.2}}},
        "divergence_limit": 1e6,
    })  # fmt: skip
    raw = changed.to_dict()
    del raw["transient"]
    changed = Scenario(raw, _text=changed._text)  # as update() makes it, with a key removed
    out = changed.to_toml_string()
    back = Scenario.from_toml_string(out)
    assert back == changed and back.to_dict() == changed.to_dict()
    assert back.n_robots == 4 and back.edges() == [(0, 1), (1, 2), (2, 3), (3, 0)]
    assert out.count("[[robots]]") == 4 and out.count("[robots.human]") == 0
    assert out.count("[[trajectory.terms]]") == 1
    assert "transient" not in out and "divergence_limit = 1000000.0" in out.splitlines()
    assert '[edges."3->1"]' not in out and '[edges."4->1"]' in out
    assert "{ kind = \"sum\", terms = [{ kind = \"constant\", value = 0.1 }, " in out  # inline, one line
    for kept in ["# the experiment's 1 kHz sampling rate", "# not given: 0.1 rad below q_d(0)",
                 "# q_d(t) = [0.25 sin 0.5t", "# netrobots.Omni defaults (g, m, s units: torques in mN·m)"]:  # fmt: skip
        assert kept in out, kept


def test_arrays_of_inline_tables_keep_their_element_comments() -> None:
    pytest.importorskip("tomlkit")
    sc = netrobots.preset("ch4.teleop_wall")
    schedule = sc.get("teleop.human.schedule")
    longer = sc.update({"teleop.human.schedule": schedule + [{"start": 40.0, "target": [0.1, 0.1]}],
                        "robots.1.subtasks.0.weight": 2.0, "teleop.human.schedule.1.target.0": 0.25})  # fmt: skip
    out = longer.to_toml_string()
    lines = out.splitlines()
    assert '  { kind = "singularity", weight = 2.0 },   # (4.39), weight not given: 1' in lines
    assert '  { start = 30.0, target = [0.25, 1.0] },   # "after t = 30": no end' in lines
    assert "  { start = 40.0, target = [0.1, 0.1] }," in lines
    assert Scenario.from_toml_string(out) == longer
    shorter = sc.set("teleop.human.schedule", schedule[:1])
    out = shorter.to_toml_string()
    assert '"after t = 30"' not in out and "# K_2 = 2 I_3" in out
    back = Scenario.from_toml_string(out)
    assert back == shorter and back.to_dict() == shorter.to_dict()
    # a scalar gain made a vector: the comment of the line stays
    vec = sc.set("robots.1.K", [1.0, 2.0, 3.0]).to_toml_string()
    assert "K = [1.0, 2.0, 3.0] # K_2 = 2 I_3" in vec.splitlines()


def test_text_is_remembered_only_from_toml(tmp_path: Path) -> None:
    """A scenario from a dict keeps the writer's layout; one from a string or a file keeps the
    text; the text is a plain string slot (pickled, immutable)."""
    pytest.importorskip("tomlkit")
    sc = netrobots.preset("ch2.omni_sync")
    plain = Scenario.from_dict(sc.to_dict())
    assert plain == sc
    written = plain.to_toml_string()
    assert written.startswith("# netrobots scenario (format v1, docs/scenario.md): ch2.omni_sync\n")
    assert "# the experiment's 1 kHz sampling rate" not in written
    assert plain.set("dt", 5e-4).to_toml_string().startswith("# netrobots scenario")
    text = 'name = "mine"   # my name\n' + _preset_text("ch2.omni_sync").split("\n", 1)[1]
    mine = Scenario.from_toml_string(text)
    assert mine.to_toml_string() == text
    assert mine.set("name", "yours").to_toml_string().startswith('name = "yours"  # my name\n')
    path = tmp_path / "mine.toml"
    path.write_text(text, encoding="utf-8")
    assert Scenario.from_toml(path).to_toml_string() == text
    assert isinstance(mine._text, str)
    with pytest.raises(AttributeError):
        mine._text = "x"  # type: ignore[misc]
    back = pickle.loads(pickle.dumps(mine.set("dt", 5e-4)))
    assert "# my name" in back.to_toml_string() and back.get("dt") == 5e-4


def test_without_tomlkit_the_writer_layout_is_used(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "tomlkit", None)  # import tomlkit now raises ImportError
    sc = netrobots.preset("ch2.omni_sync").set("dt", 5e-4)
    out = sc.to_toml_string()
    assert out.startswith("# netrobots scenario (format v1, docs/scenario.md): ch2.omni_sync\n")
    back = Scenario.from_toml_string(out)
    assert back == sc and back.to_dict() == sc.to_dict()
