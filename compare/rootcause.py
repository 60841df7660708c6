"""Root causes of disagreements over a graph of declared term dependencies: the one rule of
``check`` (every mechanism) and ``check --terms`` (one's own values).

Terms are names, each with a verdict (``agrees``, ``differs``, ``undefined``) or none (a
declared term that was not compared: not supplied in a terms file). ``depends[name]``
names the terms ``name`` is computed from.

Walking down from a term, an *agreeing* term stops the walk: its value is right, so no
error above it can come through it. A term that was not compared, or is undefined, is
*unchecked*: its value is unknown, so the walk goes on through it to the terms it is
computed from. Hence

- a differing term is a **lowest differing** term (where an error enters) when no
  differing term is reached below it through unchecked terms only; the unchecked terms
  on the way are listed (``unchecked``): the error may enter in one of them as well;
- an undefined term is a **lowest undefined** term when no undefined term is reached
  below it through terms that were not compared (an undefined term cannot be blamed on
  inputs that merely differ);
- any other non-agreeing term inherits its error: ``roots`` are the lowest terms reached
  through non-agreeing ones (``explained_by``: the differing ones among them).

With every term compared (the built-in check) this is the direct rule: a differing term
is lowest when every declared input agrees. Dependency graphs may contain cycles
(reactions and friction form a fixed point); every walk here terminates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

__all__ = ["RootCause", "analyse", "check_graph", "lowest_differing", "lowest_undefined"]

VERDICTS = ("agrees", "differs", "undefined")


@dataclass(frozen=True)
class RootCause:
    """Where the disagreement of one term comes from (see the module docstring).

    ``bad_inputs``: compared declared inputs that do not agree (direct). ``lowest``: the
    term does not agree and nothing below it explains it. ``roots``: the lowest terms
    reached through non-agreeing ones (the term itself if it is lowest; empty when it
    agrees). ``explained_by``: the differing roots other than the term. ``unchecked``:
    terms below it, reached through unchecked ones, that were not compared or are
    undefined. ``note``: the same in one sentence.
    """

    term: str
    verdict: str
    bad_inputs: tuple[str, ...]
    lowest: bool
    roots: tuple[str, ...]
    explained_by: tuple[str, ...] = ()
    unchecked: tuple[str, ...] = ()
    note: str = ""

    def to_dict(self) -> dict:
        return {"term": self.term, "verdict": self.verdict, "bad_inputs": list(self.bad_inputs),
                "lowest": self.lowest, "roots": list(self.roots), "explained_by": list(self.explained_by),
                "unchecked": list(self.unchecked), "note": self.note}


def check_graph(verdicts: Mapping[str, str | None], depends: Mapping[str, Sequence[str]]) -> None:
    """Raise ValueError for an unknown verdict or a dependency on an undeclared term (one
    that is neither compared nor a key of ``depends``)."""
    for name, v in verdicts.items():
        if v is not None and v not in VERDICTS:
            raise ValueError(f"term {name!r}: verdict {v!r} must be one of {VERDICTS}")
    for name, deps in depends.items():
        unknown = [d for d in deps if d not in verdicts and d not in depends]
        if unknown:
            raise ValueError(f"term {name!r} depends on unknown terms {unknown}")


def _below(name: str, depends: Mapping[str, Sequence[str]], through) -> list[str]:
    """Terms reached from ``name``'s inputs, going on only through terms ``through`` accepts."""
    seen: list[str] = []
    stack = list(reversed(depends.get(name, ())))
    while stack:
        d = stack.pop()
        if d in seen or d == name:
            continue
        seen.append(d)
        if through(d):
            stack.extend(reversed(depends.get(d, ())))
    return seen


def _lowest_flags(verdicts, depends) -> dict[str, bool]:
    def unchecked(d):
        return verdicts.get(d) in (None, "undefined")

    def uncompared(d):
        return verdicts.get(d) is None

    out = {}
    for n, v in verdicts.items():
        if v == "differs":
            out[n] = not any(verdicts.get(d) == "differs" for d in _below(n, depends, unchecked))
        elif v == "undefined":
            out[n] = not any(verdicts.get(d) == "undefined" for d in _below(n, depends, uncompared))
        else:
            out[n] = False
    return out


def _note(bad: RootCause, below: bool) -> str:
    if bad.explained_by:
        many = len(bad.explained_by) > 1
        also = (f"; computed also from {', '.join(bad.unchecked)}, not compared, so not ruled out either"
                if bad.unchecked else "")
        return (f"{', '.join(bad.explained_by)} differ{'' if many else 's'} too and come(s) before it: the error "
                f"may enter there (and may enter here as well){also}")
    if bad.unchecked:
        return ("lowest differing term among those compared: the error enters here or in a term it is "
                f"computed from that was not compared ({', '.join(bad.unchecked)})")
    if below:
        return "lowest differing term: every term it is computed from agrees, so the error enters here"
    return "lowest differing term (computed from no other declared term): the error enters here"


def analyse(verdicts: Mapping[str, str | None], depends: Mapping[str, Sequence[str]]) -> dict[str, RootCause]:
    """A :class:`RootCause` for every compared term of ``verdicts`` (same order; a verdict
    ``None`` marks a declared term that was not compared and gets none)."""
    check_graph(verdicts, depends)
    lowest = _lowest_flags(verdicts, depends)
    order = {n: k for k, n in enumerate(list(verdicts) + [d for d in depends if d not in verdicts])}
    out = {}
    for name, v in verdicts.items():
        if v is None:
            continue
        bad = tuple(d for d in depends.get(name, ()) if verdicts.get(d) not in (None, "agrees"))
        roots: set[str] = set()
        if v != "agrees":
            seen, stack = set(), [name]
            while stack:  # depth-first over non-agreeing (or not compared) inputs; ``seen`` breaks cycles
                n = stack.pop()
                if n in seen:
                    continue
                seen.add(n)
                if lowest.get(n, False):
                    roots.add(n)
                    continue
                stack.extend(d for d in depends.get(n, ()) if verdicts.get(d) != "agrees")
        roots_t = tuple(sorted(roots, key=order.__getitem__))
        explained = tuple(r for r in roots_t if r != name and verdicts.get(r) == "differs")
        unchecked = tuple(sorted(d for d in _below(name, depends, lambda d: verdicts.get(d) in (None, "undefined"))
                                 if verdicts.get(d) in (None, "undefined")))
        rc = RootCause(name, v, bad, lowest[name], roots_t, explained if v != "agrees" else (),
                       unchecked if v != "agrees" else ())
        if v == "differs":
            rc = RootCause(**{**rc.__dict__, "note": _note(rc, bool(depends.get(name)))})
        out[name] = rc
    return out


def lowest_differing(verdicts: Mapping[str, str | None], depends: Mapping[str, Sequence[str]]) -> list[str]:
    """The lowest differing terms (module docstring), in ``verdicts`` order."""
    check_graph(verdicts, depends)
    flags = _lowest_flags(verdicts, depends)
    return [n for n, v in verdicts.items() if v == "differs" and flags[n]]


def lowest_undefined(verdicts: Mapping[str, str | None], depends: Mapping[str, Sequence[str]]) -> list[str]:
    """The lowest undefined terms (module docstring), in ``verdicts`` order."""
    check_graph(verdicts, depends)
    flags = _lowest_flags(verdicts, depends)
    return [n for n, v in verdicts.items() if v == "undefined" and flags[n]]
