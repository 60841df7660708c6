"""Benchmark: the exact explicit model, batched (driving forces + M_CI + MCI).

N random workspace states (default 1e5), friction off, one call; prints states/s.
Run: ``python benchmarks/bench_explicit.py [--n N]``. Single core is what the target
(>= 3e5 states/s) refers to: run with OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from explicit.pkm_3ups_up.exact import evaluate_exact, exact_forces
from explicit.pkm_3ups_up.published import evaluate_published
from urdf.pkm_3ups_up.params import default_params


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    p = default_params()
    rng = np.random.default_rng(0)
    n = args.n
    # a disc well inside the workspace of Eq. (34) around Z = 1.3 m
    rho, phi = 0.3 * np.sqrt(rng.uniform(size=n)), rng.uniform(0, 2 * np.pi, n)
    r = np.stack([rho * np.cos(phi), rho * np.sin(phi), rng.uniform(1.2, 1.4, n)], 1)
    v, a = rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(-2, 2, (n, 3))
    print("| model | N | best time [s] | states/s |")
    print("|---|---|---|---|")
    for name, fn in (("exact, fast path (exact_forces: F, reactions, M_CI, MCI)", exact_forces),
                     ("exact, every term (evaluate_exact)", evaluate_exact),
                     ("published, every term (evaluate_published)", evaluate_published)):
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = fn(p, r, v, a)
            _ = (res.F, res.M_CI, res.MCI)
            best = min(best, time.perf_counter() - t0)
        print(f"| {name} | {n} | {best:.3f} | {n / best:.3g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
