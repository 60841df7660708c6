"""Studies (circle, planes, lines) and figures: checked against independent numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from compare.mechanisms.pkm_3ups_up.studies import (
    Grid,
    _reference_robust,
    axis_line,
    circle_states,
    plane_grid,
    run_studies,
    study_size,
)

S6, C6 = math.sin(math.pi / 6), math.cos(math.pi / 6)
TRI = np.array([[-1.0, 0.0, 0.0], [S6, -C6, 0.0], [S6, C6, 0.0]])  # Eq. (1)


def _rx(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _limits_ok(p, r):
    """Independent Eq. (34) check from docs/mechanism.md (sections 2-3): (lengths, ok)."""
    e4 = r / np.linalg.norm(r)
    R = _rx(math.atan2(-e4[1], e4[2])) @ _ry(math.asin(e4[0]))
    assert np.allclose(R[:, 2], e4)
    d = np.array([r + R @ (p.a * TRI[i]) - p.b * TRI[i] for i in range(3)])
    L = np.linalg.norm(d, axis=1)
    e = d / L[:, None]
    ang_A = np.arccos(np.clip(e @ e4, -1, 1))  # leg vs platform normal
    ang_B = np.arccos(np.clip(e[:, 2], -1, 1))  # leg vs base normal
    ok = np.all((L >= 0.95 - 1e-12) & (L <= 1.77 + 1e-12) & (ang_A <= math.pi / 4) & (ang_B <= math.pi / 4))
    return L, ok


# ------------------------------------------------------------------ circle
def test_circle_states_match_finite_differences():
    n = 2000
    t, r, v, a = circle_states(n)
    assert t.shape == (n,) and r.shape == v.shape == a.shape == (n, 3)
    assert t[0] == 0.0 and t[-1] < 5.0 and np.allclose(np.diff(t), 5.0 / n)
    assert np.allclose(np.hypot(r[:, 0], r[:, 1]), 0.3) and np.allclose(r[:, 2], 1.3)
    dt = t[1] - t[0]
    # central differences on the interior samples: error O(dt^2 * |r'''|)
    v_fd = (r[2:] - r[:-2]) / (2 * dt)
    a_fd = (v[2:] - v[:-2]) / (2 * dt)
    assert np.max(np.abs(v_fd - v[1:-1])) < 1e-5
    assert np.max(np.abs(a_fd - a[1:-1])) < 1e-5
    # one full period: the path closes (next sample after the last is the first)
    w = 0.4 * math.pi
    assert np.allclose([0.3 * math.cos(w * 5.0), 0.3 * math.sin(w * 5.0)], r[0, :2])


def test_circle_states_rejects_tiny_n():
    with pytest.raises(ValueError):
        circle_states(1)


# ------------------------------------------------------------------ planes
@pytest.mark.parametrize("z", [1.2, 1.3, 1.4])
def test_plane_grid_points_inside_eq34(params, z):
    g = plane_grid(z, 0.1, params)
    assert isinstance(g, Grid) and g.n > 50
    assert np.allclose(g.r[:, 2], z)
    assert g.valid.sum() == g.n
    # lattice: coordinates are integer multiples of the step
    assert np.allclose(g.r[:, :2] / 0.1, np.rint(g.r[:, :2] / 0.1), atol=1e-9)
    for r in g.r:
        L, ok = _limits_ok(params, r)
        assert ok, (r, L)
    # maximal: the lattice neighbours that are not in the grid violate Eq. (34)
    inside = {tuple(np.rint(x[:2] / 0.1).astype(int)) for x in g.r}
    outside = set()
    for i, j in inside:
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            if (i + di, j + dj) not in inside:
                outside.add((i + di, j + dj))
    assert outside
    for i, j in outside:
        _, ok = _limits_ok(params, np.array([i * 0.1, j * 0.1, z]))
        assert not ok, (i, j)


def test_plane_grid_maps_back(params):
    g = plane_grid(1.3, 0.2, params)
    img = g.to_map(g.r[:, 0])
    assert img.shape == g.valid.shape
    assert np.all(np.isnan(img[~g.valid]))
    X = np.broadcast_to(g.x[None, :], img.shape)
    assert np.allclose(img[g.valid], X[g.valid])


def test_axis_lines(params):
    for ax in ("x", "y"):
        ln = axis_line(ax, 1.3, 0.05, params)
        assert ln.n > 10
        k = 0 if ax == "x" else 1
        assert np.allclose(ln.r[:, k], ln.s) and np.allclose(ln.r[:, 1 - k], 0)
        assert np.allclose(ln.r[:, 2], 1.3)
        assert np.all(np.diff(ln.s) > 0) and ln.s.min() < 0 < ln.s.max()
        for r in ln.r:
            assert _limits_ok(params, r)[1]
        # the segment ends where Eq. (34) is first violated
        for end, sgn in ((ln.s.max(), 1), (ln.s.min(), -1)):
            r = np.zeros(3)
            r[k], r[2] = end + sgn * 0.05, 1.3
            assert not _limits_ok(params, r)[1]


# ------------------------------------------------------------------ run
@pytest.fixture(scope="module")
def small_studies(params, ref):
    return run_studies(params, ref, n_circle=40, grid_step=0.2, line_step=0.1)


def test_run_studies_shapes_and_order(small_studies, params):
    S = small_studies
    assert S.models == ("reference", "exact", "published")
    assert S.t.shape == (40,)
    for m in S.models:
        assert np.allclose(S.circle[m].r_A, S.circle_r)
        assert S.circle[m]["MCI"].shape == (40, 3)
    for z, g in S.planes.items():
        for m in S.models:
            b = S.plane_batches[z][m]
            assert np.allclose(b.r_A, g.r)  # row i of each batch is grid point i
            assert np.allclose(b.v_A, 0) and np.allclose(b.vdot_A, 0)
            # leg lengths of every model agree with the independent computation
            L = np.array([_limits_ok(params, r)[0] for r in g.r])
            assert np.allclose(b["L"], L, atol=1e-9)
    for ax, ln in S.lines.items():
        assert np.allclose(S.line_batches[ax]["reference"].r_A, ln.r)
    n_expected = 40 + sum(g.n for g in S.planes.values()) + sum(ln.n for ln in S.lines.values())
    assert S.n_reference == n_expected == study_size(params, n_circle=40, grid_step=0.2, line_step=0.1)


def test_reference_and_exact_mci_agree(small_studies):
    S = small_studies
    for z in S.planes:
        ref = S.plane_batches[z]["reference"]["MCI"]
        ex = S.plane_batches[z]["exact"]["MCI"]
        assert np.max(np.abs(ref - ex)) < 1e-7
    assert np.max(np.abs(S.circle["reference"]["F"] - S.circle["exact"]["F"])) < 1e-5 * np.max(
        np.abs(S.circle["reference"]["F"]))


def test_progress_counts_reference_states(params, ref):
    calls = []
    S = run_studies(params, ref, n_circle=10, grid_step=0.4, line_step=0.3, models=("reference",),
                    progress=calls.append)
    assert sum(calls) == S.n_reference > 10
    assert set(S.circle) == {"reference"}


def test_robust_reference_skips_unreachable(ref):
    r = np.array([[0.0, 0.0, 1.3], [0.0, 0.0, 0.3], [0.1, 0.0, 1.3]])  # middle: legs far too short
    zero = np.zeros_like(r)
    b, ok = _reference_robust(ref, r, zero, zero, friction=False, progress=None)
    assert ok.tolist() == [True, False, True]
    assert b.n == 2 and np.allclose(b.r_A, r[ok])


def test_run_studies_rejects_unknown_model(params):
    with pytest.raises(ValueError):
        run_studies(params, None, n_circle=10, models=("reference", "nonsense"))


# ------------------------------------------------------------------ figures
def test_figures_written(small_studies, tmp_path):
    from compare.mechanisms.pkm_3ups_up.figures import FIGURES, make_figures

    paths = make_figures(small_studies, tmp_path / "figs")
    assert [p.stem for p in paths] == list(FIGURES)
    for p in paths:
        data = p.read_bytes()
        assert p.exists() and len(data) > 5000
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
