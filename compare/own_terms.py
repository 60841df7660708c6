"""Checking a derivation coded elsewhere (MATLAB, Octave, Julia, ...) from its values.

The workflow (``docs/own-terms.md``): ``pkm-xval states`` writes the states to
evaluate (:func:`write_states`); the user evaluates their own code on them and writes
the values of any subset of the mechanism's declared terms into a table file;
``pkm-xval check --terms FILE`` reads it (:func:`read_terms`), evaluates the reference
at exactly those states and compares term by term (:func:`check_terms`, the engine of
:mod:`compare.registry`), then says which differing terms are the lowest ones in the
declared dependency graph (:func:`lowest_differing`).

The commands (``check --terms``, ``states``: arguments, reports, terminal) are
:mod:`compare.commands.own_terms`.

This module is mechanism-generic: it works on a :class:`TermsSpec` (coordinates, the
declared terms with their per-state shape, unit and dependencies, a reference
evaluator, a state sampler), which :func:`compare.mechanisms.terms_spec.mechanism_spec`
makes of every mechanism the same way from what it declares (``Mechanism.coordinates``, ``terms``, ``term_axes``,
``grid_states``, ...).

Naming rule (:mod:`compare.naming`, the rule of datasets too): a term ``NAME`` of
per-state shape ``s`` is flattened into the columns ``NAME_i_j_k`` with one 1-based index
per axis of ``s``, in C order (the last index runs fastest); a scalar term is the single
column ``NAME``. Example: ``M_CI`` of shape (3, 3) is ``M_CI_1_1, M_CI_1_2, ...,
M_CI_3_3`` (row, column). On input, the compact spelling without separators between the
indices (``M_CI_12``, ``J_Cri_123``) is accepted as well when every axis has at most 9
entries.

Values and validation (:func:`read_terms`): every row carries a ``state_id``; the
state columns (task coordinates, rates, accelerations) may be repeated and must then
match the states file; a term is given with all of its columns or none; a term whose
columns are all NaN at a state is *undefined* there (the user's model cannot evaluate
it, e.g. a singular matrix) and is compared only where it is defined; NaN in only some
of a term's columns, or in a state column, is an error. Units metadata, where a file
carries it, must be the SI unit of each column.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare import rootcause
from compare.models import Batch
from compare.naming import compact_names, entry_names
from compare.registry import Term, TermResult, compare_term
from compare.rootcause import RootCause
from compare.tables import FORMATS, Table, TableError, read_table, same_unit, table_format, write_table
from compare.terminal import plural
from urdf.errors import PkmXvalError

STATES_FORMAT = "pkm-xval-states/1"
TERMS_FORMAT = "pkm-xval-terms/1"
STATE_ID = "state_id"
STATE_MATCH_RTOL = 1e-10
"""A state column of a terms file matches the states file if |a - b| <= STATE_MATCH_ATOL +
STATE_MATCH_RTOL |b|: loose enough for MATLAB's 15-digit ``writetable``, tight enough that a
changed coordinate is caught."""
STATE_MATCH_ATOL = 1e-12

__all__ = [
    "Coordinate", "OwnTerms", "OwnTermsError", "RootCause", "StatesFile", "TermInfo", "TermsSpec",
    "batch_columns", "check_terms", "column_names", "describe_columns", "lowest_differing",
    "read_states", "read_terms", "resolve_params", "write_states", "write_terms",
]


class OwnTermsError(PkmXvalError, ValueError):
    """A states or terms file breaks a rule (column, state, value, shape or unit)."""


# =============================================================== the contract
@dataclass(frozen=True)
class Coordinate:
    """One task coordinate with its rate and acceleration columns, SI units."""

    name: str
    unit: str
    rate: str
    rate_unit: str
    accel: str
    accel_unit: str
    meaning: str


@dataclass(frozen=True)
class TermInfo:
    """A declared term: registry :class:`Term`, axes (meaning, length) of its per-state
    shape in C order, SI unit and the names of the terms it is computed from."""

    term: Term
    axes: tuple[tuple[str, int], ...]
    unit: str
    depends: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return self.term.name

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(n for _, n in self.axes)


MAX_STATES = 1_000_000  # states a states file or a check of own terms holds at most

@dataclass(frozen=True)
class TermsSpec:
    """What this module needs of a mechanism.

    ``reference(params, q, qd, qdd, *, friction, keys, progress)`` returns the reference
    :class:`Batch` at the (N, n) states (at least the Batch ``keys``; ``progress(1)``
    after each state, or None);
    ``sample(params, mode, **options)`` returns ``(q, qd, qdd, description)``;
    ``params_from_dict`` rebuilds parameters from their ``to_dict()`` (file metadata);
    ``former_ids``: other ids that files written for this mechanism by earlier versions carry.
    """

    name: str
    mechanism: str
    coordinates: tuple[Coordinate, ...]
    terms: tuple[TermInfo, ...]
    reference: Callable[..., Batch]
    sample: Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray, str]]
    params_from_dict: Callable[[dict], object]
    default_params: Callable[[], object]
    former_ids: tuple[str, ...] = ()
    #: rate-only state columns (name, unit, meaning) after the rates: the idle DOFs' rates
    #: of a robot from files, all or none in a file (none: zero), appended to ``qd``
    idle_rates: tuple[tuple[str, str, str], ...] = ()

    def term(self, name: str) -> TermInfo:
        for t in self.terms:
            if t.name == name:
                return t
        raise KeyError(name)

    @property
    def state_columns(self) -> list[tuple[str, str, str]]:
        """(name, unit, meaning) of the state columns, file order (after ``state_id``)."""
        c = self.coordinates
        return ([(x.name, x.unit, x.meaning) for x in c] + [(x.rate, x.rate_unit, f"rate of {x.name}") for x in c]
                + list(self.idle_rates) + [(x.accel, x.accel_unit, f"acceleration of {x.name}") for x in c])


# =============================================================== naming rule
def column_names(info: TermInfo) -> list[str]:
    """Columns of one term: ``NAME_i_j_k``, 1-based indices, C order (:mod:`compare.naming`)."""
    return entry_names(info.name, info.shape)


def _column_index(spec: TermsSpec) -> dict[str, tuple[str, int]]:
    """Every accepted column name -> (term name, flat position)."""
    out: dict[str, tuple[str, int]] = {}
    for info in spec.terms:
        for names in (column_names(info), compact_names(info.name, info.shape) or []):
            for k, c in enumerate(names):
                if c in out and out[c] != (info.name, k):
                    raise ValueError(f"column name {c!r} is claimed by {out[c][0]} and {info.name}")
                out[c] = (info.name, k)
    return out


def describe_columns(spec: TermsSpec) -> str:
    """Plain-text table of the state columns and every term's columns (the naming rule, printed)."""
    lines = [f"Columns of pkm-xval states/terms files for {spec.mechanism}", "",
             f"{STATE_ID}  (integer) row identifier of the states file, 0-based"]
    for name, unit, meaning in spec.state_columns:
        lines.append(f"{name}  [{unit}]  {meaning}")
    lines += ["", "Terms: NAME_i_j_k, 1-based indices in C order (last index fastest); "
              "compact NAME_ijk accepted on input."]
    for info in spec.terms:
        cols = column_names(info)
        axes = ", ".join(f"{m} 1..{n}" for m, n in info.axes) or "scalar"
        shown = cols[0] if len(cols) == 1 else f"{cols[0]} ... {cols[-1]}"
        lines.append(f"{info.name}  [{info.unit}]  {len(cols)} columns {shown}  ({axes}): {info.term.meaning}")
    return "\n".join(lines)


# =============================================================== states
@dataclass(frozen=True)
class StatesFile:
    """States read from a file: ``state_id`` (N,) int, ``q``, ``qd``, ``qdd`` (N, n) SI."""

    path: Path | None
    state_id: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    metadata: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.state_id)


def _state_units(spec: TermsSpec) -> dict[str, str]:
    return {STATE_ID: "1", **{n: u for n, u, _ in spec.state_columns}}


def write_states(path: str | Path, spec: TermsSpec, params, q, qd, qdd, *, description: str = "",
                 sampling: Mapping | None = None) -> Path:
    """Write states (N, n) with ``state_id`` 0..N-1 and the self-describing metadata.

    Metadata: ``format``, ``mechanism``, ``description``, ``sampling``, ``parameters``
    (SI, field names), ``units`` and ``columns`` (unit and meaning of every state
    column), ``terms`` (per term: unit, shape, axes, columns, depends) and the naming
    rule. Refuses to overwrite a file that is not a pkm-xval states file.
    """
    path = Path(path)
    table_format(path)
    if path.exists():
        if path.is_dir():
            raise OwnTermsError(f"--out {str(path)!r} is a directory; give a file name ({', '.join(FORMATS)})")
        try:
            old = read_table(path).metadata.get("format")
        except TableError:
            old = None
        if old != STATES_FORMAT:
            raise OwnTermsError(f"--out {str(path)!r} exists and is not a pkm-xval states file; "
                                "not overwriting it (remove it or choose another name)")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OwnTermsError(f"--out {str(path)!r}: directory {str(parent)!r} does not exist")
    q, qd, qdd = (np.asarray(x, float) for x in (q, qd, qdd))
    n = len(q)
    cols: dict[str, np.ndarray] = {STATE_ID: np.arange(n, dtype=np.int64)}
    rates = [c.rate for c in spec.coordinates] + [r[0] for r in spec.idle_rates]
    if qd.shape[1] < len(rates):  # idle rates not given: zero
        qd = np.hstack([qd, np.zeros((n, len(rates) - qd.shape[1]))])
    for arr, names in ((q, [c.name for c in spec.coordinates]), (qd, rates),
                       (qdd, [c.accel for c in spec.coordinates])):
        for j, name in enumerate(names):
            cols[name] = arr[:, j]
    units = _state_units(spec)
    meta = {
        "format": STATES_FORMAT, "mechanism": spec.mechanism, "mechanism_id": spec.name,
        "description": description, "sampling": dict(sampling or {}), "parameters": params.to_dict(),
        "columns": {STATE_ID: {"unit": "1", "meaning": "row identifier, 0-based; copy it into the terms file"},
                    **{nm: {"unit": u, "meaning": m} for nm, u, m in spec.state_columns}},
        "terms": {t.name: {"unit": t.unit, "shape": list(t.shape), "axes": [a for a, _ in t.axes],
                           "columns": column_names(t), "meaning": t.term.meaning, "depends": list(t.depends)}
                  for t in spec.terms},
        "naming_rule": "NAME_i_j_k: one 1-based index per axis of the term's per-state shape, C order "
                       "(last index fastest); a scalar term is the single column NAME",
    }
    return write_table(path, cols, meta, units, struct_name="states")


def _check_units(table: Table, expected: Mapping[str, str]) -> None:
    for name, u in table.units.items():
        if name in expected and not same_unit(u, expected[name]):
            raise OwnTermsError(f"{table.path}: column {name!r} has unit {u!r} in the file's metadata; "
                                f"pkm-xval expects SI {expected[name]!r}")


def _closest(name: str, known: Iterable[str]) -> str:
    lower: dict[str, str] = {}
    for k in known:
        lower.setdefault(k.lower(), k)
    m = difflib.get_close_matches(name.lower(), list(lower), n=1, cutoff=0.6)  # "Mci_1_1" -> "M_CI_1_1"
    return f" (did you mean {lower[m[0]]!r}?)" if m else ""


def _index_hint(col: str, spec: TermsSpec) -> str:
    """For ``TERM_<indices>`` of a declared term with indices out of its shape: its columns."""
    for info in sorted(spec.terms, key=lambda t: -len(t.name)):  # J_C_link before J
        rest = col[len(info.name):]
        if col.startswith(info.name + "_") and rest[1:].replace("_", "").isdigit():
            names = column_names(info)
            shown = names[0] if len(names) == 1 else f"{names[0]} ... {names[-1]}"
            shape = " x ".join(str(n) for n in info.shape) or "scalar"
            return f" ({info.name} has {plural(len(names), 'column')}, {shown}: per-state shape {shape})"
    return ""


def _state_ids(table: Table) -> np.ndarray:
    if STATE_ID not in table.columns:
        raise OwnTermsError(f"{table.path}: missing column {STATE_ID!r} (one identifier per row, copied from "
                            "the states file)" + _closest(STATE_ID, [c for c in table.columns if c != STATE_ID]))
    ids = table.columns[STATE_ID]
    if ids.size == 0:
        raise OwnTermsError(f"{table.path}: no rows (a header without values)")
    bad = np.flatnonzero(~np.isfinite(ids) | (ids != np.round(ids)) | (ids < 0))
    if bad.size:
        raise OwnTermsError(f"{table.path}: {STATE_ID} in row {bad[0] + 1} is {float(ids[bad[0]])!r}; must be a "
                            "non-negative integer")
    ids = ids.astype(np.int64)
    uniq, counts = np.unique(ids, return_counts=True)
    if (counts > 1).any():
        raise OwnTermsError(f"{table.path}: {STATE_ID} {int(uniq[counts > 1][0])} appears "
                            f"{int(counts[counts > 1][0])} times; each state once")
    return ids


def _state_block(table: Table, spec: TermsSpec, required: bool, states_file: bool = False) -> dict[str, np.ndarray]:
    idle = [r[0] for r in spec.idle_rates]
    given = [n for n in idle if n in table.columns]
    if given and len(given) != len(idle):
        raise OwnTermsError(f"{table.path}: {len(given)} of the {len(idle)} idle-rate columns ({', '.join(given)}); "
                            f"give all of {', '.join(idle)}, or none (zero idle rates)")
    # absent idle rates are zero where the block is the states (not matched against a states file)
    present = {n: np.zeros(table.n) for n in idle} if required and not given else {}
    for name, _, _ in spec.state_columns:
        if name in present:
            continue
        if name in table.columns:
            col = table.columns[name]
            bad = np.flatnonzero(~np.isfinite(col))
            if bad.size:
                k = bad[0]
                raise OwnTermsError(f"{table.path}: state column {name!r} is {float(col[k])!r} in row {k + 1} "
                                    f"({STATE_ID} {int(table.columns[STATE_ID][k])}); a value is required")
            present[name] = col
        elif required:
            need = ", ".join(n for n, _, _ in spec.state_columns)
            raise OwnTermsError(f"{table.path}: missing state column {name!r}" + (
                f" (a states file has {STATE_ID} and every one of {need})" if states_file else
                " (give the states in the file, or the states file with --states)"))
    return present


def _stack(block: Mapping[str, np.ndarray], spec: TermsSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    c, idle = spec.coordinates, [r[0] for r in spec.idle_rates]
    q, qdd = (np.column_stack([block[getattr(x, a)] for x in c]) for a in ("name", "accel"))
    return q, np.column_stack([block[x.rate] for x in c] + [block[n] for n in idle]), qdd


def _check_mechanism(table: Table, spec: TermsSpec) -> None:
    """A file written for another mechanism (its metadata's ``mechanism_id``) is named as such,
    not reported column by column."""
    meta = table.metadata if isinstance(table.metadata, dict) else {}
    mid = meta.get("mechanism_id")
    if isinstance(mid, str) and mid not in (spec.name, *spec.former_ids):
        params = meta.get("parameters")
        source = params.get("source") if isinstance(params, dict) else None
        use = f"--robot {source}" if isinstance(source, str) else f"--mechanism {mid}"  # a robot from its files
        raise OwnTermsError(f"{table.path}: written for mechanism {mid!r}, not {spec.name!r}: use {use}")


def read_states(path: str | Path, spec: TermsSpec) -> StatesFile:
    """Read and validate a states file (every state column, no NaN, unique ``state_id``)."""
    table = read_table(path)
    _check_mechanism(table, spec)
    _check_units(table, _state_units(spec))
    known = {STATE_ID} | {n for n, _, _ in spec.state_columns}
    ids = _state_ids(table)
    for name in table.columns:
        if name not in known:
            raise OwnTermsError(f"{table.path}: unknown column {name!r} in a states file{_closest(name, known)}")
    q, qd, qdd = _stack(_state_block(table, spec, required=True, states_file=True), spec)
    return StatesFile(table.path, ids, q, qd, qdd, dict(table.metadata))


# =============================================================== terms
@dataclass(frozen=True)
class OwnTerms:
    """A user's term values as a :class:`Batch` (model = ``name``) at the file's states."""

    path: Path
    name: str
    states: StatesFile
    batch: Batch
    supplied: tuple[str, ...]
    metadata: dict = field(default_factory=dict)


def read_terms(path: str | Path, spec: TermsSpec, *, states: StatesFile | str | Path | None = None,
               name: str | None = None) -> OwnTerms:
    """Read the user's term values and validate them (see the module docstring for the rules).

    With ``states`` the rows are looked up by ``state_id`` there (and any state
    columns of the terms file must match it); without, the terms file must hold
    every state column. The returned batch has the states of the states file (the
    values pkm-xval handed out), the supplied terms under their Batch keys, and a
    ``defined`` mask that is False where all of a term's columns are NaN.
    """
    table = read_table(path)
    _check_mechanism(table, spec)
    if states is not None and not isinstance(states, StatesFile):
        states = read_states(states, spec)
    index = _column_index(spec)
    state_names = [n for n, _, _ in spec.state_columns]
    known = [STATE_ID, *state_names, *index]
    ids = _state_ids(table)
    for col in table.columns:
        if col not in known:
            hint = _closest(col, known) + _index_hint(col, spec)
            raise OwnTermsError(f"{table.path}: unknown column {col!r}{hint}; "
                                "columns are state_id, the state columns and NAME_i_j_k of declared terms")
    units = _state_units(spec)
    for col in table.columns:
        if col in index:
            units[col] = spec.term(index[col][0]).unit
    _check_units(table, units)
    block = _state_block(table, spec, required=states is None)
    if states is None:
        q, qd, qdd = _stack(block, spec)
        st = StatesFile(None, ids, q, qd, qdd, dict(table.metadata))
    else:
        pos = {int(s): k for k, s in enumerate(states.state_id)}
        missing = [int(s) for s in ids if int(s) not in pos]
        if missing:
            raise OwnTermsError(f"{table.path}: {STATE_ID} {missing[0]} is not in the states file {states.path} "
                                f"({STATE_ID} {int(states.state_id.min())}..{int(states.state_id.max())})")
        rows = np.array([pos[int(s)] for s in ids], dtype=int)
        st = StatesFile(states.path, ids, states.q[rows], states.qd[rows], states.qdd[rows], states.metadata)
        ref_cols = dict(zip(state_names, np.hstack([st.q, st.qd, st.qdd]).T, strict=True))
        for col, vals in block.items():
            want = ref_cols[col]
            off = np.flatnonzero(np.abs(vals - want) > STATE_MATCH_ATOL + STATE_MATCH_RTOL * np.abs(want))
            if off.size:
                k = off[0]
                raise OwnTermsError(f"{table.path}: the state of {STATE_ID} {int(ids[k])} does not match the states "
                                    f"file {states.path}: {col} = {float(vals[k])!r} here, {float(want[k])!r} there")
    # group columns by term; every term complete
    given: dict[str, dict[int, str]] = {}
    for col in table.columns:
        if col in index:
            term, k = index[col]
            slot = given.setdefault(term, {})
            if k in slot:
                raise OwnTermsError(f"{table.path}: columns {slot[k]!r} and {col!r} are the same element of {term}")
            slot[k] = col
    if not given:
        raise OwnTermsError(f"{table.path}: no term columns (e.g. {column_names(spec.terms[-1])[0]}); see the "
                            "naming rule in docs/own-terms.md")
    values, defined, supplied = {}, {}, []
    for info in spec.terms:  # declaration order: the report lists terms as the mechanism does
        if info.name not in given:
            continue
        cols = column_names(info)
        slot = given[info.name]
        if len(slot) != len(cols):
            lack = [c for k, c in enumerate(cols) if k not in slot]
            raise OwnTermsError(f"{table.path}: term {info.name} is incomplete: {len(slot)} of {len(cols)} columns, "
                                f"missing {', '.join(lack[:4])}{' ...' if len(lack) > 4 else ''}")
        flat = np.column_stack([table.columns[slot[k]] for k in range(len(cols))])
        nan = np.isnan(flat)
        partial = np.flatnonzero(nan.any(axis=1) & ~nan.all(axis=1))
        if partial.size:
            k = partial[0]
            c = slot[int(np.flatnonzero(nan[k])[0])]
            raise OwnTermsError(f"{table.path}: {c} is NaN at {STATE_ID} {int(ids[k])} while other columns of "
                                f"{info.name} are not; a term is either defined (all columns) or undefined (all NaN)")
        inf = np.flatnonzero(np.isinf(flat).any(axis=1))
        if inf.size:
            k = inf[0]
            c = slot[int(np.flatnonzero(np.isinf(flat[k]))[0])]
            raise OwnTermsError(f"{table.path}: {c} is {float(flat[k][np.isinf(flat[k])][0])!r} at {STATE_ID} "
                                f"{int(ids[k])}; values must be finite (NaN in every column: undefined)")
        values[info.term.key] = flat.reshape((len(ids), *info.shape))
        defined[info.term.key] = ~nan.all(axis=1)
        supplied.append(info.name)
    variant = name or table.path.stem
    batch = Batch(variant, st.q, st.qd, st.qdd, values, defined)
    return OwnTerms(table.path, variant, st, batch, tuple(supplied), dict(table.metadata))


def batch_columns(batch: Batch, spec: TermsSpec, terms: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """A batch's term values as named columns (NaN for every column where a term is undefined).

    A term counts as undefined at a state where the batch's mask is False or any of
    its elements is not finite (as :func:`compare.registry.compare_term` treats it).
    """
    out: dict[str, np.ndarray] = {}
    for info in spec.terms:
        if (terms is not None and info.name not in terms) or info.term.key not in batch.values:
            continue
        x = np.asarray(batch[info.term.key], float).reshape(batch.n, -1)
        if x.shape[1] != math.prod(info.shape):
            raise OwnTermsError(f"term {info.name}: batch shape {batch[info.term.key].shape[1:]} does not match "
                                f"the declared {info.shape}")
        ok = batch.mask(info.term.key) & np.all(np.isfinite(x), axis=1)
        x = np.where(ok[:, None], x, np.nan)
        for k, c in enumerate(column_names(info)):
            out[c] = x[:, k]
    return out


def write_terms(path: str | Path, batch: Batch, spec: TermsSpec, *, terms: Sequence[str] | None = None,
                state_id: np.ndarray | None = None, with_states: bool = True, metadata: Mapping | None = None) -> Path:
    """Export a batch's terms as a terms file (what a user's own code would write)."""
    ids = np.arange(batch.n, dtype=np.int64) if state_id is None else np.asarray(state_id, np.int64)
    cols: dict[str, np.ndarray] = {STATE_ID: ids}
    if with_states:
        for arr, attr in ((batch.r_A, "name"), (batch.v_A, "rate"), (batch.vdot_A, "accel")):
            for j, c in enumerate(spec.coordinates):
                cols[getattr(c, attr)] = arr[:, j]
    tc = batch_columns(batch, spec, terms)
    cols.update(tc)
    units = {k: v for k, v in _state_units(spec).items() if k in cols}
    index = _column_index(spec)
    units.update({c: spec.term(index[c][0]).unit for c in tc})
    meta = {"format": TERMS_FORMAT, "mechanism": spec.mechanism, "model": batch.model, **dict(metadata or {})}
    return write_table(path, cols, meta, units, struct_name="terms")


# =============================================================== comparison and root cause
def check_terms(own: OwnTerms, ref: Batch, spec: TermsSpec) -> list[TermResult]:
    """Every supplied term against the reference at the same states (compare.registry's engine).

    ``peak_state`` of each result is the ``state_id`` of the worst state.
    """
    if ref.r_A.shape != own.batch.r_A.shape or not np.array_equal(ref.r_A, own.batch.r_A):
        raise ValueError("the reference is not evaluated at the states of the terms file")
    return [compare_term(spec.term(n).term, own.batch, ref, states=own.states.state_id) for n in own.supplied]


def lowest_differing(results: Sequence[TermResult], depends: Mapping[str, Sequence[str]]) -> list[RootCause]:
    """One :class:`compare.rootcause.RootCause` per differing term of ``results`` (one
    variant), result order: the rule of :mod:`compare.rootcause` (the one of ``check`` too),
    the declared terms missing from ``results`` (not supplied) being the unchecked ones it
    walks through. ``explained_by`` lists the lowest differing terms below a term."""
    verdicts: dict[str, str | None] = {r.term: r.verdict for r in results}
    for name, deps in depends.items():
        for d in (name, *deps):
            verdicts.setdefault(d, None)
    causes = rootcause.analyse(verdicts, depends)
    return [causes[r.term] for r in results if r.verdict == "differs"]


# =============================================================== the check
def _params_from_metadata(meta: Mapping, spec: TermsSpec, path) -> object | None:
    d = meta.get("parameters")
    if d is None:
        return None
    if not isinstance(d, dict):
        raise OwnTermsError(f"{path}: metadata 'parameters' must be an object")
    try:
        return spec.params_from_dict(d)
    except TypeError as exc:
        # a keyword the parameters do not have: the file was written for other parameters
        # (a robot whose files have changed since), not a defect of the file's form
        m = re.search(r"unexpected keyword argument '([^']+)'", str(exc))
        what = f"parameter {m[1]!r} is not one of {spec.name}'s" if m else str(exc)
        raise OwnTermsError(f"{path}: written for other parameters ({what}: were the robot's files changed since?); "
                            "write the states again") from exc
    except ValueError as exc:
        raise OwnTermsError(f"{path}: metadata 'parameters' are not valid parameters ({exc})") from exc


def _first_difference(a: dict, b: dict) -> str:
    for k in sorted(set(a) | set(b)):
        if a.get(k) != b.get(k):
            return f"{k}: {a.get(k)!r} vs {b.get(k)!r}"
    return ""


def resolve_params(spec: TermsSpec, given, sources: Sequence[tuple[object, Mapping]]):
    """The parameters of the check: ``given`` (``--params``) or those of the first file that
    records them, else the default; a file whose recorded parameters differ is an error."""
    params = given
    origin = "--params"
    for path, meta in sources:
        p = _params_from_metadata(meta, spec, path)
        if p is None:
            continue
        if params is None:
            params, origin = p, str(path)
        elif p.to_dict() != params.to_dict():
            raise OwnTermsError(f"{path}: its recorded mechanism parameters differ from those of {origin} "
                                f"({_first_difference(p.to_dict(), params.to_dict())}); the values were computed "
                                "for another mechanism")
    return params if params is not None else spec.default_params()
