"""Parameter files of every mechanism: TOML with the unit spelled in each key, read safely.

A mechanism's parameter file is TOML whose keys are field names with a unit suffix
(``a_mm = 150`` or ``a_m = 0.15``, ``I_rod_kg_m2 = [ixx, iyy, izz]``,
``base_half_angle_deg = 12``); the loader converts by suffix to SI (:data:`UNIT_SUFFIXES`)
and the mechanism's frozen parameter dataclass validates the values. What every mechanism's
loader shares is here: reading the file (a regular file of at most :data:`MAX_FILE_BYTES`,
UTF-8: a FIFO, a device, /dev/zero or a binary file is refused by name, never read into
memory or waited on), TOML errors, sections, keys given twice, numbers that are numbers
(``true`` and ``"150"`` are errors, not 1 and 150), inertia tensors, and the
:class:`ParamsMixin` methods of the dataclasses.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from urdf.errors import ParameterError
from urdf.files import read_text_file

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

__all__ = ["MAX_FILE_BYTES", "UNIT_SUFFIXES", "ParamsMixin", "as_inertia", "as_number", "as_numbers",
           "check_bound", "check_components", "check_inertia", "check_unit_plausible", "file_keys", "flat_keys",
           "in_file", "load_toml_params", "read_toml", "show", "suffixed_key_to_field", "unknown_key"]

MAX_FILE_BYTES = 1 << 20  # a parameter file is a few kB: read at most 1 MiB

#: unit suffix -> factor to SI. Longest suffixes first so "_kg_mm2" wins over "_mm2".
UNIT_SUFFIXES: tuple[tuple[str, float], ...] = (
    ("_N_s_per_m", 1.0),
    ("_kg_mm2", 1e-6),
    ("_kg_m2", 1.0),
    ("_m_s2", 1.0),
    ("_deg", math.pi / 180.0),
    ("_rad", 1.0),
    ("_kg", 1.0),
    ("_mm", 1e-3),
    ("_m", 1.0),
)


#: Values implausible in the unit of their key and plausible in another: a main dimension
#: of these machines (a link length, a joint circle radius: centimetres to metres, never
#: below 1 mm) written below 1 mm in a ``_mm`` key is a length in metres (``a_mm = 0.15``:
#: 0.15 mm, forces 3 orders off), one over 50 m in a ``_m`` key is one in millimetres; any
#: angle over 2 pi in a ``_rad`` key is one in degrees. Small lengths by nature (a screw
#: lead, a friction radius, an offset) are not main dimensions and keep their stated bounds
#: only. (suffix, main dimensions only, test on |value| in that unit, likely suffix, why)
_IMPLAUSIBLE: tuple[tuple[str, bool, Callable[[float], bool], str, str], ...] = (
    ("_mm", True, lambda v: 0 < v < 1.0, "_m", "below 1 mm"),
    ("_m", True, lambda v: v > 50.0, "_mm", "over 50 m"),
    ("_rad", False, lambda v: v > 2 * math.pi, "_deg", "over 2 pi rad"),
)


def check_unit_plausible(key: str, name: str, suffix: str, value: Any, dimension: bool) -> None:
    """ParameterError if ``value`` (as written in the file, in the unit of ``suffix``) is
    implausible for that unit and plausible in another (see ``_IMPLAUSIBLE``; ``dimension``:
    the field is a main dimension of the mechanism): one line naming the key, the value, why,
    and the key the user likely meant (``name`` + the other suffix). Lists are tested entry
    by entry; non-numbers are left to the number checks."""
    values = value if isinstance(value, list) else [value]
    for rule_suffix, dimensions_only, implausible, likely, why in _IMPLAUSIBLE:
        if suffix != rule_suffix or (dimensions_only and not dimension):
            continue
        for v in values:
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                continue
            try:
                x = abs(float(v))
            except OverflowError:  # a 400-digit integer: as_number says so
                continue
            if math.isfinite(x) and implausible(x):
                raise ParameterError(
                    f"{key} = {show(value)}: {x:g} {suffix[1:]} is {why}, implausible for this "
                    f"parameter; did you mean {name}{likely} = {show(value)}?")


def unknown_key(key: str, candidates: list[str], shown: list[str]) -> ParameterError:
    """The error for a parameter key that no field takes: the closest of ``candidates`` (every
    key a loader takes, e.g. each field with each unit suffix) when one is close, and the keys
    ``shown`` as the shipped file spells them."""
    close = difflib.get_close_matches(key, candidates, n=1, cutoff=0.75)
    hint = f"did you mean {close[0]!r}? " if close else ""
    return ParameterError(f"unknown parameter key {key!r}: {hint}the keys (as in the shipped file): "
                          f"{', '.join(shown)}")


def suffixed_key_to_field(key: str, value: Any, fields: set[str], dimensions: tuple[str, ...], shipped: Path,
                          unitless: tuple[str, ...] = ()) -> tuple[str, Any]:
    """(field name, SI value) of a parameter-file key: a field of ``fields`` with a unit suffix
    (:data:`UNIT_SUFFIXES`, checked by :func:`check_unit_plausible`; ``dimensions`` are the main
    dimensions), or one of the ``unitless`` fields as it stands; numbers only (``true`` or
    ``"0.5"`` is an error, not 1 or 0.5). Any other key: :func:`unknown_key` against every key
    this rule takes, listing those of the ``shipped`` file."""
    if key in unitless:
        return key, as_number(key, value)
    for suffix, factor in UNIT_SUFFIXES:
        name = key[: -len(suffix)]
        if key.endswith(suffix) and name in fields and name not in unitless:
            check_unit_plausible(key, name, suffix, value, name in dimensions)
            arr = as_numbers(key, value) if isinstance(value, list) else as_number(key, value)
            return name, (np.asarray(arr) * factor).tolist()
    candidates = {f + s for f in fields - set(unitless) for s, _ in UNIT_SUFFIXES} | set(unitless)
    raise unknown_key(key, sorted(candidates), file_keys(shipped))


def file_keys(path: str | Path) -> list[str]:
    """The keys of a shipped parameter file, in file order (sections flattened)."""
    keys: list[str] = []
    for section, body in read_toml(path).items():
        keys.extend(body if isinstance(body, dict) else [section])
    return keys


def load_toml_params(path: str | Path | None, default: Path, from_mapping: Callable[[dict[str, Any]], Any]):
    """A mechanism's parameters from the TOML file ``path`` (None: its shipped ``default``),
    built by ``from_mapping``; every error of the file's content names the file."""
    path = default if path is None else path
    data = read_toml(path)
    try:
        return from_mapping(data)
    except ParameterError as exc:
        raise in_file(path, exc) from exc


def in_file(path: str | Path, exc: ParameterError) -> ParameterError:
    """``exc`` with the parameter file's name in front (unless it names it already)."""
    text = str(exc)
    return exc if str(path) in text else ParameterError(f"parameter file {str(path)!r}: {text}")


def show(value: Any) -> str:
    """repr of a user value, shortened (a 400-digit integer is not printed whole)."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:24]}...({len(text)} characters)"


def kind(value: Any) -> str:
    """What a TOML value is, in words ("a string", "a boolean", ...)."""
    return {bool: "a boolean", str: "a string", list: "a list", dict: "a table"}.get(type(value),
                                                                                   type(value).__name__)


def as_number(name: str, value: Any) -> float:
    """A parameter value as a finite float: an int or float of the file, never a boolean or a
    string (``a_mm = true`` or ``a_mm = "150"`` is an error, not 1 mm or 150 mm)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name} = {show(value)}: must be a number, got {kind(value)}")
    try:
        x = float(value)
    except OverflowError as exc:
        raise ParameterError(f"{name} = {show(value)}: integer too large for a floating-point number "
                             "(must be a finite number)") from exc
    if not math.isfinite(x):
        raise ParameterError(f"{name} = {x!r}: must be a finite number")
    return x


MAX_NESTING = 3  # a parameter is at most a matrix of rows: deeper lists are a mistake


def as_numbers(name: str, value: Any, _depth: int = 0) -> np.ndarray:
    """A (nested) list of numbers as a float array, each entry checked by :func:`as_number`."""
    if isinstance(value, (list, tuple, np.ndarray)):
        if _depth >= MAX_NESTING:
            raise ParameterError(f"{name} = {show(value)}: lists nested deeper than {MAX_NESTING} levels "
                                 "(a parameter is a number, a vector or a matrix)")
        items = [as_numbers(f"{name}[{k}]", v, _depth + 1) for k, v in enumerate(value)]
        if len({x.shape for x in items}) > 1:
            raise ParameterError(f"{name} = {show(value)}: rows of unequal length")
        return np.array(items, dtype=float) if items else np.zeros(0)
    return np.array(as_number(name, value))


def as_inertia(name: str, value: Any) -> tuple[tuple[float, float, float], ...]:
    """An inertia tensor given as 3 principal moments or a 3 x 3 matrix, as a nested tuple
    (kg*m^2, the frame the mechanism's docstring names)."""
    arr = as_numbers(name, value)
    if arr.shape == (3,):
        arr = np.diag(arr)
    if arr.shape != (3, 3):
        raise ParameterError(
            f"{name}: inertia must be 3 principal moments or a 3x3 matrix, got shape {arr.shape}"
        )
    return tuple(tuple(float(x) for x in row) for row in arr)


def check_bound(name: str, value: float, lo: float, hi: float, unit: str) -> None:
    """ParameterError unless ``lo <= value <= hi`` (a stated bound of a mechanism, SI)."""
    if not lo <= value <= hi:
        u = f" {unit}" if unit else ""
        raise ParameterError(f"{name} = {value!r}{u}: must lie in [{lo:g}, {hi:g}]{u} (the stated bounds of "
                             "pkm-xval, SI)")


def check_leg_ratio(what: str, mass: float, legs: float, legs_what: str, limit: float, note: str = "") -> None:
    """ParameterError unless the mass ``mass`` (kg; ``what`` says what it is, ``note`` follows
    its value) is at most ``limit`` times the leg mass ``legs`` (kg, ``legs_what``): beyond it
    the reference's leg terms drown in the rounding of the whole-mechanism solve."""
    if mass / legs > limit:
        raise ParameterError(
            f"{what} = {mass:.6g} kg{note} is {mass / legs:.3g} times the leg mass {legs_what} = {legs:.6g} kg: "
            f"must be at most {limit:g} times (beyond it the check cannot resolve the leg terms)")


def check_components(name: str, values, limit: float, unit: str, what: str = "component") -> None:
    """ParameterError unless every entry of ``values`` (a vector or a matrix) lies in
    [-limit, limit]."""
    arr = np.asarray(values, dtype=float)
    if np.abs(arr).max() > limit:
        raise ParameterError(f"{name} = {arr.tolist()} {unit}: every {what} must lie in "
                             f"[-{limit:g}, {limit:g}] {unit}")


def check_inertia(name: str, arr: np.ndarray) -> str | None:
    """Raise ParameterError unless ``arr`` (3 x 3, kg*m^2) is finite, symmetric and positive
    definite; return the message of a violated triangle inequality I_a + I_b >= I_c of its
    principal moments (no rigid body has such a tensor), or None. Whether that violation is
    an error is the mechanism's rule (the paper's Table 3 has one)."""
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} = {arr.tolist()}: entries must be finite")
    if not np.allclose(arr, arr.T, rtol=0, atol=1e-12 * max(1.0, np.abs(arr).max())):
        raise ParameterError(f"{name} = {arr.tolist()} kg*m^2: must be symmetric")
    ev = np.linalg.eigvalsh(arr)
    if ev[0] <= 0:
        raise ParameterError(f"{name}: principal moments {ev.tolist()} kg*m^2 must all be > 0 (positive definite)")
    worst = max(ev[k] - ev[(k + 1) % 3] - ev[(k + 2) % 3] for k in range(3))
    if worst > 1e-12 * ev.sum():
        return (f"{name}: principal moments {ev.tolist()} kg*m^2 violate the triangle inequality "
                f"I_a + I_b >= I_c by {worst:.6g} kg*m^2 (no rigid body has this tensor)")
    return None


def read_toml(path: str | Path) -> dict[str, Any]:
    """The TOML document of a parameter file (ParameterError naming the file if it is not a
    readable regular file of at most MAX_FILE_BYTES of UTF-8, or not TOML)."""
    path = Path(path)
    text = read_text_file(path, f"parameter file {str(path)!r}", ParameterError, MAX_FILE_BYTES,
                          hint="give a TOML file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"parameter file {str(path)!r} is not valid TOML: {exc}") from exc
    except RecursionError as exc:  # tomllib parses nested arrays recursively: [[[...]]] 500 deep
        raise ParameterError(f"parameter file {str(path)!r}: arrays or tables nested too deeply "
                             "(a parameter is a number, a 3-vector or a 3 x 3 matrix)") from exc


def flat_keys(data: dict[str, Any], key_to_field: Callable[[str, Any], tuple[str, Any]],
              passthrough: tuple[str, ...] = ()) -> tuple[dict[str, Any], dict[str, Any]]:
    """Field values of a (possibly sectioned) TOML mapping of unit-suffixed keys.

    ``key_to_field(key, value)`` gives (field name, SI value) or raises; a field given twice
    (``a_mm`` and ``a_m``) is an error. Keys in ``passthrough`` are returned apart, as given.
    Returns (fields, passthrough values).
    """
    flat: dict[str, Any] = {}
    apart: dict[str, Any] = {}
    for section, body in data.items():
        items = body.items() if isinstance(body, dict) else [(section, body)]
        for key, value in items:
            if key in passthrough:
                apart[key] = value
                continue
            name, v = key_to_field(key, value)
            if name in flat:
                raise ParameterError(f"parameter {name!r} given twice (last as {key!r})")
            flat[name] = v
    return flat, apart


class ParamsMixin:
    """Methods every mechanism's frozen parameter dataclass shares (SI, base frame {B}).

    The dataclass names its inertia fields in ``INERTIA_FIELDS`` and stores gravity as the
    3-tuple field ``gravity``.
    """

    INERTIA_FIELDS: ClassVar[tuple[str, ...]] = ()

    @property
    def g(self) -> np.ndarray:
        """Gravity acceleration in {B}, m/s^2, shape (3,)."""
        return np.array(self.gravity)  # type: ignore[attr-defined]

    def inertia(self, name: str) -> np.ndarray:
        """Inertia tensor ``name`` (one of ``INERTIA_FIELDS``) as a 3x3 array, kg*m^2."""
        if name not in self.INERTIA_FIELDS:
            raise ParameterError(f"inertia name {name!r}: must be one of {self.INERTIA_FIELDS}")
        return np.array(getattr(self, name))

    def replace(self, **changes: Any):
        """A copy with ``changes`` applied (and validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary of every field, SI units (keys are field names; tuples as
        lists), which the dataclass's constructor takes back."""
        def plain(v):
            return [plain(x) for x in v] if isinstance(v, (tuple, list)) else v

        return {f.name: plain(getattr(self, f.name)) for f in dataclasses.fields(self)}  # type: ignore[arg-type]
