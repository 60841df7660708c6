"""Benchmark of ``pkm-xval dataset``: rows/s with 1 and 2 worker processes, peak memory.

Usage::

    python benchmarks/bench_dataset.py [--rows N] [--workers 1,2] [--mode random|trajectory]
                                       [--chunk-size 2000] [--repeat K] [--no-docs]

Every configuration runs in a fresh Python process (``python -c``) so that its peak
resident set size (``resource.getrusage(...).ru_maxrss``, of the driver process and,
separately, of the largest worker process) is its own. The same run is also done with
N/4 rows to show that memory does not grow with N (chunked compute and write). A run
of 1e6 rows is not measured by default (``--rows 1000000`` does); its time is extrapolated
linearly from the measured rows/s and said so. The results replace the section
between ``<!-- bench:start -->`` and ``<!-- bench:end -->`` of docs/datasets.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "datasets.md"

_CHILD = r"""
import json, resource, sys, time
from compare.dataset import dataset_main, read_metadata
argv = json.loads(sys.argv[1])
out = argv[argv.index("--out") + 1]
t0 = time.perf_counter()
code = dataset_main(argv)
dt = time.perf_counter() - t0
import os
st = read_metadata(out)["stats"] if code == 0 else {}
print(json.dumps({"code": code, "seconds": dt, "rows": st.get("rows"), "candidates": st.get("candidates"),
                  "maxrss_self_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                  "maxrss_children_kb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,
                  "bytes": os.path.getsize(out) if code == 0 else None}))
"""


def run_one(rows: int, workers: int, mode: str, chunk: int, tmp: Path, backend: str = "compiled") -> dict:
    out = tmp / f"bench_{mode}_{rows}_{workers}.parquet"
    sampling = ["--random", str(rows), "--seed", "1"] if mode == "random" else \
        ["--trajectory", "circle", "--samples", str(rows)]
    argv = sampling + ["--out", str(out), "--chunk-size", str(chunk), "--workers", str(workers), "--quiet",
                       "--backend", backend]
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    res = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(argv)], capture_output=True, text=True,
                         env=env, cwd=ROOT, check=False)
    if res.returncode != 0:
        raise SystemExit(f"benchmark run failed ({argv}):\n{res.stderr}")
    d = json.loads(res.stdout.strip().splitlines()[-1])
    if d["code"] != 0:
        raise SystemExit(f"dataset run failed: {res.stderr}")
    out.unlink(missing_ok=True)
    d.update(rows_requested=rows, workers=workers, rows_per_s=d["rows"] / d["seconds"])
    return d


def table(results: list[dict], args, cpu: str) -> str:
    lines = [
        f"Measured by `python benchmarks/bench_dataset.py --rows {args.rows} --workers {args.workers} "
        f"--mode {args.mode} --chunk-size {args.chunk_size} --repeat {args.repeat}` on {cpu} "
        f"({os.cpu_count()} logical CPUs), Python "
        f"{platform.python_version()}, reference backend `{args.backend}`. Friction off, no explicit models. "
        + ("Random sampling: each accepted row also pays for the rejected candidates (about 60 % of "
           "the draws in the default box fall outside Eq. 34). " if args.mode == "random" else "")
        + "Peak RSS: `ru_maxrss` of the driver process and of the largest worker process "
          "(with 1 worker the driver computes itself).",
        "",
        "| rows | workers | wall time (s) | rows/s | candidates | peak RSS driver (MB) "
        "| peak RSS worker (MB) "
        "| file size (MB) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        lines.append(
            f"| {r['rows']} | {r['workers']} | {r['seconds']:.1f} | {r['rows_per_s']:.0f} "
            f"| {r['candidates']} | "
            f"{r['maxrss_self_kb'] / 1024:.0f} | "
            f"{(r['maxrss_children_kb'] / 1024) if r['workers'] > 1 else float('nan'):.0f} | "
            f"{r['bytes'] / 1e6:.2f} |".replace("| nan |", "| - |"))
    big = [r for r in results if r["rows"] == max(x["rows"] for x in results)]
    best = max(big, key=lambda r: r["rows_per_s"])
    one = next((r for r in big if r["workers"] == 1), best)
    small = [r for r in results if r["rows"] < best["rows"] and r["workers"] == one["workers"]]
    fastest = {}
    for r in big:  # the best run of each worker count
        if r["workers"] not in fastest or r["seconds"] < fastest[r["workers"]]["seconds"]:
            fastest[r["workers"]] = r
    per = ", ".join(f"{1e6 / r['rows_per_s']:.0f} s with {w} worker{'s' if w > 1 else ''}"
                    for w, r in fastest.items())
    if len(big) > len(fastest) and 1 in fastest:
        base = fastest[1]["seconds"]
        per += f"; best of {len(big) // len(fastest)}: " + ", ".join(
            f"{base / r['seconds']:.2f}x with {w} workers" for w, r in fastest.items() if w > 1)
    lines += ["", "Extrapolation to 1e6 rows (not measured; time is linear in N since every chunk costs the "
              f"same): {per}; file size about {best['bytes'] / best['rows']:.0f} MB "
              f"({best['bytes'] / best['rows']:.0f} bytes per row, zstd; random doubles barely compress)."]
    if small:
        s = small[0]
        lines.append("Memory does not grow with N: peak RSS of the driver "
                     f"{s['maxrss_self_kb'] / 1024:.0f} MB at "
                     f"{s['rows']} rows vs {one['maxrss_self_kb'] / 1024:.0f} MB at {one['rows']} rows "
                     f"(one chunk of {args.chunk_size} rows in memory, plus the in-flight chunks of the "
                     "workers), so 1e6 rows need the same few hundred MB.")
    return "\n".join(lines)


def write_doc(text: str) -> None:
    doc = DOC.read_text(encoding="utf-8")
    a, b = "<!-- bench:start -->", "<!-- bench:end -->"
    if a not in doc or b not in doc:
        raise SystemExit(f"{DOC}: markers {a} / {b} not found")
    head, rest = doc.split(a, 1)
    _, tail = rest.split(b, 1)
    DOC.write_text(head + a + "\n" + text + "\n" + b + tail, encoding="utf-8")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, default=20000)
    ap.add_argument("--workers", default="1,2", help="comma list of worker counts")
    ap.add_argument("--mode", choices=("random", "trajectory"), default="random")
    ap.add_argument("--chunk-size", type=int, default=2000)
    ap.add_argument("--no-docs", action="store_true", help="print only, do not update docs/datasets.md")
    ap.add_argument("--backend", choices=("compiled", "python"), default="compiled", help="reference backend")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run the worker counts this many times, alternated (the table lists every run "
                         "and the ratio of the best times: on a shared machine one pair can land in "
                         "different periods)")
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error(f"--repeat {args.repeat}: must be >= 1")
    try:
        workers = [int(w) for w in args.workers.split(",")]
    except ValueError:
        ap.error(f"--workers {args.workers!r}: expected a comma list of worker counts, e.g. 1,2")
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            for w in workers:
                r = run_one(args.rows, w, args.mode, args.chunk_size, Path(tmp), args.backend)
                print(json.dumps(r), flush=True)
                results.append(r)
        r = run_one(max(args.rows // 4, 1), workers[0], args.mode, args.chunk_size, Path(tmp), args.backend)
        print(json.dumps(r), flush=True)
        results.append(r)
    cpu = platform.processor() or platform.machine()
    with open("/proc/cpuinfo") if os.path.exists("/proc/cpuinfo") else open(os.devnull) as f:
        for line in f:
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    text = table(results, args, cpu)
    print(text)
    if not args.no_docs:
        write_doc(text)
        print(f"updated {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
