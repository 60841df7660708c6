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
