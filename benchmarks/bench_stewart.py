"""Benchmark: the 6-UPS Gough-Stewart models (reference per state, explicit batched).

Reference: one period of the study trajectory (400 samples, warm-started), with and
without the per-leg term split, by the Python reference (``evaluate``, the oracle) and
the compiled core (``evaluate_compiled``, same keys), and the compiled core on N random
workspace states. Explicit: N random workspace states (default 1e4), one call each. Prints a markdown table. Run:
``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_stewart.py [--n N]``.
"""

from __future__ import annotations

import argparse

from timing import best

from compare.mechanisms.stewart.studies import random_states, trajectory_states
from explicit.stewart import evaluate_exact, evaluate_massless_legs
from pinmodel.stewart import StewartReference
from urdf.stewart import default_stewart_params


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    p = default_stewart_params()
    ref = StewartReference.from_params(p)
    _, xt, xdt, xddt = trajectory_states(p, 400)
    x, xd, xdd = random_states(p, args.n, seed=0)
    print("| model | N | best time [s] | us per state |")
    print("|---|---|---|---|")
    for name, fn, n in (
        ("reference, every term but the split (evaluate, decompose=False)",
         lambda: ref.evaluate(xt, xdt, xddt, decompose=False), len(xt)),
        ("reference, every term (evaluate, with M_i, C_i, G_i)", lambda: ref.evaluate(xt, xdt, xddt), len(xt)),
        ("reference, compiled core, every term but the split (evaluate_compiled, decompose=False)",
         lambda: ref.evaluate_compiled(xt, xdt, xddt, decompose=False), len(xt)),
        ("reference, compiled core, every term (evaluate_compiled)",
         lambda: ref.evaluate_compiled(xt, xdt, xddt), len(xt)),
        ("reference, compiled core, every term, random states (evaluate_compiled)",
         lambda: ref.evaluate_compiled(x, xd, xdd), args.n),
        ("exact explicit, every term (evaluate_exact)", lambda: evaluate_exact(p, x, xd, xdd), args.n),
        ("massless legs, every term (evaluate_massless_legs)",
         lambda: evaluate_massless_legs(p, x, xd, xdd), args.n),
    ):
        t = best(fn, args.repeat)[0]
        print(f"| {name} | {n} | {t:.3f} | {t / n * 1e6:.3g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
