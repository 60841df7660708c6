"""The lumping study's figure (PNG, Agg): ``delta_lumping_split.png``.

One panel per set of states (the pick-and-place cycle, random workspace states): the
lumped model's largest torque error relative to the reference's largest torque,
against the split ratio s (fraction of each rod's mass at the elbow), one curve per
forearm-to-platform mass ratio; the default s = 2/3 dashed, each curve's best s marked.
Written to a temporary name and renamed (:func:`urdf.files.replace_own`).
"""

from __future__ import annotations

import io
from pathlib import Path

FIGURE = "delta_lumping_split"
_DPI = 90


def make_lumping_figure(study: dict, out_dir) -> Path:
    """Write :data:`FIGURE` ``.png`` into ``out_dir`` from :func:`lumping_study`'s result."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from urdf.files import PNG_METADATA, replace_own

    sets = list(study["sets"])
    fig, axes = plt.subplots(1, len(sets), figsize=(5.2 * len(sets), 4.2), squeeze=False)
    s = study["splits"]
    for ax, name in zip(axes[0], sets, strict=True):
        for row in study["mass_ratios"]:
            r = row["sets"][name]
            line, = ax.plot(s, 100 * r["sweep_max_rel"], lw=1.4,
                            label=f"6 m_rod / m_platform = {row['ratio']:g} (m_platform {row['m_platform']:.3g} kg)")
            b = r["best_for_max"]
            ax.plot([b["split"]], [100 * b["max_rel"]], "o", color=line.get_color(), ms=5)
        ax.axvline(study["sets"][name]["default_split"], color="k", ls="--", lw=0.9, label="Codourey's 2/3")
        ax.set_xlabel("split ratio s (fraction of each rod's mass at the elbow)")
        ax.set_ylabel("max |tau_lumped - tau_ref| / max |tau_ref|  [%]")
        ax.set_title(f"{name}: {study['sets'][name]['n']} states", fontsize=10)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Lumped-mass Delta model: torque error against the split ratio (dots: best split)")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI, metadata=PNG_METADATA)
    plt.close(fig)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return replace_own(out / f"{FIGURE}.png", buf.getvalue())
