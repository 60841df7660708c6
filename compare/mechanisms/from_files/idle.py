"""Robots with idle DOFs (rods spinning between two ball joints) through the batch commands.

The reference of such a robot is :func:`pinmodel.idle.solve_idle`: the idle rates are
zero (the state files carry the description's coordinates only), the idle accelerations
follow from the dynamics with no generalised force along the idle DOFs. Terms (SI, the
coordinates are the actuated joints):

- ``q``: the tree's joint coordinates (the branch); ``idle_accel``: the idle joints'
  accelerations from the dynamics;
- ``F``: the driving forces; ``M_CI``: dF/dxddot with the idle DOFs free (the Schur
  complement eliminating the idle accelerations, :class:`pinmodel.idle.IdleSolution`),
  ``M_red`` the same (J = I), ``lambda`` and ``MCI`` of it (Eq. 33).

Python backend only: the compiled core does not solve idle accelerations, so a batch
asked of the compiled backend is evaluated by the Python reference and says so in its
diagnostics (:data:`PYTHON_NOTE`).
"""

from __future__ import annotations

import numpy as np

from compare.models import Batch
from compare.registry import Term


def idle_terms(mech) -> tuple[Term, ...]:
    force, inertia = mech._si("N*m", "N"), mech._si("kg*m^2", "kg")
    rm = mech.redundant
    return (
        Term("q", "q", f"tree joint coordinates ({', '.join(mech.joint_names)}), the assembly branch",
             "pinmodel.kinematics", unit="rad or m"),
        Term("idle_accel", "idle_accel", f"accelerations of the idle joints ({', '.join(rm.idle_joints)}) from "
             "the dynamics, idle rates zero", "pinmodel.idle", unit="rad/s^2"),
        Term("M_red", "M_red", "dF/dxddot with the idle DOFs free (coordinates = actuated joints)", "pinmodel.idle",
             unit=inertia),
        Term("F", "F", "driving forces of the actuated joints (no force along the idle DOFs)", "pinmodel.idle",
             unit=force, depends=("M_red",)),
        Term("M_CI", "M_CI", "joint-space inertia of the actuators with the idle DOFs free", "Eq. 32",
             unit=inertia, depends=("M_red",)),
        Term("lambda", "lam_ci", "coupling ratios lambda_i", "Eq. 33", unit="1", depends=("M_CI",)),
        Term("MCI", "MCI", "coupling indices ln(1 + lambda_i)", "Eq. 33", unit="1", depends=("lambda",)),
    )


PYTHON_NOTE = "{n} idle DOFs: evaluated by the Python reference (not by the compiled core)"  # fits 80 columns


def backend_note(mech, backend: str) -> list[str]:
    """The diagnostics of a batch asked of ``backend`` (validated)."""
    from pinmodel.compiled import check_backend

    if check_backend(backend) == "python":
        return []
    return [PYTHON_NOTE.format(n=len(mech.redundant.idle_joints))]


def solutions(mech, X, XD, XDD):
    """solve_idle along the rows (each from the one before: the continuation's path)."""
    from pinmodel.idle import solve_idle

    rm, prev, out = mech.redundant, None, []
    dyn = mech.dynamics()
    for k in range(len(X)):
        prev = solve_idle(rm, X[k], XD[k], XDD[k], dyn=dyn, previous=prev)
        out.append(prev)
    return out


def idle_batch(mech, X, XD, XDD, diagnostics=()) -> Batch:
    from pinmodel.dynamics import coupling_index

    sols = solutions(mech, X, XD, XDD)
    M = np.array([s.M_CI for s in sols])
    lam, mci = coupling_index(M)
    values = {"q": np.array([s.state.q for s in sols]), "idle_accel": np.array([s.idle_accel for s in sols]),
              "F": np.array([s.F for s in sols]), "M_red": M, "M_CI": M.copy(), "lam_ci": lam, "MCI": mci}
    return Batch("reference", X, XD, XDD, values, diagnostics=list(diagnostics))


def in_workspace(mech, x) -> np.ndarray:
    from pinmodel.idle import solve_idle
    from urdf.errors import PoseError

    ok = np.zeros(len(x), bool)
    for k, xk in enumerate(np.asarray(x, float).reshape(-1, mech.nt)):
        try:
            solve_idle(mech.redundant, xk, dyn=mech.dynamics())
        except PoseError:
            continue
        ok[k] = True
    return ok
