"""What ``pkm-xval sensitivity`` evaluates for a mechanism: the declared extension point.

``pkm-xval sensitivity`` (:mod:`compare.sensitivity`) is one implementation for every
mechanism. Its outputs y are always the same kinds, in the same order:

- ``peak_abs_F<i>``: max over a *trajectory* of |F_i| (actuator i);
- ``mean_MCI<i>`` and ``mean_MCI`` (the mean of the n): mean coupling index over a fixed
  set of *mean states* of the nominal parameters (held fixed under perturbation, so the
  sensitivity excludes the motion of the workspace boundary);
- ``F<i>`` and ``Mci_<r><c>`` (r <= c) at one *point state*.

What a mechanism declares (:meth:`compare.mechanisms.Mechanism.sensitivity_setup`, a
:class:`SensitivitySetup`) is which states those are, which options beyond the generic
ones choose them (:class:`SensitivityOption`), whether friction may be switched on, and
its parameter groups and names. The generic declaration (every mechanism that declares
nothing): the mechanism's trajectory, 20 random workspace states (seed 0), the
trajectory's first state, every numeric field of the parameter dataclass (kind
``inertial`` where the model shows it is, else ``other``). The paper's 3UPS/UP declares
e.g. a grid plane for the mean MCI and a pose (``compare.mechanisms.pkm_3ups_up.sensitivity``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

#: Newton starts of a state set (the names of :meth:`pinmodel.compiled.CompiledModel.evaluate`'s
#: ``warm``; the Python route: "path" from the previous state's first-order prediction,
#: "previous" from its q, "cold" from the home configuration)
WARM_STARTS = ("path", "previous", "cold")


@dataclass(frozen=True)
class SensitivityOption:
    """A ``sensitivity`` option a mechanism takes beyond the generic ones: ``--<name with
    dashes>`` followed by ``nargs`` numbers in ``unit``; ``positive``: each must be > 0
    (else: finite); ``default`` (for the help; None: computed, e.g. the trajectory's first
    state)."""

    name: str
    help: str
    unit: str
    nargs: int = 1
    positive: bool = False
    default: Any = None
    metavar: tuple[str, ...] | str | None = None

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")


@dataclass(frozen=True)
class SensitivityStates:
    """The states of one sensitivity run (SI, the mechanism's task coordinates).

    ``trajectory`` (peak |F|, solved with Newton starts ``trajectory_warm``), ``mean`` (the
    mean MCI; rates unused; starts ``mean_warm``), ``point`` (one state: F and M_CI; limits
    checked when ``point_check``). ``point_options``: the options that gave the point state
    (x, rate, acceleration flags), checked once through the reference before any work;
    None when it is not an input. ``mean_description``: what the mean states are; ``options``:
    the declared options' values (and the numbers that fixed the states) for the JSON.
    """

    trajectory: Any  # compare.mechanisms.base.States (not imported: base imports this module)
    mean: Any
    point: Any
    mean_description: str
    trajectory_warm: str = "path"
    mean_warm: str = "cold"
    point_check: bool = False
    point_options: tuple[str, str, str] | None = None
    options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        for w in (self.trajectory_warm, self.mean_warm):
            if w not in WARM_STARTS:
                raise ValueError(f"warm start {w!r}: must be one of {WARM_STARTS}")


def generic_states(mech, params, values: dict[str, Any], dyn, samples: int, backend: str) -> SensitivityStates:
    """The generic declaration: ``samples`` of the mechanism's trajectory (warm along the
    path), 20 random workspace states of seed 0 (each from home; ``values`` may set
    ``workspace_states`` and ``seed``, through the Python API only) and the trajectory's
    first state (no limit check)."""
    n = 20 if values.get("workspace_states") is None else int(values["workspace_states"])
    seed = 0 if values.get("seed") is None else int(values["seed"])
    traj = mech.trajectory(samples, params)
    mean = mech.random_states(params, n, seed, dyn)
    return SensitivityStates(traj, mean, first_state(traj), f"{n} random workspace states (seed {seed})",
                             options={"workspace_states": n, "seed": seed})


def first_state(traj):
    """The first state of ``traj`` (:class:`compare.mechanisms.base.States`; + 0.0: no -0.0
    in a document)."""
    return dataclasses.replace(traj, x=traj.x[:1] + 0.0, xdot=traj.xdot[:1] + 0.0, xddot=traj.xddot[:1] + 0.0,
                               t=traj.t[:1], description="the trajectory's first state")


@dataclass(frozen=True)
class SensitivitySetup:
    """What ``pkm-xval sensitivity`` takes and evaluates for one mechanism.

    options : the options beyond the generic ones (another mechanism refuses them).
    friction : whether ``--friction`` may switch friction on (then every parameter is
        differentiated by differences: the forces are not linear in pi with friction).
    groups : ((kind, names), ...): the parameters and their kinds in order (a name is
        a dataclass field or ``<3x3 field>_xx|_yy|_zz``); () for every numeric field,
        of kind ``inertial`` where the model shows it is (the regressor route) and
        ``other`` elsewhere.
    states : ``(mech, params, values, dyn, samples, backend) -> SensitivityStates``
        (``values``: the declared options, None where not given; ``dyn``: the nominal
        :meth:`Mechanism.dynamics`); default :func:`generic_states`.
    """

    options: tuple[SensitivityOption, ...] = ()
    friction: bool = False
    groups: tuple[tuple[str, tuple[str, ...]], ...] = ()
    states: Callable[..., SensitivityStates] = generic_states

    def option(self, name: str) -> SensitivityOption | None:
        return next((o for o in self.options if o.name == name), None)

    def kinds(self) -> dict[str, str] | None:
        """parameter -> declared kind, in order; None when no groups are declared."""
        if not self.groups:
            return None
        return {n: kind for kind, names in self.groups for n in names}


GENERIC = SensitivitySetup()

