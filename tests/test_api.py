"""The Python surface of the robot models: conversions (no transposes), identities seen through
the binding, and the error contract (InvalidInput naming the argument and the value)."""

from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pytest

import netrobots
from netrobots import FieldError, InvalidInput, NetRobotsError, SimulationError

rng = np.random.default_rng(11)


def random_arm(n: int) -> netrobots.PlanarArm:
    lengths = rng.uniform(0.3, 1.5, n)
    return netrobots.PlanarArm(
        lengths, rng.uniform(0.2, 3.0, n), rng.uniform(0.005, 0.3, n), com=0.4 * lengths
    )


MODELS = [random_arm(n) for n in range(1, 7)] + [netrobots.Omni()]


@pytest.mark.parametrize("robot", MODELS, ids=repr)
def test_regressor_identity_through_the_binding(robot: netrobots.RobotModel) -> None:
    n = robot.dof
    for _ in range(20):
        q, qd, v, a = (rng.uniform(-2, 2, n) for _ in range(4))
        y = robot.regressor(q, qd, v, a)
        assert y.shape == (n, robot.n_params)
        rhs = robot.mass_matrix(q) @ a + robot.coriolis(q, qd) @ v + robot.gravity(q)
        assert np.linalg.norm(y @ robot.params() - rhs) <= 1e-12 * np.linalg.norm(rhs)
        np.testing.assert_allclose(robot.inverse_dynamics(q, qd, v, a), rhs, rtol=1e-12, atol=1e-12)
        # Forward dynamics inverts inverse dynamics.
        tau = robot.inverse_dynamics(q, qd, qd, a)
        np.testing.assert_allclose(robot.forward_dynamics(q, qd, tau), a, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("robot", MODELS, ids=repr)
def test_kinematics_shapes_and_jacobian(robot: netrobots.RobotModel) -> None:
    n, m = robot.dof, robot.task_dim
    q = rng.uniform(-2, 2, n)
    x = robot.fk(q)
    assert x.shape == (m,)
    j = robot.jacobian(q)
    assert j.shape == (m, n)
    h = 1e-6
    for i in range(n):
        dq = np.zeros(n)
        dq[i] = h
        np.testing.assert_allclose(j[:, i], (robot.fk(q + dq) - robot.fk(q - dq)) / (2 * h), atol=1e-8)
    w = robot.manipulability(q)
    assert w == pytest.approx(np.sqrt(np.linalg.det(j @ j.T)), rel=1e-9, abs=1e-12)
    kinetic, potential = robot.energy(q, np.ones(n))
    assert kinetic == pytest.approx(0.5 * np.ones(n) @ robot.mass_matrix(q) @ np.ones(n), rel=1e-12)
    assert np.isfinite(potential)


def test_points_on_links() -> None:
    arm = netrobots.PlanarArm([1.0, 2.0], [1.0, 1.0], [0.1, 0.1])
    q = [np.pi / 2, -np.pi / 2]
    np.testing.assert_allclose(arm.fk(q, link=0), [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(arm.fk(q, link=1, at=0.5), [0.5, 1.0], atol=1e-15)
    np.testing.assert_allclose(arm.fk(q), [2.0, 1.0], atol=1e-15)
    # A point on link 0 does not move with joint 1.
    np.testing.assert_allclose(arm.jacobian(q, link=0, at=0.3)[:, 1], [0.0, 0.0])


def test_exception_tree() -> None:
    assert issubclass(InvalidInput, NetRobotsError)
    assert issubclass(InvalidInput, ValueError)
    assert issubclass(SimulationError, NetRobotsError) and issubclass(SimulationError, RuntimeError)
    assert not issubclass(SimulationError, ValueError)


def test_invalid_input_is_structured() -> None:
    """``path``, ``value``, ``reason`` given, or read from a ``"path: value: reason"`` message;
    ``errors`` lists every wrong field, the first one equal to the three; pickling keeps them."""
    err = InvalidInput("edges.1->2.delay: max |dT/dt| = 1.2: a delay's rate must stay below 1")
    assert (err.path, err.value, err.reason) == ("edges.1->2.delay", "max |dT/dt| = 1.2",
                                                "a delay's rate must stay below 1")  # fmt: skip
    assert err.errors == [FieldError(err.path, err.value, err.reason)]
    many = [FieldError("dt", "-1", "must be positive"), FieldError("t_final", "0", "must be positive")]
    err = InvalidInput(path="dt", value="-1", reason="must be positive", errors=many)
    assert str(err) == "dt: -1: must be positive" and err.errors == many
    err = InvalidInput("file.toml: dt: -1: must be positive", path="dt", value="-1", reason="must be positive")
    assert str(err) == "file.toml: dt: -1: must be positive" and err.path == "dt"
    err = InvalidInput(errors=many)
    assert err.path == "dt" and err.errors == many
    back = pickle.loads(pickle.dumps(InvalidInput(path="a.b", value="[1, 2]", reason="has 2 entries: needs 3")))
    assert (back.path, back.value, back.reason, str(back)) == ("a.b", "[1, 2]", "has 2 entries: needs 3",
                                                               "a.b: [1, 2]: has 2 entries: needs 3")  # fmt: skip
    assert InvalidInput("no structure here").reason == "no structure here"


@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"lengths": [1.0, -1.0]}, ["lengths[1]", "-1"]),
        ({"masses": [1.0, 0.0]}, ["masses[1]", "0"]),
        ({"masses": [1.0, float("nan")]}, ["masses[1]", "nan"]),
        ({"inertias": [1.0]}, ["inertias"]),
        ({"inertias": [0.1, float("inf")]}, ["inertias[1]", "inf"]),
        ({"lengths": "abc"}, ["lengths", "abc"]),
        ({"lengths": [[1.0, 1.0]]}, ["lengths"]),
        ({"lengths": []}, ["lengths"]),
        ({"gravity": -1.0}, ["gravity", "-1"]),
        ({"gravity": "x"}, ["gravity", "x"]),
        ({"gravity_direction": [0.0, 0.0]}, ["gravity_direction"]),
        ({"com": [0.5]}, ["com"]),
    ],
)
def test_planar_bad_input_names_field_and_value(kwargs: dict, names: list[str]) -> None:
    args = {"lengths": [1.0, 1.0], "masses": [1.0, 1.0], "inertias": [0.1, 0.1]} | kwargs
    with pytest.raises(InvalidInput) as err:
        netrobots.PlanarArm(args.pop("lengths"), args.pop("masses"), args.pop("inertias"), **args)
    for name in names:
        assert name.lower() in str(err.value).lower()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"l1": 0.0}, "l1"),
        ({"l2": -0.1}, "l2"),
        ({"m2": float("nan")}, "m2"),
        ({"m3": -5.0}, "m3"),
        ({"inertia2": [0.1, 0.1]}, "inertia2"),
        ({"inertia3": [0.1, -0.1, 0.1]}, "inertia3"),
        ({"gravity": float("inf")}, "gravity"),
    ],
)
def test_omni_bad_input_names_field(kwargs: dict, name: str) -> None:
    with pytest.raises(InvalidInput, match=name):
        netrobots.Omni(**kwargs)


def test_bad_call_arguments() -> None:
    arm = netrobots.PlanarArm([1.0, 1.0], [1.0, 1.0], [0.1, 0.1])
    with pytest.raises(InvalidInput, match=r"q has shape \(3,\)"):
        arm.mass_matrix([0.0, 0.0, 0.0])
    with pytest.raises(InvalidInput, match=r"(?i)qd\[1\] = nan"):
        arm.coriolis([0.0, 0.0], [0.0, float("nan")])
    with pytest.raises(InvalidInput, match="link = 2"):
        arm.fk([0.0, 0.0], link=2)
    with pytest.raises(InvalidInput, match="at = inf"):
        arm.jacobian([0.0, 0.0], link=0, at=float("inf"))
    with pytest.raises(InvalidInput, match="a = "):
        arm.regressor([0, 0], [0, 0], [0, 0], None)


def test_console_command() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "netrobots.cli", "--version"], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == f"netrobots {netrobots.__version__}"
    info = subprocess.run(
        [sys.executable, "-m", "netrobots.cli", "info"], capture_output=True, text=True, check=True
    )
    assert "PlanarArm" in info.stdout and "Omni" in info.stdout


@pytest.mark.parametrize(("name", "changes"), [
    ("ch2.planar5_sync", {"robots.0.q0": [0.1], "robots.3.controller.K_t": -1.0}),
    ("ch4.teleop_damping", {"teleop.lambda": -1.0, "teleop.k_r": 0.0}),
    ("ch5.scattering", {"setpoint.K1": -1.0, "divergence_limit": -1.0}),
])  # fmt: skip
def test_every_wrong_field_is_reported(name: str, changes: dict[str, object]) -> None:
    """Independent sections (each robot, each edge, each gain) are all checked: an error lists
    every wrong field, in document order, the first as its path."""
    data = netrobots.preset(name).to_dict()
    for path, value in changes.items():
        node = data
        *head, last = path.split(".")
        for part in head:
            node = node[int(part)] if isinstance(node, list) else node[part]
        node[last] = value
    with pytest.raises(netrobots.InvalidInput) as info:
        netrobots.Scenario(data)
    err = info.value
    assert [e.path.split(".K_t")[0] for e in err.errors] == [p.split(".K_t")[0] for p in changes], err.errors
    assert err.path == next(iter(changes))
    assert "and 1 more" in str(err)
