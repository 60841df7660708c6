"""``dataset --verify`` on files written before the one implementation (schema 1), and the
renaming of the paper's columns (docs/datasets.md, "Columns before schema 2").

The two files of ``tests/data/datasets`` were written by the code of ``dfd2145`` (before
the change), with::

    python -m compare.dataset --grid --planes 1.3 --box 0.6 1.0 -0.1 0.1 1 1 --step 0.1 \
        --models published --out paper_v1.parquet --quiet
    python -m compare.dataset --mechanism stewart --random 4 --seed 2 --out stewart_v1.parquet --quiet

They carry the checksum ``sha256-columns-v2`` and no schema version.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from test_dataset import _independent_checksum

from compare import dataset as ds

DATA = Path(__file__).parent / "data" / "datasets"
PAPER, STEWART = DATA / "paper_v1.parquet", DATA / "stewart_v1.parquet"
DOC = Path(__file__).parents[1] / "docs" / "datasets.md"


def _one_line(capsys, code, want_code, *fragments):
    cap = capsys.readouterr()
    text = cap.out + cap.err
    assert code == want_code, text
    assert "Traceback" not in text and len(text.strip().splitlines()) == 1, text
    for f in fragments:
        assert f in text, text


@pytest.mark.parametrize("path", [PAPER, STEWART])
def test_files_of_the_previous_version_verify(path, capsys):
    md = ds.read_metadata(path)
    assert md["checksum"]["algorithm"] == "sha256-columns-v2" and "schema_version" not in md
    assert md["checksum"]["value"] == _independent_checksum(path)  # the documented v2 definition
    _one_line(capsys, ds.dataset_main(["--verify", str(path)]), 0, "checksum OK", "sha256-columns-v2",
              "schema_version 1")
    assert ds.verify_file(path)[0]


@pytest.mark.parametrize("path", [PAPER, STEWART])
def test_a_corrupted_copy_of_an_old_file_fails(path, tmp_path, capsys):
    t = pq.read_table(path)
    name = next(c for c in t.column_names if c.startswith("ref_"))
    col = t.column(name).to_numpy().copy()
    col[1] *= 1 + 1e-12
    bad = tmp_path / "value.parquet"
    pq.write_table(t.set_column(t.schema.get_field_index(name), t.schema.field(name), pa.array(col))
                   .replace_schema_metadata(t.schema.metadata), bad)
    _one_line(capsys, ds.dataset_main(["--verify", str(bad)]), 1, "checksum MISMATCH")
    md = dict(t.schema.metadata)
    params = json.loads(md[b"pkm_xval:parameters"])
    key = next(k for k, v in params.items() if isinstance(v, float) and v != 0)
    params[key] *= 1.5
    edited = tmp_path / "parameters.parquet"
    pq.write_table(t.replace_schema_metadata({**md, b"pkm_xval:parameters": json.dumps(params).encode()}), edited)
    assert json.loads(md[b"pkm_xval:parameters"]) != params
    _one_line(capsys, ds.dataset_main(["--verify", str(edited)]), 1, "checksum MISMATCH")
    copy = tmp_path / "copy.parquet"
    shutil.copy(path, copy)
    assert ds.dataset_main(["--verify", str(copy)]) == 0


def test_an_unknown_algorithm_is_one_line(tmp_path, capsys):
    t = pq.read_table(STEWART)
    md = dict(t.schema.metadata)
    ck = json.loads(md[b"pkm_xval:checksum"]) | {"algorithm": "sha256-columns-v1"}
    other = tmp_path / "v1.parquet"
    pq.write_table(t.replace_schema_metadata({**md, b"pkm_xval:checksum": json.dumps(ck).encode()}), other)
    _one_line(capsys, ds.dataset_main(["--verify", str(other)]), 2, "'sha256-columns-v1'",
              "sha256-columns-v2, sha256-columns-v3")


# ------------------------------------------------------------------ the renaming of schema 2
AXES = {"x": 1, "y": 2, "z": 3}


def _renamed(old: str) -> str:
    """The documented renaming of a paper column of schema 1, written out as rules."""
    if old in ("sample", "t", "x", "y", "z"):
        return old
    if re.fullmatch(r"[va][xyz]", old):  # the paper's declared rate and acceleration names
        return old
    m = re.fullmatch(r"l(\d)(_dot|_ddot)?", old)
    if m:
        return f"ref_L{(m[2] or '').replace('_', '')}_{m[1]}"
    m = re.fullmatch(r"(\w+?)_F(\d)", old)
    if m:
        return f"{m[1]}_tau_{m[2]}"
    m = re.fullmatch(r"(\w+?)_Mci_(\d)(\d)", old)
    if m:
        return f"{m[1]}_M_CI_{m[2]}_{m[3]}"
    m = re.fullmatch(r"(\w+?)_MCI(\d)", old)
    if m:
        return f"{m[1]}_MCI_{m[2]}"
    m = re.fullmatch(r"(\w+?)_F([abn])(\d)_([xyz])", old)
    assert m, old
    return f"{m[1]}_F_{m[2]}_{m[3]}_{AXES[m[4]]}"


def test_the_paper_columns_of_schema_1_are_renamed_as_documented(tmp_path):
    """The same arguments today give every column of the old file under its documented new
    name, with the same unit and the same values (the same reference: equal to rounding, 1e-12
    of the column's largest value, as the file was written on another machine, whose
    rounding may differ: AVX-512 or not), and the documentation's table names each rule."""
    out = tmp_path / "new.parquet"
    assert ds.dataset_main(["--grid", "--planes", "1.3", "--box", "0.6", "1.0", "-0.1", "0.1", "1", "1", "--step",
                            "0.1", "--models", "published", "--out", str(out), "--quiet"]) == 0
    old, new = pq.read_table(PAPER), pq.read_table(out)
    assert ds.read_metadata(out)["schema_version"] == 2
    mapped = {c: _renamed(c) for c in old.column_names}
    assert len(set(mapped.values())) == len(mapped)
    for o, n in mapped.items():
        assert n in new.column_names, (o, n)
        assert old.schema.field(o).metadata[b"unit"] == new.schema.field(n).metadata[b"unit"], (o, n)
        a = old.column(o).to_numpy(zero_copy_only=False).astype(float)
        b = new.column(n).to_numpy(zero_copy_only=False).astype(float)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * max(np.max(np.abs(a)), 1e-300),
                                   err_msg=f"{o} -> {n}")
    # what is new: the published model's own leg kinematics, by the same rule
    assert sorted(set(new.column_names) - set(mapped.values())) == sorted(
        f"published_{k}_{i}" for k in ("L", "Ldot", "Lddot") for i in (1, 2, 3))
    doc = DOC.read_text()
    for row in ("`sample`, `t`, `x`, `y`, `z`, `vx` ... `az`", "`l{i}_dot`", "`{m}_F{i}`", "`{m}_Mci_{r}{c}`",
                "`{m}_MCI{i}`", "`{m}_Fa{i}_{ax}`", "`{m}_M_CI_{r}_{c}`", "`{m}_F_a_{i}_{k}`", "`ref_Lddot_{i}`"):
        assert row in doc, row


def test_the_stewart_columns_are_unchanged(tmp_path):
    """Every other mechanism already had the rule: the same arguments give the same columns,
    units and values."""
    out = tmp_path / "new.parquet"
    assert ds.dataset_main(["--mechanism", "stewart", "--random", "4", "--seed", "2", "--out", str(out),
                            "--quiet"]) == 0
    old, new = pq.read_table(STEWART), pq.read_table(out)
    assert old.column_names == new.column_names
    for c in old.column_names:
        assert old.schema.field(c).metadata[b"unit"] == new.schema.field(c).metadata[b"unit"], c
        a, b = old.column(c).to_numpy(), new.column(c).to_numpy()
        if a.dtype.kind == "f":  # written on another machine: equal to its rounding
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * max(np.max(np.abs(a)), 1e-300), err_msg=c)
        else:
            np.testing.assert_array_equal(a, b, err_msg=c)
