"""A SymPy derivation of the Gepetto-style five-bar (tests/data/robots/gepetto_fivebar),
checked term by term by ``pkm-xval check --robot ... --terms derive.py:terms``.

The robot (robot.urdf): motors mot1 at A1 = (-0.1, 0) and mot2 at A2 = (0.1, 0) m
(axes z), proximal links 0.15 m, distal links 0.2 m, the right chain's zero turned by
3 pi / 4; the loop closes where the two distal tips meet (robot.yaml: a 6D closure, of
which the in-plane position and the rotation about z are independent).

Derivation: absolute link angles t1 = q1, t2 = q1 + p1, t3 = 3 pi/4 + q2, t4 = t3 + p2
(p: the passive joints); the closure Phi(q, p) = tip_left - tip_right = 0 gives
p' = -Phi_p^-1 Phi_q q' (implicit differentiation, sympy's jacobian), so every centre
of mass c_i(q, p) has J_C = dc/dq + dc/dp (-Phi_p^-1 Phi_q) and every link the angular
rate J_w. M_red = sum_i m_i J_Ci^T J_Ci + I_i J_wi^T J_wi (kinetic energy; m_i and I_i as the
URDF states them), and with the
motors as coordinates M_CI = M_red.

``terms_with_error`` is the same derivation with one slip (the centre of mass of link4
at the end of the link instead of its middle): the check names J_C_link4 as the lowest
differing term, M_red and M_CI as differing after it.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

A1, A2, L1, L2 = (-0.1, 0.0), (0.1, 0.0), 0.15, 0.2
MASS = {"link1": 0.3, "link2": 0.25, "link3": 0.3, "link4": 0.25}
LENGTH = {"link1": L1, "link2": L2, "link3": L1, "link4": L2}
IZZ = {"link1": 0.0005625, "link2": 0.000833333, "link3": 0.0005625, "link4": 0.000833333}  # kg m^2, robot.urdf
HOME_P = (0.5376, -0.3239)  # passive joints near the assembled home (pkm-xval describe): the branch


def _model(com4: float = 0.5):
    q1, q2, p1, p2 = sp.symbols("q1 q2 p1 p2")
    t = {"link1": q1, "link2": q1 + p1, "link3": 3 * sp.pi / 4 + q2, "link4": 3 * sp.pi / 4 + q2 + p2}

    def e(a):
        return sp.Matrix([sp.cos(a), sp.sin(a)])

    base = {"link1": sp.Matrix(A1), "link3": sp.Matrix(A2)}
    base["link2"] = base["link1"] + L1 * e(t["link1"])
    base["link4"] = base["link3"] + L1 * e(t["link3"])
    frac = {"link1": 0.5, "link2": 0.5, "link3": 0.5, "link4": com4}
    com = {k: base[k] + frac[k] * LENGTH[k] * e(t[k]) for k in t}
    phi = (base["link2"] + L2 * e(t["link2"])) - (base["link4"] + L2 * e(t["link4"]))
    q, p = sp.Matrix([q1, q2]), sp.Matrix([p1, p2])
    f = {
        "phi": sp.lambdify((q1, q2, p1, p2), phi, "numpy"),
        "phi_q": sp.lambdify((q1, q2, p1, p2), phi.jacobian(q), "numpy"),
        "phi_p": sp.lambdify((q1, q2, p1, p2), phi.jacobian(p), "numpy"),
    }
    for k, c in com.items():
        f[f"c_q_{k}"] = sp.lambdify((q1, q2, p1, p2), c.jacobian(q), "numpy")
        f[f"c_p_{k}"] = sp.lambdify((q1, q2, p1, p2), c.jacobian(p), "numpy")
        f[f"w_q_{k}"] = sp.lambdify((q1, q2, p1, p2), sp.Matrix([t[k]]).jacobian(q), "numpy")
        f[f"w_p_{k}"] = sp.lambdify((q1, q2, p1, p2), sp.Matrix([t[k]]).jacobian(p), "numpy")
    return f


def _passive(f, q1, q2, p):
    for _ in range(60):  # damped Newton on the closure from the home branch
        r = np.asarray(f["phi"](q1, q2, *p), float).ravel()
        if np.abs(r).max() < 1e-15:
            break
        dp = np.linalg.solve(np.asarray(f["phi_p"](q1, q2, *p), float), r)
        p = p - dp * min(1.0, 0.2 / np.abs(dp).max())
    return p


def _terms(x, com4):
    f = _model(com4)
    n = len(x)
    out = {f"J_C_{k}": np.zeros((n, 3, 2)) for k in MASS} | {f"J_w_{k}": np.zeros((n, 3, 2)) for k in MASS}
    out["M_red"] = np.zeros((n, 2, 2))
    for i, (q1, q2) in enumerate(x):
        p = _passive(f, q1, q2, np.array(HOME_P))
        a = (q1, q2, *p)
        G = -np.linalg.solve(np.asarray(f["phi_p"](*a), float), np.asarray(f["phi_q"](*a), float))  # p' = G q'
        M = np.zeros((2, 2))
        for k, m in MASS.items():
            Jc = np.asarray(f[f"c_q_{k}"](*a), float) + np.asarray(f[f"c_p_{k}"](*a), float) @ G
            Jw = np.asarray(f[f"w_q_{k}"](*a), float) + np.asarray(f[f"w_p_{k}"](*a), float) @ G
            M += m * Jc.T @ Jc + IZZ[k] * Jw.T @ Jw
            out[f"J_C_{k}"][i, :2] = Jc
            out[f"J_w_{k}"][i, 2] = Jw[0]
        out["M_red"][i] = M
    out["M_CI"] = out["M_red"].copy()
    return out


def terms(x, xdot, xddot, params):
    """The derivation's terms at N states (x: motor angles (N, 2), rad)."""
    return _terms(np.asarray(x, float), 0.5)


def terms_with_error(x, xdot, xddot, params):
    """The same with the slip of the module docstring."""
    return _terms(np.asarray(x, float), 1.0)
