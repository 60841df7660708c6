"""Benchmark: reference inverse dynamics over the 1000-sample circle of Eq. (31).

All outputs of the reference (closed-loop state, driving forces, reactions, M_red,
M_CI, MCI), friction off, warm-started along the path, one core. Prints a markdown
table with the per-call breakdown. Run: ``python benchmarks/bench_reference.py``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from compare.mechanisms.pkm_3ups_up.studies import circle_states
from pinmodel import ReferenceModel


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    ref = ReferenceModel.default()
    _, r, v, a = circle_states(args.samples)
    best = {"state": np.inf, "inverse": np.inf, "reduced": np.inf, "total": np.inf}
    for _ in range(args.repeat):
        tt = {"state": 0.0, "inverse": 0.0, "reduced": 0.0}
        st = None
        t_all = time.perf_counter()
        for k in range(args.samples):
            t0 = time.perf_counter()
            st = ref.state(r[k], v[k], a[k], previous=st)
            t1 = time.perf_counter()
            ref.inverse_dynamics(st)
            t2 = time.perf_counter()
            ref.reduced(st)
            t3 = time.perf_counter()
            tt["state"] += t1 - t0
            tt["inverse"] += t2 - t1
            tt["reduced"] += t3 - t2
        tt["total"] = time.perf_counter() - t_all
        best = {k: min(best[k], tt[k]) for k in best}
    n = args.samples
    print("| step | us per state |")
    print("|---|---|")
    for k, label in (("state", "closed-loop kinematics (Newton, G, gamma, limits)"),
                     ("inverse", "inverse dynamics (F, lambda, F_a, F_b, F_n)"),
                     ("reduced", "reduced terms (M_red, h, g, M_CI, MCI)"),
                     ("total", "total")):
        print(f"| {label} | {best[k] / n * 1e6:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
