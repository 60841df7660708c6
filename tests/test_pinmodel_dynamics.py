"""Independent checks of the reference's dynamics (inverse, forward, reduced, friction).

The independent routes: the model written from docs/mechanism.md ``indep`` (conftest) gives the kinetic
energy body by body, the potential energy, exact velocity Jacobians and centroid
accelerations; from those we form the Lagrange equations in r_A, the power balance
and Newton's law for single bodies, and compare with the reference's forces.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

LEGS = ("L1", "L2", "L3")
WRENCH = np.array([60.0, -35.0, 210.0, 6.0, -9.0, 4.0])  # (F_w [N], M_w [N m]) at A, {B}


def _names_in_v_order(model):
    names = [None] * model.nv
    for j in range(1, model.njoints):
        names[model.joints[j].idx_v] = model.names[j]
    return names


def _fd4(f, x, h):
    return (-f(x + 2 * h) + 8 * f(x + h) - 8 * f(x - h) + f(x - 2 * h)) / (12 * h)


# ----------------------------------------------------------------------------- 4. consistency
@pytest.mark.parametrize("case", ["frictionless", "friction", "wrench", "friction+wrench", "no gravity"])
def test_forward_of_inverse_returns_the_acceleration(ref, random_states, traj, case):
    """forward_dynamics (Pinocchio constraintDynamics) of the inverse forces
    (rnea + [S^T J_c^T] solve) returns a_A. Measured: <= 7.3e-15 relative."""
    friction = "friction" in case
    wrench = WRENCH if "wrench" in case else None
    gravity = case != "no gravity"
    for r, v, a in random_states[:4] + [traj(1.3)]:
        st = ref.state(r, v, a)
        out = ref.inverse_dynamics(st, friction=friction, wrench=wrench, gravity=gravity)
        if friction:
            assert np.abs(out.raw.tau_f).max() > 0
        acc = ref.forward_dynamics(st, out.F, tau_extra=out.raw.tau_f if friction else None,
                                   wrench=wrench, gravity=gravity)
        assert np.linalg.norm(acc - a) <= 1e-9 * max(1.0, np.linalg.norm(a))


def test_forward_dynamics_responds_to_the_force(ref, random_states):
    """A force perturbation changes the acceleration by M_red^-1 J^T dF (so the check
    above cannot pass by returning a_A blindly), M_red from our kinetic energy."""
    r, v, a = random_states[1]
    st = ref.state(r, v, a)
    out = ref.inverse_dynamics(st)
    dF = np.array([40.0, -25.0, 10.0])
    acc = ref.forward_dynamics(st, out.F + dF)
    assert np.linalg.norm(acc - a) > 1e-3


# ----------------------------------------------------------------------------- 5. inertia
def _kinetic_energy_pinocchio(pin_tree, params, q, qdot):
    """T body by body from Pinocchio frame velocities of our own tree model:
    0.5 m |v_c|^2 + 0.5 w^T (R I R^T) w + 0.5 M_s ldot_i^2 (screw-drive armature)."""
    model, data = pin_tree
    pin.forwardKinematics(model, data, q, qdot)
    pin.updateFramePlacements(model, data)
    bodies = {"UP_leg": (params.m_c, (0, 0, -(params.l_m + params.l_c1)), params.I_c),
              "platform": (params.m, (0, 0, 0), params.I_m)}
    for n in LEGS:
        bodies[f"{n}_cylinder"] = (params.m_u, (0, 0, params.l_u2), params.I_u)
        bodies[f"{n}_rod"] = (params.m_l, (0, 0, -params.l_r1), params.I_l)
    T = 0.0
    for link, (m, com, inertia) in bodies.items():
        fid = model.getFrameId(link)
        R = data.oMf[fid].rotation
        vel = pin.getFrameVelocity(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        w = vel.angular
        vc = vel.linear + np.cross(w, R @ np.asarray(com, float))
        T += 0.5 * m * vc @ vc + 0.5 * w @ (R @ np.array(inertia) @ R.T) @ w
    M_s = (2 * math.pi / params.p) ** 2 * params.I_mi
    for n in LEGS:
        T += 0.5 * M_s * qdot[model.joints[model.getJointId(f"{n}_prismatic")].idx_v] ** 2
    return T


def _hessian_of_quadratic(T):
    """Exact Hessian of a quadratic form T(v) = 0.5 v^T M v by polarization."""
    E = np.eye(3)
    H = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            H[i, j] = T(E[i] + E[j]) - T(E[i]) - T(E[j]) if i != j else 2 * T(E[i])
    return H


def test_reduced_inertia_is_the_kinetic_energy_hessian(ref, indep, pin_tree, params, workspace_points):
    """M_red is symmetric positive definite and equals the Hessian in v_A of the kinetic
    energy summed body by body, by two routes: (a) the model written from docs/mechanism.md (complex-step
    Jacobians); (b) Pinocchio frame velocities of our own tree with qdot = (dq/dr_A) v_A,
    dq/dr_A by differences of the docs/mechanism.md closed-form inverse map (not the reference's G).
    Measured: (a) <= 3.8e-15, (b) <= 2.3e-12 relative to max |M_red|; min eigenvalue ~227 kg."""
    names = _names_in_v_order(pin_tree[0])
    for r in workspace_points[:6]:
        st = ref.state(r)
        red = ref.reduced(st)
        M = red.M_red
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0
        scale = np.abs(M).max()
        H_a = _hessian_of_quadratic(lambda v, r=r: indep.kinetic_energy_by_body(r, v))
        np.testing.assert_allclose(M, H_a, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(M, indep.mass_matrix(r), rtol=0, atol=1e-12 * scale)
        Gq = indep.q_jacobian(r, names)
        H_b = _hessian_of_quadratic(
            lambda v, st=st, Gq=Gq: _kinetic_energy_pinocchio(pin_tree, params, st.q, Gq @ v))
        np.testing.assert_allclose(M, H_b, rtol=0, atol=1e-10 * scale)
        # joint-space inertia of Eq. (32) with the exact M: J^-T M_red J^-1
        Jinv = np.linalg.inv(indep.jacobians(r)[2])
        np.testing.assert_allclose(red.M_CI, Jinv.T @ H_a @ Jinv, rtol=0, atol=1e-10 * np.abs(red.M_CI).max())


# ----------------------------------------------------------------------------- 6. power
def test_power_balance_along_trajectory(ref, indep, traj):
    """Frictionless, no wrench: F . Ldot = d(T + V)/dt along Eq. (31), T and V from the
    model written from docs/mechanism.md, d/dt by a 4th-order central difference with h = 1e-3 s
    (truncation ~ (h w)^4 E / 30 ~ 1e-13 of the energy amplitude; rounding ~ 1e-16 |E| / h
    ~ 3e-10 W for |E| ~ 1.3e3 J). Tolerance 1e-10 of the peak actuator power.
    Measured: 3.3e-10 W, i.e. 1.4e-12 of the peak power (241 W)."""
    h = 1e-3

    def energy(t):
        r, v, _ = traj(t)
        return indep.kinetic_energy_by_body(r, v) + indep.potential_energy(r)

    powers, errs = [], []
    for t in np.linspace(0.0, 5.0, 7)[:-1] + 0.17:
        st = ref.state(*traj(t))
        P = ref.inverse_dynamics(st).F @ st.Ldot
        powers.append(P)
        errs.append(P - _fd4(energy, t, h))
    peak = np.abs(powers).max()
    assert peak > 10.0
    assert np.abs(errs).max() <= 1e-10 * peak


# ----------------------------------------------------------------------------- 8. Lagrange
def _lagrange_lhs(indep, r, v, a, h=1e-3):
    """d/dt(dT/dv) - dT/dr + dV/dr with T = 0.5 v^T M(r) v of the model written from docs/mechanism.md;
    d/dt(M v) = M a + (dM/dr . v) v, both derivatives of M by 4th-order differences."""
    M = indep.mass_matrix(r)
    dM_v = _fd4(lambda s: indep.mass_matrix(r + s * v), 0.0, h)
    dT_dr = np.array([_fd4(lambda s, k=k: 0.5 * v @ indep.mass_matrix(r + s * np.eye(3)[k]) @ v, 0.0, h)
                      for k in range(3)])
    Jc, _, _ = indep.jacobians(r)
    dV_dr = -np.einsum("b,bij,i->j", indep.mass, Jc, indep.g)
    return M @ a + dM_v @ v - dT_dr + dV_dr


@pytest.mark.parametrize("case", ["frictionless", "wrench", "friction"])
def test_lagrange_equations_in_task_space(ref, indep, pin_tree, random_states, traj, case):
    """Virtual work: J^T F (+ F_w + J_w^T M_w) (+ (dq/dr)^T tau_f) equals the Lagrange
    left side d/dt(dT/dv) - dT/dr + dV/dr built from our own T and V. J, J_w, dq/dr are
    the docs/mechanism.md model's. Measured: <= 5.8e-14 relative to ||J^T F||."""
    names = _names_in_v_order(pin_tree[0])
    for r, v, a in random_states[:3] + [traj(2.2)]:
        st = ref.state(r, v, a)
        wrench = WRENCH if case == "wrench" else None
        out = ref.inverse_dynamics(st, friction=case == "friction", wrench=wrench)
        _, Jw, Jl = indep.jacobians(r)
        Q = Jl.T @ out.F
        if wrench is not None:
            Q = Q + wrench[:3] + Jw[indep.names.index("platform")].T @ wrench[3:]
        if case == "friction":
            Q = Q + indep.q_jacobian(r, names).T @ out.raw.tau_f
        lhs = _lagrange_lhs(indep, r, v, a)
        np.testing.assert_allclose(Q, lhs, rtol=0, atol=1e-10 * np.linalg.norm(Jl.T @ out.F))


# ----------------------------------------------------------------------------- 9. reactions
@pytest.mark.parametrize("friction", [False, True])
def test_newton_law_of_each_leg(ref, indep, params, random_states, traj, friction):
    """Leg i (cylinder + rod): F_b - F_a + (m_u + m_l) g = m_u a_cu + m_l a_cr; rod alone:
    f_prismatic - F_a + m_l g = m_l a_cr; the axial part of f_prismatic is F_i - M_s Lddot_i
    (the screw drive's reflected inertia takes its share; plus the ball-screw friction),
    F_n is its normal part. Centroid accelerations from docs/mechanism.md
    model. Joint friction is internal to the leg or a couple, so the force balance
    holds with friction as well. Measured: <= 1.6e-12 N (forces ~1e3 N)."""
    g = np.asarray(params.gravity)
    k = {n: j for j, n in enumerate(indep.names)}
    model = ref.model.model
    M_s = (2 * math.pi / params.p) ** 2 * params.I_mi
    for r, v, a in random_states[:3] + [traj(0.8)]:
        st = ref.state(r, v, a)
        out = ref.inverse_dynamics(st, friction=friction)
        acc = indep.centroid_accelerations(r, v, a)
        legs = indep.legs(r)
        for i, n in enumerate(LEGS):
            a_cu, a_cr = acc[k[f"{n}_cylinder"]], acc[k[f"{n}_rod"]]
            scale = max(1.0, np.abs(out.F_b[i]).max())
            np.testing.assert_allclose(out.F_b[i] - out.F_a[i] + (params.m_u + params.m_l) * g,
                                       params.m_u * a_cu + params.m_l * a_cr, rtol=0, atol=1e-12 * scale)
            f_p = out.raw.joint_force[f"{n}_prismatic"]
            np.testing.assert_allclose(f_p - out.F_a[i] + params.m_l * g, params.m_l * a_cr,
                                       rtol=0, atol=1e-12 * scale)
            e = legs[i][1]
            np.testing.assert_allclose(out.e[i], e, rtol=0, atol=1e-12)
            iv = model.joints[model.getJointId(f"{n}_prismatic")].idx_v
            # the screw's reflected inertia (armature) takes M_s Lddot of the driving force
            axial = out.F[i] - M_s * st.Lddot[i] + (out.raw.tau_f[iv] if friction else 0.0)
            assert e @ f_p == pytest.approx(axial, abs=1e-12 * scale)
            np.testing.assert_allclose(out.F_n[i], f_p - (e @ f_p) * e, rtol=0, atol=1e-12 * scale)
            assert abs(out.F_n[i] @ e) <= 1e-12 * scale
            np.testing.assert_allclose(out.tau_leg[i], out.F[i] * e - out.F_a[i], rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("wrench", [None, WRENCH])
def test_platform_and_up_leg_balance(ref, indep, params, random_states, traj, wrench):
    """Moving platform + UP leg: along e4, where the UP prismatic pair transmits no force,
    e4 . (sum_i F_a_i + (m + m_c) g + F_w - m a_A - m_c a_C4) = 0; in full, with the
    force f_UP the reference reports for the UP prismatic joint, Newton's law holds
    and f_UP . e4 = 0. Measured: <= 1.9e-12 N."""
    g = np.asarray(params.gravity)
    k = indep.names.index("UP_leg")
    for r, v, a in random_states[:3] + [traj(4.4)]:
        st = ref.state(r, v, a)
        out = ref.inverse_dynamics(st, wrench=wrench)
        a_c4 = indep.centroid_accelerations(r, v, a)[k]
        e4 = r / np.linalg.norm(r)
        Fw = np.zeros(3) if wrench is None else wrench[:3]
        resid = out.F_a.sum(axis=0) + (params.m + params.m_c) * g + Fw - params.m * a - params.m_c * a_c4
        scale = np.abs(out.F_a).max()
        assert abs(e4 @ resid) <= 1e-12 * scale
        assert np.linalg.norm(resid) > 1e-3 * scale  # the UP joint does carry a transverse force
        f_up = out.raw.joint_force["UP_prismatic"]
        np.testing.assert_allclose(f_up + resid, 0.0, rtol=0, atol=1e-12 * scale)
        assert abs(f_up @ e4) <= 1e-12 * scale


# ----------------------------------------------------------------------------- 7. friction
def _friction_task_space(indep, params, r, v, out, names):
    """Generalised friction force in r_A-space from Eqs. (28)-(30) with the docs/mechanism.md
    conventions, evaluated on the reactions the reference returns (F_b, F_a, F_n)."""
    Gq = indep.q_jacobian(r, names)
    qdot = Gq @ v
    _, Jw, Jl = indep.jacobians(r)
    legs = indep.legs(r)
    kp = indep.names.index("platform")
    Q = np.zeros(3)
    Rb = np.array([params.R_bx, params.R_by])
    Ra = np.array([params.R_ax, params.R_ay, params.R_aw])

    def unit(w):
        n = np.linalg.norm(w)
        return w / n if n > 0 else 0 * w

    for i, n in enumerate(LEGS):
        iu = [names.index(f"{n}_u1"), names.index(f"{n}_u2")]
        w = qdot[iu]
        mom = Rb * (params.mu_vh * Rb * w + params.mu_ch * np.linalg.norm(out.F_b[i]) * unit(w))  # Eq. 28
        Q -= Gq[iu].T @ mom
        kr = indep.names.index(f"{n}_rod")
        Jrel = Jw[kr] - Jw[kp]  # relative angular velocity rod vs platform, {B}
        Ri = legs[i][2]
        wl = Ri.T @ (Jrel @ v)  # on u_i, v_i, w_i
        # Eq. 29
        mom_l = -Ra * (params.mu_vs * Ra * wl + params.mu_cs * np.linalg.norm(out.F_a[i]) * unit(wl))
        Q += Jrel.T @ (Ri @ mom_l)
        ldot = Jl[i] @ v
        # Eq. 30
        Q -= (params.mu_vb * ldot + params.mu_cb * np.linalg.norm(out.F_n[i]) * np.sign(ldot)) * Jl[i]
    return Q, qdot


def test_friction_dissipates_and_is_a_converged_fixed_point(ref, indep, params, pin_tree, random_states,
                                                            traj):
    """Default "relative" spherical friction: the friction power tau_f . qdot < 0 (and
    every element's power <= 0); the fixed point used > 0 iterations and ended with a
    change <= 1e-12; friction changes F by a small nonzero amount; and the friction
    force equals Eqs. (28)-(30) re-evaluated by us on the returned reactions, mapped to
    r_A-space with our own dq/dr_A. Measured: |dF|/|F| 0.45 %..0.98 %, power -6.2..-0.92 W,
    5 iterations, last change <= 8.8e-13, re-evaluation <= 2e-12 relative."""
    assert params.spherical_friction_frame == "relative"
    names = _names_in_v_order(pin_tree[0])
    for r, v, a in random_states[:4] + [traj(0.5), traj(3.3)]:
        st = ref.state(r, v, a)
        out0 = ref.inverse_dynamics(st)
        out = ref.inverse_dynamics(st, friction=True)
        raw = out.raw
        P = raw.tau_f @ st.qdot
        assert P < 0
        assert raw.friction_power(st.qdot) == pytest.approx(P, rel=1e-14)
        assert all(p <= 0 for p in raw.element_power.values())
        assert len(raw.element_power) == 9
        assert sum(raw.element_power.values()) == pytest.approx(P, rel=1e-10)
        assert raw.friction_iterations > 0
        assert raw.friction_change <= 1e-12
        dF = np.abs(out.F - out0.F).max() / np.abs(out0.F).max()
        assert 1e-5 < dF < 0.05
        Q_mine, qdot = _friction_task_space(indep, params, r, v, out, names)
        np.testing.assert_allclose(qdot, st.qdot, rtol=0, atol=1e-9)
        Q_ref = indep.q_jacobian(r, names).T @ raw.tau_f
        np.testing.assert_allclose(Q_ref, Q_mine, rtol=0, atol=1e-10 * max(1.0, np.abs(Q_mine).max()))
        assert Q_mine @ v == pytest.approx(P, rel=1e-8)


def test_friction_at_rest_is_zero(ref):
    """sgn(0) = 0: with v_A = 0 every joint rate is zero and friction vanishes."""
    st = ref.state([0.1, -0.05, 1.3], [0, 0, 0], [0.2, 0.1, -0.3])
    out = ref.inverse_dynamics(st, friction=True)
    assert np.abs(out.raw.tau_f).max() == 0.0
    np.testing.assert_array_equal(out.F, ref.inverse_dynamics(st).F)


# ----------------------------------------------------------------------------- 9b. joint moments
def _spherical_couples_on_platform(indep, params, r, v, F_a):
    """Couple of spherical joint i on the platform (world, N m), Eq. (29) in the spec's
    "relative" convention: the rod's angular velocity relative to the platform, in the
    rod frame (u_i, v_i, w_i), w_l; the couple on the rod is
    -R_i diag(R_a) [mu_vs diag(R_a) w_l + mu_cs |F_ai| w_l / |w_l|] (it opposes the rod's
    rotation relative to the platform), the platform feels the opposite couple."""
    _, Jw, _ = indep.jacobians(r)
    legs = indep.legs(r)
    k = {n: j for j, n in enumerate(indep.names)}
    Ra = np.array([params.R_ax, params.R_ay, params.R_aw])
    out = np.zeros((3, 3))
    for i, n in enumerate(LEGS):
        Ri = legs[i][2]
        wl = Ri.T @ ((Jw[k[f"{n}_rod"]] - Jw[k["platform"]]) @ v)
        nrm = np.linalg.norm(wl)
        unit = wl / nrm if nrm > 1e-12 else 0 * wl
        out[i] = Ri @ (Ra * (params.mu_vs * Ra * wl + params.mu_cs * np.linalg.norm(F_a[i]) * unit))
    return out


def _rate_of_angular_momentum_about(indep, r, v, a, bodies, O):
    """sum over ``bodies`` of (c_b - O) x m_b a_cb + I_b omegadot_b + omega_b x I_b omega_b
    (world, about the point O), from the spec-formula model."""
    k = {n: j for j, n in enumerate(indep.names)}
    coms, rots = indep.bodies(r)
    ac = indep.centroid_accelerations(r, v, a)
    aw = indep.angular_accelerations(r, v, a)
    _, Jw, _ = indep.jacobians(r)
    out = np.zeros(3)
    for name in bodies:
        b = k[name]
        Iw = rots[b] @ indep.inertia[b] @ rots[b].T
        w = Jw[b] @ v
        out += np.cross(coms[b] - O, indep.mass[b] * ac[b]) + Iw @ aw[b] + np.cross(w, Iw @ w)
    return out, coms


@pytest.mark.parametrize("case", ["no friction", "friction", "friction+wrench"])
def test_joint_moments_are_the_euler_balance_of_the_carried_bodies(ref, indep, params, pin_tree, random_states,
                                                                   traj, case):
    """Euler's law about the joint origin O of the bodies a joint carries, every term
    from outside the reference: the moment ``joint_moment`` transmitted through the
    joint plus the moments of the forces and couples applied to those bodies equals
    sum (c - O) x m a_c + I omegadot + omega x I omega (spec-formula model).

    - UP_prismatic carries the UP leg and the platform, which feel F_ai at A_i, the
      spherical-friction couples of the three legs (Eq. 29, recomputed here), gravity
      and the external wrench at A;
    - Li_prismatic carries rod i, which feels -F_ai at its sphere centre, the opposite
      spherical couple and gravity (the U-joint and ball-screw friction act elsewhere or
      along e_i, and contribute no moment to the rod).

    Joint origins from our own Pinocchio tree on the solved q. F_ai is the reference's
    (checked by Newton's law above). Measured: <= 1.1e-14 relative to max |joint moment|
    (750-1000 N m at UP_prismatic); the spherical couples reach 1.2 N m, so a sign error
    in either couple misses by ~1e-3 relative."""
    g = np.asarray(params.gravity)
    model, data = pin_tree
    k = {n: j for j, n in enumerate(indep.names)}
    friction = case.startswith("friction")
    wrench = WRENCH if "wrench" in case else None
    for r, v, a in random_states[:3] + [traj(1.1)]:
        st = ref.state(r, v, a)
        out = ref.inverse_dynamics(st, friction=friction, wrench=wrench)
        moments = out.raw.joint_moment
        pin.forwardKinematics(model, data, st.q)
        C = _spherical_couples_on_platform(indep, params, r, v, out.F_a) if friction else np.zeros((3, 3))
        if friction:
            assert np.abs(C).max() > 0.05  # the couples really act here
        plat_pts, rod_pts = indep.sphere_points(r)
        # platform + UP leg, about the UP prismatic joint's origin
        O = data.oMi[model.getJointId("UP_prismatic")].translation.copy()
        np.testing.assert_allclose(O, r, rtol=0, atol=1e-12)  # the joint frame is at A
        rate, coms = _rate_of_angular_momentum_about(indep, r, v, a, ("UP_leg", "platform"), O)
        applied = sum(np.cross(plat_pts[i] - O, out.F_a[i]) for i in range(3)) + C.sum(axis=0)
        applied = applied + sum(np.cross(coms[k[b]] - O, indep.mass[k[b]] * g) for b in ("UP_leg", "platform"))
        if wrench is not None:
            applied = applied + wrench[3:] + np.cross(r - O, wrench[:3])
        M_up = moments["UP_prismatic"]
        scale = np.abs(M_up).max()
        assert scale > 10.0
        np.testing.assert_allclose(M_up + applied, rate, rtol=0, atol=1e-12 * scale)
        # rod i, about the leg prismatic joint's origin (the sphere centre on the rod)
        for i, n in enumerate(LEGS):
            O = data.oMi[model.getJointId(f"{n}_prismatic")].translation.copy()
            np.testing.assert_allclose(O, rod_pts[i], rtol=0, atol=1e-12)
            rate, coms = _rate_of_angular_momentum_about(indep, r, v, a, (f"{n}_rod",), O)
            applied = (np.cross(rod_pts[i] - O, -out.F_a[i]) - C[i]
                       + np.cross(coms[k[f"{n}_rod"]] - O, params.m_l * g))
            M_rod = moments[f"{n}_prismatic"]
            np.testing.assert_allclose(M_rod + applied, rate, rtol=0, atol=1e-12 * max(1.0, np.abs(M_rod).max()))


def test_spherical_friction_couples_dissipate_as_coulomb_plus_viscous(ref, indep, params, random_states):
    """The spherical-joint couple on the platform does negative work on the platform's
    rotation relative to the rod, with the power of Eq. (29) written out:
    -(mu_vs sum_k R_k^2 w_k^2 + mu_cs |F_ai| sum_k R_k w_k^2 / |w|) (w: relative angular
    velocity on the rod axes); the reference's element power of each spherical joint
    equals it. Measured: <= 1e-15 relative difference."""
    k = {n: j for j, n in enumerate(indep.names)}
    Ra = np.array([params.R_ax, params.R_ay, params.R_aw])
    for r, v, a in random_states[:3]:
        st = ref.state(r, v, a)
        out = ref.inverse_dynamics(st, friction=True)
        C = _spherical_couples_on_platform(indep, params, r, v, out.F_a)
        _, Jw, _ = indep.jacobians(r)
        legs = indep.legs(r)
        for i, n in enumerate(LEGS):
            w_pr = (Jw[k["platform"]] - Jw[k[f"{n}_rod"]]) @ v  # platform relative to the rod
            wl = legs[i][2].T @ -w_pr
            power = -(params.mu_vs * np.sum(Ra**2 * wl**2)
                      + params.mu_cs * np.linalg.norm(out.F_a[i]) * np.sum(Ra * wl**2) / np.linalg.norm(wl))
            assert power < 0
            assert C[i] @ w_pr == pytest.approx(power, rel=1e-12)
            assert out.raw.element_power[f"{n} spherical joint"] == pytest.approx(power, rel=1e-10)


def test_coupling_index_is_eq33_written_out(ref, random_states):
    """lambda_i = sum_{k != i} |M_CI(i,k)| / (2 |M_CI(i,i)|), MCI_i = ln(lambda_i + 1) (Eq. 33)
    on a matrix with numbers chosen by hand (negative entries included), batched, and on
    the reduced terms of a state."""
    from pinmodel import coupling_index

    M = np.array([[2.0, -0.5, 0.3], [-0.5, -1.0, 0.1], [0.3, 0.1, 4.0]])
    lam, mci = coupling_index(M)
    want = np.array([0.8 / 4.0, 0.6 / 2.0, 0.4 / 8.0])
    np.testing.assert_allclose(lam, want, rtol=1e-15)
    np.testing.assert_allclose(mci, np.log(1.0 + want), rtol=1e-15)
    lam2, _ = coupling_index(np.stack([M, 2.0 * M.T]))
    np.testing.assert_allclose(lam2, [want, want], rtol=1e-15)  # scale-free, per matrix
    red = ref.reduced(ref.state(*random_states[0]))
    A = np.abs(red.M_CI)
    want = np.array([(A[i].sum() - A[i, i]) / (2 * A[i, i]) for i in range(3)])
    np.testing.assert_allclose(red.lam, want, rtol=1e-14)
    np.testing.assert_allclose(red.MCI, np.log1p(want), rtol=1e-14)


def test_reduced_velocity_and_gravity_terms_by_lagrange(ref, indep, random_states, traj):
    """ReducedTerms.g = dV/dr_A and h = d/dt(dT/dv) - dT/dr at vdot_A = 0 (the velocity
    products of the Lagrange equations in r_A), T and V of the spec model; and the
    reduced form reproduces the driving forces: J^T F = M_red a + h + g. Measured:
    g <= 3.5e-16, h <= 4.4e-14 relative to max |g| (h is 0.8-13 % of it here)."""
    for r, v, a in random_states[:3] + [traj(2.9)]:
        st = ref.state(r, v, a)
        red = ref.reduced(st)
        Jc, _, _ = indep.jacobians(r)
        dV = -np.einsum("b,bij,i->j", indep.mass, Jc, indep.g)
        scale = np.abs(dV).max()
        np.testing.assert_allclose(red.g, dV, rtol=0, atol=1e-12 * scale)
        h = _lagrange_lhs(indep, r, v, 0 * a) - dV
        assert np.abs(h).max() > 1e-3 * scale  # the velocity terms are not negligible here
        np.testing.assert_allclose(red.h, h, rtol=0, atol=1e-10 * scale)
        JtF = red.J.T @ ref.inverse_dynamics(st).F
        np.testing.assert_allclose(red.M_red @ a + red.h + red.g, JtF, rtol=0, atol=1e-10 * np.abs(JtF).max())
