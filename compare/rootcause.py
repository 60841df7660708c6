"""Root causes of disagreements over a graph of declared term dependencies.

Generic: terms are names, each with a verdict (``agrees``, ``differs``, ``undefined``)
and the names of the terms it is computed from. A term that does not agree while
every one of its declared inputs agrees is where an error *starts* (a "lowest"
term); any other non-agreeing term may only inherit its error from the inputs that do
not agree. Differing and undefined are followed separately: a term is a lowest
*differing* term when it differs and all its inputs agree, a lowest *undefined* term
when it is undefined and all its inputs are defined (agree or differ), since an
undefined term cannot be blamed on inputs that merely differ.

Dependency graphs may contain cycles (reactions and friction form a fixed point);
every walk here terminates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

__all__ = ["RootCause", "analyse", "lowest_differing", "lowest_undefined", "check_graph"]

VERDICTS = ("agrees", "differs", "undefined")


@dataclass(frozen=True)
class RootCause:
    """Where the disagreement of one term comes from.

    ``bad_inputs``: declared inputs that do not agree (direct). ``lowest``: the term
    does not agree and no input explains it (see the module docstring). ``roots``:
    the lowest terms reachable from this term through non-agreeing inputs (the term
    itself if it is lowest; empty when it agrees).
    """

    term: str
    verdict: str
    bad_inputs: tuple[str, ...]
    lowest: bool
    roots: tuple[str, ...]

    def to_dict(self) -> dict:
        d = asdict(self)
        d["bad_inputs"], d["roots"] = list(self.bad_inputs), list(self.roots)
        return d


def check_graph(verdicts: Mapping[str, str], depends: Mapping[str, Sequence[str]]) -> None:
    """Raise ValueError for an unknown verdict or a dependency on an unknown term."""
    for name, v in verdicts.items():
        if v not in VERDICTS:
            raise ValueError(f"term {name!r}: verdict {v!r} must be one of {VERDICTS}")
    for name, deps in depends.items():
        unknown = [d for d in deps if d not in verdicts]
        if unknown:
            raise ValueError(f"term {name!r} depends on unknown terms {unknown}")


def _is_lowest(name: str, verdicts: Mapping[str, str], depends: Mapping[str, Sequence[str]]) -> bool:
    v = verdicts[name]
    deps = depends.get(name, ())
    if v == "differs":
        return all(verdicts[d] == "agrees" for d in deps)
    if v == "undefined":
        return all(verdicts[d] != "undefined" for d in deps)
    return False


def analyse(verdicts: Mapping[str, str], depends: Mapping[str, Sequence[str]]) -> dict[str, RootCause]:
    """A :class:`RootCause` for every term of ``verdicts`` (same order)."""
    check_graph(verdicts, depends)
    lowest = {n: _is_lowest(n, verdicts, depends) for n in verdicts}
    out = {}
    for name, v in verdicts.items():
        bad = tuple(d for d in depends.get(name, ()) if verdicts[d] != "agrees")
        roots: list[str] = []
        if v != "agrees":
            seen, stack = set(), [name]
            while stack:  # depth-first over non-agreeing inputs; ``seen`` breaks cycles
                n = stack.pop()
                if n in seen:
                    continue
                seen.add(n)
                if lowest[n]:
                    roots.append(n)
                    continue
                stack.extend(reversed([d for d in depends.get(n, ()) if verdicts[d] != "agrees"]))
        order = list(verdicts)
        out[name] = RootCause(name, v, bad, lowest[name], tuple(sorted(set(roots), key=order.index)))
    return out


def lowest_differing(verdicts: Mapping[str, str], depends: Mapping[str, Sequence[str]]) -> list[str]:
    """Terms that differ while every declared input agrees (in ``verdicts`` order)."""
    check_graph(verdicts, depends)
    return [n for n, v in verdicts.items() if v == "differs" and _is_lowest(n, verdicts, depends)]


def lowest_undefined(verdicts: Mapping[str, str], depends: Mapping[str, Sequence[str]]) -> list[str]:
    """Terms that are undefined while every declared input is defined."""
    check_graph(verdicts, depends)
    return [n for n, v in verdicts.items() if v == "undefined" and _is_lowest(n, verdicts, depends)]
