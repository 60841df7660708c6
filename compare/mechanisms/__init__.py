"""Mechanisms: one declarative :class:`Mechanism` per closed-loop mechanism.

The installed ones are found through the entry-point group ``pkm_xval.mechanisms``
(this package declares the paper's 3UPS/UP and the Gough-Stewart platform; a third
party's package adds its own the same way). :func:`get` returns one by name,
:func:`available` all of them.
"""

from __future__ import annotations

import difflib
import functools
from importlib.metadata import entry_points

from compare.mechanisms.base import Convention, Coordinate, Mechanism, States
from compare.mechanisms.pkm_3ups_up import Pkm3UpsUp
from urdf.errors import PkmXvalError

GROUP = "pkm_xval.mechanisms"
DEFAULT = "3ups_up"

__all__ = ["DEFAULT", "GROUP", "Convention", "Coordinate", "Mechanism", "MechanismError", "Pkm3UpsUp", "States",
           "available", "get"]


class MechanismError(PkmXvalError, LookupError):
    """An unknown or broken mechanism name."""


@functools.lru_cache(maxsize=1)
def _discover() -> tuple[dict[str, Mechanism], dict[str, str]]:
    found: dict[str, Mechanism] = {}
    broken: dict[str, str] = {}
    for ep in entry_points(group=GROUP):
        if ep.name in found:
            continue  # the first distribution on sys.path wins, as for any entry point
        try:
            obj = ep.load()
            mech = obj() if isinstance(obj, type) else obj
        except Exception as exc:  # noqa: BLE001 - a broken plugin must not break every command
            broken[ep.name] = f"{ep.value}: {type(exc).__name__}: {exc}"
            continue
        if not isinstance(mech, Mechanism):
            broken[ep.name] = f"{ep.value} is a {type(mech).__name__}, not a compare.mechanisms.Mechanism"
            continue
        found[ep.name] = mech
    if DEFAULT not in found:  # running from a source tree without installed metadata
        found[DEFAULT] = Pkm3UpsUp()
    return found, broken


def refresh() -> None:
    """Forget the discovered mechanisms (after installing a plugin in this process)."""
    _discover.cache_clear()


def available() -> dict[str, Mechanism]:
    """Installed mechanisms by name, the paper's first."""
    found = _discover()[0]
    return dict(sorted(found.items(), key=lambda kv: (kv[0] != DEFAULT, kv[0])))


def broken() -> dict[str, str]:
    """Entry points that failed to load: name -> reason."""
    return dict(_discover()[1])


def get(name: str | None) -> Mechanism:
    """The mechanism called ``name`` (``None``: the paper's), or once called so (its
    ``former_ids``)."""
    name = DEFAULT if name is None else name
    found, bad = _discover()
    if name in found:
        return found[name]
    # a name an earlier version gave a mechanism (its files carry it: "3ups-up")
    former = [m for m in found.values() if name in m.former_ids]
    if len(former) == 1:
        return former[0]
    if name in bad:
        raise MechanismError(f"mechanism {name!r} is installed but cannot be loaded: {bad[name]}")
    close = difflib.get_close_matches(name, list(found), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise MechanismError(f"mechanism {name!r} is not installed (installed: {', '.join(sorted(found))}){hint}")
