"""urdf.params_io and urdf.files.read_text_file: what every mechanism's parameter loader
and the description loaders share (safe reading, numbers that are numbers, inertia)."""

from __future__ import annotations

import contextlib
import os
import threading
import time

import numpy as np
import pytest

from pinmodel.model import ClosedLoopModel
from urdf.closure import load_closure_spec
from urdf.errors import DescriptionError, ParameterError
from urdf.files import read_text_file
from urdf.params_io import MAX_FILE_BYTES, as_number, as_numbers, check_inertia, flat_keys, read_toml
from urdf.sdf import load_sdf
from urdf.stewart import StewartParams, default_stewart_params


@pytest.mark.parametrize(("value", "words"), [(True, "a boolean"), ("150", "a string"), ([1.0], "a list"),
                                              (float("nan"), "finite"), (10**400, "too large")])
def test_as_number_refuses_what_is_not_a_finite_number(value, words):
    with pytest.raises(ParameterError, match="a_mm") as exc:
        as_number("a_mm", value)
    assert words in str(exc.value)


def test_as_numbers_names_the_entry_and_the_ragged_row():
    assert as_numbers("g", [1, 2.5, -3]).tolist() == [1.0, 2.5, -3.0]
    with pytest.raises(ParameterError, match=r"I\[1\]\[0\]"):
        as_numbers("I", [[1, 0], [False, 1]])
    with pytest.raises(ParameterError, match="unequal length"):
        as_numbers("I", [[1, 0], [1]])


def test_check_inertia_raises_on_impossible_and_reports_the_triangle_violation():
    assert check_inertia("I", np.diag([1.0, 2.0, 2.5])) is None
    msg = check_inertia("I", np.diag([0.2, 14.26, 14.6]))  # the paper's I_u shape: 0.2 + 14.26 < 14.6
    assert msg is not None and "triangle inequality" in msg and msg.startswith("I:")
    for bad, words in ((np.diag([1.0, -1.0, 1.0]), "must all be > 0"),
                       (np.array([[1.0, 0.1, 0], [0, 1, 0], [0, 0, 1]]), "symmetric"),
                       (np.diag([1.0, np.inf, 1.0]), "finite")):
        with pytest.raises(ParameterError, match=words):
            check_inertia("I", bad)


def test_flat_keys_sections_twice_and_passthrough():
    def k2f(key, value):
        return key.removesuffix("_mm"), value * 1e-3

    flat, apart = flat_keys({"geometry": {"a_mm": 150.0}, "b_mm": 50.0, "tilt": 3}, k2f, passthrough=("tilt",))
    assert flat == {"a": 0.15, "b": 0.05} and apart == {"tilt": 3}
    with pytest.raises(ParameterError, match="'a' given twice"):
        flat_keys({"x": {"a_mm": 1.0}, "y": {"a_mm": 2.0}}, k2f)


def test_read_toml_refuses_what_is_not_a_small_utf8_regular_file(tmp_path):
    fifo = tmp_path / "p.fifo"
    os.mkfifo(fifo)
    big = tmp_path / "big.toml"
    big.write_bytes(b"# " + b"x" * (MAX_FILE_BYTES + 1) + b"\n")
    latin = tmp_path / "latin.toml"
    latin.write_bytes("a_mm = 1 # \xe9\n".encode("latin-1"))
    for path, words in ((tmp_path, "a directory"), ("/dev/zero", "a device"), (fifo, "a FIFO"),
                        (big, "larger than"), (latin, "not UTF-8"), (tmp_path / "none.toml", "cannot read")):
        with pytest.raises(ParameterError, match=words) as exc:
            read_toml(path)
        assert str(path) in str(exc.value)
    (tmp_path / "ok.toml").write_text("[g]\na_mm = 1\n", encoding="utf-8")
    assert read_toml(tmp_path / "ok.toml") == {"g": {"a_mm": 1}}


@contextlib.contextmanager
def _fifo_that_cannot_hang(path):
    """A FIFO, and a thread that opens its writing end whenever a reader blocks on it, so that
    a loader that regresses to a blocking read fails this test instead of hanging the suite."""
    os.mkfifo(path)
    stop = threading.Event()

    def unblock():
        while not stop.is_set():
            try:
                os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))  # ENXIO while nobody reads
            except OSError:
                pass
            time.sleep(0.05)

    t = threading.Thread(target=unblock, daemon=True)
    t.start()
    try:
        yield path
    finally:
        stop.set()
        t.join()


def test_description_files_are_read_safely(tmp_path):
    """A FIFO named as a URDF, closure or SDF file is refused at once (it would block), /dev/zero
    without reading it (it would fill the memory)."""
    good = tmp_path / "c.json"
    good.write_text("{}", encoding="utf-8")
    with _fifo_that_cannot_hang(tmp_path / "x.fifo") as fifo:
        for load in (load_closure_spec, load_sdf, lambda p: ClosedLoopModel.from_files(p, good)):
            for path, words in ((fifo, "a FIFO"), ("/dev/zero", "a device"), (tmp_path / "no.file", "cannot read")):
                with pytest.raises(DescriptionError, match=words):
                    load(path)
    big = tmp_path / "big.urdf"
    big.write_text("x" * 11, encoding="utf-8")
    with pytest.raises(DescriptionError, match="big.urdf' is larger than 10 bytes: give a URDF"):
        read_text_file(big, repr(str(big)), DescriptionError, 10, hint="give a URDF")


def test_the_mixin_methods_on_both_mechanisms():
    from urdf.pkm_3ups_up.params import default_params

    for p in (default_params(), default_stewart_params()):
        assert p.g.shape == (3,) and np.array_equal(p.g, np.array(p.gravity))
        name = type(p).INERTIA_FIELDS[0]
        assert np.array_equal(p.inertia(name), np.array(getattr(p, name)))
        with pytest.raises(ParameterError, match="inertia name 'I_x'"):
            p.inertia("I_x")
    s = default_stewart_params()
    assert isinstance(s.replace(m_rod=2.0), StewartParams) and s.replace(m_rod=2.0).m_rod == 2.0
    with pytest.raises(ParameterError, match="m_rod"):
        s.replace(m_rod=-1.0)


def test_nesting_too_deep_is_a_parameter_error_not_a_recursion_error(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("a_mm = " + "[" * 500 + "1" + "]" * 500 + "\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="nested too deeply"):
        read_toml(deep)
    with pytest.raises(ParameterError, match=r"I_l_kg_m2\[0\]\[0\]\[0\] = .*nested deeper than 3"):
        as_numbers("I_l_kg_m2", [[[[1.0]]]])
    assert as_numbers("I", [[1, 0, 0], [0, 1, 0], [0, 0, 1]]).shape == (3, 3)


def test_to_dict_round_trips_through_the_constructor_on_both_mechanisms():
    import json
    import warnings

    from urdf.pkm_3ups_up.params import MechanismParams, default_params

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the paper's I_u (accepted, listed)
        for p, cls in ((default_params(), MechanismParams), (default_stewart_params(), StewartParams)):
            d = json.loads(json.dumps(p.to_dict()))  # plain JSON
            assert cls(**d) == p


# ------------------------------------------------------------------ what a user mistypes
def _write(tmp_path, default_file, old: str, new: str):
    text = default_file.read_text(encoding="utf-8")
    assert old in text, old
    path = tmp_path / "params.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


@pytest.mark.parametrize("old, new, meant", [
    ("a_mm = 150.00", "a_mm = 0.15", "a_m = 0.15"),          # metres typed into a mm key
    ("b_mm = 400.00", "b_m = 400", "b_mm = 400"),            # millimetres typed into a metre key
    ("alpha_A_max_deg = 45", "alpha_A_max_rad = 45", "alpha_A_max_deg = 45"),
])
def test_a_value_implausible_for_its_unit_names_the_key_meant_and_the_file(tmp_path, old, new, meant):
    from urdf.pkm_3ups_up.params import DEFAULT_PARAMS_FILE, load_params

    path = _write(tmp_path, DEFAULT_PARAMS_FILE, old, new)
    with pytest.raises(ParameterError) as info:
        load_params(path)
    text = str(info.value)
    assert "\n" not in text and str(path) in text and f"did you mean {meant}?" in text, text


def test_a_small_length_by_nature_is_no_unit_slip(tmp_path):
    """A friction radius of 0.5 mm is not a main dimension: it loads, as 5e-4 m."""
    from urdf.pkm_3ups_up.params import DEFAULT_PARAMS_FILE, load_params

    params = load_params(_write(tmp_path, DEFAULT_PARAMS_FILE, "R_ax_mm = 10.00", "R_ax_mm = 0.5"))
    assert params.R_ax == pytest.approx(5e-4, rel=1e-15)


def test_stewart_dimension_in_millimetres_under_a_metre_key(tmp_path):
    from urdf.stewart.params import DEFAULT_STEWART_FILE, load_stewart_params

    text = DEFAULT_STEWART_FILE.read_text(encoding="utf-8")
    line = next(ln for ln in text.splitlines() if ln.startswith("base_radius_m"))
    value = float(line.split("=")[1].split("#")[0])
    path = _write(tmp_path, DEFAULT_STEWART_FILE, line, f"base_radius_m = {value * 1000:g}")
    with pytest.raises(ParameterError, match=r"did you mean base_radius_mm = "):
        load_stewart_params(path)


@pytest.mark.parametrize("mechanism", ["3ups_up", "stewart", "delta"])
def test_misspelled_key_gets_the_closest_name_the_file_and_the_shipped_spelling(tmp_path, mechanism):
    if mechanism == "delta":
        from urdf.delta.params import DEFAULT_DELTA_FILE as default
        from urdf.delta.params import load_delta_params as load
        line = next(ln for ln in default.read_text(encoding="utf-8").splitlines() if ln.startswith("m_platform_kg"))
        old, typo, meant = line, line.replace("m_platform_kg", "m_platfrom_kg"), "m_platform_kg"
    elif mechanism == "3ups_up":
        from urdf.pkm_3ups_up.params import DEFAULT_PARAMS_FILE as default
        from urdf.pkm_3ups_up.params import load_params as load
        old, typo, meant = "m_kg = 32.66", "m_kgs = 32.66", "m_kg"
    else:
        from urdf.stewart.params import DEFAULT_STEWART_FILE as default
        from urdf.stewart.params import load_stewart_params as load
        line = next(ln for ln in default.read_text(encoding="utf-8").splitlines() if ln.startswith("m_platform_kg"))
        old, typo, meant = line, line.replace("m_platform_kg", "m_platfrom_kg"), "m_platform_kg"
    path = _write(tmp_path, default, old, typo)
    with pytest.raises(ParameterError) as info:
        load(path)
    text = str(info.value)
    assert str(path) in text and f"did you mean {meant!r}?" in text, text
    listed = text.split("the keys (as in the shipped file): ", 1)[1].split(", ")
    shipped = [ln.split("=")[0].strip() for ln in default.read_text(encoding="utf-8").splitlines()
               if "=" in ln and not ln.lstrip().startswith(("#", "["))]
    assert listed == shipped  # e.g. gravity_magnitude_m_s2 as the file spells it, not the field `gravity`


def test_a_key_far_from_every_name_gets_no_guess(tmp_path):
    from urdf.pkm_3ups_up.params import DEFAULT_PARAMS_FILE, load_params

    path = _write(tmp_path, DEFAULT_PARAMS_FILE, "m_kg = 32.66", "m_kg = 32.66\nwheelbase_in = 3")
    with pytest.raises(ParameterError) as info:
        load_params(path)
    assert "unknown parameter key 'wheelbase_in'" in str(info.value) and "did you mean" not in str(info.value)


def test_a_range_message_puts_the_unit_beside_the_value_and_the_range():
    from urdf.errors import WorkspaceError

    text = str(WorkspaceError("L1", "stroke l_i [m]", 2.01556, (0.95, 1.77)))
    assert text == "L1: stroke l_i = 2.01556 m outside the valid range [0.95, 1.77] m"
    text = str(WorkspaceError("cone S1", "angle", 1.0, (0.0, 0.7), unit="rad"))
    assert text == "cone S1: angle = 1 rad outside the valid range [0, 0.7] rad"


def test_delta_dimension_in_millimetres_under_a_metre_key(tmp_path):
    from urdf.delta.params import DEFAULT_DELTA_FILE, load_delta_params

    text = DEFAULT_DELTA_FILE.read_text(encoding="utf-8")
    line = next(ln for ln in text.splitlines() if ln.startswith("arm_length_m"))
    value = float(line.split("=")[1].split("#")[0])
    path = _write(tmp_path, DEFAULT_DELTA_FILE, line, f"arm_length_m = {value * 1000:g}")
    with pytest.raises(ParameterError, match=r"did you mean arm_length_mm = "):
        load_delta_params(path)
