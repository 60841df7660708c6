"""Benchmark: ``pkm-xval sensitivity``'s table, one implementation for every mechanism.

For each installed mechanism (or ``--mechanisms``), the default table (every declared
parameter, the declared states, 100 trajectory samples) on both backends: the declared
states, then :func:`compare.sensitivity.sensitivity_table`, the best of ``--repeat``
wall times. Prints a markdown table. Run:
``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_sensitivity.py``.
"""

from __future__ import annotations

import argparse
import time

from compare import mechanisms
from compare.sensitivity import sensitivity_table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--mechanisms", default=None, help="comma list (default: every installed one)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    names = args.mechanisms.split(",") if args.mechanisms else sorted(mechanisms.available())
    print(f"| mechanism | backend | rows | seconds (best of {args.repeat}) |")
    print("|---|---|---|---|")
    for name in names:
        mech = mechanisms.get(name)
        p = mech.default_params()
        for backend in ("compiled", "python"):
            best, rows = float("inf"), 0
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                st = mech.sensitivity_setup().states(mech, p, {}, mech.dynamics(p), 100, backend)
                rows = len(sensitivity_table(mech, p, backend=backend, states=st)["rows"])
                best = min(best, time.perf_counter() - t0)
            print(f"| {name} | {backend} | {rows} | {best:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
