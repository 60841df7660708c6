"""Bounded fuzz of the command line: random mutations of the default parameter file and random
CLI vectors through ``inverse`` and ``check --samples 5 --random 5``.

Asserts only what must hold for any input: exit code 0 or 2, exactly one line on stderr
with exit 2, no traceback, no RuntimeWarning. Seeded, so a failure reproduces; the case
that failed is in the assertion message.
"""

from __future__ import annotations

import os
import re
import warnings
from collections import Counter

import numpy as np
import pytest

from compare.cli import main
from urdf.pkm_3ups_up.params import DEFAULT_PARAMS_FILE

SEED = int(os.environ.get("PKM_XVAL_FUZZ_SEED", "20240521"))
SCALE = int(os.environ.get("PKM_XVAL_FUZZ_SCALE", "1"))  # more cases for a long local run
N_INVERSE = 40 * SCALE
N_CHECK = 6 * SCALE
DEFAULT_LINES = DEFAULT_PARAMS_FILE.read_text(encoding="utf-8").splitlines()
ASSIGN = re.compile(r"^(\w+)\s*=\s*(.*?)\s*(#.*)?$")
COUNTS: Counter = Counter()

_WEIRD = ["true", "false", '"abc"', '"150"', "[1, 2]", "[]", "{x = 1}", "0", "-1", "nan", "inf", "-inf",
          "1" + "0" * 400, "1e308", "1e-300", "-0.0", '"I_u"', '["I_x"]', "5", "[9.81, 0, 0]"]


def _scale(value: str, f: float) -> str:
    nums = re.findall(r"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?", value)
    if not nums or value.strip().startswith('"'):
        return value
    out = value
    for n in nums:
        out = out.replace(n, repr(float(n) * f), 1)
    return out


def mutate(rng: np.random.Generator) -> tuple[str, str]:
    """(TOML text, description) of one random mutation of the default parameter file."""
    lines = list(DEFAULT_LINES)
    idx = [k for k, line in enumerate(lines) if ASSIGN.match(line)]
    k = int(rng.choice(idx))
    key, value, _ = ASSIGN.match(lines[k]).groups()
    kind = rng.choice(["perturb", "scale", "weird", "delete", "duplicate", "bytes"],
                      p=[0.3, 0.2, 0.25, 0.08, 0.07, 0.1])
    if kind == "perturb":  # mostly valid: a few per cent
        new = _scale(value, float(rng.uniform(0.95, 1.05)))
        lines[k] = f"{key} = {new}"
    elif kind == "scale":
        f = float(10.0 ** rng.choice([-300, -12, -6, -3, 3, 6, 12, 300]))
        lines[k] = f"{key} = {_scale(value, f)}"
    elif kind == "weird":
        lines[k] = f"{key} = {rng.choice(_WEIRD)}"
    elif kind == "delete":
        del lines[k]
    elif kind == "duplicate":
        lines.insert(k, lines[k])
    text = "\n".join(lines) + "\n"
    if kind == "bytes":  # truncation or a stray byte somewhere
        data = bytearray(text.encode())
        pos = int(rng.integers(0, len(data)))
        if rng.random() < 0.5:
            data = data[:pos]
        else:
            data[pos] = int(rng.integers(0, 256))
        return data.decode("latin-1"), f"bytes at {pos}"
    return text, f"{kind} {key}: {lines[k] if kind not in ('delete',) else '(deleted)'}"


def _number(rng: np.random.Generator, centre: float, spread: float) -> str:
    """A CLI number in a random notation; mostly near ``centre``, sometimes huge or in mm."""
    r = rng.random()
    if r < 0.85:
        x = centre + spread * rng.uniform(-1, 1)
    elif r < 0.9:
        x = (centre + spread * rng.uniform(-1, 1)) * 1000.0  # typed in millimetres
    else:
        x = float(rng.choice([-1, 1])) * 10.0 ** rng.uniform(-20, 308)
    fmt = rng.choice(["{!r}", "{:e}", "{:g}", "{:.3E}", "{:.17g}"])
    return fmt.format(x)


def vector(rng, centre, spread) -> list[str]:
    return [_number(rng, c, s) for c, s in zip(centre, spread, strict=True)]


def _run(argv: list[str], capsys) -> tuple[int, str, list[str]]:
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        code = main(argv)
    err = capsys.readouterr().err
    return code, err, [str(w.message) for w in seen if issubclass(w.category, RuntimeWarning)]


def _assert_clean(code: int, err: str, rw: list[str], case: str) -> None:
    assert code in (0, 2), f"exit {code} for {case}: {err}"
    assert "Traceback" not in err and "internal error" not in err, f"{case}: {err}"
    assert not rw, f"{case}: RuntimeWarning {rw[:2]}"
    if code == 2:
        assert len(err.strip().splitlines()) == 1, f"{case}: {err}"


def test_fuzz_inverse(tmp_path, capsys):
    rng = np.random.default_rng(SEED)
    for n in range(N_INVERSE):
        argv = ["inverse", "--model", str(rng.choice(["reference", "exact", "published"])),
                "--pose", *vector(rng, (0.0, 0.0, 1.3), (0.4, 0.4, 0.25)),
                "--velocity", *vector(rng, (0, 0, 0), (0.5, 0.5, 0.5)),
                "--acceleration", *vector(rng, (0, 0, 0), (2, 2, 2))]
        desc = "default parameters"
        if rng.random() < 0.5:
            text, desc = mutate(rng)
            f = tmp_path / f"p{n}.toml"
            f.write_bytes(text.encode("latin-1", "replace") if desc.startswith("bytes") else text.encode())
            argv += ["--params", str(f)]
        if rng.random() < 0.5:
            argv.append("--json")
        if rng.random() < 0.3:
            argv.append("--friction")
        code, err, rw = _run(argv, capsys)
        _assert_clean(code, err, rw, f"case {n}: {' '.join(argv)} ({desc})")
        COUNTS[f"inverse exit {code}"] += 1
    assert COUNTS["inverse exit 0"] > 0 and COUNTS["inverse exit 2"] > 0  # both outcomes exercised


@pytest.fixture
def no_figures(monkeypatch):
    """check without its matplotlib figures (seconds each; drawn and tested in test_check.py and the
    terminal runs of test_cli_pty.py): the fuzz is about input handling, not plotting."""
    import compare.mechanisms.pkm_3ups_up.figures

    monkeypatch.setattr(compare.mechanisms.pkm_3ups_up.figures, "make_figures", lambda st, out_dir, **kw: [])


def test_fuzz_check(tmp_path, capsys, no_figures):
    rng = np.random.default_rng(SEED + 1)
    for n in range(N_CHECK):
        text, desc = mutate(rng)
        f = tmp_path / f"p{n}.toml"
        f.write_bytes(text.encode("latin-1", "replace") if desc.startswith("bytes") else text.encode())
        argv = ["check", "--samples", "5", "--random", "5", "--grid-step", "0.2", "--no-progress",
                "--seed", str(int(rng.integers(0, 1000))), "--params", str(f), "--out", str(tmp_path / f"r{n}")]
        code, err, rw = _run(argv, capsys)
        _assert_clean(code, err, rw, f"case {n}: {desc}")
        COUNTS[f"check exit {code}"] += 1
    print(f"\nfuzz counts: {dict(sorted(COUNTS.items()))}")
