"""Attribution and ablations, against closed-form expectations."""

import numpy as np
import pytest

from compare.attribution import ablations, attribute_mci
from compare.models import reference_batch
from compare.studies import circle_states
from explicit.published import evaluate_published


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
    from compare.attribution import attribute_forces

    rows = attribute_forces(params, circle[3])
    assert rows[0].max_rel_err > 0.1  # the printed model, projection repaired, is far off
    assert rows[-1].max_rel_err < 1e-12  # every correction applied: the reference's F
    assert all(np.isfinite(r.max_rel_err) for r in rows)
