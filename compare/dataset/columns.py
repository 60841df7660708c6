"""The columns of the paper's dataset files: names, SI units, descriptions, in file order
(``docs/datasets.md``); any other mechanism's: :mod:`compare.dataset_mechanism`."""

from __future__ import annotations

from collections.abc import Iterable

KNOWN_MODELS = ("exact", "published")


LEG_IDX = (1, 2, 3)
_XYZ = ("x", "y", "z")


def _output_columns(prefix: str) -> list[tuple[str, str, str]]:
    """(name, unit, description) of the model outputs, one model prefix."""
    who = {"ref": "reference (Pinocchio loop-closure model)", "exact": "explicit exact model",
           "published": "explicit published model (as printed)"}[prefix]
    cols = [(f"{prefix}_F{i}", "N", f"driving force F_{i} along e_{i}, {who}") for i in LEG_IDX]
    mci_unit = "kg*m" if prefix == "published" else "kg"
    cols += [(f"{prefix}_Mci_{r}{c}", mci_unit, f"M_CI({r},{c}) = (J^-T M J^-1)({r},{c}), {who}")
             for r in LEG_IDX for c in LEG_IDX]
    cols += [(f"{prefix}_MCI{i}", "1", f"coupling index MCI_{i} = ln(1 + lambda_{i}) (Eq. 33), {who}")
             for i in LEG_IDX]
    for key, what in (("Fa", "force of leg {i} on the moving platform at A_{i} (spherical joint)"),
                      ("Fb", "force of the base on leg {i} through its universal joint at B_{i}"),
                      ("Fn", "force of the cylinder on the rod of leg {i}, part normal to e_{i}")):
        cols += [(f"{prefix}_{key}{i}_{ax}", "N", what.format(i=i) + f", {ax} component in {{B}}, {who}")
                 for i in LEG_IDX for ax in _XYZ]
    return cols


def _input_columns(trajectory: bool) -> list[tuple[str, str, str]]:
    cols = [("sample", "1", "sample index (trajectory instant, grid point or random draw); unique")]
    if trajectory:
        cols.append(("t", "s", "time on the Eq. (31) circle"))
    cols += [(ax, "m", f"platform point A, {ax} in {{B}}") for ax in _XYZ]
    cols += [(f"v{ax}", "m/s", f"velocity of A, {ax} in {{B}}") for ax in _XYZ]
    cols += [(f"a{ax}", "m/s^2", f"acceleration of A, {ax} in {{B}}") for ax in _XYZ]
    cols += [(f"l{i}", "m", f"length l_{i} of UPS leg {i} (B_{i} to A_{i})") for i in LEG_IDX]
    cols += [(f"l{i}_dot", "m/s", f"leg rate dl_{i}/dt") for i in LEG_IDX]
    cols += [(f"l{i}_ddot", "m/s^2", f"leg acceleration d2l_{i}/dt2") for i in LEG_IDX]
    return cols


def column_docs(trajectory: bool, models: Iterable[str] = ()) -> list[tuple[str, str, str]]:
    """(name, unit, description) of every column, file order."""
    cols = _input_columns(trajectory) + _output_columns("ref")
    for m in models:
        cols += _output_columns(m)
    return cols


def column_names(trajectory: bool, models: Iterable[str] = ()) -> list[str]:
    """Column names in file order."""
    return [c[0] for c in column_docs(trajectory, models)]


#: documentation of all columns a file can have (trajectory, both explicit models)
COLUMN_DOCS = column_docs(True, KNOWN_MODELS)


def _schema(trajectory: bool, models: Iterable[str], mech=None):
    import pyarrow as pa

    if mech is not None:
        from compare.dataset_mechanism import column_docs as generic_docs

        docs = generic_docs(mech, trajectory, tuple(models))
    else:
        docs = column_docs(trajectory, models)
    fields = []
    for name, unit, desc in docs:
        typ = pa.int64() if name == "sample" else pa.float64()
        fields.append(pa.field(name, typ, nullable=name != "sample",
                               metadata={"unit": unit, "description": desc}))
    return pa.schema(fields)

