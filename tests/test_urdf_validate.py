"""urdf.validate: the URDF summary (link names, inertials) and its hand-over between processes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import urdf.validate as V
from urdf import DescriptionError, default_params, make_urdf
from urdf.stewart import make_stewart_urdf
from urdf.stewart.params import default_stewart_params


@pytest.fixture(autouse=True)
def _fresh_cache(monkeypatch):
    monkeypatch.setattr(V, "_SUMMARIES", {})


def test_summary_is_what_yourdfpy_reads():
    text = make_urdf(default_params())
    s = V.summarize_urdf(text)
    robot = V.load_urdf_checked(text)
    assert s.link_names == tuple(link.name for link in robot.robot.links)
    direct = V.link_inertials(robot)
    assert sorted(s.inertials) == sorted(direct)
    for name, ine in direct.items():
        got = s.inertials[name]
        assert got.mass == ine.mass
        np.testing.assert_array_equal(got.com, ine.com)
        np.testing.assert_array_equal(got.inertia, ine.inertia)


def test_a_validated_text_is_not_parsed_again(monkeypatch):
    text = make_urdf(default_params())
    first = V.summarize_urdf(text)

    def fail(_):
        raise AssertionError("parsed twice")

    monkeypatch.setattr(V, "load_urdf_checked", fail)
    assert V.summarize_urdf(text) is first
    with pytest.raises(AssertionError, match="parsed twice"):  # another text is validated anew
        V.summarize_urdf(make_stewart_urdf(default_stewart_params()))


def test_a_malformed_text_is_still_refused_and_not_remembered():
    with pytest.raises(DescriptionError):
        V.summarize_urdf("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    assert V.known_summaries() == {}


def test_the_cache_is_bounded():
    s = V.summarize_urdf(make_urdf(default_params()))
    V.remember_summaries({f"{k:064x}": s for k in range(3 * V._MAX_SUMMARIES)})
    assert len(V.known_summaries()) == V._MAX_SUMMARIES


def test_a_process_given_the_summary_builds_the_model_without_yourdfpy():
    # what a dataset worker does: the driver's summary in, no yourdfpy import (about a second)
    text = make_urdf(default_params())
    V.summarize_urdf(text)
    import pickle

    blob = pickle.dumps(V.known_summaries()).hex()
    code = f"""
import pickle, sys
import urdf.validate as V
V.remember_summaries(pickle.loads(bytes.fromhex({blob!r})))
from pinmodel import ReferenceModel
ref = ReferenceModel.default()
F = ref.compiled().evaluate([[0.0, 0.0, 1.3]])["F"]
print(__import__("json").dumps({{"yourdfpy": "yourdfpy" in sys.modules, "F": F.tolist()}}))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["yourdfpy"] is False
    from pinmodel import ReferenceModel

    np.testing.assert_allclose(res["F"], ReferenceModel.default().compiled().evaluate([[0.0, 0.0, 1.3]])["F"],
                               rtol=1e-13)


# ------------------------------------------------------------------ the cache on disk
_SUMMARY_IN_A_NEW_PROCESS = """
import json, sys
import urdf.validate as V
from urdf import default_params, make_urdf
s = V.summarize_urdf(make_urdf(default_params()))
print(json.dumps({"yourdfpy": "yourdfpy" in sys.modules, "summary": V._to_json("k", s)}))
"""


def _summary_in_a_new_process(cache) -> dict:
    env = {**__import__("os").environ, "PKM_XVAL_CACHE": str(cache)}
    out = subprocess.run([sys.executable, "-c", _SUMMARY_IN_A_NEW_PROCESS], capture_output=True, text=True,
                         check=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_text_validated_by_an_earlier_command_is_not_parsed_again(tmp_path):
    cache = tmp_path / "cache"
    first = _summary_in_a_new_process(cache)
    files = list(cache.iterdir())
    assert first["yourdfpy"] is True and len(files) == 1
    assert files[0].name.startswith(V._key(make_urdf(default_params()))) and "rules-1" in files[0].name
    second = _summary_in_a_new_process(cache)
    assert second["yourdfpy"] is False  # the second command never imports yourdfpy
    assert second["summary"] == first["summary"]  # the same floats, bit for bit (JSON repr)
    assert [p.name for p in cache.iterdir()] == [files[0].name]


@pytest.mark.parametrize("damage", ["not json", '{"sha256": "x"}', "{}", "[]",
                                    '{"sha256": "%s", "link_names": ["a"], "inertials": {"a": {"mass": true, '
                                    '"com": [0, 0, 0], "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}}}'])
def test_a_damaged_cache_file_is_ignored_and_left_alone(tmp_path, monkeypatch, damage):
    monkeypatch.setenv("PKM_XVAL_CACHE", str(tmp_path))
    text = make_urdf(default_params())
    key = V._key(text)
    path = V._cache_path(key)
    path.write_text(damage.replace("%s", key))
    s = V.summarize_urdf(text)  # validated by yourdfpy instead
    robot = V.load_urdf_checked(text)
    assert s.link_names == tuple(link.name for link in robot.robot.links)
    assert path.read_text() == damage.replace("%s", key)  # not ours to overwrite


def test_a_refused_text_is_never_cached_and_off_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("PKM_XVAL_CACHE", str(tmp_path / "c"))
    with pytest.raises(DescriptionError):
        V.summarize_urdf("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    assert not (tmp_path / "c").exists() or not list((tmp_path / "c").iterdir())
    monkeypatch.setenv("PKM_XVAL_CACHE", "off")
    assert V.cache_dir() is None
    V.summarize_urdf(make_urdf(default_params()))
    assert not (tmp_path / "c").exists() or not list((tmp_path / "c").iterdir())
    monkeypatch.delenv("PKM_XVAL_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert V.cache_dir() == tmp_path / "xdg" / "pkm-xval" / "urdf"


def test_a_fifo_in_the_cache_is_not_waited_on(tmp_path, monkeypatch):
    """Reading it would block every command; it is ignored like any damaged entry."""
    import os
    import threading

    monkeypatch.setenv("PKM_XVAL_CACHE", str(tmp_path))
    text = make_urdf(default_params())
    path = V._cache_path(V._key(text))
    os.mkfifo(path)
    done = []
    t = threading.Thread(target=lambda: done.append(V.summarize_urdf(text)), daemon=True)
    t.start()
    t.join(60)
    if t.is_alive():  # unblock the regressed reader so the suite goes on, then fail
        os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("summarize_urdf blocked on a FIFO in the cache")
    assert done and done[0].link_names
