"""The standard pick-and-place cycle of Delta robots, with analytic rates (numpy only).

The test cycle robot makers quote: 25 mm up, 305 mm across, 25 mm down, and back the
same way. Here it lies in the plane y = 0, centred on x = 0 at the working height
``z0`` = -(home_height + 0.1 m) (0.9 m below the base for the default design). Each
of the six straight segments starts and ends at rest (corners not blended) with the
quintic time law s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (zero velocity and
acceleration at both ends; peak velocity 1.875 D / T, peak acceleration
5.774 D / T^2 for a segment of length D in time T): vertical segments 0.05 s,
horizontal ones 0.15 s, one cycle 0.5 s (peaks 3.8 m/s and 78 m/s^2 across, 58 m/s^2
up and down).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from urdf.errors import PkmXvalError

__all__ = ["CYCLE", "Cycle", "cycle_at", "cycle_states"]


@dataclass(frozen=True)
class Cycle:
    """Heights and times of the cycle (m, s)."""

    up: float = 0.025
    across: float = 0.305
    t_vertical: float = 0.05
    t_across: float = 0.15
    below_home: float = 0.10  # working plane below the home pose, m

    @property
    def period(self) -> float:
        return 2 * (2 * self.t_vertical + self.t_across)

    def describe(self) -> str:
        return (f"{self.up * 1e3:g} mm up, {self.across * 1e3:g} mm across, {self.up * 1e3:g} mm down and back, "
                f"quintic segments from rest to rest, {self.period:g} s")


CYCLE = Cycle()


def _segments(p, c: Cycle):
    z0 = -(p.home_height + c.below_home)
    a, b = np.array([-c.across / 2, 0.0, z0]), np.array([c.across / 2, 0.0, z0])
    up = np.array([0.0, 0.0, c.up])
    pts = [a, a + up, b + up, b, b + up, a + up, a]
    times = [c.t_vertical, c.t_across, c.t_vertical] * 2
    return pts, times


def cycle_at(p, t, c: Cycle = CYCLE):
    """(x, xdot, xddot), each (len(t), 3), of the cycle at times t (s, taken modulo the period)."""
    t = np.mod(np.atleast_1d(np.asarray(t, dtype=float)), c.period)
    pts, times = _segments(p, c)
    x, xd, xdd = np.zeros((len(t), 3)), np.zeros((len(t), 3)), np.zeros((len(t), 3))
    start = 0.0
    for k, T in enumerate(times):
        on = (t >= start) & (t < start + T) if k < len(times) - 1 else t >= start
        tau = (t[on] - start) / T
        s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
        sd = (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4) / T
        sdd = (60 * tau - 180 * tau ** 2 + 120 * tau ** 3) / T ** 2
        D = pts[k + 1] - pts[k]
        x[on] = pts[k] + s[:, None] * D
        xd[on] = sd[:, None] * D
        xdd[on] = sdd[:, None] * D
        start += T
    return x, xd, xdd


def cycle_states(p, n: int, c: Cycle = CYCLE):
    """One period of :func:`cycle_at`, n samples: (t, x, xdot, xddot); refuses a design whose
    workspace does not hold the cycle."""
    from explicit.delta import workspace_mask

    n = int(n)
    if n < 2:
        raise PkmXvalError(f"trajectory samples = {n}: need at least 2")
    t = np.arange(n) * (c.period / n)
    x, xd, xdd = cycle_at(p, t, c)
    ok = workspace_mask(p, x)
    if not ok.all():
        k = int(np.flatnonzero(~ok)[0])
        raise PkmXvalError(f"the pick-and-place cycle leaves the workspace at t = {t[k]:.3g} s "
                           f"(x = {x[k].round(4).tolist()} m)")
    return t, x, xd, xdd
