"""An independent symbolic derivation of the robot models, compared with the Rust core.

The test derives each model itself with sympy, from the kinematics and Euler-Lagrange
(L = K - P, d/dt dL/dqd - dL/dq = tau), and compares the Rust models (through the Python API)
at random configurations, velocities and physical data, to 1e-10 relative:

* planar arms of 1..4 links: relative joint angles, vertical plane, gravity g along -y; link k
  has length l_k, mass m_k, centre of mass at lc_k along the link from its proximal joint,
  inertia I_k about it; P = sum m_k g y_ck;
* the PHANToM Omni (Appendix B): rotation matrices of the joints (B.2), explicit centre-of-mass
  positions, body angular velocities w = (R^T R')^vee and diagonal body inertias, gravity along
  -y. This path shares no code with tools/derive_omni.py (which uses twists and a regressor
  base change) and is written from the physical description of the model in omni.rs.

Compared: M(q), C(q, qd) qd (against the Euler-Lagrange velocity terms, form-free), the
Christoffel C(q, qd), g(q), Y(q, qd, v, a) Theta = M a + C v + g, kinetic and potential energy
(the potential up to its reference constant), point positions and Jacobians. For the Omni, also
Theta against (B.21) (with ERRATA 17 and 19) and Y against (B.22)-(B.24) (read per ERRATA 18).
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp

import netrobots

RTOL = 1e-10
RNG_SEED = 20240611


def assert_close(actual, expected, what: str) -> None:
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} vs {expected.shape}"
    err = float(np.linalg.norm(actual - expected))
    scale = max(float(np.linalg.norm(expected)), 1e-300)
    assert err <= RTOL * scale, (
        f"{what}: relative error {err / scale:.3e}\nactual\n{actual}\nexpected\n{expected}"
    )


# ------------------------------------------------------------------------------------------------
# Generic Euler-Lagrange machinery
# ------------------------------------------------------------------------------------------------
def lagrange(K, P, q, qd, qdd):
    """M, the Christoffel C, g and the Euler-Lagrange velocity terms h = C(q, qd) qd."""
    n = len(q)
    M = sp.Matrix(n, n, lambda i, j: sp.diff(K, qd[i], qd[j]))
    g = sp.Matrix([sp.diff(P, qi) for qi in q])
    dK = sp.Matrix([sp.diff(K, x) for x in qd])
    # d/dt dK/dqd - dK/dq + dP/dq with qdd: the velocity terms are what remains at qdd = 0.
    tau = dK.jacobian(q) * sp.Matrix(qd) + dK.jacobian(qd) * sp.Matrix(qdd)
    tau -= sp.Matrix([sp.diff(K, qi) for qi in q])
    h = tau.subs({x: 0 for x in qdd})
    dM = [M.diff(qi) for qi in q]
    C = sp.Matrix(n, n, lambda k, j: sum(
        sp.Rational(1, 2) * (dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * qd[i] for i in range(n)))
    return M, C, g, h


def lam(args, expr):
    return sp.lambdify(args, expr, modules="numpy", cse=True)


# ------------------------------------------------------------------------------------------------
# Planar n-link arm
# ------------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def planar_model(n: int):
    q = sp.symbols(f"q1:{n + 1}", real=True)
    qd = sp.symbols(f"qd1:{n + 1}", real=True)
    qdd = sp.symbols(f"qdd1:{n + 1}", real=True)
    ls = sp.symbols(f"l1:{n + 1}", positive=True)
    ms = sp.symbols(f"m1:{n + 1}", positive=True)
    lcs = sp.symbols(f"lc1:{n + 1}", real=True)
    Is = sp.symbols(f"I1:{n + 1}", nonnegative=True)
    g, s = sp.symbols("g s", real=True)
    phi = [sum(q[: k + 1]) for k in range(n)]  # absolute angles (relative joint angles summed)

    def point(k, dist):
        x = sum(ls[j] * sp.cos(phi[j]) for j in range(k)) + dist * sp.cos(phi[k])
        y = sum(ls[j] * sp.sin(phi[j]) for j in range(k)) + dist * sp.sin(phi[k])
        return sp.Matrix([x, y])

    K = 0
    P = 0
    for k in range(n):
        pc = point(k, lcs[k])
        vc = pc.jacobian(q) * sp.Matrix(qd)
        phid = sum(qd[: k + 1])
        K += sp.Rational(1, 2) * ms[k] * (vc.T * vc)[0] + sp.Rational(1, 2) * Is[k] * phid**2
        P += ms[k] * g * pc[1]
    M, C, G, h = lagrange(K, P, q, qd, qdd)
    params = (ls, ms, lcs, Is, g)
    args = (q, qd, params)
    pts = [point(k, s) for k in range(n)]
    return {
        "M": lam((q, params), M),
        "C": lam(args, C),
        "g": lam((q, params), G),
        "h": lam(args, h),
        "K": lam(args, K),
        "P": lam((q, params), P),
        "point": [lam((q, ls, s), p) for p in pts],
        "jac": [lam((q, ls, s), p.jacobian(q)) for p in pts],
    }


def random_planar(rng, n):
    lengths = rng.uniform(0.3, 1.5, n)
    masses = rng.uniform(0.2, 3.0, n)
    inertias = rng.uniform(0.005, 0.3, n)
    com = lengths * rng.uniform(0.1, 0.9, n)
    return lengths, masses, inertias, com


def test_planar_arms_match_symbolic_euler_lagrange():
    rng = np.random.default_rng(RNG_SEED)
    for n in range(1, 5):
        model = planar_model(n)
        for _ in range(3):
            lengths, masses, inertias, com = random_planar(rng, n)
            gravity = float(rng.uniform(5.0, 12.0))
            arm = netrobots.PlanarArm(lengths, masses, inertias, com=com, gravity=gravity)
            params = (tuple(lengths), tuple(masses), tuple(com), tuple(inertias), gravity)
            theta = arm.params()
            p_ref = None
            for _ in range(5):
                q = rng.uniform(-np.pi, np.pi, n)
                qd, v = rng.uniform(-2.0, 2.0, (2, n))
                a = rng.uniform(-5.0, 5.0, n)
                M = np.atleast_2d(np.array(model["M"](q, params), dtype=float))
                C = np.atleast_2d(np.array(model["C"](q, qd, params), dtype=float))
                g = np.array(model["g"](q, params), dtype=float).reshape(n)
                h = np.array(model["h"](q, qd, params), dtype=float).reshape(n)
                tag = f"planar n={n}"
                assert_close(arm.mass_matrix(q), M, f"{tag} M")
                assert_close(arm.coriolis(q, qd) @ qd, h, f"{tag} C qd")
                assert_close(arm.coriolis(q, qd), C, f"{tag} C (Christoffel)")
                assert_close(arm.gravity(q), g, f"{tag} g")
                assert_close(arm.regressor(q, qd, v, a) @ theta, M @ a + C @ v + g, f"{tag} Y Theta")
                kin, pot = arm.energy(q, qd)
                assert_close(kin, model["K"](q, qd, params), f"{tag} kinetic energy")
                # Potential energies agree up to their reference: compare differences.
                pot_ref = float(model["P"](q, params))
                if p_ref is not None:
                    assert_close(pot - p_ref[0], pot_ref - p_ref[1], f"{tag} potential")
                p_ref = (pot, pot_ref)
                for k in range(n):
                    for dist in (0.0, 0.4 * lengths[k], lengths[k]):
                        want = np.array(model["point"][k](q, tuple(lengths), dist), float).ravel()
                        assert_close(arm.fk(q, link=k, at=dist), want, f"{tag} point {k}")
                        jw = np.array(model["jac"][k](q, tuple(lengths), dist), float)
                        assert_close(arm.jacobian(q, link=k, at=dist), jw, f"{tag} J {k}")
                tip = np.array(model["point"][n - 1](q, tuple(lengths), lengths[-1]), float)
                assert_close(arm.fk(q), tip.ravel(), f"{tag} tip")


# ------------------------------------------------------------------------------------------------
# The PHANToM Omni
# ------------------------------------------------------------------------------------------------
def _rot_y_b2(t):
    """e^{w1^ t} with w1 = [0, -1, 0], as printed in (B.2)."""
    c, s = sp.cos(t), sp.sin(t)
    return sp.Matrix([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def _rot_x_b2(t):
    """e^{w2^ t} = e^{w3^ t} with w2 = w3 = [-1, 0, 0] ((B.2), ERRATA 15)."""
    c, s = sp.cos(t), sp.sin(t)
    return sp.Matrix([[1, 0, 0], [0, c, s], [0, -s, c]])


@functools.lru_cache(maxsize=None)
def omni_model():
    q = sp.symbols("q1:4", real=True)
    qd = sp.symbols("qd1:4", real=True)
    qdd = sp.symbols("qdd1:4", real=True)
    l1, l2, lc2, lc3, m2, m3, g, s = sp.symbols("l1 l2 lc2 lc3 m2 m3 g s", real=True)
    inert = [sp.symbols(f"I{i}x I{i}y I{i}z", real=True) for i in (1, 2, 3)]
    # Home configuration (B.1), g_st(0) = I: tip at the origin, shoulder (where joint 1's
    # vertical axis meets joint 2's) at (0, l2, -l1), upper arm along +z, forearm along -y.
    shoulder = sp.Matrix([0, l2, -l1])
    R1 = _rot_y_b2(q[0])
    R2 = R1 * _rot_x_b2(q[1])
    R3 = R2 * _rot_x_b2(q[2])
    elbow = shoulder + R2 * sp.Matrix([0, 0, l1])
    upper = shoulder + R2 * sp.Matrix([0, 0, s])
    fore = elbow + R3 * sp.Matrix([0, -s, 0])
    pc = {2: shoulder + R2 * sp.Matrix([0, 0, lc2]), 3: elbow + R3 * sp.Matrix([0, -lc3, 0])}
    mass = {2: m2, 3: m3}

    def ddt(expr):
        return sp.Matrix(expr).jacobian(q) * sp.Matrix(qd)

    K = 0
    for i, R in ((1, R1), (2, R2), (3, R3)):
        Rd = sp.Matrix(3, 3, lambda r, c: ddt(sp.Matrix([R[r, c]]))[0])
        W = R.T * Rd
        w = sp.Matrix([W[2, 1], W[0, 2], W[1, 0]])  # body angular velocity
        K += sp.Rational(1, 2) * sum(inert[i - 1][k] * w[k] ** 2 for k in range(3))
        if i in pc:
            vc = ddt(pc[i])
            K += sp.Rational(1, 2) * mass[i] * (vc.T * vc)[0]
    P = g * (m2 * pc[2][1] + m3 * pc[3][1])
    M, C, G, h = lagrange(K, P, q, qd, qdd)
    params = (l1, l2, lc2, lc3, m2, m3, g, *inert[0], *inert[1], *inert[2])
    args = (q, qd, params)
    return {
        "M": lam((q, params), M),
        "C": lam(args, C),
        "g": lam((q, params), G),
        "h": lam(args, h),
        "K": lam(args, K),
        "P": lam((q, params), P),
        "points": [lam((q, params, s), shoulder + sp.Matrix([0, s, 0])),
                   lam((q, params, s), upper), lam((q, params, s), fore)],
        "jacs": [lam((q, params, s), sp.zeros(3, 3)),
                 lam((q, params, s), upper.jacobian(q)), lam((q, params, s), fore.jacobian(q))],
    }


def random_omni(rng):
    kw = dict(
        l1=float(rng.uniform(0.08, 0.2)),
        l2=float(rng.uniform(0.08, 0.2)),
        m2=float(rng.uniform(20.0, 150.0)),
        m3=float(rng.uniform(20.0, 150.0)),
        com2=float(rng.uniform(-0.08, 0.15)),
        com3=float(rng.uniform(0.02, 0.15)),
        inertia1=rng.uniform(0.05, 0.8, 3),
        inertia2=rng.uniform(0.05, 0.8, 3),
        inertia3=rng.uniform(0.05, 0.8, 3),
        gravity=float(rng.uniform(5.0, 12.0)),
    )
    sym = (kw["l1"], kw["l2"], kw["com2"], kw["com3"], kw["m2"], kw["m3"], kw["gravity"],
           *kw["inertia1"], *kw["inertia2"], *kw["inertia3"])
    return kw, tuple(float(x) for x in sym)


def test_omni_matches_symbolic_euler_lagrange():
    rng = np.random.default_rng(RNG_SEED + 1)
    model = omni_model()
    for case in range(4):
        kw, params = random_omni(rng)
        omni = netrobots.Omni(**kw)
        theta = omni.params()
        assert theta.shape == (8,)
        p_ref = None
        for _ in range(6):
            q = rng.uniform(-np.pi, np.pi, 3)
            qd, v = rng.uniform(-3.0, 3.0, (2, 3))
            a = rng.uniform(-5.0, 5.0, 3)
            M = np.array(model["M"](q, params), dtype=float)
            C = np.array(model["C"](q, qd, params), dtype=float)
            g = np.array(model["g"](q, params), dtype=float).reshape(3)
            h = np.array(model["h"](q, qd, params), dtype=float).reshape(3)
            tag = f"Omni case {case}"
            assert_close(omni.mass_matrix(q), M, f"{tag} M")
            assert_close(omni.coriolis(q, qd) @ qd, h, f"{tag} C qd")
            assert_close(omni.coriolis(q, qd), C, f"{tag} C (Christoffel)")
            assert_close(omni.gravity(q), g, f"{tag} g")
            assert_close(omni.regressor(q, qd, v, a) @ theta, M @ a + C @ v + g, f"{tag} Y Theta")
            kin, pot = omni.energy(q, qd)
            assert_close(kin, model["K"](q, qd, params), f"{tag} kinetic energy")
            pot_ref = float(model["P"](q, params))
            if p_ref is not None:
                assert_close(pot - p_ref[0], pot_ref - p_ref[1], f"{tag} potential")
            p_ref = (pot, pot_ref)
            lengths = (0.0, kw["l1"], kw["l2"])
            for link in range(3):
                for dist in (0.0, 0.3 * lengths[link], lengths[link]):
                    want = np.array(model["points"][link](q, params, dist), float).ravel()
                    assert_close(omni.fk(q, link=link, at=dist), want, f"{tag} point {link}")
                    jw = np.array(model["jacs"][link](q, params, dist), float)
                    got = omni.jacobian(q, link=link, at=dist)
                    if link == 0:
                        assert np.array_equal(got, np.zeros((3, 3))), f"{tag} turret J"
                    else:
                        assert_close(got, jw, f"{tag} J {link}")
            tip = np.array(model["points"][2](q, params, kw["l2"]), float).ravel()
            assert_close(omni.fk(q), tip, f"{tag} tip")
            assert_close(omni.jacobian(q), model["jacs"][2](q, params, kw["l2"]), f"{tag} J tip")


def b21_theta(l1, l2, m2, m3, g, i1, i2, i3):
    """(B.21) as printed, mid-link, with ERRATA 17 (Theta8) and the labels of ERRATA 19
    (the print's I_iy, I_iz are the body-frame Iz, Iy of inertia_i = [Ix, Iy, Iz])."""
    i1z = i1[1]
    i2x, i2z, i2y = i2
    i3x, i3z, i3y = i3
    return np.array([
        0.5 * m3 * l1**2 + m2 * l1**2 / 8 + 0.5 * i2z - 0.5 * i2y,
        -m3 * l2**2 / 8 - 0.5 * i3y + 0.5 * i3z,
        0.5 * m3 * l1 * l2,
        m2 * l1**2 / 8 + m3 * l2**2 / 8 + 0.5 * m3 * l1**2 + 0.5 * (i2z + i3y + i2y + i3z) + i1z,
        0.25 * m3 * l2**2 + m3 * l1**2 + 0.25 * m2 * l1**2 + i2x + i3x,
        0.25 * m3 * l2**2 + i3x,
        0.5 * m3 * g * l2,
        g * l1 * (m3 + 0.5 * m2),  # printed: 1/2 m3 g l1 + 1/2 m2 g l1 (ERRATA 17)
    ])


def b22_b24_regressor(q, qd, v, a):
    """(B.22)-(B.24) as printed, lines 2+3 of Y1 added and line 5 joined to line 4 (ERRATA 18)."""
    s3, c3 = np.sin(q[2]), np.cos(q[2])
    s22, c22 = np.sin(2 * q[1]), np.cos(2 * q[1])
    s2223, c2223 = np.sin(2 * q[1] + 2 * q[2]), np.cos(2 * q[1] + 2 * q[2])
    s223, c223 = np.sin(2 * q[1] + q[2]), np.cos(2 * q[1] + q[2])
    s23, c2 = np.sin(q[1] + q[2]), np.cos(q[1])
    t1, t2, t3 = qd
    v1, v2, v3 = v
    a1, a2, a3 = a
    y1 = [
        a1 * c22 - v2 * s22 * t1 - v1 * s22 * t2,
        -v3 * s2223 * t1 - v1 * s2223 * t2 - v1 * s2223 * t3 + a1 * c2223 - v2 * s2223 * t1,
        a1 * (s223 + s3) + (0.5 * v3 * c3 + v2 * c223 + 0.5 * v3 * c223) * t1 + v1 * c223 * t2
        + (0.5 * v1 * c3 + 0.5 * v1 * c223) * t3,
        a1, 0, 0, 0, 0,
    ]
    y2 = [v1 * s22 * t1, v1 * s2223 * t1,
          2 * a2 * s3 + a3 * s3 - v1 * c223 * t1 + v3 * c3 * t2 + (v3 * c3 + c3 * v2) * t3,
          0, a2, a3, s23, c2]
    y3 = [0, v1 * s2223 * t1,
          a2 * s3 - (0.5 * v1 * c223 + 0.5 * v1 * c3) * t1 - c3 * v2 * t2,
          0, 0, a2 + a3, s23, 0]
    return np.array([y1, y2, y3], dtype=float)


def test_omni_mid_link_theta_and_regressor_are_the_print_corrected():
    rng = np.random.default_rng(RNG_SEED + 2)
    for _ in range(4):
        kw, _ = random_omni(rng)
        kw["com2"], kw["com3"] = kw["l1"] / 2, kw["l2"] / 2
        omni = netrobots.Omni(**kw)
        want = b21_theta(kw["l1"], kw["l2"], kw["m2"], kw["m3"], kw["gravity"],
                         kw["inertia1"], kw["inertia2"], kw["inertia3"])
        assert_close(omni.params(), want, "Theta vs (B.21)")
        for _ in range(5):
            q = rng.uniform(-np.pi, np.pi, 3)
            qd, v = rng.uniform(-3.0, 3.0, (2, 3))
            a = rng.uniform(-5.0, 5.0, 3)
            assert_close(omni.regressor(q, qd, v, a), b22_b24_regressor(q, qd, v, a),
                         "Y vs (B.22)-(B.24)")


def test_default_omni_has_the_gravity_numbers_of_5_39():
    theta = netrobots.Omni().params()
    assert_close(theta[6:], [70.0, 85.0], "default Theta7, Theta8 (mN m)")
