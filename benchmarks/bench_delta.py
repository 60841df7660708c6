"""Benchmark: the Delta robot's models (reference per state on both backends, explicit batched).

Reference: the pick-and-place cycle (500 samples) and N random workspace states, every
declared term (``Delta.reference_batch``: 12 terms, 9 angular and 10 centroid Jacobians),
by the compiled core and by the Python reference; also the compiled core alone
(``CompiledModel.evaluate``, arrays, no term mapping). Explicit: ``exact`` and ``lumped``
at N states, one call each. Prints a markdown table. Run:
``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_delta.py [--n N]``.
"""

from __future__ import annotations

import argparse

from timing import best

from compare.mechanisms.delta import MECHANISM as delta
from explicit.delta import evaluate_exact, evaluate_lumped
from pinmodel import compiled


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--python-n", type=int, default=500, help="states for the Python reference")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    p = delta.default_params()
    ref = delta.reference(p)
    cyc = delta.trajectory(500, p)
    rnd = delta.random_states(p, args.n, 0, ref)
    core = compiled.compiled_of(ref, ref.m, ref)
    print("| model | states | best time [s] | us per state |")
    print("|---|---|---|---|")
    cases = (
        ("reference, compiled, every term, cycle", cyc, lambda s: delta.reference_batch(
            p, s.x, s.xdot, s.xddot, ref=ref, backend="compiled"), cyc.n),
        ("reference, compiled, every term, random", rnd, lambda s: delta.reference_batch(
            p, s.x, s.xdot, s.xddot, ref=ref, backend="compiled"), rnd.n),
        ("reference, compiled core only (arrays), random", rnd, lambda s: core.evaluate(
            s.x, s.xdot, s.xddot), rnd.n),
        ("reference, Python, every term, random", rnd, lambda s: delta.reference_batch(
            p, s.x[:args.python_n], s.xdot[:args.python_n], s.xddot[:args.python_n], ref=ref, backend="python"),
         min(args.python_n, rnd.n)),
        ("explicit exact, every term, random", rnd, lambda s: evaluate_exact(p, s.x, s.xdot, s.xddot), rnd.n),
        ("explicit lumped, every term, random", rnd, lambda s: evaluate_lumped(p, s.x, s.xdot, s.xddot), rnd.n),
    )
    for name, st, fn, n in cases:
        t = best(lambda fn=fn, st=st: fn(st), 1 if "Python" in name else args.repeat)[0]
        print(f"| {name} | {n} | {t:.3f} | {t / n * 1e6:.3g} |")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
