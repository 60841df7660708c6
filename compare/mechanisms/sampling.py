"""The samplings of ``pkm-xval dataset``: what a mechanism declares about how its states are drawn.

A :class:`Sampling` is one way of choosing the states of a dataset file, selected on the
command line by its mode option (``--trajectory NAME``, ``--random N``, or a mode a
mechanism adds, e.g. a grid). It declares the options it takes (:class:`SamplingOption`),
turns the parsed arguments into a *plan* (a JSON dictionary whose items are exactly what
determines the rows: file metadata and resume identity) and produces the states of one
chunk of sample indices. Every mechanism has the two generic samplings of this module
(:meth:`compare.mechanisms.base.Mechanism.dataset_samplings`); a mechanism with its own
(e.g. the paper's grid of Z planes, ``compare.mechanisms.pkm_3ups_up.dataset``) declares
them there.

Two kinds:

- *indexed* (``redraw = False``): sample index k is one state; :meth:`Sampling.block`
  gives the states of indices start..stop-1; states the reference cannot evaluate are
  skipped (gaps in ``sample``);
- *redrawn* (``redraw = True``): a chunk holds exactly stop - start rows; candidates are
  drawn from :meth:`Sampling.rng` by :meth:`Sampling.draw` until that many are accepted
  (rejected ones are redrawn and counted), numbered in order of acceptance.
"""

from __future__ import annotations

import abc
import math
import threading
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from urdf.errors import PkmXvalError

MAX_SAMPLE_INDICES = 50_000_000  # sample indices of one file (grid points, random rows)
MAX_TRAJECTORY_SAMPLES = 1_000_000  # trajectory instants (each process holds all of them)
DEFAULT_SAMPLES = 1000
_LOCAL = threading.local()


@dataclass(frozen=True)
class SamplingOption:
    """A ``dataset`` option a sampling takes: ``flag`` (``--box``) and the keywords of
    ``argparse.ArgumentParser.add_argument`` (``help`` included; no ``default``: an
    option not given is None, so that one given where it does not apply is refused)."""

    flag: str
    kwargs: dict = field(default_factory=dict, hash=False, compare=False)

    @property
    def dest(self) -> str:
        return self.flag.lstrip("-").replace("-", "_")


@dataclass(frozen=True)
class Block:
    """The states of one chunk: sample indices (None for a redrawn sampling), task
    coordinates, rates, accelerations (N, nt), SI, and the time of trajectory samples."""

    index: np.ndarray | None
    x: np.ndarray
    xdot: np.ndarray
    xddot: np.ndarray
    t: np.ndarray | None = None


class Sampling(abc.ABC):
    """One sampling (see the module docstring). Class attributes to declare:

    mode : the mode's name; its option is ``--<mode>`` (:attr:`mode_option`).
    options : the further options it takes (:class:`SamplingOption`).
    path : consecutive states are near each other (Newton may start from the previous one).
    redraw : rejected candidates are redrawn (see the module docstring).
    timed : the rows have a time ``t`` (a column of the file).
    """

    mode: ClassVar[str]
    mode_option: ClassVar[SamplingOption]
    options: ClassVar[tuple[SamplingOption, ...]] = ()
    path: ClassVar[bool] = False
    redraw: ClassVar[bool] = False
    timed: ClassVar[bool] = False

    @abc.abstractmethod
    def plan(self, mech, params, args) -> dict[str, Any]:
        """The validated plan of the parsed ``args`` (JSON types; ``"mode"`` first), or a
        one-line :class:`urdf.errors.PkmXvalError` naming the option, value and valid range."""

    @abc.abstractmethod
    def n_indices(self, plan: dict[str, Any]) -> int:
        """Number of sample indices of the plan (rows at most)."""

    def usage(self) -> str:
        """How to ask for it, e.g. ``--random N [--seed S]``."""
        return self.mode_option.flag

    def block(self, mech, params, plan: dict[str, Any], chunk: int, start: int, stop: int, ref=None) -> Block:
        """Indexed samplings: the states of sample indices start..stop-1 of chunk ``chunk``."""
        raise NotImplementedError

    def rng(self, plan: dict[str, Any], chunk: int) -> np.random.Generator:
        """Redrawn samplings: the random stream of chunk ``chunk``."""
        return np.random.default_rng(np.random.SeedSequence(int(plan["seed"]), spawn_key=(chunk,)))

    def draw(self, mech, params, plan: dict[str, Any], rng: np.random.Generator,
             n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Redrawn samplings: the next ``n`` candidates (x, xdot, xddot) of the stream."""
        raise NotImplementedError

    def give_up(self, mech, params, plan: dict[str, Any], chunk: int, accepted: int, want: int, tried: int,
                skipped: dict[str, int]) -> PkmXvalError:
        """Redrawn samplings: the error when too few candidates are accepted."""
        why = ", ".join(f"{k} {v}" for k, v in sorted(skipped.items())) or "none"
        return PkmXvalError(f"random sampling: only {accepted} of {want} states of chunk {chunk} accepted after "
                            f"{tried} candidates (rejected: {why})")

    def stats(self, plan: dict[str, Any]) -> dict[str, Any]:
        """Further entries of the file's ``stats`` (e.g. the shape of a grid)."""
        return {}

    def empty_hint(self, mech, params, plan: dict[str, Any]) -> str:
        """Appended to the error of a plan whose every state was skipped."""
        return ""

    @abc.abstractmethod
    def convention(self, plan: dict[str, Any]) -> str:
        """How the rows are drawn (the file's ``conventions.sampling``)."""


def samples_arg(args, lo: int, hi: int = MAX_TRAJECTORY_SAMPLES) -> int:
    """``--samples`` (default :data:`DEFAULT_SAMPLES`) in lo..hi."""
    n = DEFAULT_SAMPLES if getattr(args, "samples", None) is None else int(args.samples)
    if not lo <= n <= hi:
        raise PkmXvalError(f"--samples {n}: must be in {lo}..{hi}")
    return n


def count_arg(flag: str, value, hi: int = MAX_SAMPLE_INDICES) -> int:
    if not 1 <= int(value) <= hi:
        raise PkmXvalError(f"{flag} {value}: must be in 1..{hi}")
    return int(value)


SAMPLES = SamplingOption("--samples", {"type": int, "metavar": "N",
                                       "help": f"trajectory: samples (default {DEFAULT_SAMPLES})"})


class TrajectorySampling(Sampling):
    """The mechanism's trajectory (:meth:`Mechanism.trajectory`) at ``--samples`` instants."""

    mode = "trajectory"
    mode_option = SamplingOption("--trajectory", {"metavar": "NAME", "help": "the mechanism's trajectory"})
    options = (SAMPLES,)
    path = True
    timed = True
    #: names ``--trajectory`` accepts (the first is recorded); min_samples: the fewest instants
    names: tuple[str, ...] = ("default",)
    min_samples = 2

    def usage(self) -> str:
        return f"--trajectory {self.names[0]} [--samples N]"

    def check_name(self, mech, name: str) -> None:
        if name not in self.names:
            also = f" (also called {', '.join(repr(n) for n in self.names[1:])})" if self.names[1:] else ""
            raise PkmXvalError(f"--trajectory {name!r}: {mech.name} has one trajectory, {self.names[0]!r}{also}")

    def plan(self, mech, params, args) -> dict[str, Any]:
        self.check_name(mech, args.trajectory)
        return {"mode": "trajectory", "trajectory": self.names[0],
                "samples": samples_arg(args, self.min_samples)}

    def n_indices(self, plan):
        return int(plan["samples"])

    def states(self, mech, params, n: int):
        """The whole trajectory (each process or thread computes it once per mechanism,
        parameters and length)."""
        cached = getattr(_LOCAL, "trajectory", None)  # holds mech and params: their ids stay theirs
        if cached is None or cached[0] is not mech or cached[1] is not params or cached[2] != n:
            _LOCAL.trajectory = (mech, params, n, mech.trajectory(n, params))
        return _LOCAL.trajectory[3]

    def block(self, mech, params, plan, chunk, start, stop, ref=None) -> Block:
        st = self.states(mech, params, int(plan["samples"]))
        return Block(np.arange(start, stop), st.x[start:stop], st.xdot[start:stop], st.xddot[start:stop],
                     st.t[start:stop])

    def convention(self, plan):
        return f"the mechanism's trajectory at {plan['samples']} instants; sample k is instant k"


class RandomStatesSampling(Sampling):
    """``--random N``: the mechanism's random workspace states (:meth:`Mechanism.random_states`),
    chunk c drawn with seed ``SeedSequence(seed, spawn_key=(c,)).generate_state(1)[0]``."""

    mode = "random"
    mode_option = SamplingOption("--random", {"type": int, "metavar": "N", "help": "N random workspace states"})

    def usage(self) -> str:
        return "--random N [--seed S]"

    def plan(self, mech, params, args) -> dict[str, Any]:
        seed = int(args.seed)
        if not math.isfinite(seed) or seed < 0:
            raise PkmXvalError(f"--seed {args.seed}: must be >= 0")
        return {"mode": "random", "n_random": count_arg("--random", args.random), "seed": seed}

    def n_indices(self, plan):
        return int(plan["n_random"])

    def block(self, mech, params, plan, chunk, start, stop, ref=None) -> Block:
        seed = int(np.random.SeedSequence(int(plan["seed"]), spawn_key=(chunk,)).generate_state(1)[0])
        st = mech.random_states(params, stop - start, seed, ref)
        return Block(np.arange(start, stop), st.x, st.xdot, st.xddot, None)

    def convention(self, plan):
        return ("per chunk c: the mechanism's random workspace states with seed "
                "SeedSequence(seed, spawn_key=(c,)).generate_state(1)[0]")


GENERIC_SAMPLINGS = (TrajectorySampling(), RandomStatesSampling())
