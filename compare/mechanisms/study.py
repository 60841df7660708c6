"""Studies: the declared extension point of ``check`` for what only some mechanisms have.

``check`` runs the same steps for every mechanism (reference and variants at the
trajectory and random states, the term-by-term comparison, root causes, input
attribution, figures of the declared terms). A mechanism adds analyses of its own by
declaring :attr:`compare.mechanisms.Mechanism.studies`, a tuple of :class:`Study`
objects. Each study

- runs after the comparison with everything it computed (:class:`CheckContext`) and
  returns its own JSON sections (top-level keys of the check document, named in
  :attr:`Study.sections`) and the figures it wrote (:class:`StudyResult`);
- declares the ``check`` options it takes beyond the generic ones
  (:attr:`Study.options`, e.g. the paper's ``--grid-step``); another mechanism's
  check refuses them;
- adds lines (or rich renderables) to the terminal summary (:meth:`Study.summary`) and
  may write the report (:meth:`Study.report`, blocks of :mod:`compare.document`)
  and names the figure files it may write (:attr:`Study.figure_files`), so that
  ``check`` refuses a foreign file of that name before any work.

The paper's 3UPS/UP declares one study (its claims, grid maps, printed model's
structure, attributions, ablations, Figs. 6-11: ``compare.mechanisms.pkm_3ups_up.study``).
Before the declared ones, ``check`` runs the generic study of every mechanism
(:mod:`compare.mechanisms.generic_study`: inertia physicality, the reference's
ablations, conventions, trajectory figure facts); a study sees the sections of those
run before it (:attr:`CheckContext.sections`).
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from compare.models import Batch


@dataclass(frozen=True)
class StudyOption:
    """A ``check`` option a study takes: ``--<name with dashes>``, its default and valid
    closed range [lo, hi] in ``unit``."""

    name: str
    default: float
    lo: float
    hi: float
    unit: str
    help: str
    scope: str = "study"  # what a mechanism without the option lacks ("grid studies")

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")


@dataclass
class CheckContext:
    """What a study gets from ``check``: the mechanism and its parameters, the states
    (:class:`compare.mechanisms.base.States`), the reference and variant batches at them,
    the reference object (:meth:`Mechanism.reference`), the run's options and
    ``task(description, total) -> advance`` for a progress bar of its own."""

    mech: Any
    params: Any
    states: Any
    reference: Batch
    batches: dict[str, Batch]
    ref: Any
    friction: bool
    backend: str
    samples: int
    random_n: int
    seed: int
    out_dir: Path | None
    options: dict[str, float] = field(default_factory=dict)
    #: the sections of the studies run before this one (the generic study's first:
    #: :func:`compare.check.all_studies`), so that a study reuses them instead of recomputing
    sections: dict[str, Any] = field(default_factory=dict)
    task: Callable[[str, int], Callable[..., None]] = lambda *a, **k: (lambda *a, **k: None)


@dataclass
class StudyResult:
    """A study's JSON sections (key -> JSON-ready value) and the figure files it wrote."""

    sections: dict[str, Any]
    figures: list[Path] = field(default_factory=list)


class Study(abc.ABC):
    """One declared study (see the module docstring)."""

    name: ClassVar[str]
    sections: ClassVar[tuple[str, ...]] = ()
    options: ClassVar[tuple[StudyOption, ...]] = ()
    figure_files: ClassVar[tuple[str, ...]] = ()
    #: sections of the generic study this study reports itself, in its own words (the paper's:
    #: its conventions and ablations); the generic report section then points to them instead
    #: of repeating them (the JSON keeps both)
    covers: ClassVar[tuple[str, ...]] = ()

    @abc.abstractmethod
    def run(self, ctx: CheckContext) -> StudyResult:
        """Compute the study's sections (and write its figures into ``ctx.out_dir`` if set)."""

    def summary(self, doc: dict) -> list:
        """Lines (str, rich markup) or rich renderables for the terminal summary, after the
        generic ones; default none."""
        return []

    def report(self, doc: dict, figures: list[Path]) -> list | None:
        """The report's blocks (:mod:`compare.document`) when the study writes the whole
        report of its mechanism (the paper's does); None (default): the generic report."""
        return None

    def report_blocks(self, D) -> list:
        """Blocks (:mod:`compare.document`) this study adds to the generic report, after the
        generic study's section (``D``: the document with its JSON pointers); default none."""
        return []
