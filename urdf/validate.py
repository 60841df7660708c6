"""URDF loading and validation with yourdfpy (no Pinocchio here).

Importing yourdfpy (trimesh, scipy.spatial) takes about a second, more than a check of the
paper's mechanism spends on anything else but its reference. A URDF text that yourdfpy has
validated is therefore summarised once (:class:`UrdfSummary`) and the summary kept: in the
process, handed to dataset workers (:func:`remember_summaries`), and on disk
(:func:`cache_dir`, one JSON file per text, named by the text's sha256, yourdfpy's version
and :data:`RULES`), so that the next command on the same description does not import
yourdfpy at all. A cache file that cannot be read back exactly is ignored (and left alone);
a text that fails validation is never cached; ``PKM_XVAL_CACHE=off`` turns the disk cache
off, ``PKM_XVAL_CACHE=DIR`` moves it.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from urdf.errors import DescriptionError


@dataclass(frozen=True)
class LinkInertial:
    """Inertial of one URDF link: mass (kg), centroid (m) and inertia (kg*m^2, about the
    centroid) expressed in the link frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def load_urdf_checked(text: str):
    """Parse and validate URDF text with yourdfpy; return the ``yourdfpy.URDF`` object.

    Raises
    ------
    DescriptionError
        If the XML is malformed or yourdfpy's validation fails (the message lists why).
    """
    import yourdfpy

    try:
        robot = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)
    except Exception as exc:  # yourdfpy raises lxml/ValueError/KeyError variants
        raise DescriptionError(f"URDF cannot be parsed: {type(exc).__name__}: {exc}") from exc
    if not robot.validate():
        raise DescriptionError(f"URDF fails yourdfpy validation: {robot.errors}")
    names = [j.name for j in robot.robot.joints]
    for j in robot.robot.joints:
        if j.type in ("revolute", "prismatic") and j.limit is None:
            raise DescriptionError(f"URDF joint {j.name!r} ({j.type}) has no <limit>")
        if j.type not in ("revolute", "prismatic", "fixed", "continuous"):
            raise DescriptionError(
                f"URDF joint {j.name!r} has type {j.type!r}; supported: revolute, continuous, prismatic, fixed"
            )
    if len(set(names)) != len(names):
        raise DescriptionError(f"URDF joint names are not unique: {names}")
    return robot


def link_inertials(robot) -> dict[str, LinkInertial]:
    """Per-link inertials of a parsed ``yourdfpy.URDF`` (links without mass omitted)."""
    out = {}
    for link in robot.robot.links:
        ine = link.inertial
        if ine is None or ine.mass is None or ine.mass == 0:
            continue
        T = np.eye(4) if ine.origin is None else np.asarray(ine.origin)
        rot = T[:3, :3]
        out[link.name] = LinkInertial(
            mass=float(ine.mass), com=T[:3, 3].copy(), inertia=rot @ np.asarray(ine.inertia) @ rot.T
        )
    return out


@dataclass(frozen=True)
class UrdfSummary:
    """What the models take from a validated URDF: the link names (file order) and the
    inertials of the links with mass (see :func:`link_inertials`)."""

    link_names: tuple[str, ...]
    inertials: dict[str, LinkInertial]


_SUMMARIES: dict[str, UrdfSummary] = {}  # sha256 of the URDF text -> its summary
_MAX_SUMMARIES = 64  # parameter studies build many models: keep the most recent


def _key(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


RULES = 1  # version of load_urdf_checked's rules: a change of them must not reuse old verdicts
CACHE_ENV = "PKM_XVAL_CACHE"


def cache_dir() -> Path | None:
    """Directory of the validated-URDF summaries: ``$PKM_XVAL_CACHE`` (``off``: none), else
    ``$XDG_CACHE_HOME/pkm-xval/urdf`` (default ``~/.cache/pkm-xval/urdf``)."""
    v = os.environ.get(CACHE_ENV, "")
    if v.lower() == "off":
        return None
    if v:
        return Path(v)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pkm-xval" / "urdf"


def _cache_path(key: str) -> Path | None:
    d = cache_dir()
    if d is None:
        return None
    from importlib.metadata import PackageNotFoundError, version

    try:
        yv = version("yourdfpy")
    except PackageNotFoundError:
        return None
    return d / f"{key}-yourdfpy-{yv}-rules-{RULES}.json"


def _to_json(key: str, s: UrdfSummary) -> str:
    return json.dumps({"sha256": key, "link_names": list(s.link_names),
                       "inertials": {n: {"mass": i.mass, "com": i.com.tolist(), "inertia": i.inertia.tolist()}
                                     for n, i in s.inertials.items()}})


def _from_json(key: str, text: str) -> UrdfSummary | None:
    """The summary of a cache file, or None unless every field has the expected type and
    shape (a damaged or foreign file is ignored, never trusted)."""
    try:
        d = json.loads(text)
        names = d["link_names"]
        if d["sha256"] != key or not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            return None
        out = {}
        for n, i in d["inertials"].items():
            com, ine = np.array(i["com"], dtype=float), np.array(i["inertia"], dtype=float)
            m = i["mass"]
            if (n not in names or isinstance(m, bool) or not isinstance(m, (int, float)) or com.shape != (3,)
                    or ine.shape != (3, 3) or not np.all(np.isfinite(com)) or not np.all(np.isfinite(ine))):
                return None
            out[n] = LinkInertial(mass=float(m), com=com, inertia=ine)
        return UrdfSummary(tuple(names), out)
    except (ValueError, TypeError, KeyError, AttributeError):
        return None


def _read_cached(key: str) -> UrdfSummary | None:
    path = _cache_path(key)
    if path is None:
        return None
    from urdf.files import read_text_file

    try:  # a FIFO or a device in the cache is not read (it would block every command)
        return _from_json(key, read_text_file(path, "cache file", DescriptionError, 1 << 22))
    except DescriptionError:
        return None


def _write_cached(key: str, s: UrdfSummary) -> None:
    """Store a validated summary (best effort: a cache that cannot be written is no error);
    written under a temporary name and linked into place, never over an existing file."""
    path = _cache_path(key)
    if path is None or path.exists():
        return
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        try:
            tmp.write_text(_to_json(key, s), encoding="utf-8")
            os.link(tmp, path)  # fails if another process wrote it meanwhile: keep theirs
        finally:
            tmp.unlink(missing_ok=True)


def summarize_urdf(text: str) -> UrdfSummary:
    """Validate URDF text (:func:`load_urdf_checked`) and summarise it; a text already
    validated in this process, handed over by :func:`remember_summaries`, or validated by an
    earlier command (:func:`cache_dir`), is not parsed again (importing yourdfpy alone takes
    about a second)."""
    key = _key(text)
    s = _SUMMARIES.get(key)
    if s is None:
        s = _read_cached(key)
        if s is None:
            robot = load_urdf_checked(text)
            s = UrdfSummary(tuple(link.name for link in robot.robot.links), link_inertials(robot))
            _write_cached(key, s)
        remember_summaries({key: s})
    return s


def known_summaries() -> dict[str, UrdfSummary]:
    """The summaries of the URDF texts validated in this process (sha256 of the text -> summary)."""
    return dict(_SUMMARIES)


def remember_summaries(summaries: dict[str, UrdfSummary]) -> None:
    """Adopt summaries that another process of the same run validated (the dataset workers
    get the driver's): keyed by the text's sha256, a different text is validated anew."""
    _SUMMARIES.update(summaries)
    while len(_SUMMARIES) > _MAX_SUMMARIES:
        del _SUMMARIES[next(iter(_SUMMARIES))]
