"""Controllers written in Python (docs/python_controllers.md): the protocol, the errors, the
examples' equality with the built-in sampled controllers, sweeps."""

from __future__ import annotations

import importlib.util
import math
import operator
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

import netrobots
from netrobots import ControllerError, InvalidInput

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "python_controllers"


def _example(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"_example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclass-free, but pickle and deepcopy find the classes
    spec.loader.exec_module(mod)
    return mod


def _ch5(t_final: float = 1.0, architecture: str = "scattering") -> netrobots.Scenario:
    return (netrobots.preset(f"ch5.{architecture}").set("t_final", t_final)
            .set("setpoint.controller", {"kind": "python", "sample_period": 1e-3}))


class Zero:
    """Returns zeros (Chapter 5: the wave z2 = 0) and remembers what it saw."""

    def __init__(self) -> None:
        self.info: dict[str, Any] | None = None
        self.calls = 0
        self.seen: list[tuple[int, ...]] = []

    def reset(self, info: dict[str, Any]) -> None:
        self.info = info
        self.out = np.zeros(info["output_len"])

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, received: Any) -> np.ndarray:
        self.calls += 1
        self.seen.append((id(q), id(qd), *(id(received[k]) for k in received)))
        return self.out


class Faulty:
    """Returns zeros until ``t_bad``, then ``bad(t)`` (raises, or a bad value)."""

    def __init__(self, t_bad: float, bad: Any) -> None:
        self.t_bad, self.bad = t_bad, bad

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, received: Any) -> Any:
        return self.bad(t) if t >= self.t_bad - 1e-12 else [0.0, 0.0, 0.0]


def _divide(t: float) -> Any:
    return 1.0 / 0.0


# --- the protocol ----------------------------------------------------------------------------


def test_reset_gets_the_info_and_each_sample_the_same_read_only_buffers() -> None:
    law = Zero()
    r = netrobots.simulate(_ch5(0.1), controllers={0: law})
    assert r.status == "finished"
    info = law.info
    assert info is not None
    assert (info["role"], info["index"], info["dof"], info["output"], info["output_len"]) == ("controller", 0, 3, "z2", 3)
    assert info["dt"] == r.scenario.get("dt") and info["sample_period"] == 1e-3
    assert info["received"] == {"v2": 3}
    assert info["model"]["kind"] == "omni" and len(info["model"]["theta"]) == 8
    assert info["controller"]["kind"] == "python" and info["scenario"] == "ch5.scattering"
    # one call per tick k T_s, 0 ≤ k T_s ≤ t_final (both ends)
    assert law.calls == round(0.1 / 1e-3) + 1
    # the same arrays at every sample: buffers allocated once
    assert len(set(law.seen)) == 1


def test_arguments_are_read_only() -> None:
    tried: dict[str, type[BaseException] | None] = {}

    class Meddler(Zero):
        def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, received: Any) -> np.ndarray:
            for what, poke in (("array", lambda: received["v2"].__setitem__(0, 1.0)),
                               ("mapping", lambda: operator.setitem(received, "v2", None))):
                try:
                    poke()
                    tried[what] = None
                except (ValueError, TypeError) as err:
                    tried[what] = type(err)
            return super().__call__(t, q, qd, received)

    netrobots.simulate(_ch5(0.01), controllers={0: Meddler()})
    assert tried == {"array": ValueError, "mapping": TypeError}


def test_the_object_itself_is_run() -> None:
    law = Zero()
    netrobots.simulate(_ch5(0.05), controllers={0: law})
    assert law.calls == 51


# --- errors ----------------------------------------------------------------------------------


def test_a_python_controller_without_its_object_is_refused_naming_its_path() -> None:
    with pytest.raises(InvalidInput, match="controllers=") as err:
        netrobots.simulate(_ch5(0.1))
    assert err.value.path == "setpoint.controller.kind"


def test_an_object_for_a_built_in_controller_is_refused() -> None:
    with pytest.raises(InvalidInput) as err:
        netrobots.simulate(netrobots.preset("ch5.scattering").set("t_final", 0.1), controllers={0: Zero()})
    assert err.value.path == "controllers[0]"
    assert "built in" in err.value.reason


@pytest.mark.parametrize(("given", "words"), [
    (Zero, "is a class, not an object: pass an instance, controllers={0: Zero()}"),
    (3.0, "is not callable"),
])
def test_a_class_or_a_non_callable_is_refused(given: Any, words: str) -> None:
    with pytest.raises(InvalidInput, match=r"^controllers\[0\]") as err:
        netrobots.simulate(_ch5(0.1), controllers={0: given})
    assert words in str(err.value)


def test_keys_are_robot_indices() -> None:
    with pytest.raises(InvalidInput, match="robot indices"):
        netrobots.simulate(_ch5(0.1), controllers={"0": Zero()})  # type: ignore[dict-item]


def test_an_exception_in_the_law_stops_the_run_raised_from_it_with_the_partial_result() -> None:
    with pytest.raises(ControllerError) as info:
        netrobots.simulate(_ch5(2.0), controllers={0: Faulty(0.513, _divide)})
    err = info.value
    assert isinstance(err, RuntimeError) and isinstance(err, netrobots.NetRobotsError)
    assert isinstance(err.__cause__, ZeroDivisionError)
    # the law's own frame is in the traceback of its exception
    tb = err.__cause__.__traceback__
    frames = []
    while tb is not None:
        frames.append(tb.tb_frame.f_code.co_name)
        tb = tb.tb_next
    assert "_divide" in frames
    assert err.t == pytest.approx(0.513, abs=1e-12)
    assert "controllers[0]" in str(err) and "ZeroDivisionError" in str(err)
    r = err.result
    assert r is not None and r.status == "failed"
    assert r.t[-1] <= 0.513 + 1e-12 and r.t[-1] > 0.513 - 0.05
    assert r.signal("q", robot=0).shape[0] == r.t.size


@pytest.mark.parametrize(("bad", "words"), [
    (lambda t: [0.0, 0.0], "2 values, expected 3"),
    (lambda t: "abc", "a str, expected a sequence of 3 floats"),
    (lambda t: [0.0, "x", 0.0], "entry 1 = 'x'"),
    (lambda t: None, "a NoneType, expected a sequence of 3 floats"),
    (lambda t: np.array([0.0, math.nan, 0.0]), "z2[1] = NaN"),
    (lambda t: [0.0, 0.0, math.inf], "z2[2] = inf"),
])
def test_a_wrong_return_value_stops_the_run_naming_the_law(bad: Any, words: str) -> None:
    with pytest.raises(ControllerError) as info:
        netrobots.simulate(_ch5(1.0), controllers={0: Faulty(0.25, bad)})
    err = info.value
    assert "controllers[0]" in str(err) and words.lower() in str(err).lower(), str(err)
    assert err.t == pytest.approx(0.25, abs=1e-12)
    assert err.result is not None and err.result.status == "failed"


def test_an_exception_in_reset_is_raised_from_it() -> None:
    class BadReset(Zero):
        def reset(self, info: dict[str, Any]) -> None:
            raise KeyError("K9")

    with pytest.raises(ControllerError) as info:
        netrobots.simulate(_ch5(0.1), controllers={0: BadReset()})
    assert isinstance(info.value.__cause__, KeyError)


def test_ctrl_c_inside_a_law_interrupts_the_run_with_the_partial_result() -> None:
    def interrupt(t: float) -> Any:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt) as info:
        netrobots.simulate(_ch5(2.0), controllers={0: Faulty(0.3, interrupt)})
    r = getattr(info.value, "result")
    assert r.status == "cancelled" and r.t[-1] <= 0.3 + 1e-12


# --- the examples: equal to the built-in sampled controllers ---------------------------------


def test_the_chapter_5_position_feedback_law_equals_the_built_in_one() -> None:
    assert _example("ch5_position_feedback").main() <= 1e-9


def test_the_chapter_2_slotine_li_laws_equal_the_built_in_ones() -> None:
    assert _example("ch2_slotine_li").main(t_final=2.0) <= 1e-9


# --- sweeps ----------------------------------------------------------------------------------


class Counting:
    """A stateful law: z2 = −c k v2 after k calls (its output depends on its own history), so
    a run that did not start from a fresh copy would give other numbers."""

    def __init__(self) -> None:
        self.k = 0

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, received: Any) -> np.ndarray:
        self.k += 1
        return np.asarray(-min(self.k, 200) * 1e-3 * received["v2"], dtype=float)


def test_a_sweep_gives_every_run_its_own_copy_the_same_numbers_on_any_thread_count() -> None:
    sc = _ch5(0.5)
    law = Counting()
    space = {"setpoint.K2": netrobots.grid([200.0, 300.0, 400.0, 500.0])}
    one = netrobots.sweep(sc, space, controllers={0: law}, workers=1, verbose=False)
    two = netrobots.sweep(sc, space, controllers={0: law}, workers=3, chunk_size=2, verbose=False)
    assert law.k == 0  # the object given is never run, only its copies
    assert (one["status"] == "finished").all()
    metrics = [c for c in one.columns if c.startswith(("storage", "error"))]
    assert metrics
    assert one[metrics].equals(two[metrics])
    # each run equals a single simulate with a fresh object
    for k2, row in zip([200.0, 300.0, 400.0, 500.0], one.itertuples()):
        alone = netrobots.simulate(sc.set("setpoint.K2", k2), controllers={0: Counting()})
        for m in metrics:
            assert getattr(row, m) == alone.metrics[m] or (math.isnan(alone.metrics[m]) and math.isnan(getattr(row, m)))


def test_a_sweep_of_the_position_feedback_law_equals_the_built_in_sweep() -> None:
    ex = _example("ch5_position_feedback")
    base = netrobots.preset("ch5.position_feedback").set("t_final", 2.0)
    space = {"setpoint.K1": netrobots.grid([30.0, 40.0])}
    built_in = netrobots.sweep(base.set("setpoint.controller", {"sample_period": 1e-3}), space, verbose=False)
    python = netrobots.sweep(base.set("setpoint.controller", {"kind": "python", "sample_period": 1e-3}), space,
                             controllers={0: ex.PositionFeedback()}, workers=2, verbose=False)
    assert (python["status"] == "finished").all()
    for m in ("error_final", "error_peak"):
        if m in built_in:
            assert np.allclose(python[m], built_in[m], rtol=0, atol=1e-9)


def test_a_failing_law_makes_its_run_an_error_not_the_sweep() -> None:
    sc = _ch5(1.0)

    class FailsForLargeK2(Zero):
        def reset(self, info: dict[str, Any]) -> None:
            super().reset(info)
            self.bad = info["K2"][0] > 350

        def __call__(self, t: float, q: np.ndarray, qd: np.ndarray, received: Any) -> np.ndarray:
            if self.bad and t >= 0.5:
                raise ZeroDivisionError("boom")
            return self.out

    df = netrobots.sweep(sc, {"setpoint.K2": netrobots.grid([300.0, 400.0])}, controllers={0: FailsForLargeK2()},
                         verbose=False)
    assert df["status"].tolist() == ["finished", "error"]
    assert "ZeroDivisionError: boom" in df["reason"][1] and "controllers[0]" in df["reason"][1]


def test_a_dask_sweep_needs_picklable_controllers() -> None:
    class Local(Zero):  # defined in a function: pickle cannot find it
        pass

    with pytest.raises(InvalidInput, match=r"controllers\[0\].*not picklable"):
        netrobots.sweep(_ch5(0.1), {"setpoint.K2": netrobots.grid([300.0])}, controllers={0: Local()},
                        client=object(), verbose=False)


def test_a_sweep_refuses_a_class() -> None:
    with pytest.raises(InvalidInput, match=r"controllers\[0\].*is a class"):
        netrobots.sweep(_ch5(0.1), {"setpoint.K2": netrobots.grid([300.0])}, controllers={0: Zero},
                        verbose=False)


@pytest.mark.parametrize(("preset", "table", "key", "role", "received"), [
    ("ch2.omni_sync_delay", "robots.0.controller", 0, "robot", {"2->1": 3}),
    ("ch4.teleop_damping", "robots.0.controller", 0, "master", None),
    ("ch4.teleop_damping", "robots.1.controller", 1, "slave", None),
])
def test_a_python_controller_sits_in_every_role(preset: str, table: str, key: int, role: str,
                                                 received: dict[str, int] | None) -> None:
    sc = netrobots.preset(preset).set("t_final", 0.05)
    new = {"kind": "python", "sample_period": 1e-2}
    if role == "robot":  # a network robot still sends s_i of (2.4): its Lambda, its K_s
        old = sc.to_dict(filled=True)["robots"][key]["controller"]
        new |= {"Lambda": old["Lambda"], "K_s": old["K_s"]}
    law = Zero()
    r = netrobots.simulate(sc.set(table, new), controllers={key: law})
    assert r.status == "finished"
    assert law.info is not None and law.info["role"] == role and law.info["output"] == "tau"
    assert law.calls == 6  # t = 0, 0.01, ..., 0.05
    if received is not None:
        assert law.info["received"] == received
    else:
        assert set(law.info["received"]) == {"X", "Xdot"}
