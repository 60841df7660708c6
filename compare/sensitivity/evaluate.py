"""The outputs y of ``pkm-xval sensitivity`` at the declared states, for every mechanism.

With na actuators, in this order (:func:`output_names`):

- ``peak_abs_F1..na``: max_k abs(F_i(t_k)) over the trajectory;
- ``mean_MCI1..na`` and ``mean_MCI`` (their mean): the mean MCI over the mean states;
- ``F1..na`` and ``Mci_rc`` (r <= c) at the point state.

Two backends give y: the Python route (:func:`outputs`, also the regressor route's
derivatives dy/dp along the same states) and the compiled core
(:func:`outputs_compiled`, no derivatives). Both solve each state set with the Newton
starts its declaration names (:class:`compare.mechanisms.sensitivity.SensitivityStates`),
so that they agree to rounding.
"""

from __future__ import annotations

import numpy as np

from compare.sensitivity.routes import forces, mci


def pairs(na: int) -> list[tuple[int, int]]:
    """The (r, c), r <= c, entries of an na x na symmetric M_CI that are outputs."""
    return [(r, c) for r in range(na) for c in range(na) if r <= c]


def output_names(na: int, force_unit: str, mci_unit: str) -> list[tuple[str, str, str]]:
    """(name, unit, description) of every output, in the order of y."""
    return ([(f"peak_abs_F{i + 1}", force_unit, f"max over the trajectory of |F_{i + 1}|") for i in range(na)]
            + [(f"mean_MCI{i + 1}", "1", f"mean MCI_{i + 1} over the mean states") for i in range(na)]
            + [("mean_MCI", "1", f"mean of MCI_1..{na} over the mean states")]
            + [(f"F{i + 1}", force_unit, f"driving force F_{i + 1} at the point state") for i in range(na)]
            + [(_mci_name(r, c, na), mci_unit, f"M_CI({r + 1},{c + 1}) at the point state") for r, c in pairs(na)])


def _mci_name(r: int, c: int, na: int) -> str:
    """``Mci_<row><col>`` (1-based); from 10 actuators on ``Mci_<row>_<col>``, as
    ``Mci_1112`` would be (11, 12) or (1, 112)."""
    return f"Mci_{r + 1}{c + 1}" if na < 10 else f"Mci_{r + 1}_{c + 1}"


def values(Fs, mcis, F0, M0) -> tuple[np.ndarray, list[int]]:
    """(y, argmax sample of each abs(F_i)) from the forces along the trajectory ``Fs`` (n, na),
    the MCI at the mean states ``mcis`` (m, na), and F and M_CI at the point state."""
    Fs = np.asarray(Fs)
    mcis = np.asarray(mcis).reshape(-1, Fs.shape[1])
    kmax = np.argmax(np.abs(Fs), axis=0)
    na = Fs.shape[1]
    y = [abs(Fs[kmax[i], i]) for i in range(na)] + list(mcis.mean(axis=0)) + [mcis.mean()] + list(F0)
    return np.array(y + [M0[r, c] for r, c in pairs(na)], float), kmax.tolist()


def _solve(m, x, xdot, xddot, prev, warm: str, check: bool):
    """One state, the Newton start of ``warm`` from the previous state ``prev``."""
    from pinmodel import solve_state

    if warm == "path":
        return solve_state(m, x, xdot, xddot, previous=prev, check=check)
    q = prev.q if warm == "previous" and prev is not None else None
    return solve_state(m, x, xdot, xddot, q_guess=q, check=check)


def outputs(dyn, st, *, friction: bool = False, dpi=None, darm=None):
    """(y, dy (n_out, k) or None, peak samples) by the Python route at the states ``st``;
    with directions dpi (n_pi, k), darm (nv, k) of k inertial parameters (friction off)
    also their derivatives by the regressor route."""
    derivs = dpi is not None
    traj = st.trajectory
    Fs, dFs, prev = [], [], None
    for k in range(traj.n):
        prev = _solve(dyn.m, traj.x[k], traj.xdot[k], traj.xddot[k], prev, st.trajectory_warm, False)
        F, dF = forces(dyn, prev, dpi, darm, friction)
        Fs.append(F)
        dFs.append(dF)
    mcis, dmcis, prev = [], [], None
    for x in st.mean.x:
        prev = _solve(dyn.m, x, None, None, prev, st.mean_warm, False)
        _, m, _, dm = mci(dyn, prev, dpi, darm)
        mcis.append(m)
        dmcis.append(dm)
    p = st.point
    s0 = _solve(dyn.m, p.x[0], p.xdot[0], p.xddot[0], None, "cold", st.point_check)
    F0, dF0 = forces(dyn, s0, dpi, darm, friction)
    M0, _, dM0, _ = mci(dyn, s0, dpi, darm)
    y, kmax = values(Fs, mcis, F0, M0)
    if not derivs:
        return y, None, kmax
    na = len(F0)
    dm = np.mean(dmcis, axis=0)  # (na, k)
    dy = ([np.sign(Fs[kmax[i]][i]) * dFs[kmax[i]][i] for i in range(na)] + list(dm) + [dm.mean(axis=0)]
          + list(dF0) + [dM0[r, c] for r, c in pairs(na)])
    return y, np.array(dy, float), kmax


def outputs_compiled(dyn, st, *, friction: bool = False):
    """(y, peak samples) of :func:`outputs` by the compiled core (no derivatives): the same
    states, Newton starts and limit checks."""
    from pinmodel.compiled import CompiledModel

    cm = CompiledModel(dyn.m, dyn)
    t = st.trajectory
    bt = cm.evaluate(t.x, t.xdot, t.xddot, friction=friction, check=False, warm=st.trajectory_warm)
    zero = np.zeros_like(st.mean.x)
    bm = cm.evaluate(st.mean.x, zero, zero, check=False, warm=st.mean_warm)
    p = st.point
    bp = cm.evaluate(p.x, p.xdot, p.xddot, friction=friction, check=st.point_check, warm="cold")
    return values(bt["F"], bm["MCI"], bp["F"][0], bp["M_CI"][0])
