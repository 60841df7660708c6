"""The paper's check states besides the Eq. 31 circle: random workspace states, and the
mechanism's full title as the check documents name it.

(Were in ``compare.check``, which the mechanism's own modules imported for them: an import
circle between the command and the mechanism; ``compare.check`` re-exports both names.)
"""

from __future__ import annotations

import numpy as np

MECHANISM = "3UPS/UP parallel manipulator (Guo, Cheng, Pang, MMT 167 (2022) 104509)"


def random_states(params, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random poses inside the workspace (Eq. 34) with velocities up to 0.5 m/s and
    accelerations up to 2 m/s^2 per component: states with vertical motion, which the
    planar circle never exercises."""
    from explicit.pkm_3ups_up.geometry import pose
    from urdf.errors import PoseError, WorkspaceError

    rng = np.random.default_rng(seed)
    if n == 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3))
    keep = []
    for _ in range(50):  # bounded: a mechanism whose workspace misses the box must not hang
        cand = rng.uniform([-0.35, -0.35, 1.1], [0.35, 0.35, 1.55], size=(4 * n, 3))
        for c in cand:
            try:
                pose(params, c[None])
            except PoseError:
                continue
            keep.append(c)
            if len(keep) == n:
                break
        if len(keep) == n:
            break
    else:
        raise WorkspaceError("random states", "workspace points found in the box X, Y in [-0.35, 0.35] m, "
                             "Z in [1.1, 1.55] m", len(keep), (n, n))
    r = np.array(keep)
    return r, rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(-2.0, 2.0, (n, 3))
