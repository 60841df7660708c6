"""Attribution and ablations, against closed-form expectations."""

import numpy as np
import pytest

from compare.mechanisms.pkm_3ups_up.attribution import ablations, attribute_mci
from compare.mechanisms.pkm_3ups_up.models import reference_batch
from compare.mechanisms.pkm_3ups_up.studies import circle_states
from explicit.pkm_3ups_up.published import evaluate_published


@pytest.fixture(scope="module")
def circle(ref):
    _, r, v, a = circle_states(12)
    return r, v, a, reference_batch(ref, r, v, a)


def test_recomposed_printed_mci_is_the_published_models_own(params, circle):
    r, v, a, R = circle
    rows = attribute_mci(params, R)
    pub = evaluate_published(params, r, v, a)
    direct = np.abs(pub.M_CI - R["M_CI"]).max() / np.abs(R["M_CI"]).max()
    # Eqs. 26 and 32 re-assembled from the printed terms give the model's M_CI
    assert rows[0].max_rel_err == pytest.approx(direct, rel=1e-12)
    assert rows[-1].max_rel_err < 1e-12 and rows[-1].removed_fraction == pytest.approx(1.0)


def test_rotor_inertia_ablation_shifts_mci_by_exactly_m_s(params, circle):
    r, v, a, R = circle
    rows = {x.name: x for x in ablations(params, r, v, a, R)}
    rotor = next(x for name, x in rows.items() if name.startswith("rotor"))
    # J^-T (M_s J^T J) J^-1 = M_s E3: the reflected inertia adds M_s to each diagonal entry
    expected = params.M_s * (1 - 1e-12) / np.abs(R["M_CI"]).max()
    assert rotor.max_rel_change_M_CI == pytest.approx(expected, rel=1e-9)
    gravity = next(x for name, x in rows.items() if name.startswith("gravity"))
    assert gravity.max_rel_change_M_CI == 0.0 and gravity.max_rel_change_F > 0.1


def test_force_attribution_ends_at_the_reference(params, circle):
    from compare.mechanisms.pkm_3ups_up.attribution import attribute_forces

    rows = attribute_forces(params, circle[3])
    assert rows[0].max_rel_err > 0.1  # the printed model, projection repaired, is far off
    assert rows[-1].max_rel_err < 1e-12  # every correction applied: the reference's F
    assert all(np.isfinite(r.max_rel_err) for r in rows)


def _rel_to(target):
    return lambda x: float(np.abs(x - target).max() / np.abs(target).max())


@pytest.fixture(scope="module")
def random_batch(params, ref):
    """States with vertical motion, where the printed J differs from the exact one (on the
    planar circle it does not: the J row of the attribution is then the printed one)."""
    from compare.mechanisms.pkm_3ups_up.states import random_states

    r, v, a = random_states(params, 8, seed=3)
    return r, v, a, reference_batch(ref, r, v, a)


@pytest.mark.parametrize("states", ["circle", "random_batch"])
def test_every_attribution_row_is_its_substitution(params, indep, request, states):
    """Each row of the M_CI attribution against an expectation built here: the printed
    model's own M (Eq. 26, ``pub.M``) with exactly that term's contribution exchanged
    for the reference's counterpart, the counterparts computed independently of
    compare.mechanisms.pkm_3ups_up.attribution (moment arms by np.cross, the platform + UP-leg inertial moment
    about B from the spec-formula model's complex-step Jacobians):

    - J: J^-T M J^-1 with the reference's J, in Eq. 32 and in the S M_s J term of Eq. 26;
    - M_i: M + sum_i P_i (M_i^ref - M_i);
    - P_i: M + sum_i (P_i^ref - P_i) M_i + M_s (S^ref - S) J, P_i^ref x = e4 x (A_i x x);
    - M_m: M + (M_m^ref - M_m), M_m^ref vdot = e4 x [m r_A x vdot + m_c C4 x (J_C4 vdot)
      + R (I_m + I_c) R^T J_w vdot] (moment about B of the inertial forces at rest);
    - all four at once.
    Measured: the rows agree with these to <= 1e-12 relative."""
    r, v, a, R = request.getfixturevalue(states)
    rows = attribute_mci(params, R)
    assert [x.substituted for x in rows[1:6]] == ["J", "M_i", "P_i", "M_m", "J, M_i, P_i, M_m"]
    pub = evaluate_published(params, r, v, a)
    rel = _rel_to(R["M_CI"])
    e, Ms = pub.pose.e, params.M_s
    k = {n: j for j, n in enumerate(indep.names)}

    def mci(M, J):
        Jinv = np.linalg.inv(J)
        return np.swapaxes(Jinv, 1, 2) @ M @ Jinv

    n = len(r)
    P_ref = np.zeros((n, 3, 3, 3))
    M_m_ref = np.zeros((n, 3, 3))
    for s in range(n):
        e4 = r[s] / np.linalg.norm(r[s])
        Jc, Jw, _ = indep.jacobians(r[s])
        coms, rots = indep.bodies(r[s])
        c4 = coms[k["UP_leg"]]
        Rp = rots[k["platform"]]
        I_p = Rp @ (np.array(params.I_m) + np.array(params.I_c)) @ Rp.T
        for c in range(3):
            x = np.eye(3)[c]
            for i in range(3):
                P_ref[s, i, :, c] = np.cross(e4, np.cross(pub.pose.A_pts[s, i], x))
            N = (params.m * np.cross(r[s], x) + params.m_c * np.cross(c4, Jc[k["UP_leg"]] @ x)
                 + I_p @ (Jw[k["platform"]] @ x))
            M_m_ref[s, :, c] = np.cross(e4, N)
    S_pub = np.einsum("nikl,nil->nki", pub.P, e)
    S_ref = np.einsum("nikl,nil->nki", P_ref, e)
    expected = {
        "J": mci(pub.M + Ms * S_pub @ (R["J"] - pub.J), R["J"]),
        "M_i": mci(pub.M + np.einsum("nikl,nilm->nkm", pub.P, R["M_i"] - pub.M_i), pub.J),
        "P_i": mci(pub.M + np.einsum("nikl,nilm->nkm", P_ref - pub.P, pub.M_i) + Ms * (S_ref - S_pub) @ pub.J,
                   pub.J),
        "M_m": mci(pub.M + M_m_ref - pub.M_m, pub.J),
        "J, M_i, P_i, M_m": mci(M_m_ref + np.einsum("nikl,nilm->nkm", P_ref, R["M_i"]) + Ms * S_ref @ R["J"],
                                R["J"]),
    }
    base = rows[0].max_rel_err
    for row in rows[1:6]:
        want = rel(expected[row.substituted])
        assert row.max_rel_err == pytest.approx(want, rel=1e-9, abs=1e-12), row.substituted
        assert row.removed_fraction == pytest.approx((base - want) / base, rel=1e-9, abs=1e-12), row.substituted
    # each substitution matters on its own (on the circle the printed J is the exact one)
    changed = [abs(x.max_rel_err - base) / base > 1e-5 for x in rows[1:6]]
    assert changed == [states != "circle", True, True, True, True]
