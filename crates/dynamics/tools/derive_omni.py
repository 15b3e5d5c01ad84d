#!/usr/bin/env python3
"""Symbolic derivation of the PHANToM Omni model of Appendix B, and the Rust code generated from it.

Re-derives the three-actuated-joint Omni from its kinematics instead of transcribing the printed
(B.19)-(B.24), which carry misprints (../../../../shared/ERRATA.md items 14-19):

1. Kinematics (B.1)-(B.5): product of exponentials with the twists of (B.1)-(B.3) and the
   exponential of (B.4) with its bracket corrected (ERRATA 14), g_st(0) = I. Checks the rotations
   (B.2), the exponentials (B.6)-(B.8) with ERRATA 15 applied, R(theta) of (B.9), the tip p(theta)
   against the corrected (B.10) (ERRATA 16) and its Jacobian against the printed (B.11)-(B.12).
2. Link frames: the product of exponentials applied to each link's centre-of-mass frame at home.
   Link 1 (the turret) has its centre of mass on the joint-1 axis; link 2 (the upper arm, length
   l1, along +z at home) has its centre of mass at distance lc2 from joint 2 along the arm; link 3
   (the forearm, length l2, along -y at home) at distance lc3 from joint 3. Body velocities
   v^b = R^T p', w^b = (R^T R')^vee (B.15); kinetic energy (B.16) with the inertia tensors
   diagonal in the body frames, whose axes coincide with the spatial axes of (B.1) at home;
   potential energy (B.17) with gravity along -y (joint 1's axis w1 = [0, -1, 0] is vertical:
   the upper arm is horizontal and the forearm hangs down at home).
   Mid-link centres of mass are lc2 = l1/2, lc3 = l2/2 (Appendix B's assumption); the offsets
   d1 = d2 are massless and drop out. A side check shows why link 2's centre of mass must lie in
   the plane x = 0 (ERRATA 20): an offset e along the joint-2 axis couples joints 1 and 2.
3. Euler-Lagrange (B.13)-(B.14): M = Hessian of K in theta', C in the Christoffel form, G = dP/dtheta.
4. Linear parametrisation (B.20): the kinetic and potential energies are linear in the standard
   parameters pi = [I1y, I2x, I2y, I2z, I3x, I3y, I3z, m2 lc2^2, m3, m3 lc3, m3 lc3^2,
   g m2 lc2, g m3, g m3 lc3]. Theta = B pi is the generalised (B.21) (with ERRATA 17 and 19),
   Y_Theta = Y_pi S for a right inverse S of B, and Y_Theta B == Y_pi is verified symbolically,
   which proves Y(q, q', v, a) Theta = M a + C v + G for every parameter value.
5. Trigonometric polynomials are put into a canonical Fourier form (sums of cos and sin of
   integer combinations of theta2, theta3), i.e. the shorthand of (B.12): c22 = cos 2theta2,
   s22_3 = sin(2theta2 + theta3), c22_23 = cos(2theta2 + 2theta3), ...
6. The printed (B.19) entries (with the label swap of ERRATA 19) and (B.21)-(B.24) (read as
   ERRATA 18 says) are compared with the derivation and every difference is reported.

Usage (from crates/dynamics):
    python3 tools/derive_omni.py            # derive, check, print the generated Rust block
    python3 tools/derive_omni.py --write    # ... and replace the block in src/omni.rs
    python3 tools/derive_omni.py --check    # exit 1 if src/omni.rs holds a different block

Needs sympy (tested with 1.14). Runs in about 20 s.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import sympy as sp

# ----------------------------------------------------------------------------------------------
# Symbols
# ----------------------------------------------------------------------------------------------
t1, t2, t3 = sp.symbols("theta1 theta2 theta3", real=True)
TH = sp.Matrix([t1, t2, t3])
qd = sp.Matrix(sp.symbols("qd1 qd2 qd3", real=True))
vv = sp.Matrix(sp.symbols("v1 v2 v3", real=True))
aa = sp.Matrix(sp.symbols("a1 a2 a3", real=True))
l1, l2, d1, g = sp.symbols("l1 l2 d1 g", positive=True)
d2 = d1  # Appendix B: the two offsets have the same length
lc2, lc3 = sp.symbols("lc2 lc3", real=True)
m2, m3 = sp.symbols("m2 m3", positive=True)
I1x, I1y, I1z, I2x, I2y, I2z, I3x, I3y, I3z = sp.symbols(
    "I1x I1y I1z I2x I2y I2z I3x I3y I3z", nonnegative=True
)
# Standard parameters (step 4): second moments and gravity first moments as independent symbols.
k2, h3, k3, gh2, gm3, gh3 = sp.symbols("k2 h3 k3 gh2 gm3 gh3", real=True)
PI = [I1y, I2x, I2y, I2z, I3x, I3y, I3z, k2, m3, h3, k3, gh2, gm3, gh3]
THETA = sp.symbols("th0:8", real=True)  # Theta_1..Theta_8 of (B.21), 0-based in the code

s1, c1 = sp.sin(t1), sp.cos(t1)
s2, c2 = sp.sin(t2), sp.cos(t2)
s3, c3 = sp.sin(t3), sp.cos(t3)
s23, c23 = sp.sin(t2 + t3), sp.cos(t2 + t3)


def check(cond: bool, what: str) -> None:
    if not cond:
        raise SystemExit(f"derive_omni: check failed: {what}")


def is_zero(expr) -> bool:
    expr = sp.Matrix(expr) if isinstance(expr, (list, sp.MatrixBase)) else expr
    if isinstance(expr, sp.MatrixBase):
        return all(is_zero(e) for e in expr)
    return sp.simplify(sp.expand_trig(sp.expand(expr))) == 0


# ----------------------------------------------------------------------------------------------
# 1. Kinematics (B.1)-(B.12)
# ----------------------------------------------------------------------------------------------
def hat(w):
    return sp.Matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def vee(W):
    return sp.Matrix([W[2, 1], W[0, 2], W[1, 0]])


def rot(w, th):
    """Rodrigues' formula e^{w^ th} for a unit w (Murray-Li-Sastry (2.14))."""
    W = hat(w)
    return sp.eye(3) + W * sp.sin(th) + W * W * (1 - sp.cos(th))


def twist_exp(w, q, th):
    """e^{xi^ th} of (B.4) with ERRATA 14: [R, (I - R)(w x v) + w w^T v th; 0, 1], v = -w x q."""
    v = -w.cross(q)
    R = rot(w, th)
    p = (sp.eye(3) - R) * w.cross(v) + w * (w.T * v)[0] * th
    return sp.Matrix(sp.BlockMatrix([[R, p], [sp.zeros(1, 3), sp.ones(1, 1)]]))


# (B.1)
W1, W2, W3 = sp.Matrix([0, -1, 0]), sp.Matrix([-1, 0, 0]), sp.Matrix([-1, 0, 0])
Q1, Q2, Q3 = sp.Matrix([0, 0, -l1]), sp.Matrix([-d1, l2, -l1]), sp.Matrix([d2 - d1, l2, 0])
E1, E2, E3 = twist_exp(W1, Q1, t1), twist_exp(W2, Q2, t2), twist_exp(W3, Q3, t3)

# (B.2)
check(is_zero(rot(W1, t1) - sp.Matrix([[c1, 0, -s1], [0, 1, 0], [s1, 0, c1]])), "(B.2) joint 1")
check(is_zero(rot(W3, t3) - sp.Matrix([[1, 0, 0], [0, c3, s3], [0, -s3, c3]])), "(B.2) joint 3")
# (B.6)-(B.8), ERRATA 15: (B.6) entry (2,4) is 0, (B.8) entry (2,3) is sin theta3.
B6 = sp.Matrix([[c1, 0, -s1, -l1 * s1], [0, 1, 0, 0], [s1, 0, c1, l1 * c1 - l1], [0, 0, 0, 1]])
B7 = sp.Matrix([[1, 0, 0, 0], [0, c2, s2, l1 * s2 - l2 * c2 + l2],
                [0, -s2, c2, l1 * c2 + l2 * s2 - l1], [0, 0, 0, 1]])
B8 = sp.Matrix([[1, 0, 0, 0], [0, c3, s3, -l2 * c3 + l2], [0, -s3, c3, l2 * s3], [0, 0, 0, 1]])
check(is_zero(E1 - B6), "(B.6) with ERRATA 15")
check(is_zero(E2 - B7), "(B.7)")
check(is_zero(E3 - B8), "(B.8) with ERRATA 15")

# (B.5) with g_st(0) = I, (B.9), (B.10) corrected (ERRATA 16)
G_ST = sp.simplify(E1 * E2 * E3)
R_TIP, P_TIP = G_ST[:3, :3], G_ST[:3, 3]
B9 = sp.Matrix([[c1, s23 * s1, -c23 * s1], [0, c23, s23], [s1, -s23 * c1, c23 * c1]])
check(is_zero(R_TIP - B9), "(B.9)")
P_B10_CORRECTED = sp.Matrix([
    -s1 * (l2 * s23 + l1 * c2),
    l2 - l2 * c23 + l1 * s2,
    c1 * (l2 * s23 + l1 * c2) - l1,  # ERRATA 16: the print has l1 sin(theta2 + theta3)
])
P_B10_PRINTED = P_B10_CORRECTED.copy()
P_B10_PRINTED[2] = c1 * (l1 * s23 + l1 * c2) - l1
check(is_zero(P_TIP - P_B10_CORRECTED), "(B.10) corrected")
check(not is_zero(P_TIP - P_B10_PRINTED), "(B.10) as printed should differ")
# (B.11)-(B.12) as printed: already the derivative of the corrected p (ERRATA 16).
J_B12 = sp.Matrix([
    [-l1 * c1 * c2 - l2 * c1 * c2 * s3 - l2 * c1 * s2 * c3,
     l2 * s1 * s2 * s3 + l1 * s1 * s2 - l2 * s1 * c2 * c3,
     -l2 * s1 * c2 * c3 + l2 * s1 * s2 * s3],
    [0, l2 * s2 * c3 + l2 * c2 * s3 + l1 * c2, l2 * c2 * s3 + l2 * s2 * c3],
    [-l2 * s1 * s2 * c3 - l1 * s1 * c2 - l2 * s1 * c2 * s3,
     l2 * c1 * c2 * c3 - l2 * c1 * s2 * s3 - l1 * c1 * s2,
     l2 * c1 * c2 * c3 - l2 * s3 * c1 * s2],
])
check(is_zero(P_TIP.jacobian(TH) - J_B12), "(B.12) is the Jacobian of the corrected (B.10)")

# ----------------------------------------------------------------------------------------------
# 2. Link frames, energies (B.15)-(B.17)
# ----------------------------------------------------------------------------------------------
at1, at2 = sp.symbols("s t", real=True)  # distance along the upper arm / the forearm
SHOULDER0 = sp.Matrix([0, l2, -l1])  # joint 1 and joint 2 axes meet here (x = 0: d1 drops out)
ELBOW0 = sp.Matrix([0, l2, 0])  # on joint 3's axis, x = d2 - d1 = 0
# Points of each link at home: upper arm along +z from the shoulder, forearm along -y from the
# elbow (the tip, at the forearm's end, is the spatial origin since g_st(0) = I).
UPPER0 = SHOULDER0 + sp.Matrix([0, 0, at1])
FORE0 = ELBOW0 + sp.Matrix([0, -at2, 0])


def moved(g4, p0):
    return (g4 * sp.Matrix([*p0, 1]))[:3, 0]


G1, G12, G123 = E1, E1 * E2, E1 * E2 * E3
UPPER = sp.simplify(moved(G12, UPPER0))
FORE = sp.simplify(moved(G123, FORE0))
check(is_zero(FORE.subs(at2, l2) - P_TIP), "forearm point at t = l2 is the tip")
check(is_zero(UPPER.subs(at1, l1) - FORE.subs(at2, 0)), "upper arm ends at the elbow")
check(is_zero(moved(G1, SHOULDER0) - SHOULDER0), "the shoulder is fixed")
check(is_zero(moved(G1, sp.Matrix([0, l2 + at1, -l1])) - sp.Matrix([0, l2 + at1, -l1])),
      "points on joint 1's axis are fixed")

# The structured form the Rust code implements: p = (-s1 rho, y, c1 rho - l1) with the arm-plane
# radius rho and height y of the point (see omni.rs, `ArmPlane`).
RHO_UPPER, Y_UPPER = at1 * c2, l2 + at1 * s2
RHO_FORE, Y_FORE = l1 * c2 + at2 * s23, l2 + l1 * s2 - at2 * c23
for name, pt, rho, y in (("upper arm", UPPER, RHO_UPPER, Y_UPPER),
                         ("forearm", FORE, RHO_FORE, Y_FORE)):
    check(is_zero(pt - sp.Matrix([-s1 * rho, y, c1 * rho - l1])), f"{name} arm-plane form")

# Centres of mass, rotations of the link frames (cumulative, ERRATA 19).
PC2 = UPPER.subs(at1, lc2)
PC3 = FORE.subs(at2, lc3)
R1, R2, R3 = G1[:3, :3], G12[:3, :3], G123[:3, :3]


def ddt(expr):
    """Time derivative along theta(t) with theta' = qd."""
    return sp.Matrix(expr).jacobian(TH) * qd


def body_omega(R):
    """w^b = (R^T R')^vee (B.15)."""
    Rd = sp.Matrix(3, 3, lambda i, j: (sp.Matrix([R[i, j]]).jacobian(TH) * qd)[0])
    return vee(sp.simplify(R.T * Rd))


def rot_ke(R, Ix, Iy, Iz):
    w = body_omega(R)
    return sp.Rational(1, 2) * (Ix * w[0] ** 2 + Iy * w[1] ** 2 + Iz * w[2] ** 2)


def trans_ke_standard(pc, lc, mass_sym, first, second):
    """1/2 m |pc'|^2 with m, m lc, m lc^2 replaced by the standard-parameter symbols."""
    v2 = sp.expand((ddt(pc).T * ddt(pc))[0])
    poly = sp.Poly(v2, lc)
    out = 0
    for (k,), coeff in poly.terms():
        sym = {0: mass_sym, 1: first, 2: second}[k]
        out += sp.Rational(1, 2) * sym * coeff
    return out


# Link 2's mass m2 multiplies |shoulder'|^2 = 0 and its first moment multiplies shoulder' = 0,
# so only m2 lc2^2 (k2) survives in K; link 3's m3, m3 lc3 (h3) and m3 lc3^2 (k3) all appear.
K_STD = (sp.Rational(1, 2) * I1y * qd[0] ** 2
         + rot_ke(R2, I2x, I2y, I2z) + rot_ke(R3, I3x, I3y, I3z)
         + trans_ke_standard(PC2, lc2, 0, 0, k2)
         + trans_ke_standard(PC3, lc3, m3, h3, k3))
K_STD = sp.expand(sp.simplify(K_STD))
# (B.17) with gravity along -y, referenced to the home configuration (P(0) = 0):
# P = g (m2 y_c2 + m3 y_c3), y_c linear in lc, so g m2 lc2 (gh2), g m3 (gm3), g m3 lc3 (gh3).
def _lin(expr, lc):
    e = sp.expand(expr)
    return e.subs(lc, 0), sp.expand(e - e.subs(lc, 0)) / lc


_y2_0, _y2_1 = _lin(PC2[1], lc2)
_y3_0, _y3_1 = _lin(PC3[1], lc3)
P_PHYS = g * (m2 * PC2[1] + m3 * PC3[1])
P_PHYS = sp.expand(P_PHYS - P_PHYS.subs({t1: 0, t2: 0, t3: 0}))
P_STD = g * m2 * _y2_0 + gh2 * _y2_1 + gm3 * _y3_0 + gh3 * sp.simplify(_y3_1)
P_STD = sp.expand(P_STD - P_STD.subs({t1: 0, t2: 0, t3: 0}))
check(set(P_STD.free_symbols) <= {gh2, gm3, gh3, l1, t2, t3}, f"P in standard form: {P_STD}")
check(set(K_STD.free_symbols) <= set(PI) | {l1, t2, t3, *qd},
      f"K in standard form: {K_STD.free_symbols}")

# Side check (ERRATA 20): a centre of mass of link 2 off the plane x = 0 couples joints 1 and 2.
_e = sp.Symbol("e", real=True)
_pc2e = moved(G12, SHOULDER0 + sp.Matrix([_e, 0, lc2]))
_k2e = sp.Rational(1, 2) * m2 * (ddt(_pc2e).T * ddt(_pc2e))[0]
_m12e = sp.simplify(sp.diff(_k2e, qd[0], qd[1]))
check(_m12e != 0 and sp.simplify(_m12e.subs(_e, 0)) == 0, "ERRATA 20 side check")

# ----------------------------------------------------------------------------------------------
# 3. Euler-Lagrange (B.13)-(B.14)
# ----------------------------------------------------------------------------------------------
def mass_matrix(K):
    return sp.Matrix(3, 3, lambda i, j: sp.expand(sp.diff(K, qd[i], qd[j])))


def christoffel(M):
    """C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i."""
    return sp.Matrix(3, 3, lambda k, j: sp.expand(sum(
        sp.Rational(1, 2) * (sp.diff(M[k, j], TH[i]) + sp.diff(M[k, i], TH[j])
                             - sp.diff(M[i, j], TH[k])) * qd[i] for i in range(3))))


M_STD = mass_matrix(K_STD)
C_STD = christoffel(M_STD)
G_STD = sp.Matrix([sp.diff(P_STD, th) for th in TH])
TAU_STD = sp.expand(M_STD * aa + C_STD * vv + G_STD)
Y_STD = TAU_STD.jacobian(PI)
check(is_zero(Y_STD * sp.Matrix(PI) - TAU_STD), "tau is linear in the standard parameters")
# Euler-Lagrange directly (C in any form): d/dt dK/dqd - dK/dq + dP/dq with v = qd.
_el = sp.Matrix([sp.diff(K_STD, qd[i]) for i in range(3)])
_el = _el.jacobian(TH) * qd + _el.jacobian(qd) * aa - sp.Matrix([sp.diff(K_STD, th) for th in TH])
check(is_zero(_el + G_STD - TAU_STD.subs(dict(zip(vv, qd)))), "Euler-Lagrange")

# ----------------------------------------------------------------------------------------------
# 4. The 8 base parameters: Theta = B pi, the generalised (B.21) (ERRATA 17, 19)
# ----------------------------------------------------------------------------------------------
half = sp.Rational(1, 2)
THETA_STD = [
    half * (m3 * l1**2 + k2 + I2y - I2z),  # Theta1: coefficient of cos 2theta2 in M11
    half * (I3y - I3z - k3),  # Theta2: cos(2theta2 + 2theta3) in M11
    l1 * h3,  # Theta3 = m3 l1 lc3
    I1y + half * (I2y + I2z + I3y + I3z + k2 + m3 * l1**2 + k3),  # Theta4: constant of M11
    I2x + I3x + k2 + m3 * l1**2 + k3,  # Theta5: constant of M22
    I3x + k3,  # Theta6 = M33
    gh3,  # Theta7 = g m3 lc3
    gh2 + gm3 * l1,  # Theta8 = g (m2 lc2 + m3 l1)  (ERRATA 17)
]
B = sp.Matrix(THETA_STD).jacobian(PI)
# A right inverse: one physical realisation pi = S Theta of every Theta.
S = sp.zeros(len(PI), 8)
S[PI.index(I2y), 0] = 2
S[PI.index(I3y), 1] = 2
S[PI.index(h3), 2] = 1 / l1
S[PI.index(I1y), 3] = 1
S[PI.index(I1y), 0] = -1
S[PI.index(I1y), 1] = -1
S[PI.index(I2x), 4] = 1
S[PI.index(I2x), 5] = -1
S[PI.index(I3x), 5] = 1
S[PI.index(gh3), 6] = 1
S[PI.index(gh2), 7] = 1
check(sp.simplify(B * S - sp.eye(8)) == sp.zeros(8, 8), "B S = I")
Y_THETA = sp.expand(Y_STD * S)
check(is_zero(Y_THETA * B - Y_STD), "Y_Theta B = Y_pi: Theta of (B.21) is a complete base")
THETA_COL = sp.Matrix(THETA)
M_TH = sp.expand(M_STD.subs(dict(zip(PI, S * THETA_COL))))
C_TH = sp.expand(C_STD.subs(dict(zip(PI, S * THETA_COL))))
G_TH = sp.expand(G_STD.subs(dict(zip(PI, S * THETA_COL))))
P_TH = sp.expand(P_STD.subs(dict(zip(PI, S * THETA_COL))))
check(is_zero(Y_THETA * THETA_COL - (M_TH * aa + C_TH * vv + G_TH)), "Y Theta = M a + C v + G")
check(is_zero(sp.Matrix([sp.diff(P_TH, th) for th in TH]) - G_TH), "G = dP/dtheta")

# Physical Theta (what OmniParams maps to), and the mid-link reduction to (B.21) + ERRATA 17/19.
PHYS = {k2: m2 * lc2**2, h3: m3 * lc3, k3: m3 * lc3**2, gh2: g * m2 * lc2, gm3: g * m3,
        gh3: g * m3 * lc3}
THETA_PHYS = [sp.expand(th.subs(PHYS)) for th in THETA_STD]
MID = {lc2: l1 / 2, lc3: l2 / 2}
# (B.21) as printed, its inertia labels converted (ERRATA 19: printed y, z = our z, y).
SWAP = {I1z: I1y, I2y: I2z, I2z: I2y, I3y: I3z, I3z: I3y}
B21_PRINTED = [
    half * m3 * l1**2 + m2 * l1**2 / 8 + half * I2z - half * I2y,
    -m3 * l2**2 / 8 - half * I3y + half * I3z,
    half * m3 * l1 * l2,
    m2 * l1**2 / 8 + m3 * l2**2 / 8 + half * m3 * l1**2
    + half * (I2z + I3y + I2y + I3z) + I1z,
    m3 * l2**2 / 4 + m3 * l1**2 + m2 * l1**2 / 4 + I2x + I3x,
    m3 * l2**2 / 4 + I3x,
    half * m3 * g * l2,
    half * m3 * g * l1 + half * m2 * g * l1,
]
B21_DIFF = [sp.simplify(ours.subs(MID) - pr.xreplace(SWAP))
            for ours, pr in zip(THETA_PHYS, B21_PRINTED)]
check(all(d == 0 for d in B21_DIFF[:7]), f"(B.21) entries 1-7 (mid-link): {B21_DIFF}")
check(sp.simplify(B21_DIFF[7] - half * m3 * g * l1) == 0, "(B.21) Theta8: ERRATA 17")

# ----------------------------------------------------------------------------------------------
# 5. Canonical trigonometric form and the shorthand of (B.12)
# ----------------------------------------------------------------------------------------------
z2, z3 = sp.symbols("z2 z3")


def fourier(expr):
    """Rewrites a trigonometric polynomial in theta2, theta3 as sum_k (A_k cos phi_k + B_k sin phi_k),
    phi_k integer combinations of theta2, theta3 (first non-zero multiple positive)."""
    e = sp.expand(sp.expand_trig(expr))
    e = e.subs({sp.sin(t2): (z2 - 1 / z2) / (2 * sp.I), sp.cos(t2): (z2 + 1 / z2) / 2,
                sp.sin(t3): (z3 - 1 / z3) / (2 * sp.I), sp.cos(t3): (z3 + 1 / z3) / 2})
    e = sp.expand(e)
    terms: dict[tuple[int, int], sp.Expr] = {}
    for term in sp.Add.make_args(e):
        powers = term.as_powers_dict()
        a, b = int(powers.get(z2, 0)), int(powers.get(z3, 0))
        coeff = term / (z2**a * z3**b)
        terms[(a, b)] = terms.get((a, b), 0) + coeff
    out = 0
    done = set()
    for (a, b), c in terms.items():
        if (a, b) in done:
            continue
        cm = terms.get((-a, -b), 0)
        done |= {(a, b), (-a, -b)}
        if (a, b) == (0, 0):
            out += sp.expand(c)
            continue
        if a < 0 or (a == 0 and b < 0):
            a, b, c, cm = -a, -b, cm, c
        phi = a * t2 + b * t3
        out += sp.expand(c + cm) * sp.cos(phi) + sp.expand(sp.I * (c - cm)) * sp.sin(phi)
    check(is_zero(out - expr), "Fourier rewrite")
    return out


def trig_name(f):
    """sin(2 theta2 + theta3) -> s22_3, cos(theta2 + theta3) -> c23, sin(theta3) -> s3, ..."""
    arg = f.args[0]
    a, b = int(arg.coeff(t2)), int(arg.coeff(t3))
    pre = "s" if f.func == sp.sin else "c"
    part2 = {0: "", 1: "2", 2: "22"}[a]
    part3 = {0: "", 1: "3", 2: "23"}[b]
    if a and b:
        name = f"{pre}{part2}{part3}" if (a, b) == (1, 1) else f"{pre}{part2}_{part3}"
    else:
        name = pre + (part2 or part3)
    return name


TRIG_SYMS: dict[str, sp.Symbol] = {}


def to_shorthand(expr):
    e = fourier(expr)
    rep = {}
    for f in e.atoms(sp.sin, sp.cos):
        name = trig_name(f)
        TRIG_SYMS.setdefault(name, sp.Symbol(name))
        rep[f] = TRIG_SYMS[name]
    return sp.expand(e.xreplace(rep))


M_SH = M_TH.applyfunc(to_shorthand)
C_SH = C_TH.applyfunc(to_shorthand)
G_SH = G_TH.applyfunc(to_shorthand)
P_SH = to_shorthand(P_TH)
Y_SH = Y_THETA.applyfunc(to_shorthand)

# ----------------------------------------------------------------------------------------------
# 6. Comparison with the print: (B.19) and (B.22)-(B.24)
# ----------------------------------------------------------------------------------------------
# Printed shorthand of (B.12): s22 = sin 2t2, s22_3 = sin(2t2 + t3), c22_23 = cos(2t2 + 2t3) ...
c22, s22 = sp.cos(2 * t2), sp.sin(2 * t2)
c2223, s2223 = sp.cos(2 * t2 + 2 * t3), sp.sin(2 * t2 + 2 * t3)
c223, s223 = sp.cos(2 * t2 + t3), sp.sin(2 * t2 + t3)
R8, R4 = sp.Rational(1, 8), sp.Rational(1, 4)
th1d, th2d, th3d = qd
B19 = {
    "M11": half * I2z - half * I2y * c22 + half * I3y + half * I2y - half * I3y * c2223
    + half * I2z * c22 + half * I3z * c2223 + half * I3z + I1z + R8 * m2 * l1**2
    + half * m3 * l1**2 * c22 + half * m3 * l1 * l2 * s223 + half * m3 * l1**2
    + R8 * m2 * l1**2 * c22 + R8 * m3 * l2**2 - R8 * m3 * l2**2 * c2223
    + half * m3 * l1 * l2 * s3,
    "M22": I2x + I3x + m3 * l1**2 + m3 * l1 * l2 * s3 + R4 * m3 * l2**2 + R4 * m2 * l1**2,
    "M23": I3x + R4 * m3 * l2**2 + half * m3 * l1 * l2 * s3,
    "M33": I3x + R4 * m3 * l2**2,
    "C11": (R8 * m3 * l2**2 * s2223 - half * m3 * l1**2 * s22 + 3 * R8 * m2 * l1**2 * s22
            - half * m2 * l1**2 * s22 + half * m3 * l1 * l2 * c223 - half * I2z * s22
            + half * I2y * s22 - half * I3z * s2223 + half * I3y * s2223) * th2d
    + (R8 * m3 * l2**2 * s2223 + R4 * m3 * l1 * l2 * c223 + R4 * m3 * l1 * l2 * c3
       + half * I3y * s2223 - half * I3z * s2223) * th3d,
    "C12": (R8 * m3 * l2**2 * s2223 - half * m3 * l1**2 * s22 + 3 * R8 * m2 * l1**2 * s22
            + half * m3 * l1 * l2 * c223 - half * m2 * l1**2 * s22 + half * I2y * s22
            - half * I3z * s2223 + half * I3y * s2223 - half * I2z * s22) * th1d,
    "C13": (R8 * m3 * l2**2 * s2223 + R4 * m3 * l1 * l2 * c223 + R4 * m3 * l1 * l2 * c3
            - half * I3z * s2223 + half * I3y * s2223) * th1d,
    "C22": half * m3 * l1 * l2 * c3 * th3d,
    "C23": half * m3 * l1 * l2 * c3 * th2d + half * m3 * l1 * l2 * c3 * th3d,
    "C32": -half * m3 * l1 * l2 * c3 * th2d,
    "G2": half * m3 * g * l2 * s23 + half * m3 * g * l1 * c2 + half * m2 * g * l1 * c2,
    "G3": half * m3 * g * l2 * s23,
}
B19["C21"] = -B19["C12"]
B19["C31"] = -B19["C13"]
B19["C33"] = 0
PHYS_MID = {**PHYS}
M_PHYS = M_STD.subs(PHYS).subs(MID)
C_PHYS = C_STD.subs(PHYS).subs(MID)
G_PHYS = G_STD.subs(PHYS).subs(MID)
B19_REPORT = []
for key, printed in B19.items():
    kind, i, j = key[0], int(key[1]) - 1, int(key[2]) - 1 if len(key) > 2 else 0
    ours = {"M": M_PHYS, "C": C_PHYS}[kind][i, j] if kind != "G" else G_PHYS[i]
    diff = sp.simplify(sp.expand_trig(ours - sp.sympify(printed).xreplace(SWAP)))
    B19_REPORT.append((key, diff))
for key, diff in B19_REPORT:
    if key == "G2":
        check(sp.simplify(diff - half * m3 * g * l1 * c2) == 0, "(B.19) G2: ERRATA 17")
    else:
        check(diff == 0, f"(B.19) {key}: {diff}")

# (B.22)-(B.24), read as ERRATA 18 says (lines 2 and 3 of Y1 add; line 5 continues line 4).
Y1 = [
    aa[0] * c22 - vv[1] * s22 * th1d - vv[0] * s22 * th2d,
    (-vv[2] * s2223 * th1d - vv[0] * s2223 * th2d - vv[0] * s2223 * th3d)
    + (aa[0] * c2223 - vv[1] * s2223 * th1d),
    aa[0] * (s223 + s3) + (half * vv[2] * c3 + vv[1] * c223 + half * vv[2] * c223) * th1d
    + vv[0] * c223 * th2d + (half * vv[0] * c3 + half * vv[0] * c223) * th3d,
    aa[0], 0, 0, 0, 0,
]
Y2 = [vv[0] * s22 * th1d, vv[0] * s2223 * th1d,
      2 * aa[1] * s3 + aa[2] * s3 - vv[0] * c223 * th1d + vv[2] * c3 * th2d
      + (vv[2] * c3 + c3 * vv[1]) * th3d,
      0, aa[1], aa[2], s23, c2]
Y3 = [0, vv[0] * s2223 * th1d,
      aa[1] * s3 - (half * vv[0] * c223 + half * vv[0] * c3) * th1d - c3 * vv[1] * th2d,
      0, 0, aa[1] + aa[2], s23, 0]
Y_PRINTED = sp.Matrix([Y1, Y2, Y3])
check(is_zero(Y_PRINTED - Y_THETA), "(B.22)-(B.24) read per ERRATA 18 equal the derived Y")

# ----------------------------------------------------------------------------------------------
# 7. Rust code generation
# ----------------------------------------------------------------------------------------------
def rs_num(r: sp.Rational) -> str:
    r = sp.Rational(r)
    if r.q == 1:
        return f"{int(r.p)}.0"
    return f"{float(r)!r}" if len(repr(float(r))) < 8 else f"({int(r.p)}.0 / {int(r.q)}.0)"


RS_NAMES = {**{f"th{i}": f"th[{i}]" for i in range(8)},
            **{f"qd{i + 1}": f"qd[{i}]" for i in range(3)},
            **{f"v{i + 1}": f"v[{i}]" for i in range(3)},
            **{f"a{i + 1}": f"a[{i}]" for i in range(3)}}


def rs_mono(m) -> str:
    parts = []
    for f, p in sorted(m.as_powers_dict().items(), key=lambda kv: str(kv[0])):
        name = str(f)
        name = RS_NAMES.get(name, f"t.{name}" if name in TRIG_SYMS else name)
        parts += [name] * int(p)
    return " * ".join(parts)


def rs_sum(expr) -> str:
    """A sum of rational-coefficient monomials as Rust; an outer factor per trig symbol."""
    expr = sp.expand(expr)
    if expr == 0:
        return "0.0"
    out = []
    for term in sorted(sp.Add.make_args(expr), key=sp.default_sort_key):
        coeff, mono = term.as_coeff_Mul()
        body = rs_mono(mono) if mono != 1 else ""
        c = sp.Rational(coeff)
        sign = "-" if c < 0 else "+"
        c = abs(c)
        if body == "":
            txt = rs_num(c)
        elif c == 1:
            txt = body
        else:
            txt = f"{rs_num(c)} * {body}"
        out.append((sign, txt))
    s = ("-" if out[0][0] == "-" else "") + out[0][1]
    for sign, txt in out[1:]:
        s += f" {sign} {txt}"
    return s


def rs_grouped(expr, keys) -> str:
    """Groups by the symbols `keys` (Theta entries or trig symbols): k1 * (..) + k2 * (..)."""
    expr = sp.expand(expr)
    if expr == 0:
        return "0.0"
    groups = sp.collect(expr, keys, evaluate=False)
    pieces = []
    for key in sorted(groups, key=sp.default_sort_key):
        inner = rs_sum(groups[key])
        if key == 1:
            pieces.append(inner)
            continue
        kname = rs_mono(key)
        if inner == "1.0":
            pieces.append(kname)
        elif inner == "-1.0":
            pieces.append(f"-{kname}")
        elif len(sp.Add.make_args(groups[key])) == 1:
            pieces.append(f"{inner} * {kname}")
        else:
            pieces.append(f"({inner}) * {kname}")
    s = pieces[0]
    for p in pieces[1:]:
        s += f" - {p[1:]}" if p.startswith("-") else f" + {p}"
    return s


def gen_rust() -> str:
    th_keys = list(THETA)
    trig_keys = [TRIG_SYMS[k] for k in sorted(TRIG_SYMS)]
    L = []
    w = L.append
    w("// BEGIN GENERATED by tools/derive_omni.py -- do not edit by hand; re-run the script.")
    w("//")
    w("// Shorthand of (B.12): s3 = sin θ3, s23 = sin(θ2 + θ3), s22 = sin 2θ2,")
    w("// s22_3 = sin(2θ2 + θ3), s22_23 = sin(2θ2 + 2θ3); c… the cosines. th[k] = Θ_{k+1} of (B.21).")
    w("#[rustfmt::skip]")
    w("mod generated {")
    w("/// The sines and cosines the Omni's dynamics need (shorthand of (B.12)).")
    w("#[derive(Debug, Clone, Copy)]")
    w("pub(super) struct Trig {")
    for k in sorted(TRIG_SYMS):
        w(f"    pub(super) {k}: f64,")
    w("}")
    w("")
    w("impl Trig {")
    w("    #[inline]")
    w("    pub(super) fn new(q: &[f64]) -> Self {")
    w("        let (s2, c2) = q[1].sin_cos();")
    w("        let (s3, c3) = q[2].sin_cos();")
    w("        let (s23, c23) = (q[1] + q[2]).sin_cos();")
    w("        let (s22, c22) = (2.0 * q[1]).sin_cos();")
    w("        let (s22_3, c22_3) = (2.0 * q[1] + q[2]).sin_cos();")
    w("        let (s22_23, c22_23) = (2.0 * (q[1] + q[2])).sin_cos();")
    fields = ", ".join(sorted(TRIG_SYMS))
    w(f"        Self {{ {fields} }}")
    w("    }")
    w("}")
    w("")
    w("/// M(θ) of (B.19) in terms of Θ (ERRATA 19: M12 = M13 = 0).")
    w("#[inline]")
    w("pub(super) fn mass_entries(th: &[f64; 8], t: &Trig) -> [[f64; 3]; 3] {")
    for i in range(3):
        for j in range(i, 3):
            w(f"    let m{i + 1}{j + 1} = {rs_grouped(M_SH[i, j], th_keys)};")
    w("    [[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]]")
    w("}")
    w("")
    w("/// C(θ, θ̇) of (B.19), Christoffel form C_kj = Σ_i ½(∂M_kj/∂θ_i + ∂M_ki/∂θ_j − ∂M_ij/∂θ_k) θ̇_i.")
    w("#[inline]")
    w("pub(super) fn coriolis_entries(th: &[f64; 8], t: &Trig, qd: &[f64]) -> [[f64; 3]; 3] {")
    for i in range(3):
        for j in range(3):
            w(f"    let c{i + 1}{j + 1} = {rs_grouped(C_SH[i, j], th_keys)};")
    w("    [[c11, c12, c13], [c21, c22, c23], [c31, c32, c33]]")
    w("}")
    w("")
    w("/// G(θ) = ∂P/∂θ of (B.19) with ERRATA 17 (Θ8 carries all of link 3's mass at l1).")
    w("#[inline]")
    w("pub(super) fn gravity_entries(th: &[f64; 8], t: &Trig) -> [f64; 3] {")
    w(f"    [{', '.join(rs_grouped(G_SH[i], th_keys) for i in range(3))}]")
    w("}")
    w("")
    w("/// Potential energy (B.17), gravity along −y, zero at the home configuration θ = 0.")
    w("#[inline]")
    w("pub(super) fn potential_entries(th: &[f64; 8], t: &Trig) -> f64 {")
    w(f"    {rs_grouped(P_SH, th_keys)}")
    w("}")
    w("")
    w("/// Regressor rows (B.22)–(B.24) (read as ERRATA 18 says): Y[i][k] multiplies Θ_{k+1}.")
    w("#[inline]")
    w("pub(super) fn regressor_entries(t: &Trig, qd: &[f64], v: &[f64], a: &[f64]) -> [[f64; 8]; 3] {")
    for i in range(3):
        w(f"    let y{i + 1} = [")
        for k in range(8):
            w(f"        {rs_grouped(Y_SH[i, k], trig_keys)},")
        w("    ];")
    w("    [y1, y2, y3]")
    w("}")
    w("}")
    w("// END GENERATED")
    return "\n".join(L) + "\n"


def report() -> str:
    lines = ["Derived closed forms (Theta_k = th[k-1]):"]
    for i in range(3):
        for j in range(i, 3):
            lines.append(f"  M{i + 1}{j + 1} = {M_SH[i, j]}")
    for i in range(3):
        lines.append(f"  G{i + 1} = {G_SH[i]}")
    lines.append(f"  P = {P_SH}")
    lines.append("Theta (physical, general centres of mass):")
    for k, th in enumerate(THETA_PHYS):
        lines.append(f"  Theta{k + 1} = {th}")
    lines.append("Departures from the print (mid-link, labels of ERRATA 19):")
    for key, diff in B19_REPORT:
        if diff != 0:
            lines.append(f"  (B.19) {key}: derived - printed = {diff}")
    for k, d in enumerate(B21_DIFF):
        if d != 0:
            lines.append(f"  (B.21) Theta{k + 1}: derived - printed = {d}")
    lines.append("  (B.10) third entry: l2 sin(theta2+theta3) where l1 is printed (ERRATA 16)")
    return "\n".join(lines)


BEGIN, END = "// BEGIN GENERATED", "// END GENERATED"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="rewrite the block in src/omni.rs")
    ap.add_argument("--check", action="store_true", help="fail if src/omni.rs is out of date")
    args = ap.parse_args()
    code = gen_rust()
    target = pathlib.Path(__file__).resolve().parent.parent / "src" / "omni.rs"
    if args.write or args.check:
        src = target.read_text()
        i, j = src.find(BEGIN), src.find(END)
        if i < 0 or j < 0:
            print(f"{target}: no generated block", file=sys.stderr)
            return 1
        j = src.index("\n", j) + 1
        new = src[:i] + code + src[j:]
        if args.check:
            if new != src:
                print(f"{target}: generated block is out of date", file=sys.stderr)
                return 1
            print("omni.rs is up to date")
            return 0
        target.write_text(new)
        print(f"wrote the generated block of {target}")
        return 0
    print(report())
    print()
    print(code)
    return 0


if __name__ == "__main__":
    sys.exit(main())
