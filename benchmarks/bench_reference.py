"""Benchmark: the reference, both backends in one run, per state.

Cases: the 1000-sample circle of Eq. (31) (warm-started along the path) and N random
workspace states (default 1e5; cold starts). For each backend, all outputs of
``compare.mechanisms.pkm_3ups_up.models.reference_batch`` (closed-loop state, Jacobians and their rates,
driving forces, joint reactions, M_red, M_CI, MCI) without and with the per-leg term
split (``decompose``), and the bare compiled core (``CompiledModel.evaluate``, arrays
only, no Python mapping). The Python backend runs the random case on the first
``--python-random`` states only (it costs ~1 ms per state); its per-state time is
reported as measured on that subset. Best of ``--repeat`` runs, wall clock
(``time.perf_counter``) and CPU time of this process (``time.process_time``).

One core: ``--cpu K`` pins the process to CPU K (``os.sched_setaffinity``) and BLAS to
one thread. Prints a markdown table. Run: ``python benchmarks/bench_reference.py``.
"""

from __future__ import annotations

import argparse
import os
import platform

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from timing import best  # noqa: E402

from compare.mechanisms.pkm_3ups_up.models import reference_batch  # noqa: E402
from compare.mechanisms.pkm_3ups_up.studies import circle_states  # noqa: E402
from pinmodel import ReferenceModel  # noqa: E402


def random_workspace_states(ref, n: int, seed: int = 0):
    """n random states in the workspace (Eq. 34), |v| <= 0.5 m/s, |a| <= 2 m/s^2 per axis."""
    rng = np.random.default_rng(seed)
    keep = []
    while sum(len(k) for k in keep) < n:
        cand = rng.uniform([-0.35, -0.35, 1.1], [0.35, 0.35, 1.55], size=(2 * n, 3))
        ok = ref.batch(cand, kinematics=False, warm="cold", on_error="skip").ok
        keep.append(cand[ok])
    r = np.vstack(keep)[:n]
    return r, rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(-2.0, 2.0, (n, 3))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=1000, help="circle samples (default 1000)")
    ap.add_argument("--random", type=int, default=100_000, help="random states, compiled backend (default 1e5)")
    ap.add_argument("--python-random", type=int, default=2000,
                    help="random states the Python backend is timed on (default 2000)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cpu", type=int, default=None, help="pin to this CPU (one core)")
    args = ap.parse_args(argv)
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    ref = ReferenceModel.default()
    _, rc, vc, ac = circle_states(args.samples)
    rr, vr, ar = random_workspace_states(ref, args.random)
    cm = ref.compiled()
    cases = {"circle": (rc, vc, ac), "random": (rr, vr, ar)}
    rows = []
    for case, (r, v, a) in cases.items():
        n_py = len(r) if case == "circle" else min(len(r), args.python_random)
        for label, dec in (("all outputs", False), ("all outputs + term split", True)):
            t = {}
            for backend in ("python", "compiled"):
                n = n_py if backend == "python" else len(r)
                rep = 1 if backend == "python" and case == "random" else args.repeat
                w, c = best(lambda b=backend, n=n, r=r, v=v, a=a, dec=dec: reference_batch(
                    ref, r[:n], v[:n], a[:n], decompose=dec, backend=b), rep)
                t[backend] = (w / n * 1e6, c / n * 1e6, n)
            rows.append((case, label, t))
        w, c = best(lambda r=r, v=v, a=a: cm.evaluate(r, v, a), args.repeat)
        rows.append((case, "compiled core only (arrays, no term split)", {"compiled": (w / len(r) * 1e6,
                                                                                     c / len(r) * 1e6, len(r))}))
    print(f"Python {platform.python_version()}, numpy {np.__version__}, CPU affinity "
          f"{sorted(os.sched_getaffinity(0))}, load average {os.getloadavg()[0]:.2f}")
    print()
    print("| case | outputs | python: us/state (wall, cpu) [states] | compiled: us/state (wall, cpu) [states] "
          "| states/s compiled | ratio python/compiled (wall) |")
    print("|---|---|---|---|---|---|")
    for case, label, t in rows:
        py = t.get("python")
        co = t["compiled"]
        pys = f"{py[0]:.1f}, {py[1]:.1f} [{py[2]}]" if py else "-"
        ratio = f"{py[0] / co[0]:.0f}" if py else "-"
        print(f"| {case} | {label} | {pys} | {co[0]:.2f}, {co[1]:.2f} [{co[2]}] | {1e6 / co[0]:.3g} | {ratio} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
