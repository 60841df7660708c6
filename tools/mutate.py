"""Mutation runner: does the test suite fail when the code is wrong?

Each mutation of ``tools/mutations.py`` (a realistic one-line fault: sign flip, dropped
term, swapped index, unit factor, off-by-one, loosened tolerance, strict vs inclusive
limit) is applied, one at a time, to a scratch copy of the repository, and the suite
runs there as ``python -m pytest -x -q -p no:cacheprovider``. A mutation is *caught*
when the suite fails (the first failing test is reported), *survived* when it passes.
Score = caught / run.

Usage (from the repository root, in the project's venv)::

    python tools/mutate.py --list            # the mutations, numbered (and validated)
    python tools/mutate.py                   # all of them (about an hour on 2 cores)
    python tools/mutate.py --only 3,7-9      # a selection
    python tools/mutate.py --out mut.jsonl   # also record each result as a JSON line
    python tools/mutate.py --out mut.jsonl --resume   # skip those already recorded
    python tools/mutate.py --report mut.jsonl # markdown table of a recorded run (docs/testing.md)

Not part of CI (too slow). The last score is in ``docs/testing.md``.

How the scratch copy is made sure to be the code under test: the venv has an editable
install of the working tree, so before the mutations the runner (1) checks in a scratch
copy that ``urdf``, ``pinmodel``, ``explicit`` and ``compare`` import from the copy with
``PYTHONPATH`` set to it, and (2) applies a sanity mutation that breaks an import and
requires the suite to fail. Test files run in this order: those of the mutated module's
own package (``tests/test_<package>_*.py``, and ``tests/test_<module>.py`` for ``compare``),
the other module-mirroring ones in data-flow order, the end-to-end ones (``END_TO_END``)
last; so the reported catching test is the most specific one, and ``own`` says whether
the module's own tests catch the fault by themselves.

The scratch copy holds the files git knows (tracked, and untracked ones that are not
ignored), or without git everything but ``IGNORE``; it lives in a new temporary
directory that is removed afterwards, also when interrupted (Ctrl-C or SIGTERM kill the
running suites, which run in their own process groups; with ``--out`` every finished
result is already on disk and ``--resume`` continues).

Mutations of the C++ core (``src/``, ``CMakeLists.txt``) rebuild the scratch copy's
``pinmodel._core`` once per mutation, in the copy's own build directory (``cmake`` of the
copy's sources against the venv's Pinocchio, as ``pip install`` does, replacing the
installed core the copy got); the build time is reported with the result (``build_seconds``)
and counts in ``seconds``. A mutation that does not compile is an ``error``, not a catch.

Exit codes: 0 every mutation caught, 1 some survived, 2 bad arguments or a stale
mutation list (an ``old`` snippet not found exactly once), 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from mutations import MUTATIONS, M  # noqa: E402

PACKAGES = ("urdf", "pinmodel", "explicit", "compare")
# whole-pipeline tests: run after the module-mirroring ones
END_TO_END = ("test_studies.py", "test_claims.py", "test_sensitivity_table.py", "test_sensitivity_command.py",
              "test_dataset.py", "test_cli.py", "test_check.py")
IGNORE = (".git", ".venv", "__pycache__", "*.egg-info", ".pytest_cache", ".ruff_cache", "build", "out",
          "report", "*.tmp")
DEFAULT_TIMEOUT = 1800.0  # s per mutation (the unmutated suite takes 45-150 s on the shared machine)
BUILD_TIMEOUT = 3600.0  # s: one build of the compiled core (5-10 min on the shared machine)
CORE_SOURCES = ("src/", "CMakeLists.txt")  # a mutation here needs a rebuild of pinmodel._core
DIAGNOSTIC_TIMEOUT = 240.0  # s: re-runs that only look for the catching test after a collection error
FAIL_LINE = re.compile(r"^(FAILED|ERROR) (\S+)")


class StaleMutation(Exception):
    """An ``old`` snippet does not occur exactly once in its file."""


@dataclass
class Result:
    index: int
    description: str
    file: str
    status: str  # caught | survived | timeout | error
    catching_test: str
    seconds: float
    own: bool = False  # caught by a test file of the mutated module's own package
    build_seconds: float = 0.0  # rebuild of the compiled core (C++ mutations only)


# ------------------------------------------------------------------ mutations
def validate(mutations, root: Path = ROOT) -> list[str]:
    """Problems of the list: snippets missing or ambiguous, no-op edits."""
    problems = []
    for k, m in enumerate(mutations, 1):
        for file, old, new in m.edits:
            path = root / file
            if not path.is_file():
                problems.append(f"#{k}: {file} does not exist")
                continue
            n = path.read_text(encoding="utf-8").count(old)
            if n != 1:
                problems.append(f"#{k}: snippet found {n} times in {file} (need exactly 1): {old!r}")
            if old == new:
                problems.append(f"#{k}: old and new are the same")
    return problems


def apply(m: M, root: Path) -> None:
    for file, old, new in m.edits:
        path = root / file
        text = path.read_text(encoding="utf-8")
        if text.count(old) != 1:
            raise StaleMutation(f"{file}: snippet not found exactly once: {old!r}")
        path.write_text(text.replace(old, new), encoding="utf-8")


def parse_selection(spec: str, n: int) -> list[int]:
    """'3,7-9' -> [3, 7, 8, 9] (1-based, within 1..n)."""
    out = []
    for part in spec.split(","):
        part = part.strip()
        if not part:
            continue
        lo, _, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi or lo)
        except ValueError:
            raise ValueError(f"--only {spec!r}: {part!r} is not a number or a range a-b") from None
        if not 1 <= a <= b <= n:
            raise ValueError(f"--only {spec!r}: {part!r} is outside 1..{n}")
        out.extend(range(a, b + 1))
    return sorted(set(out))


# ------------------------------------------------------------------ scratch copies
def _git_files(root: Path) -> list[str] | None:
    try:
        out = subprocess.run(["git", "-C", str(root), "ls-files", "-co", "--exclude-standard", "-z"],
                             capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return [f for f in out.decode().split("\0") if f and (root / f).is_file()]


def scratch_copy(root: Path = ROOT) -> Path:
    """A fresh copy of the repository (without venv, git, caches) in a new temp dir."""
    tmp = Path(tempfile.mkdtemp(prefix="pkm-xval-mut-"))
    dest = tmp / "repo"
    files = _git_files(root)
    if files is None:
        shutil.copytree(root, dest, ignore=shutil.ignore_patterns(*IGNORE))
    else:
        for f in files:
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(root / f, dest / f)
    _add_compiled_core(dest)
    return dest


_NO_REDIRECT = """# written by tools/mutate.py: the editable install (scikit-build-core, redirect mode)
# puts a finder first on sys.meta_path that imports the packages from the source tree;
# the mutated scratch copy on PYTHONPATH must win instead
import sys
sys.meta_path[:] = [f for f in sys.meta_path if type(f).__name__ != "ScikitBuildRedirectingFinder"]
"""


def _add_compiled_core(dest: Path) -> None:
    """The compiled reference core is built into site-packages, not the source tree: copy it
    next to the scratch copy's pinmodel/ and disable the editable redirect in the children
    (a sitecustomize.py on their PYTHONPATH), so that they import the scratch copy only."""
    import importlib.util

    spec = importlib.util.find_spec("pinmodel._core")
    if spec is not None and spec.origin and Path(spec.origin).is_file():
        shutil.copy2(spec.origin, dest / "pinmodel" / Path(spec.origin).name)
    site = dest.parent / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(_NO_REDIRECT)


def remove_scratch(dest: Path) -> None:
    shutil.rmtree(dest.parent, ignore_errors=True)  # the temp dir this tool made


def environment(dest: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(dest), str(dest.parent / "site")]
                                        + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["MPLBACKEND"] = "Agg"
    return env


def needs_build(m: M) -> bool:
    """Whether the mutation edits the compiled core's sources (a rebuild per mutation)."""
    return any(f.startswith(CORE_SOURCES) for f, _, _ in m.edits)


def build_core(dest: Path, timeout: float = BUILD_TIMEOUT) -> tuple[bool, str, float]:
    """Build the scratch copy's ``pinmodel._core`` from its own sources in its own build
    directory (``dest/build/core``) and put it in place of the copied one.
    Returns (ok, last output line, seconds)."""
    t0 = time.perf_counter()
    build = dest / "build" / "core"
    steps = [["cmake", "-S", str(dest), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
              f"-DPython_EXECUTABLE={sys.executable}", "-DPKM_STRIP=ON"],
             ["cmake", "--build", str(build), "-j", "1"]]
    for cmd in steps:
        left = timeout - (time.perf_counter() - t0)
        rc, out = _run(cmd, dest, max(left, 1.0))
        if rc != 0:
            return False, ("build timed out" if rc is None else f"build failed: {_tail(out)}"), \
                time.perf_counter() - t0
    built = sorted(build.glob("_core*.so"))
    if not built:
        return False, "build produced no _core*.so", time.perf_counter() - t0
    for old in (dest / "pinmodel").glob("_core*.so"):
        old.unlink()
    shutil.copy2(built[0], dest / "pinmodel" / built[0].name)
    return True, "", time.perf_counter() - t0


def own_tests(files: list[str], mutated: str) -> list[str]:
    """The test files of the mutated module's package: ``tests/test_<package>_*.py``, and
    for ``compare/<module>.py`` also ``tests/test_<module>.py`` (claims, studies, check, ...).
    The C++ core (``src/``) is ``pinmodel._core``: its package is ``pinmodel``."""
    pkg, _, mod = mutated.partition("/")
    if pkg == "src" or mutated == "CMakeLists.txt":
        pkg, mod = "pinmodel", "_core"
    mod = Path(mod).stem
    return [f for f in files if f.startswith(f"test_{pkg}_") or (pkg == "compare" and f == f"test_{mod}.py")]


def test_files(dest: Path, mutated: str | None = None) -> list[str]:
    """Test files in run order: the mutated package's own, then the other unit-level
    files in data-flow order (urdf, pinmodel, explicit, compare), then END_TO_END."""
    files = sorted(p.name for p in (dest / "tests").glob("test_*.py"))
    own = own_tests(files, mutated) if mutated else []
    flow = ("test_urdf_", "test_pinmodel_", "test_explicit_", "test_compare_")

    def rank(f):
        if f in own:
            return (0, own.index(f))
        if f in END_TO_END:
            return (3, END_TO_END.index(f))
        k = next((n for n, pre in enumerate(flow) if f.startswith(pre)), len(flow))
        return (1 if k < len(flow) else 2, k, f)

    return [f"tests/{f}" for f in sorted(files, key=rank)]


_running: dict[int, subprocess.Popen] = {}
_lock = threading.Lock()


def _run(cmd, cwd: Path, timeout: float) -> tuple[int | None, str]:
    """Run ``cmd`` in its own process group; on timeout kill that group. (rc or None, output)."""
    proc = subprocess.Popen(cmd, cwd=cwd, env=environment(cwd), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    with _lock:
        _running[proc.pid] = proc
    try:
        out, _ = proc.communicate(timeout=timeout)
        return proc.returncode, out
    except subprocess.TimeoutExpired:
        _kill(proc)
        out, _ = proc.communicate()
        return None, out
    except BaseException:  # interrupted: the child runs in its own session and would outlive us
        _kill(proc)
        raise
    finally:
        with _lock:
            _running.pop(proc.pid, None)


def _kill(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # the group this tool started (pytest and its workers)
    except ProcessLookupError:
        pass


def pytest_cmd(dest: Path, tests=None, mutated: str | None = None) -> list[str]:
    return [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *(tests or test_files(dest, mutated))]


def first_failure(output: str) -> str:
    """The first failing test of the summary; a collection error only if no test failed."""
    found = [mt.groups() for mt in map(FAIL_LINE.match, output.splitlines()) if mt]
    tests = [name for kind, name in found if "::" in name]
    if tests:
        return tests[0]
    return f"{found[0][1]} (collection error)" if found else ""


def collection_errors(output: str) -> list[str]:
    return [mt.group(2) for mt in map(FAIL_LINE.match, output.splitlines()) if mt and "::" not in mt.group(2)]


def check_imports(dest: Path) -> None:
    """The packages import from the scratch copy, not from the editable install."""
    code = "import json, " + ", ".join(PACKAGES) + "; print(json.dumps({p: __import__(p).__file__ for p in "
    code += repr(PACKAGES) + "}))"
    rc, out = _run([sys.executable, "-c", code], dest, 300)
    if rc != 0:
        raise RuntimeError(f"import check failed in the scratch copy: {out.strip()[-500:]}")
    files = json.loads(out.strip().splitlines()[-1])
    wrong = {p: f for p, f in files.items() if not Path(f).resolve().is_relative_to(dest.resolve())}
    if wrong:
        raise RuntimeError(f"packages import from outside the scratch copy {dest}: {wrong}")


def sanity(timeout: float) -> None:
    """A mutation that must break the suite: if it does not, the scratch copy is not under test."""
    dest = scratch_copy()
    try:
        check_imports(dest)
        geo = dest / "explicit" / "pkm_3ups_up" / "geometry.py"
        geo.write_text(geo.read_text(encoding="utf-8") + '\nraise RuntimeError("mutation-runner sanity check")\n',
                       encoding="utf-8")
        cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "tests/test_explicit_geometry.py"]
        rc, out = _run(cmd, dest, timeout)
        if rc == 0 or "mutation-runner sanity check" not in out:
            raise RuntimeError("the sanity mutation (explicit/pkm_3ups_up/geometry.py raising on import) did not "
                               "fail the "
                               "tests: the suite does not test the scratch copy")
    finally:
        remove_scratch(dest)


def run_one(index: int, m: M, timeout: float, tests=None) -> Result:
    t0 = time.perf_counter()
    dest = scratch_copy()
    built = 0.0
    try:
        apply(m, dest)
        if needs_build(m):
            ok, why, built = build_core(dest)
            if not ok:
                return Result(index, m.description, m.file, "error", why, time.perf_counter() - t0,
                              build_seconds=built)
        cmd = pytest_cmd(dest, tests, m.file)
        rc, out = _run(cmd, dest, timeout)
        broken: list[str] = []
        rc2, out2 = rc, out
        # a test module failed to import (pytest -x stops at the first): which test catches the
        # fault among the others? The verdict (caught) stands either way.
        while rc2 in (1, 2) and "::" not in first_failure(out2) and len(broken) < 40:
            new = [f for f in collection_errors(out2) if f not in broken]
            if not new:
                break
            broken += new
            # diagnostic only, so a short budget: a mutated model can make a sampling loop spin
            rc2, out2 = _run([c for c in cmd if c not in broken], dest, min(timeout, DIAGNOSTIC_TIMEOUT))
        if broken and rc2 == 1:
            out = out2 + f"\n(after collection errors in {', '.join(broken)})"
    finally:
        remove_scratch(dest)
    dt = time.perf_counter() - t0
    if rc is None:
        return Result(index, m.description, m.file, "timeout", f"(no result in {timeout:g} s)", dt,
                      build_seconds=built)
    if rc == 0:
        return Result(index, m.description, m.file, "survived", "", dt, build_seconds=built)
    if rc in (1, 2):  # test failures, or collection / import errors (interrupted session)
        first = first_failure(out)
        own = "::" in first and Path(first.split("::")[0]).name in own_tests(
            [Path(f).name for f in test_files(ROOT)], m.file)
        if "(after collection errors" in out:
            first += " (others fail to import)"
        return Result(index, m.description, m.file, "caught", first or _tail(out), dt, own, built)
    return Result(index, m.description, m.file, "error", f"pytest exit {rc}: {_tail(out)}", dt,
                  build_seconds=built)


def _tail(out: str) -> str:
    lines = [x for x in out.strip().splitlines() if x.strip()]
    return lines[-1][:200] if lines else ""


def baseline(timeout: float, tests=None) -> tuple[bool, str, float]:
    t0 = time.perf_counter()
    dest = scratch_copy()
    try:
        rc, out = _run(pytest_cmd(dest, tests), dest, timeout)
    finally:
        remove_scratch(dest)
    return rc == 0, _tail(out), time.perf_counter() - t0


# ------------------------------------------------------------------ CLI
class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (not the usage block)
        self.exit(2, f"{self.prog}: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="tools/mutate.py", description=__doc__.split("\n\n")[0],
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--list", action="store_true", help="print the numbered mutations and exit")
    p.add_argument("--only", metavar="N[,M-K]", help="run only these mutations (1-based, ranges allowed)")
    p.add_argument("--jobs", type=int, default=1, help="mutations run in parallel (default 1; 2 cores, shared)")
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT, help="seconds per mutation (default %(default)g)")
    p.add_argument("--out", metavar="FILE", help="append one JSON line per result to FILE (a new file)")
    p.add_argument("--resume", action="store_true", help="with --out: skip mutations already in FILE, append")
    p.add_argument("--no-baseline", action="store_true", help="skip the run of the unmutated suite")
    p.add_argument("--no-sanity", action="store_true", help="skip the import check and the sanity mutation")
    p.add_argument("--report", metavar="FILE", help="print a recorded run (--out FILE) as a markdown table and exit")
    p.add_argument("--tests", nargs="+", metavar="NODE",
                   help="run only these test files / node ids instead of the whole suite (e.g. to check that "
                        "a new test kills a mutation); the score is then not the suite's")
    return p


def _print(msg: str) -> None:
    print(msg, flush=True)


def report(path: Path) -> str:
    """Markdown summary of a recorded run: score, date, one row per mutation."""
    recs = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            rec = json.loads(line)
            recs[rec["index"]] = rec
    rows = [recs[k] for k in sorted(recs)]
    caught = [r for r in rows if r["status"] in ("caught", "timeout")]
    own = sum(bool(r.get("own")) for r in caught)
    dates = sorted({r.get("date", "?") for r in rows})
    core = [r for r in rows if r.get("build_seconds")]
    total = sum(float(r.get("seconds", 0.0)) for r in rows)
    spans = [r["build_seconds"] for r in core]
    builds = f"; {len(core)} in the C++ core, each rebuilt in {min(spans):.0f}-{max(spans):.0f} s" if core else ""
    out = [f"Score: **{len(caught)}/{len(rows)} caught = {100.0 * len(caught) / len(rows):.1f} %** "
           f"({', '.join(dates)}); {own} of the caught by a test of the mutated module's own package; "
           f"{total / 60:.0f} min of mutation runs{builds}.", "",
           "| # | file | mutation | result | first failing test | s |", "|---|---|---|---|---|---|"]
    for r in rows:
        test = r["catching_test"].replace("tests/", "").replace("|", "\\|") if r["status"] != "survived" else "-"
        mark = {"caught": "caught" + (" (own)" if r.get("own") else ""), "survived": "**survived**"}.get(
            r["status"], r["status"])
        secs = f"{float(r.get('seconds', 0.0)):.0f}"
        if r.get("build_seconds"):
            secs += f" (build {r['build_seconds']:.0f})"
        out.append(f"| {r['index']} | `{r['file']}` | {r['description']} | {mark} | `{test}` | {secs} |")
    return "\n".join(out)


def _on_signal(signum, frame):
    # first Ctrl-C / SIGTERM: unwind (kill the running suites, remove the scratch copies);
    # further ones are ignored so that the cleanup is not cut short
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _on_signal)
        signal.signal(signal.SIGTERM, _on_signal)
    if args.report:
        try:
            _print(report(Path(args.report)))
        except (OSError, ValueError, KeyError) as exc:
            print(f"--report {args.report}: cannot read a recorded run ({type(exc).__name__}: {exc})",
                  file=sys.stderr)
            return 2
        return 0
    problems = validate(MUTATIONS)
    if problems:
        print("tools/mutations.py is stale (fix the snippets):\n  " + "\n  ".join(problems), file=sys.stderr)
        return 2
    if args.list:
        for k, m in enumerate(MUTATIONS, 1):
            extra = (f" (+{len(m.also)} more edit)" if m.also else "") + (" [rebuilds the core]" * needs_build(m))
            _print(f"{k:3d}  {m.file:28s} {m.description}{extra}")
        return 0
    if args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: must be >= 1")
    if not args.timeout > 0:
        parser.error(f"--timeout {args.timeout}: must be > 0 s")
    try:
        selected = parse_selection(args.only, len(MUTATIONS)) if args.only else list(range(1, len(MUTATIONS) + 1))
    except ValueError as exc:
        parser.error(str(exc))
    done: dict[int, dict] = {}
    out_path = Path(args.out) if args.out else None
    if args.resume and out_path is None:
        parser.error("--resume needs --out FILE")
    if out_path is not None:
        if out_path.exists() and not args.resume:
            parser.error(f"--out {out_path}: exists (use --resume to continue it, or another name)")
        if out_path.exists():
            for line in out_path.read_text(encoding="utf-8").splitlines():
                if line.strip():
                    rec = json.loads(line)
                    done[rec["index"]] = rec
    todo = [k for k in selected if k not in done]
    pool = ThreadPoolExecutor(max_workers=args.jobs)
    try:
        if not args.no_sanity:
            _print("sanity: scratch copy imports and a breaking mutation ...")
            sanity(args.timeout)
        if not args.no_baseline:
            _print("baseline: the unmutated suite in a scratch copy ...")
            ok, tail, dt = baseline(args.timeout, args.tests)
            _print(f"baseline: {'green' if ok else 'RED'} in {dt:.0f} s ({tail})")
            if not ok:
                print("the unmutated suite fails: fix it before measuring mutations", file=sys.stderr)
                return 2
        results = [Result(**{k: v for k, v in done[k].items() if k in Result.__dataclass_fields__})
                   for k in selected if k in done]
        try:
            futs = {pool.submit(run_one, k, MUTATIONS[k - 1], args.timeout, args.tests): k for k in todo}
            for fut in as_completed(futs):
                r = fut.result()
                results.append(r)
                build = f" (build {r.build_seconds:.0f} s)" if r.build_seconds else ""
                _print(f"[{len(results):3d}/{len(selected)}] #{r.index:<3d} {r.status:8s} {r.seconds:6.0f} s{build}  "
                       f"{r.description}  <- {r.catching_test or '-'}")
                if out_path is not None:
                    with out_path.open("a", encoding="utf-8") as fh:
                        fh.write(json.dumps(asdict(r) | {"date": date.today().isoformat()}) + "\n")
        finally:
            pool.shutdown(wait=False, cancel_futures=True)  # on Ctrl-C: no new mutation starts
    except KeyboardInterrupt:
        with _lock:
            for proc in list(_running.values()):
                _kill(proc)
        pool.shutdown(wait=True)  # the workers remove their scratch copies once their suite is dead
        print("interrupted" + (f"; finished results are in {out_path}" if out_path else ""), file=sys.stderr)
        return 130
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    results.sort(key=lambda r: r.index)
    caught = [r for r in results if r.status in ("caught", "timeout")]
    survived = [r for r in results if r.status == "survived"]
    errors = [r for r in results if r.status == "error"]
    n = len(results)
    score = 100.0 * len(caught) / n if n else float("nan")
    own = sum(r.own for r in caught)
    _print(f"\nscore {len(caught)}/{n} caught = {score:.1f} % ({date.today().isoformat()}); "
           f"{own} of them by a test of the mutated module's own package")
    for r in survived:
        _print(f"  survived #{r.index}: {r.file}: {r.description}")
    for r in errors:
        _print(f"  error #{r.index}: {r.catching_test}")
    return 0 if not survived and not errors else 1


if __name__ == "__main__":
    sys.exit(main())
