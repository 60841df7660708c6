"""Figures 6-11 of [Guo2022] redrawn from a :class:`compare.studies.Studies` (PNG, Agg).

Every panel overlays (or, for maps, sets side by side) the reference, the exact
explicit model and the published model where that model defines the quantity.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["FIGURES", "make_figures"]

FIGURES = ("fig6", "fig7", "fig8", "fig9", "fig10", "fig11")
_STYLE = {
    "reference": {"color": "black", "lw": 2.2, "ls": "-", "label": "reference (Pinocchio)"},
    "exact": {"color": "tab:orange", "lw": 1.2, "ls": "--", "label": "exact explicit"},
    "published": {"color": "tab:blue", "lw": 1.2, "ls": ":", "label": "published (as printed)"},
}
_LEGS = ("L1", "L2", "L3")
_DPI = 90


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _masked(batch, key):
    v = np.array(batch[key], dtype=float)
    m = batch.mask(key)
    v[~m] = np.nan
    return v, bool(m.any())


def _save(fig, out_dir: Path, name: str, paths: list):
    path = out_dir / f"{name}.png"
    fig.savefig(path, dpi=_DPI)
    _plt().close(fig)
    paths.append(path)


def _curves(ax, x, batches, key, leg, models, scale=1.0):
    """Plot ``key[:, leg]`` of each model; returns the models that had nothing defined."""
    missing = []
    for m in models:
        b = batches.get(m)
        if b is None or key not in b.values:
            missing.append(m)
            continue
        v, ok = _masked(b, key)
        if not ok:
            missing.append(m)
            continue
        st = _STYLE[m]
        ax.plot(x, v[:, leg] * scale, color=st["color"], lw=st["lw"], ls=st["ls"], label=st["label"])
    return missing


def _legend_note(ax, missing):
    h, _ = ax.get_legend_handles_labels()
    if h:
        ax.legend(fontsize=7, loc="best")
    if missing:
        ax.text(0.01, 0.01, "undefined: " + ", ".join(missing), transform=ax.transAxes, fontsize=7,
                color="tab:red", va="bottom")


def _fig_circle(S, key, unit, scale, title, ylabel):
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), sharex=True)
    for i, ax in enumerate(axes):
        missing = _curves(ax, S.t, S.circle, key, i, S.models, scale)
        ax.set_title(f"{_LEGS[i]}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{ylabel}_{i + 1} [{unit}]")
        ax.grid(alpha=0.3)
        _legend_note(ax, missing)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _fig6(S):
    plt = _plt()
    fig, axes = plt.subplots(3, 3, figsize=(12, 8), sharex=True)
    rows = (("L", "l", "mm", 1e3), ("Ldot", "ldot", "mm/s", 1e3), ("Lddot", "lddot", "mm/s^2", 1e3))
    for r, (key, sym, unit, sc) in enumerate(rows):
        for i in range(3):
            ax = axes[r, i]
            missing = _curves(ax, S.t, S.circle, key, i, S.models, sc)
            ax.set_ylabel(f"{sym}_{i + 1} [{unit}]")
            ax.grid(alpha=0.3)
            if r == 0:
                ax.set_title(_LEGS[i])
                _legend_note(ax, missing)
            if r == 2:
                ax.set_xlabel("t [s]")
    fig.suptitle("Fig. 6: leg length, velocity and acceleration on the circle of Eq. (31)", fontsize=10)
    fig.tight_layout()
    return fig


def _fig9(S):
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5))
    for r, ax_name in enumerate(("x", "y")):
        ln = S.lines[ax_name]
        for i in range(3):
            ax = axes[r, i]
            missing = _curves(ax, ln.s * 1e3, S.line_batches[ax_name], "MCI", i, S.models)
            other = "Y" if ax_name == "x" else "X"
            ax.set_xlabel(f"{ax_name.upper()} [mm] ({other} = 0, Z = {ln.z * 1e3:.0f} mm)")
            ax.set_ylabel(f"MCI_{i + 1} [-]")
            ax.grid(alpha=0.3)
            if r == 0:
                ax.set_title(_LEGS[i])
            _legend_note(ax, missing)
    fig.suptitle("Fig. 9: MCI along X and along Y on the plane Z = 1300 mm (at rest)", fontsize=10)
    fig.tight_layout()
    return fig


def _map(ax, grid, values, vmin=None, vmax=None):
    img = grid.to_map(values)
    step = grid.step * 1e3
    extent = (grid.x[0] * 1e3 - step / 2, grid.x[-1] * 1e3 + step / 2,
              grid.y[0] * 1e3 - step / 2, grid.y[-1] * 1e3 + step / 2)
    im = ax.imshow(img, origin="lower", extent=extent, aspect="equal", vmin=vmin, vmax=vmax, cmap="viridis")
    ax.set_xlabel("X [mm]")
    ax.set_ylabel("Y [mm]")
    return im


def _fig10(S):
    plt = _plt()
    g = S.plane(1.3)
    models = list(S.models)
    fig, axes = plt.subplots(len(models), 4, figsize=(14, 3.3 * len(models)), squeeze=False)
    for r, m in enumerate(models):
        b = S.plane_batches[g.z].get(m)
        if b is None:
            continue
        v, ok = _masked(b, "MCI")
        cols = [v[:, 0], v[:, 1], v[:, 2], np.nanmean(v, axis=1) if ok else v[:, 0]]
        lo = np.nanmin(v) if ok else 0.0
        hi = np.nanmax(v) if ok else 1.0
        for c, vals in enumerate(cols):
            ax = axes[r, c]
            im = _map(ax, g, vals, lo, hi)
            name = f"MCI_{c + 1}" if c < 3 else "mean MCI"
            ax.set_title(f"{m}: {name}" + ("" if ok else " (undefined)"), fontsize=9)
            fig.colorbar(im, ax=ax, shrink=0.8, label="MCI [-]")
    fig.suptitle(f"Fig. 10: MCI maps on the plane Z = {g.z * 1e3:.0f} mm (grid step {g.step * 1e3:.0f} mm, "
                 "blank = outside Eq. 34)", fontsize=10)
    fig.tight_layout()
    return fig


def _fig11(S):
    plt = _plt()
    zs = sorted(S.planes)
    fig, axes = plt.subplots(len(S.models), len(zs), figsize=(4.3 * len(zs), 3.3 * len(S.models)),
                             squeeze=False)
    for r, m in enumerate(S.models):
        vals = []
        for z in zs:
            b = S.plane_batches[z].get(m)
            vals.append(_masked(b, "MCI") if b is not None else (None, False))
        defined = [v[:, 1] for v, ok in vals if ok]
        lo = min(np.nanmin(x) for x in defined) if defined else 0.0
        hi = max(np.nanmax(x) for x in defined) if defined else 1.0
        for c, z in enumerate(zs):
            ax = axes[r, c]
            v, ok = vals[c]
            if v is None:
                ax.set_axis_off()
                continue
            im = _map(ax, S.planes[z], v[:, 1], lo, hi)
            ax.set_title(f"{m}: MCI_2, Z = {z * 1e3:.0f} mm" + ("" if ok else " (undefined)"), fontsize=9)
            fig.colorbar(im, ax=ax, shrink=0.8, label="MCI_2 [-]")
    fig.suptitle("Fig. 11: MCI_2 on the planes Z = 1200, 1300, 1400 mm (common colour scale per row)",
                 fontsize=10)
    fig.tight_layout()
    return fig


def make_figures(studies, out_dir) -> list[Path]:
    """Write fig6.png .. fig11.png into ``out_dir`` (created); return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    S = studies
    paths: list[Path] = []
    _save(_fig6(S), out, "fig6", paths)
    _save(_fig_circle(S, "F", "N", 1.0, "Fig. 7: driving forces on the circle (F_i > 0 pushes the rod out "
                      f"along e_i; friction {'on' if S.friction else 'off'})", "F"), out, "fig7", paths)
    _save(_fig_circle(S, "MCI", "-", 1.0, "Fig. 8: MCI along the circular path", "MCI"), out, "fig8", paths)
    _save(_fig9(S), out, "fig9", paths)
    _save(_fig10(S), out, "fig10", paths)
    _save(_fig11(S), out, "fig11", paths)
    return paths
