"""Bad input at the command line: exit 2 and one line naming the value, never a traceback,
a NaN result, a RuntimeWarning, or an internal error.

Parameter files, CLI numbers, overflowing states, inputs in millimetres.
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
import warnings

import pytest

from compare.cli import main
from urdf.pkm_3ups_up.params import DEFAULT_PARAMS_FILE, MAX_FILE_BYTES

DEFAULT = DEFAULT_PARAMS_FILE.read_text(encoding="utf-8")
POSE = ["--pose", "0.3", "0", "1.3"]


def run(argv, capsys) -> tuple[int, str, str, list]:
    """main(argv) with every warning recorded (as a terminal would show it)."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err, [w for w in seen if issubclass(w.category, RuntimeWarning)]


@pytest.fixture
def no_figures(monkeypatch):
    """check without its matplotlib figures (seconds each; drawn and tested in test_check.py
    and the terminal runs of test_cli_pty.py): these tests are about input handling."""
    import compare.mechanisms.pkm_3ups_up.figures

    monkeypatch.setattr(compare.mechanisms.pkm_3ups_up.figures, "make_figures", lambda st, out_dir, **kw: [])


def one_line_error(capsys, argv, *fragments) -> str:
    code, _, err, rw = run(argv, capsys)
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err and "internal error" not in err, err
    assert not rw, [str(w.message) for w in rw]
    for f in fragments:
        assert f in err, err
    return err


def _edit(text: str, key: str, value: str) -> str:
    """The default file with ``key = ...`` replaced (or added to [geometry])."""
    pat = re.compile(rf"^{re.escape(key)}\s*=.*$", re.M)
    if pat.search(text):
        return pat.sub(f"{key} = {value}", text, count=1)
    return text.replace("[geometry]", f"[geometry]\n{key} = {value}", 1)


# ------------------------------------------------------------------ parameter files
@pytest.mark.parametrize("key, value, fragments", [
    ("a_mm", "1" + "0" * 399, ("a_mm", "too large")),  # 400-digit integer
    ("p_mm", "1e-300", ("p = ", "[1e-05, 1] m")),  # overflows (2 pi / p)^2 downstream
    ("gravity_magnitude_m_s2", '"abc"', ("gravity_magnitude_m_s2", "must be a number", "string")),
    ("gravity_magnitude_m_s2", "[9.81, 0]", ("gravity_magnitude_m_s2", "must be a number", "list")),
    ("a_mm", "true", ("a_mm", "must be a number", "boolean")),  # was accepted as 1 mm
    ("a_mm", '"150"', ("a_mm", "must be a number", "string")),  # was accepted as 150 mm
    ("nonphysical_inertia_ok", "5", ("nonphysical_inertia_ok", '["I_u"]')),
    ("nonphysical_inertia_ok", '"I_u"', ("nonphysical_inertia_ok", '["I_u"]')),
    ("I_mi_kg_mm2", "1e300", ("I_mi", "must lie in")),  # was "exact differs", exit 1
    ("m_kg", "1e9", ("m = ", "[1e-06, 10000] kg")),
    ("m_l_kg", "0.001", ("m + m_c", "times the leg mass")),  # with m_u_kg = 0.001: dynamic range of the check
    ("I_mi_kg_mm2", "500000", ("M_s", "times the leg mass")),
    ("gravity_magnitude_m_s2", "1e300", ("gravity_magnitude_m_s2", "[0, 1000]")),
    ("I_c_kg_mm2", "[1e300, 1e300, 1e300]", ("I_c = ", "[-10000, 10000] kg*m^2")),
    ("mu_ch", '"0.05"', ("mu_ch", "must be a number")),
    ("mu_cs", "nan", ("mu_cs", "finite")),
    ("I_l_kg_mm2", '[5942980, "x", 29240]', ("I_l_kg_mm2[1]", "must be a number")),
    ("I_l_kg_mm2", "5942980", ("I_l_kg_mm2", "list")),
    ("base_tilt_deg", "1e300", ("base_tilt_deg", "[-360, 360]")),
])
def test_malformed_parameter_value_is_one_line_naming_the_field(tmp_path, capsys, key, value, fragments):
    f = tmp_path / "p.toml"
    text = _edit(DEFAULT, key, value)
    f.write_text(_edit(text, "m_u_kg", "0.001") if key == "m_l_kg" else text, encoding="utf-8")
    for argv in (["inverse", *POSE, "--params", str(f)], ["urdf", "--params", str(f), "--out", str(tmp_path)]):
        one_line_error(capsys, argv, *fragments)


def test_parameter_files_that_are_not_text(tmp_path, capsys):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    one_line_error(capsys, ["inverse", *POSE, "--params", str(binary)], "not UTF-8")
    latin = tmp_path / "latin1.toml"
    latin.write_bytes(DEFAULT.replace("Table 1", "Tabelle \u00e4").encode("latin-1"))
    one_line_error(capsys, ["inverse", *POSE, "--params", str(latin)], "not UTF-8", "byte")
    nul = tmp_path / "nul.toml"
    nul.write_bytes(b"\x00" * 100)
    one_line_error(capsys, ["inverse", *POSE, "--params", str(nul)], "not valid TOML")
    big = tmp_path / "big.toml"
    big.write_bytes(b"# " + b"x" * (MAX_FILE_BYTES + 10) + b"\n")
    one_line_error(capsys, ["inverse", *POSE, "--params", str(big)], "larger than")


def _cli_limited(argv: list[str]) -> subprocess.CompletedProcess:
    """pkm-xval ARGV in a child with 1 GiB of address space and a deadline: reading /dev/zero
    or a FIFO must not take the machine's memory or block the suite, even if it regresses."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))

    code = "import sys; from compare.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=60,
                          preexec_fn=limit)


#: an inverse-dynamics call of each mechanism (each has its own parameter loader)
INVERSE = {"3ups_up": ["inverse", *POSE],
           "stewart": ["inverse", "--mechanism", "stewart", "--pose", "0.02", "-0.01", "0.8", "0.05", "-0.04", "0.1"]}


@pytest.mark.parametrize("mech", sorted(INVERSE))
def test_parameter_file_that_is_a_device_or_fifo_is_refused_without_reading(tmp_path, capsys, mech):
    one_line_error(capsys, [*INVERSE[mech], "--params", str(tmp_path)], "a directory")
    fifo = tmp_path / "params.fifo"
    os.mkfifo(fifo)
    for path, kind in (("/dev/zero", "a device"), (str(fifo), "a FIFO")):
        try:
            res = _cli_limited([*INVERSE[mech], "--params", path])
        except subprocess.TimeoutExpired:
            pytest.fail(f"--params {path}: still reading after 60 s")
        assert res.returncode == 2, res.stderr
        assert kind in res.stderr and "not a regular file" in res.stderr and len(res.stderr.splitlines()) == 1


def test_parameters_at_the_stated_bounds_keep_the_check_consistent(tmp_path, capsys, no_figures):
    """The bounds are not arbitrary: just inside them the exact model still agrees with the
    reference in every term (exit 0, 0 differ); just outside, validation says why."""
    inside = _edit(DEFAULT, "I_mi_kg_mm2", "60000")  # M_s = 6.6e4 kg: 660 times m_l + m_u, bound 1e3
    f = tmp_path / "inside.toml"
    f.write_text(inside, encoding="utf-8")
    out = tmp_path / "r"
    assert main(["check", "--params", str(f), "--samples", "5", "--random", "3", "--grid-step", "0.2",
                 "--no-progress", "--out", str(out), "--json", str(out / "c.json")]) == 0
    doc = json.loads((out / "c.json").read_text())
    assert doc["summary"]["exact"]["differs"] == 0
    capsys.readouterr()


# ------------------------------------------------------------------ CLI numbers
NEGATIVES = ["-4.6e-17", "-0.377", "-1", "-.5", "-1E+2", "-2.", "-1e-3"]


@pytest.mark.parametrize("text", NEGATIVES)
def test_negative_numbers_in_any_notation_for_every_vector_option(text, tmp_path, capsys):
    v = float(text)
    code, out, err, _ = run(["inverse", "--pose", "0.3", "0", "1.3", "--velocity", text, "0", text,
                             "--acceleration", text, text, "0", "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["F"] is not None
    code, out, err, _ = run(["inverse", "--pose", str(-0.3 if v < -0.3 else v), "0", "1.3", "--json"], capsys)
    assert code in (0, 2) and "expected 3 argument" not in err, err
    from compare.dataset import _Parser, build_dataset_parser
    from compare.sensitivity import build_sensitivity_parser

    d = build_dataset_parser(_Parser(prog="x")).parse_args(
        ["--random", "3", "--box", text, "1", text, "1", "1", "2", "--v-range", text, "1", "--a-range", text, text,
         "--planes", text, "1.3", "--out", "x.parquet"])
    assert d.box[0] == v and d.v_range[0] == v and d.a_range == [v, v] and d.planes[0] == v
    s = build_sensitivity_parser(_Parser(prog="x")).parse_args(
        ["--pose", text, text, "1.3", "--vel", text, "0", text, "--acc", "0", text, text])
    assert s.pose[:2] == [v, v] and s.vel[2] == v and s.acc[1:] == [v, v]


def test_non_finite_cli_vector_names_the_option(capsys):
    one_line_error(capsys, ["inverse", *POSE, "--velocity", "-inf", "0", "0"], "--velocity", "finite")
    one_line_error(capsys, ["inverse", "--pose", "0", "nan", "1.3"], "--pose", "finite")


def test_check_random_zero_is_accepted_and_negative_counts_are_exit_2(tmp_path, capsys, no_figures):
    code, _, err, _ = run(["check", "--samples", "5", "--random", "0", "--grid-step", "0.2", "--no-progress",
                           "--out", str(tmp_path / "r")], capsys)
    assert code == 0, err
    one_line_error(capsys, ["check", "--seed", "-1", "--out", str(tmp_path / "r")], "--seed", ">= 0")
    one_line_error(capsys, ["check", "--random", "-1", "--out", str(tmp_path / "r")], "--random", "in 0..100000")
    one_line_error(capsys, ["check", "--samples", "4", "--out", str(tmp_path / "r")], "--samples", "in 5..100000")


# ------------------------------------------------------------------ non-finite results
@pytest.mark.parametrize("model", ["reference", "exact", "published"])
@pytest.mark.parametrize("extra, fragment", [
    (["--velocity", "1e155", "0", "0"], "--velocity 1e+155 0 0"),
    (["--acceleration", "0", "-1e306", "0"], "--acceleration 0 -1e+306 0"),
])
def test_overflowing_state_is_exit_2_naming_the_input(model, extra, fragment, capsys):
    if model == "published" and "--acceleration" in extra:
        pytest.skip("the printed model has no driving force to overflow (rank-2 S); its other outputs are finite")
    for js in ([], ["--json"]):  # was exit 0 with null forces (--json) or an internal error
        one_line_error(capsys, ["inverse", "--model", model, *POSE, *extra, *js], fragment, "overflow")


def test_overflowing_state_in_sensitivity_names_the_option(capsys):
    one_line_error(capsys, ["sensitivity", "--vel", "1e155", "0", "0", "--only", "m_l"], "--vel 1e+155", "overflow")


# ------------------------------------------------------------------ units: metres, not mm
def test_pose_in_millimetres_gets_the_metres_hint(capsys):
    for model in ("reference", "exact"):
        one_line_error(capsys, ["inverse", "--model", model, "--pose", "0", "0", "1300"],
                       "inputs are in metres (SI)", "did you mean 0 0 1.3?")
    one_line_error(capsys, ["sensitivity", "--pose", "300", "0", "1300", "--only", "m_l"], "did you mean 0.3 0 1.3?")
    one_line_error(capsys, ["sensitivity", "--plane-z", "1300", "--grid-step", "0.5", "--only", "m_l"],
                   "did you mean 1.3?")
    # a pose that is simply outside gets no such hint
    err = one_line_error(capsys, ["inverse", "--pose", "0", "0", "3.0"], "stroke")
    assert "did you mean" not in err


def test_no_runtime_warning_reaches_stderr_on_bad_input(tmp_path, capsys):
    """Each of these printed RuntimeWarnings before its message."""
    f = tmp_path / "p.toml"
    f.write_text(_edit(DEFAULT, "p_mm", "1e-300"), encoding="utf-8")
    for argv in (["inverse", *POSE, "--velocity", "1e200", "1e200", "1e200", "--json"],
                 ["inverse", *POSE, "--acceleration", "1e308", "-1e308", "1e308"],
                 ["inverse", *POSE, "--params", str(f)],
                 ["inverse", "--pose", "1e300", "1e300", "1e300"]):
        code, _, err, rw = run(argv, capsys)
        assert code == 2 and not rw and "Warning" not in err and len(err.strip().splitlines()) == 1, (argv, err)


@pytest.mark.parametrize(("argv", "words"), [
    (["urdf", "--out", "{file}"], "exists and is not a directory"),
    (["check", "--samples", "5", "--random", "0", "--out", "{file}"], "exists and is not a directory"),
    (["check", "--terms", "{terms}", "--states", "/dev/null", "--out", "{dir}"], "'/dev/null': not a regular file"),
    (["check", "--terms", "/dev/null", "--out", "{dir}"], "unknown file type"),
    (["check", "--terms", "{fifo}", "--out", "{dir}"], "not a regular file"),
    (["check", "--random", "100001"], "--random = 100001: must be in 0..100000"),
    (["check", "--samples", "100001"], "--samples = 100001: must be in 5..100000"),
])
def test_output_and_input_paths_of_the_wrong_kind_are_named(tmp_path, capsys, argv, words):
    file = tmp_path / "afile"
    file.write_text("the user's file")
    terms = tmp_path / "t.csv"
    terms.write_text("state_id,L_1\n0,1\n")
    fifo = tmp_path / "t.fifo.csv"
    os.mkfifo(fifo)
    argv = [a.format(file=file, terms=terms, fifo=fifo, dir=tmp_path / "rep") for a in argv]
    one_line_error(capsys, argv, words)
    assert file.read_text() == "the user's file" and not (tmp_path / "rep").exists()


@pytest.mark.parametrize(("argv", "words"), [
    (["check", "--mechanism", "stewart", "--grid-step", "0.05"], "--grid-step: check --mechanism stewart has no grid"),
    (["check", "--terms", "{terms}", "--random", "5"], "--random does not apply to check --terms"),
    (["check", "--terms", "{terms}", "--samples", "50"], "--samples does not apply to check --terms"),
])
def test_check_options_that_would_be_ignored_are_refused(tmp_path, capsys, argv, words):
    terms = tmp_path / "t.csv"
    terms.write_text("state_id,L_1\n0,1\n")
    argv = [a.format(terms=terms) for a in argv] + ["--out", str(tmp_path / "rep")]
    one_line_error(capsys, argv, words)
    assert not (tmp_path / "rep").exists()
