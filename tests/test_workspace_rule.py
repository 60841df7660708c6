"""One workspace rule and one conditioning rule, applied identically by every model.

Poses exactly on the boundary of Eq. (34) (found by bisection on the raw limited
quantities) must be accepted by the reference and the exact model alike (inclusive
limits), poses clearly outside rejected by both; near an actuator singularity both must
give the same verdict at every distance (the rule on the 1-norm condition of J).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from compare.cli import main
from compare.mechanisms.pkm_3ups_up.models import evaluate_batch
from explicit.pkm_3ups_up.geometry import pose, workspace_values
from pinmodel import ReferenceModel
from urdf.errors import PoseError, SingularPoseError
from urdf.workspace import LIMIT_TOL, SINGULAR_COND

CENTRE = np.array([0.0, 0.0, 1.3])


def _margin(params, r: np.ndarray) -> float:
    """max over the limits of Eq. (34) of the raw violation (> 0 outside), m or rad."""
    ps = pose(params, r[None], check_workspace=False)
    v = workspace_values(params, ps)
    return float(max(np.max(v["stroke"] - params.l_max), np.max(params.l_min - v["stroke"]),
                     np.max(v["alpha_A"] - params.alpha_A_max), np.max(v["beta_B"] - params.beta_B_max)))


def boundary_poses(params, n: int = 33, seed: int = 3) -> list[np.ndarray]:
    """n poses on the boundary: along random rays from the centre, bisected to adjacent floats
    of the ray parameter (the last point with raw margin <= 0)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        lo, hi = 0.0, 2.0
        if _margin(params, CENTRE + hi * d) <= 0:
            continue
        while True:
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            lo, hi = (mid, hi) if _margin(params, CENTRE + mid * d) <= 0 else (lo, mid)
        out.append(CENTRE + lo * d)
    return out


def _verdict(model: str, params, r: np.ndarray, ref) -> str:
    z = np.zeros((1, 3))
    try:
        evaluate_batch(model, params, r[None], z, z, ref=ref, decompose=False)
    except SingularPoseError:
        return "singular"
    except PoseError:
        return "outside"
    return "ok"


def test_boundary_poses_are_accepted_by_every_model(params, ref):
    poses = boundary_poses(params)
    assert all(abs(_margin(params, r)) < 1e-12 for r in poses)  # really on the boundary
    verdicts = {m: [_verdict(m, params, r, ref) for r in poses] for m in ("reference", "exact")}
    assert verdicts["reference"] == verdicts["exact"] == ["ok"] * len(poses)


def test_poses_just_outside_the_tolerance_are_rejected_by_every_model(params, ref):
    for r in boundary_poses(params, n=8, seed=5):
        d = (r - CENTRE) / np.linalg.norm(r - CENTRE)
        far = r + 1e3 * LIMIT_TOL * d  # 1e-6 m further out along the ray
        assert _margin(params, far) > LIMIT_TOL
        assert _verdict("reference", params, far, ref) == _verdict("exact", params, far, ref) == "outside"


@pytest.fixture(scope="module")
def wide(params):
    """Widened limits: the actuator singularity det J = 0 lies inside the workspace."""
    return params.replace(l_min=0.05, l_max=5.0, alpha_A_max=math.radians(89), beta_B_max=math.radians(89))


def _fd_det_J(params, r: np.ndarray, h: float = 1e-6) -> float:
    """det of dL/dr_A by central differences of the leg lengths (independent of the models' J)."""
    cols = []
    for j in range(3):
        dr = np.zeros(3)
        dr[j] = h
        lp = pose(params, (r + dr)[None], check_workspace=False).L[0]
        lm = pose(params, (r - dr)[None], check_workspace=False).L[0]
        cols.append((lp - lm) / (2 * h))
    return float(np.linalg.det(np.array(cols).T))


@pytest.fixture(scope="module")
def singular_root(wide) -> np.ndarray:
    """A pose on the singular surface det J = 0, inside the widened workspace."""
    # det J changes sign between these two workspace poses: bisect to the singular surface
    lo, hi = np.array([0.6026897, 0.4260324, 0.15043447]), np.array([0.6026897, 0.4260324, 0.20043447])
    assert _fd_det_J(wide, lo) < 0 < _fd_det_J(wide, hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _fd_det_J(wide, mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def test_every_model_applies_the_same_singularity_rule(wide, singular_root):
    ref = ReferenceModel.from_params(wide)
    root = singular_root
    verdicts = []
    for d in np.geomspace(1e-12, 1e-5, 50):  # the condition number of J falls like 1 / d
        r = root + [0.0, 0.0, d]
        v = (_verdict("reference", wide, r, ref), _verdict("exact", wide, r, ref))
        assert v[0] == v[1], f"d = {d:.3g} m: reference {v[0]}, exact {v[1]}"
        verdicts.append(v[0])
    assert verdicts[0] == "singular" and verdicts[-1] == "ok"  # the sweep crosses SINGULAR_COND
    assert set(verdicts) == {"singular", "ok"}
    assert SINGULAR_COND == 1e9


@pytest.mark.parametrize("d, code", [(0.0, 2), (1e-10, 2), (2.5e-8, 0), (1e-3, 0)])
def test_near_singular_pose_gives_one_exit_code_for_reference_and_exact(wide, singular_root, d, code, tmp_path,
                                                                       capsys):
    f = tmp_path / "wide.toml"
    f.write_text(wide.to_toml())
    r = [repr(float(x)) for x in singular_root + [0.0, 0.0, d]]
    for model in ("reference", "exact"):
        assert main(["inverse", "--model", model, "--params", str(f), "--pose", *r, "--json"]) == code, model
        err = capsys.readouterr().err
        if code == 2:
            assert "actuator Jacobian J has condition number" in err and len(err.strip().splitlines()) == 1


def test_the_published_model_applies_the_rule_to_its_own_J(params, monkeypatch):
    """The printed J differs from the exact one and is regular wherever the exact J is singular
    (so no pose tests it); the rule is applied to whatever J the printed model computes."""
    import dataclasses

    import explicit.pkm_3ups_up.published as pub

    real = pub._kinematics

    def rank_deficient(p, ps, v):
        k = real(p, ps, v)
        J = k.J.copy()
        J[:, 2] = J[:, 0] + J[:, 1]  # det J = 0 exactly
        return dataclasses.replace(k, J=J)

    monkeypatch.setattr(pub, "_kinematics", rank_deficient)
    z = np.zeros((1, 3))
    with pytest.raises(SingularPoseError, match="actuator Jacobian J has condition number"):
        pub.evaluate_published(params, np.array([[0.1, 0.0, 1.3]]), z, z)
