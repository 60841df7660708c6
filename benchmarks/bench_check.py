"""Benchmark: where the time of ``pkm-xval check`` (default arguments) goes.

Runs the check in-process once per repeat and times its phases by wrapping the
functions that carry them: every reference evaluation (term split, ablations,
studies), the claims (with their convention alternatives), the figures and the report
files. Wall time and CPU time (``time.process_time``) are both printed: on a shared
machine the CPU time is the stable number. Imports are done before the clock starts.
Run: ``OMP_NUM_THREADS=1 python benchmarks/bench_check.py [--out DIR] [--repeat N]``.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import tempfile
import time


def _wrap(mod, name: str, label: str, acc: dict) -> None:
    f = getattr(mod, name)
    active: set = acc.setdefault("_active", set())

    @functools.wraps(f)
    def timed(*a, **k):
        if label in active:  # nested calls (the studies call the reference) count once
            return f(*a, **k)
        active.add(label)
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return f(*a, **k)
        finally:
            w, c = acc.get(label, (0.0, 0.0))
            acc[label] = (w + time.perf_counter() - t0, c + time.process_time() - c0)
            active.discard(label)

    setattr(mod, name, timed)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", help="report directory (default: a temporary one)")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    import compare.cli
    import compare.mechanisms.pkm_3ups_up.claims
    import compare.mechanisms.pkm_3ups_up.figures
    import compare.mechanisms.pkm_3ups_up.models
    import compare.mechanisms.pkm_3ups_up.studies
    import compare.report

    acc: dict = {}
    # the check's own reference batch goes through the mechanism (models), the study's ablations
    # import it from models at call time, the grid studies hold their own name
    for mod in (compare.mechanisms.pkm_3ups_up.models, compare.mechanisms.pkm_3ups_up.studies):
        _wrap(mod, "reference_batch", "reference (every call)", acc)
    _wrap(compare.mechanisms.pkm_3ups_up.claims, "evaluate_claims", "claims", acc)
    _wrap(compare.mechanisms.pkm_3ups_up.figures, "make_figures", "figures", acc)
    _wrap(compare.report, "write_reports", "report files", acc)
    rows = []
    for _ in range(args.repeat):
        acc.clear()
        with tempfile.TemporaryDirectory() as tmp:
            t0, c0 = time.perf_counter(), time.process_time()
            with contextlib.redirect_stdout(io.StringIO()):
                code = compare.cli.main(["check", "--out", args.out or tmp, "--no-progress"])
            total = (time.perf_counter() - t0, time.process_time() - c0)
        rows.append((total, {k: v for k, v in acc.items() if not k.startswith("_")}, code))
    print("| phase | wall [s] | CPU [s] |\n|---|---|---|")
    total, parts, code = min(rows, key=lambda r: r[0][1])
    for k, (w, c) in parts.items():
        print(f"| {k} | {w:.2f} | {c:.2f} |")
    rest = (total[0] - sum(w for w, _ in parts.values()), total[1] - sum(c for _, c in parts.values()))
    print(f"| everything else (explicit models, attribution, studies' explicit part, JSON) | {rest[0]:.2f} | "
          f"{rest[1]:.2f} |")
    print(f"| **total** (exit code {code}) | **{total[0]:.2f}** | **{total[1]:.2f}** |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
