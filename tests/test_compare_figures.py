"""Figs. 6-11 as a referee holds them against the paper's: resolution and type size, the
difference panel of Fig. 6, one condition in Fig. 7, the shared axis of Fig. 8."""

from __future__ import annotations

import numpy as np
import pytest

from compare.mechanisms.pkm_3ups_up import figures as figs
from compare.mechanisms.pkm_3ups_up.studies import run_studies

matplotlib = pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def studies(params, ref):
    return run_studies(params, ref, n_circle=40, grid_step=0.2, line_step=0.1)


@pytest.fixture(scope="module")
def drawn(studies):
    """Every figure built and drawn as make_figures does (its rc settings)."""
    out = {}
    with matplotlib.rc_context(figs.RC):
        for name in figs.FIGURES:
            fig = figs.build_figure(name, studies)
            fig.canvas.draw()
            out[name] = fig
    return out


def test_pngs_are_150_dpi(studies, tmp_path):
    from PIL import Image

    paths = figs.make_figures(studies, tmp_path)
    assert [p.name for p in paths] == [f"{n}.png" for n in figs.FIGURES]
    for p in paths:
        with Image.open(p) as im:
            dpi = im.info["dpi"]  # the PNG pHYs chunk
            assert min(dpi) >= 149.9, p.name
            assert im.size[0] >= 1500, p.name  # at least 10 in wide at 150 dpi


def test_tick_labels_and_legends_are_at_least_9_pt(drawn):
    for name, fig in drawn.items():
        assert fig.dpi >= 150
        texts = []
        for ax in fig.axes:
            texts += [t for t in ax.get_xticklabels() + ax.get_yticklabels() if t.get_text()]
        for leg in fig.legends:
            texts += leg.get_texts()
        assert texts, name
        small = [(t.get_text(), t.get_fontsize()) for t in texts if t.get_fontsize() < 9]
        assert not small, (name, small[:3])


def test_fig6_has_a_printed_minus_reference_panel(drawn, studies, params):
    """The bottom row's curves equal printed minus reference, computed here from the models
    directly (the exact model stands in for the reference: it agrees to round-off)."""
    from compare.mechanisms.pkm_3ups_up.models import exact_batch, published_batch

    r, v, a = studies.circle_r, studies.circle_v, studies.circle_a
    pub, ex = published_batch(params, r, v, a), exact_batch(params, r, v, a)
    fig = drawn["fig6"]
    bottom = fig.axes[3:6]
    for ax, key, tol in zip(bottom, ("L", "Ldot", "Lddot"), (1e-9, 1e-8, 1e-7), strict=True):
        assert "printed minus reference" in ax.get_title()
        lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == len(studies.t)]
        assert len(lines) == 3
        want = (np.asarray(pub[key]) - np.asarray(ex[key])) * 1e3  # mm, mm/s, mm/s^2
        for i, ln in enumerate(lines):
            np.testing.assert_allclose(ln.get_xdata(), studies.t)
            np.testing.assert_allclose(ln.get_ydata(), want[:, i], atol=tol)
    # the velocity difference is real (J is off), not a flat zero line
    vel = [ln for ln in bottom[1].get_lines() if len(ln.get_xdata()) == len(studies.t)]
    assert max(np.abs(ln.get_ydata()).max() for ln in vel) > 1e-3


def test_fig8_shares_the_y_axis_between_reference_and_printed(drawn, studies):
    fig = drawn["fig8"]
    a0, a1, a2 = fig.axes[:3]
    assert a0.get_shared_y_axes().joined(a0, a1)
    assert not a2.get_shared_y_axes().joined(a0, a2)  # the reference's own axis shows its shape
    ref = np.asarray(studies.circle["reference"]["MCI"])
    pub = np.asarray(studies.circle["published"]["MCI"])
    lo, hi = a0.get_ylim()
    assert a1.get_ylim() == (lo, hi)
    assert lo <= ref.min() and hi >= pub.max()
    assert pub.mean() > 1.8 * ref.mean()  # the factor the shared axis makes visible
    lo2, hi2 = a2.get_ylim()
    assert hi2 - lo2 < 0.5 * (hi - lo)


def test_fig7_draws_every_curve_under_one_condition(params, studies, ref):
    """fig7_curves: the reference curve is the friction-off reference even when a
    friction-on batch is given, the exact curve is friction off too; the figure says so."""
    from compare.mechanisms.pkm_3ups_up.models import exact_batch, reference_batch
    from compare.mechanisms.pkm_3ups_up.study import fig7_curves

    t, r, v, a = studies.t, studies.circle_r, studies.circle_v, studies.circle_a
    plain = reference_batch(ref, r, v, a, decompose=False)
    fric = reference_batch(ref, r, v, a, friction=True, decompose=False)
    c = fig7_curves(params, t, r, v, a, fric, plain)
    F0 = np.asarray(exact_batch(params, r, v, a, friction=False)["F"])
    scale = np.abs(F0).max()
    assert c["friction"] is False and c["summary"]["friction"] is False
    assert np.abs(c["curves"]["reference"] - F0).max() / scale < 1e-9
    assert np.abs(c["curves"]["exact"] - F0).max() / scale < 1e-9
    # friction is a visible effect, so drawing the friction-on reference would have been a different curve
    assert c["summary"]["friction_effect"] > 1e-3
    with matplotlib.rc_context(figs.RC):
        fig = figs.build_figure("fig7", studies, c)
    words = " ".join(t.get_text() for t in fig.texts)
    assert "every curve: friction off" in words
