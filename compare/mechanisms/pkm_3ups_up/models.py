"""The paper's models at N states: reference, exact, published (3UPS/UP).

Every model is evaluated at N states (r_A, v_A, vdot_A: (N, 3), SI, base frame {B})
into a :class:`compare.models.Batch`: a dictionary of arrays with the same keys and
meanings for every model (:data:`KEYS`), plus per-key "defined" masks (False where a
model cannot evaluate a term, e.g. the published driving forces with a rank-2 S).

Per-leg terms use the *nut* convention of Eq. (24): tau_i = F_i e_i - F_ai where
F_i is the axial force of the screw nut on the rod, i.e. the driving force minus
the reflected screw inertia M_s lddot_i (Eq. 26 adds S M_s J separately). The
reference and the exact model include that inertia in F; it is removed here.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from compare.models import Batch
from urdf.errors import InputShapeError, PoseError
from urdf.pkm_3ups_up.params import MechanismParams
from urdf.states import as_state_batches

MODELS = ("reference", "exact", "published")

KEYS = (
    "L", "Ldot", "Lddot", "J", "Jdot_v", "J_w", "Jdot_w_v", "J_wi", "Jdot_wi_v",
    "J_Cri", "Jdot_Cri_v", "J_Cui", "Jdot_Cui_v", "J_Cr4", "Jdot_Cr4_v",
    "M_i", "C_i", "G_i", "tau_fi", "tau_i", "F_a", "F_a_normal", "F_b", "F_n",
    "A", "b", "F", "M_CI", "lam", "MCI",
)



def as_states(r_A, v_A=None, vdot_A=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate (N, 3) state arrays, N >= 0 (zeros for missing rates)."""
    return as_state_batches(r_A, v_A, vdot_A, 3, names=("r_A", "v_A", "vdot_A"), allow_empty=True)


# ------------------------------------------------------------------ reference
def reference_batch(ref, r_A, v_A=None, vdot_A=None, *, friction: bool = False, wrench=None,
                    decompose: bool = True, progress=None, backend: str = "compiled") -> Batch:
    """Evaluate the Pinocchio reference state by state (warm-started along the batch).

    With ``decompose`` the per-leg resultant tau_i is split by linearity of the
    inverse dynamics in (vdot_A, velocity products, gravity): M_i from unit task
    accelerations at rest without gravity, C_i v_A at vdot_A = 0 without gravity,
    G_i at rest, tau_fi as friction on minus friction off.

    ``backend``: ``"compiled"`` (the C++ core, :mod:`pinmodel.compiled`) or
    ``"python"`` (the per-state Python reference, the oracle); same outputs and errors.
    """
    from pinmodel.compiled import check_backend

    r, v, a = as_states(r_A, v_A, vdot_A)
    if check_backend(backend) == "compiled":
        return _reference_batch_compiled(ref, r, v, a, friction=friction, wrench=wrench, decompose=decompose,
                                         progress=progress)
    n = r.shape[0]
    Ms = ref.params.M_s if ref.params is not None else 0.0
    out = {k: [] for k in KEYS}
    st = None
    for k in range(n):
        # the previous sample predicts the next pose only along a path; random batches jump
        near = st is not None and np.abs(r[k] - st.x).max() < 0.05
        st = ref.state(r[k], v[k], a[k], previous=st if near else None, q_guess=None if near or st is None
                       else st.q)
        kin = ref.kinematics(st)
        full = ref.inverse_dynamics(st, friction=friction, wrench=wrench)
        red = ref.reduced(st)
        e = full.e
        L, Ld, Ldd = st.L, st.Ldot, st.Lddot
        nut = full.F - Ms * Ldd
        out["L"].append(L)
        out["Ldot"].append(Ld)
        out["Lddot"].append(Ldd)
        for key in ("J", "Jdot_v", "J_w", "Jdot_w_v", "J_wi", "Jdot_wi_v", "J_Cr4", "Jdot_Cr4_v"):
            out[key].append(getattr(kin, key))
        out["J_Cri"].append(kin.J_Cr)
        out["Jdot_Cri_v"].append(kin.Jdot_Cr_v)
        out["J_Cui"].append(kin.J_Cu)
        out["Jdot_Cui_v"].append(kin.Jdot_Cu_v)
        out["tau_i"].append(nut[:, None] * e - full.F_a)
        out["F_a"].append(full.F_a)
        proj = np.eye(3)[None] - e[:, :, None] * e[:, None, :]
        out["F_a_normal"].append(np.einsum("ijk,ik->ij", proj, full.F_a))
        out["F_b"].append(full.F_b)
        out["F_n"].append(full.F_n)
        out["F"].append(full.F)
        A = np.linalg.solve(red.J.T, red.M_red)  # tau = A vdot_A + b (docs/mechanism.md section 7)
        out["A"].append(A)
        out["b"].append(full.F - A @ a[k])
        out["M_CI"].append(red.M_CI)
        out["lam"].append(red.lam)
        out["MCI"].append(red.MCI)
        if decompose:
            zero = np.zeros(st.qdot.shape)
            rest = dataclasses.replace(st, xdot=np.zeros(3), qdot=zero, gamma=zero)
            cols = []
            for j in range(3):
                unit = np.eye(3)[j]
                s_j = dataclasses.replace(rest, xddot=unit, qddot=st.G @ unit)
                o = ref.inverse_dynamics(s_j, gravity=False)
                cols.append((o.F - Ms * (st.J @ unit))[:, None] * e - o.F_a)
            out["M_i"].append(np.stack(cols, axis=-1))  # (leg, 3, 3): column j = d tau_i / d vdot_j
            s_v = dataclasses.replace(st, xddot=np.zeros(3), qddot=st.gamma)
            o = ref.inverse_dynamics(s_v, gravity=False)
            out["C_i"].append((o.F - Ms * kin.Jdot_v)[:, None] * e - o.F_a)
            o = ref.inverse_dynamics(dataclasses.replace(rest, xddot=np.zeros(3), qddot=zero))
            out["G_i"].append(o.F[:, None] * e - o.F_a)
            if friction:
                o = ref.inverse_dynamics(st, friction=False, wrench=wrench)
                out["tau_fi"].append(out["tau_i"][-1] - ((o.F - Ms * Ldd)[:, None] * e - o.F_a))
            else:
                out["tau_fi"].append(np.zeros((3, 3)))
        if progress is not None:
            progress(1)
    values = {k: np.array(v_) for k, v_ in out.items() if v_}
    return Batch("reference", r, v, a, values)


def _reference_batch_compiled(ref, r, v, a, *, friction, wrench, decompose, progress) -> Batch:
    """reference_batch by the compiled core: the same keys from the same linear split."""
    n = r.shape[0]
    if n == 0:
        return Batch("reference", r, v, a, {})
    pk = ref.batch(r, v, a, friction=friction, wrench=wrench, decompose=decompose)
    if progress is not None:
        progress(n)
    return Batch("reference", r, v, a, _compiled_values(ref, pk.values, a, friction=friction, decompose=decompose))


def reference_batch_skipping(ref, r_A, v_A=None, vdot_A=None, *, friction: bool = False, wrench=None,
                             decompose: bool = False, skip=PoseError) -> tuple[Batch | None, np.ndarray]:
    """The compiled reference at N states, states that raise ``skip`` left out.

    Returns (Batch of the states that evaluated, in order, or None if none did; (N,) ok
    mask). The first error that is not a ``skip`` (e.g. FrictionDivergedError) is raised.
    """
    r, v, a = as_states(r_A, v_A, vdot_A)
    ok = np.zeros(r.shape[0], bool)
    if r.shape[0] == 0:
        return None, ok
    pk = ref.batch(r, v, a, friction=friction, wrench=wrench, decompose=decompose, on_error="skip")
    ok = pk.ok
    for k in np.flatnonzero(~ok):
        err = pk.raw.error(int(k))
        if not isinstance(err, skip):
            raise err
    if not ok.any():
        return None, ok
    vals = _compiled_values(ref, pk.values, a, friction=friction, decompose=decompose)
    return Batch("reference", r[ok], v[ok], a[ok], {k: x[ok] for k, x in vals.items()}), ok


def _compiled_values(ref, V: dict, a: np.ndarray, *, friction: bool, decompose: bool) -> dict:
    """The :data:`KEYS` of reference_batch from the outputs of ReferenceModel.batch."""
    Ms = ref.params.M_s if ref.params is not None else 0.0
    n = a.shape[0]
    e = V["e"]

    def per_leg(F, F_a):  # tau_i = F_i e_i - F_ai for F (..., 3) and F_a (..., 3, 3)
        return F[..., None] * e - F_a

    vals = {key: V[key] for key in ("L", "Ldot", "Lddot", "J", "Jdot_v", "J_w", "Jdot_w_v", "J_wi", "Jdot_wi_v",
                                    "J_Cr4", "Jdot_Cr4_v", "F_a", "F_b", "F_n", "F", "A", "M_CI", "lam", "MCI")}
    vals.update(J_Cri=V["J_Cr"], Jdot_Cri_v=V["Jdot_Cr_v"], J_Cui=V["J_Cu"], Jdot_Cui_v=V["Jdot_Cu_v"])
    from pinmodel.compiled import output_block

    # in place in one allocation (pinmodel.compiled.output_block: page faults at 1e5 states)
    blk = output_block(n, {"tau_i": (3, 3), "F_a_normal": (3, 3), "b": (3,), "s": (3,)})
    s = np.subtract(V["F"], np.multiply(Ms, V["Lddot"], out=blk["s"]), out=blk["s"])
    tau_i = np.multiply(s[..., None], e, out=blk["tau_i"])  # tau_i = (F - M_s Lddot) e - F_a
    tau_i -= V["F_a"]
    # (I - e e^T) F_a as F_a - e (e . F_a): no (N, 3, 3, 3) projector
    s = np.einsum("nij,nij->ni", V["F_a"], e, out=blk["s"])
    F_a_normal = np.multiply(s[..., None], e, out=blk["F_a_normal"])
    np.subtract(V["F_a"], F_a_normal, out=F_a_normal)
    b = np.einsum("nij,nj->ni", V["A"], a, out=blk["b"])
    np.subtract(V["F"], b, out=b)
    vals.update(tau_i=tau_i, F_a_normal=F_a_normal, b=b)
    if decompose:
        # row j of F_M: unit task acceleration e_j; the nut convention removes M_s J e_j
        FM = V["F_M"] - Ms * np.swapaxes(V["J"], 1, 2)
        cols = FM[..., None] * e[:, None] - V["F_a_M"]  # (N, j, leg, 3)
        vals["M_i"] = cols.transpose(0, 2, 3, 1)  # (N, leg, 3, j): column j = d tau_i / d vdot_j
        vals["C_i"] = per_leg(V["F_C"] - Ms * V["Jdot_v"], V["F_a_C"])
        vals["G_i"] = per_leg(V["F_G"], V["F_a_G"])
        vals["tau_fi"] = (vals["tau_i"] - per_leg(V["F_nofriction"] - Ms * V["Lddot"], V["F_a_nofriction"])
                          if friction else np.zeros((n, 3, 3)))
    return {k: vals[k] for k in KEYS if k in vals}


# ------------------------------------------------------------------ explicit
def exact_batch(params: MechanismParams, r_A, v_A=None, vdot_A=None, *, friction=False, wrench=None) -> Batch:
    """Evaluate the exact explicit variant (numpy, vectorised)."""
    from explicit.pkm_3ups_up.exact import evaluate_exact

    r, v, a = as_states(r_A, v_A, vdot_A)
    x = evaluate_exact(params, r, v, a, friction=friction, wrench=wrench)
    Ms = params.M_s
    e = x.e
    # exact M_i / Cv_i include the reflected screw inertia along e_i: remove it (nut convention)
    M_i = x.M_i - Ms * e[:, :, :, None] * x.J[:, :, None, :]
    C_i = x.Cv_i - Ms * e * x.Jdot_v[:, :, None]
    tau_i = x.tau_i - Ms * e * x.Lddot[:, :, None]
    proj = np.eye(3) - e[..., :, None] * e[..., None, :]
    A = np.linalg.solve(np.swapaxes(x.J, 1, 2), x.M_red)
    vals = {
        "L": x.L, "Ldot": x.Ldot, "Lddot": x.Lddot, "J": x.J, "Jdot_v": x.Jdot_v, "J_w": x.J_w,
        "Jdot_w_v": x.Jdot_w_v, "J_wi": x.J_wi, "Jdot_wi_v": x.Jdot_wi_v, "J_Cri": x.J_Cr,
        "Jdot_Cri_v": x.Jdot_Cr_v, "J_Cui": x.J_Cu, "Jdot_Cui_v": x.Jdot_Cu_v, "J_Cr4": x.J_Cr4,
        "Jdot_Cr4_v": x.Jdot_Cr4_v, "M_i": M_i, "C_i": C_i, "G_i": x.G_i, "tau_fi": x.tau_fi,
        "tau_i": tau_i, "F_a": x.F_a, "F_a_normal": np.einsum("nijk,nik->nij", proj, x.F_a),
        "F_b": x.F_b, "F_n": x.F_n, "A": A, "b": x.F - np.einsum("nij,nj->ni", A, a), "F": x.F,
        "M_CI": x.M_CI, "lam": x.lam, "MCI": x.MCI,
    }
    return Batch("exact", r, v, a, vals)


def published_batch(params: MechanismParams, r_A, v_A=None, vdot_A=None, *, friction=False,
                    wrench=None) -> Batch:
    """Evaluate the published variant as printed; undefined terms are masked, not patched."""
    from explicit.pkm_3ups_up.published import evaluate_published, to_canonical

    r, v, a = as_states(r_A, v_A, vdot_A)
    x = evaluate_published(params, r, v, a, friction=friction, wrench=wrench)
    can = to_canonical(x)
    vals = {
        "L": x.pose.L, "Ldot": x.Ldot, "Lddot": x.Lddot, "J": x.J, "Jdot_v": x.Jdot_v, "J_w": x.J_w,
        "Jdot_w_v": x.Jdot_w_v, "J_wi": x.J_wi, "Jdot_wi_v": x.Jdot_wi_v, "J_Cri": x.J_Cri,
        "Jdot_Cri_v": x.Jdot_Cri_v, "J_Cui": x.J_Cui, "Jdot_Cui_v": x.Jdot_Cui_v, "J_Cr4": x.J_Cr4,
        "Jdot_Cr4_v": x.Jdot_Cr4_v, "M_i": x.M_i, "C_i": x.C_i_v, "G_i": x.G_i, "tau_fi": x.tau_fi,
        "tau_i": x.tau_i, "F_a": x.F_ai, "F_a_normal": x.F_ai_normal, "F_b": x.F_bi, "F_n": x.F_nci,
        "A": can.A, "b": can.b, "F": x.F, "M_CI": x.M_CI, "lam": x.lambda_, "MCI": x.MCI,
    }
    fd = np.asarray(x.F_defined, bool)
    td = np.asarray(x.tau_defined, bool)
    frd = np.asarray(x.friction_defined, bool) if friction else np.ones_like(fd)
    mci = np.asarray(x.M_CI_defined, bool)
    defined = {k: fd for k in ("F", "F_a", "F_b", "F_n")}
    defined.update({"A": np.asarray(can.defined, bool), "b": np.asarray(can.defined, bool) & frd})
    defined.update({k: td & frd for k in ("tau_i", "tau_fi")})
    defined.update({"F_a_normal": frd, "M_CI": mci, "lam": mci, "MCI": mci})
    b = Batch("published", r, v, a, vals, defined, list(x.diagnostics) + list(can.diagnostics))
    return b


def evaluate_batch(model: str, params: MechanismParams, r_A, v_A=None, vdot_A=None, *,
                   friction: bool = False, wrench=None, ref=None, decompose: bool = True,
                   backend: str = "compiled") -> Batch:
    """Dispatch to one of :data:`MODELS` (``decompose``: the reference's per-leg term split;
    ``backend``: the reference's, see :func:`reference_batch`)."""
    if model == "reference":
        from pinmodel import ReferenceModel

        ref = ref or ReferenceModel.from_params(params)
        return reference_batch(ref, r_A, v_A, vdot_A, friction=friction, wrench=wrench, decompose=decompose,
                               backend=backend)
    if model == "exact":
        return exact_batch(params, r_A, v_A, vdot_A, friction=friction, wrench=wrench)
    if model == "published":
        return published_batch(params, r_A, v_A, vdot_A, friction=friction, wrench=wrench)
    raise InputShapeError(f"model {model!r}: must be one of {MODELS}")


def inverse_outputs(model: str, params, r_A, v_A, vdot_A, *, friction=False, backend: str = "compiled") -> dict:
    """The CLI's ``inverse`` keys for any model (batched; None where undefined)."""
    b = evaluate_batch(model, params, r_A, v_A, vdot_A, friction=friction, decompose=False, backend=backend)
    out = {"model": model, "diagnostics": list(b.diagnostics)}
    for key, name in (("F", "F"), ("M_CI", "Mci"), ("MCI", "MCI"), ("L", "L"), ("Ldot", "Ldot"),
                      ("Lddot", "Lddot"), ("F_a", "F_a"), ("F_b", "F_b"), ("F_n", "F_n")):
        m = b.mask(key)
        # one value per state: the whole quantity, or None where the model cannot evaluate it
        out[name] = [b[key][k] if m[k] else None for k in range(b.n)]
    return out
