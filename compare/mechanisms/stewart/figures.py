"""Figures of the Stewart-platform check (PNG, Agg), from a :class:`StewartStudy`.

(The study is passed in, its class not imported: ``studies`` imports this module for its
``--figures``, and a type hint here would close an import circle.)

- ``stewart_F_trajectory``: driving forces F_1..F_6 over one period of the trajectory;
- ``stewart_MCI_trajectory``: coupling indices MCI_1..MCI_6 over the same period;
- ``stewart_F_slice``: at rest over the home-height slice, the reference's largest
  driving force and the massless-legs error max_j |dF_j|;
- ``stewart_MCI_slice``: the reference's largest MCI_j and the massless-legs error
  max_j |dMCI_j| over the slice.

Curves overlay the reference and every explicit variant. Files of these names in the
output directory are replaced (written to a temporary name, then renamed); nothing
else is touched.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

__all__ = ["STEWART_FIGURES", "make_stewart_figures"]

STEWART_FIGURES = ("stewart_F_trajectory", "stewart_MCI_trajectory", "stewart_F_slice", "stewart_MCI_slice")
_STYLE = {
    "reference": {"color": "black", "lw": 2.2, "ls": "-", "label": "reference (Pinocchio)"},
    "exact": {"color": "tab:orange", "lw": 1.2, "ls": "--", "label": "exact explicit"},
    "massless_legs": {"color": "tab:blue", "lw": 1.2, "ls": ":", "label": "massless legs"},
}
_DPI = 90


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out_dir: Path, name: str, paths: list) -> None:
    from urdf.files import PNG_METADATA, replace_own

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI, metadata=PNG_METADATA)
    _plt().close(fig)
    paths.append(replace_own(out_dir / f"{name}.png", buf.getvalue()))


def _trajectory(study, key: str, ylabel: str, title: str):
    plt = _plt()
    n = study.n_trajectory
    fig, axes = plt.subplots(2, 3, figsize=(11, 6), sharex=True)
    models = {"reference": study.ref, **study.variants}
    for j, ax in enumerate(axes.ravel()):
        for name, vals in models.items():
            ax.plot(study.t, vals[key][:n, j], **_STYLE[name])
        ax.set_title(f"L{j + 1}")
        ax.grid(alpha=0.3)
        if j >= 3:
            ax.set_xlabel("t [s]")
        if j % 3 == 0:
            ax.set_ylabel(ylabel)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _maps(study, key: str, label: str, title: str):
    plt = _plt()
    sl = study.slice
    ref = np.abs(study.slice_ref[key]).max(axis=1)
    err = np.abs(study.slice_variants["massless_legs"][key] - study.slice_ref[key]).max(axis=1)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    ext = [sl.X.min(), sl.X.max(), sl.Y.min(), sl.Y.max()]
    for ax, vals, name in ((axes[0], ref, f"reference: max_j {label}"),
                           (axes[1], err, f"massless legs: max_j |error of {label}|")):
        im = ax.imshow(sl.to_map(vals), origin="lower", extent=ext, cmap="viridis")
        fig.colorbar(im, ax=ax, shrink=0.85)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def make_stewart_figures(study, out_dir) -> list[Path]:
    """Write :data:`STEWART_FIGURES` into ``out_dir`` (created if missing); return the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    z = study.slice.x[0, 2]
    paths: list[Path] = []
    _save(_trajectory(study, "F", "F [N]", "Driving forces over one period of the trajectory"), out_dir,
          STEWART_FIGURES[0], paths)
    _save(_trajectory(study, "MCI", "MCI", "Coupling indices over one period of the trajectory"), out_dir,
          STEWART_FIGURES[1], paths)
    _save(_maps(study, "F", "F_j [N]", f"Driving forces at rest, level platform, z = {z:.3g} m"), out_dir,
          STEWART_FIGURES[2], paths)
    _save(_maps(study, "MCI", "MCI_j", f"Coupling indices, level platform, z = {z:.3g} m"), out_dir,
          STEWART_FIGURES[3], paths)
    return paths
