"""Generic figures of any mechanism: declared terms along its trajectory, every model overlaid.

A mechanism lists the terms worth a figure in ``Mechanism.figure_terms`` (names of
its registry); each becomes one PNG with one panel per component (actuator / leg),
the reference solid and each explicit variant dashed, against the trajectory time.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from urdf.files import PNG_METADATA, replace_own

_STYLE = {"reference": dict(color="black", lw=1.6)}
_VARIANT_STYLES = (dict(color="tab:blue", ls="--", lw=1.2), dict(color="tab:red", ls=":", lw=1.4),
                   dict(color="tab:green", ls="-.", lw=1.2))


def trajectory_figures(mech, states, batches: dict, out_dir: str | Path) -> list[Path]:
    """One figure per ``mech.figure_terms`` entry over the trajectory part of ``states``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    on_path = np.isfinite(states.t)
    if not on_path.any():
        return []
    t = states.t[on_path]
    by_name = {term.name: term for term in mech.terms}
    paths = []
    for name in getattr(mech, "figure_terms", ()):
        term = by_name[name]
        ref = batches["reference"]
        if term.key not in ref.values:
            continue
        y = ref[term.key][on_path].reshape(on_path.sum(), -1)
        k = y.shape[1]
        fig, axes = plt.subplots(k, 1, figsize=(7.0, 1.2 + 1.3 * k), sharex=True, squeeze=False)
        for model, b in batches.items():
            if term.key not in b.values:
                continue
            style = _STYLE.get(model) or _VARIANT_STYLES[list(batches).index(model) % len(_VARIANT_STYLES)]
            vals = np.where(b.mask(term.key)[on_path, None], b[term.key][on_path].reshape(on_path.sum(), -1),
                            np.nan)
            for j in range(k):
                axes[j, 0].plot(t, vals[:, j], label=model, **style)
        for j in range(k):
            axes[j, 0].set_ylabel(f"{name}[{j + 1}] [{term.unit or '-'}]")
            axes[j, 0].grid(alpha=0.3)
        axes[-1, 0].set_xlabel("t [s]")
        axes[0, 0].legend(loc="upper right", fontsize=8)
        fig.suptitle(f"{mech.name}: {name} ({term.meaning}) along the trajectory", fontsize=10)
        fig.subplots_adjust(left=0.14, right=0.97, top=1 - 0.5 / (1.2 + 1.3 * k), bottom=0.5 / (1.2 + 1.3 * k),
                            hspace=0.15)
        buf = io.BytesIO()
        fig.savefig(buf, dpi=90, format="png", metadata=PNG_METADATA)
        plt.close(fig)
        paths.append(replace_own(out / f"{mech.name}_{name}_trajectory.png", buf.getvalue()))
    return paths
