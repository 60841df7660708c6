"""Figures 6-11 of [Guo2022] redrawn from a :class:`compare.mechanisms.pkm_3ups_up.studies.Studies` (PNG, Agg).

Laid out to be held against the paper's figures: the three legs share one axis (as
the paper draws them), colour = leg, line style = model; the reference and the
printed model get their own panels wherever their scales differ, so the reference's
shape stays visible. The exact variant (which agrees with the reference to round-off)
is drawn as sparse markers on the reference. Every axis carries its unit.

What each figure must show (issue 24): Fig. 6 has a second row with the printed model
minus the reference (the dashed curves lie under the solid ones); Fig. 7 draws every
curve under one condition, friction off (the printed model has no friction terms to
repair); Fig. 8 puts the reference and the printed model on one shared y axis (the
factor of 2 between them) and the reference again on its own axis (its shape).
Resolution 150 dpi, tick labels 9 pt.

Speed: figures are built with :class:`matplotlib.figure.Figure` on the Agg canvas
(no pyplot state), with fixed margins instead of ``tight_layout`` (which redraws
every text to measure it), and with fast PNG compression.
:func:`figure_facts` returns the numbers the captions cite (for the JSON document).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from urdf.files import PNG_METADATA, replace_own

__all__ = ["FIGURES", "RC", "build_figure", "figure_facts", "make_figures"]

FIGURES = ("fig6", "fig7", "fig8", "fig9", "fig10", "fig11")
LEG_COLORS = ("tab:blue", "tab:orange", "tab:green")
_LEGS = ("L1", "L2", "L3")
_DPI = 150
_PNG = {"compress_level": 1}
_MARKS = 24  # exact-variant markers per curve
# explicit title height: matplotlib otherwise measures every axis to place titles (slow)
_RC = {"axes.titley": 1.0, "axes.titlepad": 4.0, "font.size": 10, "axes.labelsize": 10, "xtick.labelsize": 9,
       "ytick.labelsize": 9, "legend.fontsize": 9}
TICK_PT = 9  # the smallest text of a figure: tick labels, legend
RC = _RC


def _figure(w: float, h: float, **adjust):
    import matplotlib

    matplotlib.use("Agg", force=True)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=_DPI)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(**adjust)
    return fig


def _axes(fig, nrows, ncols, **kw):
    """``fig.subplots`` with at most ~5 ticks per axis (every tick is an artist to draw)."""
    from matplotlib.ticker import MaxNLocator

    axes = fig.subplots(nrows, ncols, **kw)
    for ax in np.ravel(axes):
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.yaxis.set_major_locator(MaxNLocator(5))
    return axes


def _save(fig, out_dir: Path, name: str, paths: list) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, dpi=_DPI, format="png", pil_kwargs=_PNG, metadata=PNG_METADATA)
    paths.append(replace_own(out_dir / f"{name}.png", buf.getvalue()))


def _values(batch, key):
    """(values with NaN where undefined, any defined) of a batch key; (None, False) if absent."""
    if batch is None or key not in batch.values:
        return None, False
    v = np.array(batch[key], dtype=float)
    m = np.asarray(batch.mask(key), bool)
    v[~m] = np.nan
    return v, bool(m.any())


def _every(n: int) -> int:
    return max(1, n // _MARKS)


def _legs(ax, x, v, *, model: str, scale: float = 1.0, legs=(0, 1, 2)):
    """The three legs of ``v`` (n, 3) on one axis in the style of ``model``."""
    for i in legs:
        y = v[:, i] * scale
        if model == "reference":
            ax.plot(x, y, color=LEG_COLORS[i], lw=1.8, label=_LEGS[i])
        elif model == "exact":
            ax.plot(x, y, ls="none", marker="o", ms=3.5, mfc="none", mec="k", mew=0.7,
                    markevery=(i * _every(len(x)) // 3, _every(len(x))))
        else:
            ax.plot(x, y, color=LEG_COLORS[i], lw=1.2, ls="--")


def _style_legend(fig, models, extra=None, y=0.995):
    """One legend for the figure: colour = leg, style = model."""
    from matplotlib.lines import Line2D

    h = [Line2D([], [], color=c, lw=2) for c in LEG_COLORS]
    lab = list(_LEGS)
    names = {"reference": "reference (solid)", "exact": "exact variant (markers)",
             "published": "printed model (dashed)"}
    for m in models:
        if m == "reference":
            h.append(Line2D([], [], color="0.3", lw=1.8))
        elif m == "exact":
            h.append(Line2D([], [], ls="none", marker="o", mfc="none", mec="k"))
        else:
            h.append(Line2D([], [], color="0.3", lw=1.2, ls="--"))
        lab.append(extra.get(m, names[m]) if extra else names[m])
    fig.legend(h, lab, loc="upper center", ncol=len(lab), fontsize=TICK_PT, frameon=False, bbox_to_anchor=(0.5, y))


def _circle_models(S):
    return [m for m in ("reference", "exact", "published") if m in S.models]


# ------------------------------------------------------------------ figures
def _fig6(S):
    """Top: l_i, dl_i/dt, d2l_i/dt2 of every model; bottom: printed minus reference."""
    fig = _figure(12, 5.6, left=0.07, right=0.99, bottom=0.09, top=0.88, wspace=0.3, hspace=0.35)
    axes = _axes(fig, 2, 3, sharex=True)
    rows = (("L", "leg length l_i [mm]", "mm"), ("Ldot", "leg velocity dl_i/dt [mm/s]", "mm/s"),
            ("Lddot", "leg accel. d2l_i/dt2 [mm/s^2]", "mm/s^2"))
    models = _circle_models(S)
    for k, (key, label, unit) in enumerate(rows):
        ax, dax = axes[0, k], axes[1, k]
        for m in models:
            v, ok = _values(S.circle.get(m), key)
            if ok:
                _legs(ax, S.t, v, model=m, scale=1e3)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ref, ok_r = _values(S.circle.get("reference"), key)
        pub, ok_p = _values(S.circle.get("published"), key)
        if ok_r and ok_p:
            d = (pub - ref) * 1e3
            for i in range(3):
                dax.plot(S.t, d[:, i], color=LEG_COLORS[i], lw=1.2)
        dax.axhline(0.0, color="0.5", lw=0.6)
        dax.set_title("printed minus reference", fontsize=TICK_PT)
        dax.set_ylabel(f"difference [{unit}]")
        dax.set_xlabel("t [s]")
        dax.grid(alpha=0.3)
    _style_legend(fig, models)
    return fig


def _fig7(S, forces):
    """Driving forces on the circle, every curve under one condition (friction off)."""
    fig = _figure(12, 3.7, left=0.07, right=0.99, bottom=0.15, top=0.8, wspace=0.28)
    axes = _axes(fig, 1, 3, sharex=True)
    t = forces["t"]
    c = forces["curves"]
    for i, ax in enumerate(axes):
        ax.plot(t, c["reference"][:, i], color="k", lw=2.0)
        ax.plot(t, c["exact"][:, i], ls="none", marker="o", ms=3.5, mfc="none", mec="tab:orange", mew=0.9,
                markevery=_every(len(t)))
        ax.plot(t, c["printed_repaired"][:, i], color="tab:blue", lw=1.3, ls="--")
        ax.set_title(f"leg {_LEGS[i]}", fontsize=TICK_PT)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"driving force F_{i + 1} [N]")
        ax.grid(alpha=0.3)
    from matplotlib.lines import Line2D

    h = [Line2D([], [], color="k", lw=2),
         Line2D([], [], ls="none", marker="o", mfc="none", mec="tab:orange"),
         Line2D([], [], color="tab:blue", ls="--")]
    cond = "friction " + ("on" if forces.get("friction") else "off")
    fig.legend(h, ["reference", "exact variant", "printed model, only the projection of Eq. 25 repaired"],
               loc="upper center", ncol=3, fontsize=TICK_PT, frameon=False, bbox_to_anchor=(0.5, 0.995))
    fig.text(0.5, 0.865, f"every curve: {cond}", ha="center", fontsize=TICK_PT)
    return fig


def _pair(S, fig, axes, x, batches, key, xlabel, ylabel):
    """Left: reference (+ exact markers); right: printed model; each on its own y axis."""
    left = [m for m in ("reference", "exact") if m in S.models]
    for m in left:
        v, ok = _values(batches.get(m), key)
        if ok:
            _legs(axes[0], x, v, model=m)
    v, ok = _values(batches.get("published"), key)
    if "published" in S.models:
        if ok:
            _legs(axes[1], x, v, model="published")
        else:
            axes[1].text(0.5, 0.5, "undefined", ha="center", va="center", transform=axes[1].transAxes)
    for ax, name in zip(axes, ("reference and exact variant", "printed model"), strict=True):
        ax.set_title(name, fontsize=TICK_PT)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)


def _fig8(S):
    """Left and middle: the reference and the printed model on one shared y axis (the factor
    between them shows); right: the reference on its own axis (its shape shows)."""
    import math

    fig = _figure(13, 3.7, left=0.06, right=0.99, bottom=0.15, top=0.8, wspace=0.25)
    axes = _axes(fig, 1, 3, sharex=True)
    axes[1].sharey(axes[0])
    _pair(S, fig, axes[:2], S.t, S.circle, "MCI", "t [s]", "MCI_i [-]")
    for ax in axes[:2]:
        ax.axhline(math.log(1.5), color="0.4", lw=0.8, ls=":")
    axes[0].set_title("reference and exact variant (shared y axis)", fontsize=TICK_PT)
    axes[1].set_title("printed model (shared y axis); dotted: ln 1.5", fontsize=TICK_PT)
    for m in ("reference", "exact"):
        v, ok = _values(S.circle.get(m), "MCI")
        if ok and m in S.models:
            _legs(axes[2], S.t, v, model=m)
    axes[2].set_title("reference, own y axis", fontsize=TICK_PT)
    axes[2].set_xlabel("t [s]")
    axes[2].set_ylabel("MCI_i [-]")
    axes[2].grid(alpha=0.3)
    _style_legend(fig, _circle_models(S))
    return fig


def _fig9(S):
    fig = _figure(11, 6.2, left=0.07, right=0.99, bottom=0.08, top=0.89, wspace=0.22, hspace=0.45)
    axes = _axes(fig, 2, 2)
    for r, ax_name in enumerate(("x", "y")):
        ln = S.lines[ax_name]
        other = "Y" if ax_name == "x" else "X"
        _pair(S, fig, axes[r], ln.s * 1e3, S.line_batches[ax_name], "MCI",
              f"{ax_name.upper()} [mm] ({other} = 0, Z = {ln.z * 1e3:.0f} mm)", "MCI_i [-]")
    _style_legend(fig, _circle_models(S))
    return fig


def _extent(grid):
    step = grid.step * 1e3
    return (grid.x[0] * 1e3 - step / 2, grid.x[-1] * 1e3 + step / 2,
            grid.y[0] * 1e3 - step / 2, grid.y[-1] * 1e3 + step / 2)


def _map_rows(S):
    return [m for m in ("reference", "published") if m in S.models]


def _maps(fig, rows, cols, panels, row_labels, col_titles, cbar_label):
    """A grid of maps; ``panels[r][c]`` = (grid, values (N,)); one colour scale per row."""
    axes = _axes(fig, len(rows), len(cols), squeeze=False, sharex=True, sharey=True)
    for r in range(len(rows)):
        vals = [v for _, v in panels[r] if v is not None and np.isfinite(v).any()]
        lo = min(np.nanmin(v) for v in vals) if vals else 0.0
        hi = max(np.nanmax(v) for v in vals) if vals else 1.0
        im = None
        for c in range(len(cols)):
            ax = axes[r, c]
            g, v = panels[r][c]
            if v is None:
                ax.set_axis_off()
                continue
            im = ax.imshow(g.to_map(v), origin="lower", extent=_extent(g), aspect="equal", vmin=lo, vmax=hi,
                           cmap="viridis", interpolation="nearest")
            ax.set_title(f"{row_labels[r]}: {col_titles[c]}", fontsize=TICK_PT)
            if r == len(rows) - 1:
                ax.set_xlabel("X [mm]")
            if c == 0:
                ax.set_ylabel("Y [mm]")
        if im is not None:
            cb = fig.colorbar(im, ax=list(axes[r]), fraction=0.025, pad=0.015)
            cb.set_label(cbar_label)
    return axes


def _fig10(S):
    g = S.plane(1.3)
    rows = _map_rows(S)
    fig = _figure(13, 3.3 * len(rows) + 0.3, left=0.06, right=0.93, bottom=0.1, top=0.93, wspace=0.12,
                  hspace=0.16)
    panels = []
    for m in rows:
        v, ok = _values(S.plane_batches[g.z].get(m), "MCI")
        cols = [None] * 4 if not ok else [v[:, 0], v[:, 1], v[:, 2], np.nanmean(v, axis=1)]
        panels.append([(g, c) for c in cols])
    _maps(fig, rows, range(4), panels, ["reference" if m == "reference" else "printed" for m in rows],
          ["MCI_1", "MCI_2", "MCI_3", "mean of MCI_1..3"], "MCI [-]")
    return fig


def _fig11(S):
    zs = sorted(S.planes)
    rows = _map_rows(S)
    fig = _figure(3.3 * len(zs) + 1.2, 3.3 * len(rows) + 0.3, left=0.08, right=0.9, bottom=0.1, top=0.93,
                  wspace=0.12, hspace=0.16)
    panels = []
    for m in rows:
        row = []
        for z in zs:
            v, ok = _values(S.plane_batches[z].get(m), "MCI")
            row.append((S.planes[z], v[:, 1] if ok else None))
        panels.append(row)
    _maps(fig, rows, zs, panels, ["reference" if m == "reference" else "printed" for m in rows],
          [f"Z = {z * 1e3:.0f} mm" for z in zs], "MCI_2 [-]")
    return fig


def make_figures(studies, out_dir, *, forces: dict | None = None) -> list[Path]:
    """Write fig6.png .. fig11.png into ``out_dir`` (created); return their paths.

    ``forces``: the Fig. 7 curves (``{"t", "curves": {"reference", "exact",
    "printed_repaired"}}``, each (n, 3) N, as built by ``compare.check``); without it
    Fig. 7 shows the study circle's own forces (reference and exact; the printed model
    has none).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    S = studies
    import matplotlib

    paths: list[Path] = []
    with matplotlib.rc_context(_RC):
        for name in FIGURES:
            _save(build_figure(name, S, forces), out, name, paths)
    return paths


def build_figure(name: str, studies, forces: dict | None = None):
    """The matplotlib Figure ``name`` (one of :data:`FIGURES`); call it inside
    ``matplotlib.rc_context(RC)`` as :func:`make_figures` does (fonts, tick sizes)."""
    S = studies
    if forces is None:
        ref, _ = _values(S.circle.get("reference", S.circle.get("exact")), "F")
        ex, _ = _values(S.circle.get("exact", S.circle.get("reference")), "F")
        forces = {"t": S.t, "friction": S.friction,
                  "curves": {"reference": ref, "exact": ex, "printed_repaired": np.full_like(ref, np.nan)}}
    builders = {"fig6": lambda: _fig6(S), "fig7": lambda: _fig7(S, forces), "fig8": lambda: _fig8(S),
                "fig9": lambda: _fig9(S), "fig10": lambda: _fig10(S), "fig11": lambda: _fig11(S)}
    return builders[name]()


def _maxdiff(a, b):
    if a is None or b is None:
        return None
    d = np.abs(np.asarray(a, float) - np.asarray(b, float))
    d = d[np.isfinite(d)]
    return float(d.max()) if d.size else None


def _rng(v):
    if v is None:
        return None
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    return [float(v.min()), float(v.max())] if v.size else None


def figure_facts(studies) -> dict:
    """The numbers the figure captions cite (JSON-ready): per figure, ranges of the
    plotted quantities per model and the largest |exact - reference| difference."""
    S = studies
    out: dict = {}

    def get(b, key):
        return _values(b, key)[0] if b is not None else None

    c = S.circle
    out["fig6"] = {f"{k}_max_diff_published": _maxdiff(get(c.get("published"), k), get(c.get("reference"), k))
                   for k in ("L", "Ldot", "Lddot")}
    out["fig6"].update({f"{k}_max_diff_exact": _maxdiff(get(c.get("exact"), k), get(c.get("reference"), k))
                        for k in ("L", "Ldot", "Lddot")})
    out["fig8"] = {f"MCI_range_{m}": _rng(get(c.get(m), "MCI")) for m in S.models}
    out["fig8"]["MCI_max_diff_exact"] = _maxdiff(get(c.get("exact"), "MCI"), get(c.get("reference"), "MCI"))
    f9 = {}
    for ax in S.lines:
        b = S.line_batches[ax]
        for m in S.models:
            f9[f"{ax}_MCI_range_{m}"] = _rng(get(b.get(m), "MCI"))
        f9[f"{ax}_MCI_max_diff_exact"] = _maxdiff(get(b.get("exact"), "MCI"), get(b.get("reference"), "MCI"))
        f9[f"{ax}_span_mm"] = [float(S.lines[ax].s.min() * 1e3), float(S.lines[ax].s.max() * 1e3)]
    out["fig9"] = f9
    g = S.plane(1.3)
    pb = S.plane_batches[g.z]
    mean = {m: (np.nanmean(get(pb.get(m), "MCI"), axis=1) if get(pb.get(m), "MCI") is not None else None)
            for m in S.models}
    out["fig10"] = {"z_mm": g.z * 1e3, "step_mm": g.step * 1e3, "n_points": int(g.n)}
    out["fig10"].update({f"mean_range_{m}": _rng(mean[m]) for m in S.models})
    out["fig10"]["MCI_max_diff_exact"] = _maxdiff(get(pb.get("exact"), "MCI"), get(pb.get("reference"), "MCI"))
    f11 = {"z_mm": [z * 1e3 for z in sorted(S.planes)]}
    for m in S.models:
        f11[f"MCI2_range_{m}"] = _rng(np.concatenate([
            get(S.plane_batches[z].get(m), "MCI")[:, 1] for z in sorted(S.planes)
            if get(S.plane_batches[z].get(m), "MCI") is not None] or [np.zeros(0)]))
    f11["MCI_max_diff_exact"] = max((d for z in S.planes if (d := _maxdiff(
        get(S.plane_batches[z].get("exact"), "MCI"), get(S.plane_batches[z].get("reference"), "MCI"))) is not None),
        default=None)
    out["fig11"] = f11
    return out
