"""compare.tables: exact round trips in .csv, .parquet, .mat; foreign files; clear errors."""

import json

import numpy as np
import pytest
import scipy.io as sio

from compare.tables import MAT_METADATA_VAR, TableError, read_table, same_unit, write_table

FORMATS = (".csv", ".parquet", ".mat")


def _columns():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(7) * 10.0 ** rng.integers(-12, 12, 7)
    x[2] = np.nan
    return {"state_id": np.arange(7, dtype=np.int64), "x": x, "M_CI_1_2": rng.standard_normal(7) / 3.0,
            "tiny": np.array([5e-324, -0.0, 1e-300, 1e300, 0.1, 1 / 3, -2.5])}


@pytest.mark.parametrize("suffix", FORMATS)
def test_round_trip_is_exact(tmp_path, suffix):
    cols = _columns()
    meta = {"format": "test/1", "parameters": {"a": 0.15, "I": [[1.0, 0.0], [0.0, 2.0]]}, "text": "Z = 1.3 m"}
    units = {"x": "m", "M_CI_1_2": "kg", "state_id": "1"}
    path = write_table(tmp_path / f"t{suffix}", cols, meta, units)
    t = read_table(path)
    assert t.names == list(cols) and t.n == 7
    for name, c in cols.items():
        assert np.array_equal(t.columns[name], np.asarray(c, float), equal_nan=True), name
        assert t.columns[name].dtype == np.float64
    assert np.signbit(t.columns["tiny"][1])  # -0.0 survives
    assert t.metadata["parameters"] == meta["parameters"] and t.metadata["text"] == meta["text"]
    assert t.units == units


def test_csv_layout_is_what_matlab_readtable_expects(tmp_path):
    path = write_table(tmp_path / "t.csv", {"state_id": np.arange(2), "x": np.array([0.3, np.nan])}, {"k": 1})
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# pkm-xval: ") and json.loads(lines[0][len("# pkm-xval: "):]) == {"k": 1}
    assert lines[1] == "state_id,x" and lines[2] == "0,0.3" and lines[3] == "1,NaN"


def test_csv_written_elsewhere(tmp_path):
    # a spreadsheet's byte-order mark, no metadata, other comments, blank lines, an empty field
    p = tmp_path / "m.csv"
    p.write_bytes("\ufeff# written by hand\n\nstate_id, M_CI_1_1\n0,1.5\n\n1,\n2,nan\n3,-Inf\n".encode())
    t = read_table(p)
    assert t.names == ["state_id", "M_CI_1_1"] and t.metadata == {}
    assert np.array_equal(t.columns["M_CI_1_1"], [1.5, np.nan, np.nan, -np.inf], equal_nan=True)


def test_mat_from_matlab_save_struct_and_row_vectors(tmp_path):
    # save(f, '-struct', 'S'): the fields become top-level variables; 1 x N rows are accepted
    p = tmp_path / "s.mat"
    sio.savemat(p, {"state_id": np.arange(3.0)[None, :], "L_1": np.array([[1.0], [2.0], [3.0]])})
    t = read_table(p)
    assert set(t.names) == {"state_id", "L_1"} and np.array_equal(t.columns["L_1"], [1, 2, 3])
    # one struct of any name, with the metadata variable beside it
    q = tmp_path / "q.mat"
    sio.savemat(q, {"T": {"state_id": np.arange(2.0)[:, None]}, MAT_METADATA_VAR: '{"units": {"state_id": "1"}}'})
    t = read_table(q)
    assert t.names == ["state_id"] and t.units == {"state_id": "1"}


def test_one_row_files(tmp_path):
    for suffix in FORMATS:
        t = read_table(write_table(tmp_path / f"one{suffix}", {"state_id": np.array([4]), "x": np.array([0.25])}))
        assert t.n == 1 and t.columns["x"][0] == 0.25


@pytest.mark.parametrize("text, fragment", [
    ("state_id,x\n0,1.0\n1,abc\n", "column 'x', line 3: 'abc' is not a number"),
    ("state_id,x\n0,1.0\n1\n", "line 3 has 1 fields, the header has 2"),
    ("state_id,x,x\n0,1,2\n", "'x' appears twice"),
    ("state_id,,x\n0,1,2\n", "column 2 of the header"),
    ("# pkm-xval: {not json\nstate_id\n0\n", "metadata on line 1 is not valid JSON"),
    ('# pkm-xval: [1, 2]\nstate_id\n0\n', "must be a JSON object"),
    ("# only a comment\n", "no header line"),
    ('# pkm-xval: {"units": ["m"]}\nstate_id\n0\n', "'units' must be an object"),
])
def test_bad_csv(tmp_path, text, fragment):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(TableError, match="bad.csv") as exc:
        read_table(p)
    assert fragment in str(exc.value)


def test_bad_mat(tmp_path):
    cases = {
        "shape": ({"T": {"state_id": np.arange(4.0)[:, None], "x": np.zeros((4, 2))}}, "has shape (4, 2)"),
        "length": ({"state_id": np.arange(4.0)[:, None], "x": np.zeros((3, 1))}, "'x' has 3 rows"),
        "text": ({"state_id": np.arange(4.0)[:, None], "x": "abc"}, "'x' is not numeric"),
        "mixed": ({"S": {"x": np.zeros(2)}, "y": np.zeros(2)}, "struct next to other variables"),
        "meta": ({"x": np.zeros(2), MAT_METADATA_VAR: np.zeros(2)}, "must be a char array"),
    }
    for name, (data, fragment) in cases.items():
        p = tmp_path / f"{name}.mat"
        sio.savemat(p, data)
        with pytest.raises(TableError) as exc:
            read_table(p)
        assert fragment in str(exc.value), name
    junk = tmp_path / "junk.mat"
    junk.write_bytes(b"not a mat file at all" * 20)
    with pytest.raises(TableError, match="not a readable MATLAB"):
        read_table(junk)


def test_bad_parquet(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = tmp_path / "list.parquet"
    pq.write_table(pa.table({"state_id": [0, 1], "M_CI": [[1.0, 2.0], [3.0, 4.0]]}), p)
    with pytest.raises(TableError, match="a list per row"):
        read_table(p)
    p = tmp_path / "str.parquet"
    pq.write_table(pa.table({"state_id": [0, 1], "x": ["a", "b"]}), p)
    with pytest.raises(TableError, match="'x' is of type string"):
        read_table(p)
    # field metadata and the metadata 'units' disagree
    schema = pa.schema([pa.field("x", pa.float64(), metadata={"unit": "mm"})],
                       metadata={"pkm-xval": '{"units": {"x": "m"}}'})
    p = tmp_path / "units.parquet"
    pq.write_table(pa.Table.from_arrays([pa.array([1.0])], schema=schema), p)
    with pytest.raises(TableError, match="unit 'mm' in its field metadata but 'm'"):
        read_table(p)
    p = tmp_path / "junk.parquet"
    p.write_bytes(b"PAR1 nonsense")
    with pytest.raises(TableError, match="not a readable Parquet file"):
        read_table(p)


def test_paths_and_names(tmp_path):
    with pytest.raises(TableError, match="unknown file type '.txt'"):
        read_table(tmp_path / "a.txt")
    with pytest.raises(TableError, match="no such file"):
        read_table(tmp_path / "missing.csv")
    with pytest.raises(TableError, match="valid MATLAB identifier"):
        write_table(tmp_path / "a.mat", {"1x": np.zeros(2)})
    with pytest.raises(TableError, match="has 3 rows"):
        write_table(tmp_path / "a.csv", {"a": np.zeros(2), "b": np.zeros(3)})
    with pytest.raises(TableError, match="1-D"):
        write_table(tmp_path / "a.csv", {"a": np.zeros((2, 2))})
    assert not list(tmp_path.iterdir())  # nothing written by a refused call


@pytest.mark.parametrize("a, b, same", [
    ("m/s^2", "m/s2", True), ("m/s^2", "m / s**2", True), ("rad/m", "1/m", True), ("1", "", True),
    ("1", "dimensionless", True), ("kg", "kg", True), ("mm", "m", False), ("kg*m", "kg", False),
    ("N", "kg*m/s^2", True), ("rad/s^2", "1/s^2", True), ("m", "m/s", False),
])
def test_same_unit(a, b, same):
    assert same_unit(a, b) is same
