"""The mechanism interface: what a closed-loop mechanism declares to go through every command.

A :class:`Mechanism` is one declarative object: its name and citation, its parameter
dataclass and TOML loader, its URDF + closure generator, its task coordinates, its
state samplers and workspace test, its hand-derived explicit variants and its term
registry. The generic engine (reference evaluation, term-by-term comparison, root
causes, reports, ``inverse``, ``urdf``) is written once here, against that
declaration; a concrete mechanism implements three methods:

- :meth:`Mechanism.default_params` (and optionally :meth:`Mechanism.load_params`),
- :meth:`Mechanism.description`: parameters -> (URDF text, closure spec),
- :meth:`Mechanism.evaluate`: one explicit variant at N states -> :class:`Batch`.

Everything is SI; the task coordinates x are those of the closure file (world frame
unless a coordinate says otherwise); rates are xdot, xddot.

Mechanisms are found through the entry-point group ``pkm_xval.mechanisms``: a third
party's installed package adds one by declaring, in its ``pyproject.toml``::

    [project.entry-points."pkm_xval.mechanisms"]
    fivebar = "my_package.fivebar:MECHANISM"
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from compare.models import Batch
from compare.registry import Term
from urdf.errors import InputShapeError, PkmXvalError, PoseError, WorkspaceError, did_you_mean


@dataclass(frozen=True)
class Coordinate:
    """One task coordinate: ``name`` (a column/option name), SI ``unit``, ``meaning`` with its frame.

    ``rate_name``, ``accel_name``: the columns of its rate and acceleration in states files
    (default ``<name>_dot``, ``<name>_ddot``); a mechanism whose files have always used other
    names (the paper's ``vx``, ``ax``) declares them here.
    """

    name: str
    unit: str
    meaning: str
    rate_name: str = ""
    accel_name: str = ""

    @property
    def rate_column(self) -> str:
        return self.rate_name or f"{self.name}_dot"

    @property
    def accel_column(self) -> str:
        return self.accel_name or f"{self.name}_ddot"

    def rate_units(self) -> tuple[str, str]:
        """Units of the coordinate's first and second time derivatives."""
        return f"{self.unit}/s", f"{self.unit}/s^2"


@dataclass(frozen=True)
class States:
    """N states of a mechanism: task coordinates, rates and accelerations (N, nt), SI.

    ``t`` (N,) is the time of trajectory samples (NaN for states not on a trajectory);
    ``description`` says where the states come from.
    """

    x: np.ndarray
    xdot: np.ndarray
    xddot: np.ndarray
    t: np.ndarray
    description: str

    @property
    def n(self) -> int:
        return self.x.shape[0]

    def concat(self, other: States) -> States:
        return States(np.vstack([self.x, other.x]), np.vstack([self.xdot, other.xdot]),
                      np.vstack([self.xddot, other.xddot]), np.concatenate([self.t, other.t]),
                      f"{self.description} + {other.description}")


@dataclass(frozen=True)
class Convention:
    """One convention a mechanism declares: ``topic`` (a few words) and ``text`` (the choice, its frame)."""

    topic: str
    text: str


class Mechanism(abc.ABC):
    """A closed-loop mechanism as every pkm-xval command sees it (see the module docstring).

    Class attributes to declare
    ---------------------------
    name : short identifier used by ``--mechanism`` (lower case, no spaces).
    title, citation : one line each, for listings and reports.
    coordinates : the task coordinates, in order.
    variants : names of the explicit variants :meth:`evaluate` accepts.
    terms : the term registry (:class:`compare.registry.Term`); a term's ``ref`` builds
        the reference value from :class:`pinmodel.terms.StateTerms` (generic builders),
        unless the mechanism overrides :meth:`reference_batch`.
    check_variant : the variant whose disagreement with the reference is a failure of
        the tool itself (``check`` exits 1); the others' disagreements are findings.
    figure_terms : names of terms ``check`` plots along the trajectory (one figure each).
    dataset_terms : names of terms ``dataset`` writes per model (default: driving forces, M_CI, MCI).
    studies : what ``check`` runs beyond the generic comparison for this mechanism alone
        (:class:`compare.mechanisms.study.Study`: JSON sections, options, terminal lines, figures).
    conventions : the conventions of the mechanism's models (:class:`Convention`: frames, signs,
        choices the source leaves open); none by default. ``check`` lists them (the generic study,
        :mod:`compare.mechanisms.generic_study`) beside what the closure file fixes.
    """

    name: ClassVar[str]
    title: ClassVar[str]
    citation: ClassVar[str] = ""
    coordinates: ClassVar[tuple[Coordinate, ...]]
    variants: ClassVar[tuple[str, ...]] = ()
    terms: ClassVar[tuple[Term, ...]] = ()
    check_variant: ClassVar[str | None] = None
    figure_terms: ClassVar[tuple[str, ...]] = ()
    dataset_terms: ClassVar[tuple[str, ...]] = ("tau", "M_CI", "MCI")
    studies: ClassVar[tuple] = ()
    conventions: ClassVar[tuple[Convention, ...]] = ()
    #: the declared terms ``inverse`` reports as F (driving forces or torques), M_red, M_CI, MCI
    inverse_terms: ClassVar[dict[str, str]] = {"F": "tau", "M_red": "M_red", "M_CI": "M_CI", "MCI": "MCI"}

    # own terms (``states``, ``check --terms``: compare.mechanisms.terms_spec.mechanism_spec)
    #: what each axis of a term's per-state shape numbers, (meaning, length) in C order, by term
    #: name, for the column listing; undeclared axes are called ``index``
    term_axes: ClassVar[dict[str, tuple[tuple[str, int], ...]]] = {}
    #: ids that states and terms files of earlier versions carry for this mechanism
    former_ids: ClassVar[tuple[str, ...]] = ()
    #: the name ``--trajectory`` gives the mechanism's trajectory (``default`` is always accepted)
    trajectory_name: ClassVar[str] = "default"
    #: rate-only state columns (name, unit, meaning): the rates of idle DOFs (a robot from files
    #: whose mobility exceeds its motors); none for a mechanism without idle DOFs
    idle_rate_columns: ClassVar[tuple[tuple[str, str, str], ...]] = ()

    # ------------------------------------------------------------ to implement
    @abc.abstractmethod
    def default_params(self) -> Any:
        """The mechanism's default parameters (a frozen, validated dataclass)."""

    @abc.abstractmethod
    def description(self, params) -> tuple[str, Any]:
        """(URDF text of the open tree, :class:`urdf.closure.ClosureSpec`) for ``params``."""

    @abc.abstractmethod
    def evaluate(self, variant: str, params, x, xdot, xddot, *, friction: bool = False) -> Batch:
        """Explicit variant ``variant`` at N states (arrays (N, nt), SI) -> :class:`Batch`
        whose ``values`` are keyed by the terms' ``key``; ``defined`` masks where a
        variant cannot evaluate a term."""

    # ------------------------------------------------------------ parameters
    def load_params(self, path: str | Path | None):
        """Parameters from a TOML file (``None``: the defaults). Override for a TOML loader;
        the default accepts only ``None``."""
        if path is None:
            return self.default_params()
        raise PkmXvalError(f"mechanism {self.name!r} takes no parameter file (got {str(path)!r})")

    def params_from_dict(self, d: dict):
        """Parameters from :meth:`params_dict` output (the metadata of states and terms files)."""
        return type(self.default_params())(**d)

    def params_dict(self, params) -> dict:
        """Every parameter, SI, JSON-serialisable (for reports and dataset metadata)."""
        to_dict = getattr(params, "to_dict", None)
        if to_dict is not None:
            return to_dict()
        import dataclasses

        return dataclasses.asdict(params) if dataclasses.is_dataclass(params) else {}

    # ------------------------------------------------------------ description
    def write_description(self, params, out_dir: str | Path) -> list[Path]:
        """Write ``<name>.urdf`` and ``<name>.closures.json`` into ``out_dir``; returns the
        paths. Existing files are not overwritten (:class:`urdf.files.OutputExistsError`)."""
        from urdf.files import write_new_files

        text, spec = self.description(params)
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        return write_new_files([(out / f"{self.name}.urdf", text), (out / f"{self.name}.closures.json", spec.dumps())])

    def dynamics(self, params):
        """The generic reference: :class:`pinmodel.Dynamics` of the generated description."""
        from pinmodel import ClosedLoopModel, Dynamics

        text, spec = self.description(params)
        return Dynamics(ClosedLoopModel(text, spec))

    def reference(self, params):
        """The object :meth:`reference_batch` evaluates (default: :meth:`dynamics`); a mechanism
        with its own reference glue returns that."""
        return self.dynamics(params)

    def reference_from(self, params, urdf_text: str, spec):
        """The reference object (as :meth:`reference`) of a modified description, e.g. the closure
        file with gravity or armature switched off (the generic study's ablations). Default: the
        generic :class:`pinmodel.Dynamics`; a mechanism with its own reference glue overrides."""
        from pinmodel import ClosedLoopModel, Dynamics

        return Dynamics(ClosedLoopModel(urdf_text, spec))

    # ------------------------------------------------------------ states
    @property
    def nt(self) -> int:
        return len(self.coordinates)

    def as_states(self, x, xdot=None, xddot=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Validate (N, nt) state arrays (zeros for missing rates); the error names the coordinates."""
        names = ", ".join(f"{c.name} [{c.unit}]" for c in self.coordinates)
        out = []
        for label, v in (("x", x), ("xdot", xdot), ("xddot", xddot)):
            if v is None:
                out.append(np.zeros_like(out[0]))
                continue
            a = np.asarray(v, dtype=float)
            if a.ndim == 1:
                a = a[None]
            if a.ndim != 2 or a.shape[1] != self.nt:
                raise InputShapeError(f"{label}: {self.name} has {self.nt} task coordinates ({names}), "
                                      f"got shape {np.shape(v)}")
            if not np.all(np.isfinite(a)):
                raise InputShapeError(f"{label} = {a.tolist()}: entries must be finite")
            out.append(a)
        if not out[0].shape == out[1].shape == out[2].shape:
            raise InputShapeError(f"x, xdot, xddot: shapes {[o.shape for o in out]} differ")
        return out[0], out[1], out[2]

    def trajectory(self, n: int, params=None) -> States:
        """The mechanism's reference trajectory, ``n`` samples (override; default: none).
        ``params`` (None: the defaults) for trajectories that depend on the geometry."""
        raise PkmXvalError(f"mechanism {self.name!r} declares no trajectory")

    def random_box(self, params) -> tuple[np.ndarray, np.ndarray, float, float]:
        """(lower, upper) of the random-pose box (nt,), and the rate and acceleration bounds
        per component; override to change."""
        raise PkmXvalError(f"mechanism {self.name!r} declares no random-state box")

    def in_workspace(self, params, x: np.ndarray, ref=None, backend: str = "compiled") -> np.ndarray:
        """(N,) True where pose x (N, nt) assembles within every limit of the reference
        (:func:`pinmodel.solve_state` from the home configuration succeeds). Override with
        a closed-form test where one exists (it must apply the same rule).

        ``backend="compiled"`` (default, when the compiled core can be used) solves all
        poses in one batch of the compiled core, each from home as the Python loop does;
        a pose is in the workspace unless the core reports one of solve_state's errors
        (assembly, a limit, a singular [J_c; J_t] or J)."""
        from pinmodel import compiled, solve_state

        dyn = ref if ref is not None else self.reference(params)
        x = np.asarray(x, float).reshape(-1, self.nt)
        if backend == "compiled" and compiled.available() and len(x):
            b = compiled.compiled_of(dyn, dyn.m, dyn).evaluate(x, reduced=False, warm="cold", on_error="skip")
            return ~np.isin(b.status, compiled.KINEMATIC_ERRORS)
        ok = np.zeros(len(x), bool)
        for k, xk in enumerate(x):
            try:
                solve_state(dyn.m, xk)
            except PoseError:
                continue
            ok[k] = True
        return ok

    def random_states(self, params, n: int, seed: int, ref=None) -> States:
        """``n`` random workspace states: poses uniform in :meth:`random_box` (rejected outside
        the workspace, bounded tries), rates and accelerations uniform per component."""
        lo, hi, vmax, amax = self.random_box(params)
        rng = np.random.default_rng(seed)
        keep: list[np.ndarray] = []
        for _ in range(50):  # bounded: a workspace that misses the box must not hang
            cand = rng.uniform(lo, hi, size=(4 * max(n, 1), self.nt))
            keep += list(cand[self.in_workspace(params, cand, ref)])
            if len(keep) >= n:
                break
        if len(keep) < n:
            raise WorkspaceError("random states", f"workspace points found in the box {lo.tolist()}..{hi.tolist()}",
                                 len(keep), (n, n))
        x = np.array(keep[:n]).reshape(n, self.nt)
        return States(x, rng.uniform(-vmax, vmax, (n, self.nt)), rng.uniform(-amax, amax, (n, self.nt)),
                      np.full(n, math.nan), f"{n} random workspace states (seed {seed})")

    def grid_states(self, params, planes: tuple[float, ...], step: float) -> States:
        """States at rest on a grid of the workspace (``states --grid``): override where the
        mechanism has one (the paper's: Z planes of the platform point); default: none."""
        raise PkmXvalError(f"--grid: {self.name} declares no grid; use --trajectory default or --random N")

    def check_states(self, params, samples: int, random_n: int, seed: int, ref=None) -> States:
        """The states ``check`` compares at: the trajectory, then random workspace states."""
        st = self.trajectory(samples, params)
        return st.concat(self.random_states(params, random_n, seed, ref)) if random_n else st

    # ------------------------------------------------------------ reference
    def reference_batch(self, params, x, xdot=None, xddot=None, *, friction: bool = False, ref=None,
                        progress: Callable[[int], None] | None = None, backend: str = "compiled",
                        check: bool = True) -> Batch:
        """The reference value of every declared term at N states (generic builders).

        ``backend``: ``"compiled"`` (default) solves all states in the compiled core
        (:class:`pinmodel.terms.CompiledTerms`) and runs the builders on its outputs;
        ``"python"`` solves them in order with the Python reference (the oracle), each
        Newton solve started from the previous state's first-order prediction when it is
        near (paths), from the home pose otherwise. ``check=False``: no limit checks (the
        caller checks the states it keeps: a continuation's intermediate poses are not the
        user's).
        """
        from pinmodel.compiled import check_backend
        from pinmodel.terms import CompiledTerms

        x, xd, xdd = self.as_states(x, xdot, xddot)
        dyn = ref if ref is not None else self.reference(params)
        keys = {t.key: t.ref for t in self.terms if t.ref is not None}
        out: dict[str, list] = {k: [] for k in keys}
        if check_backend(backend) == "compiled":
            ct = CompiledTerms(dyn, x, xd, xdd, friction=friction, check=check)
            views = (ct.at(k) for k in range(len(x)))
        else:
            views = _python_states(dyn, x, xd, xdd, friction, check)
        for s in views:
            for key, build in keys.items():
                out[key].append(np.asarray(build(s), dtype=float))
            if progress is not None:
                progress(1)
        return Batch("reference", x, xd, xdd, {k: np.array(v) for k, v in out.items()})

    # ------------------------------------------------------------ sensitivity (issue 21 item 5)
    def sensitivity_setup(self):
        """What ``pkm-xval sensitivity`` takes and evaluates for this mechanism
        (:class:`compare.mechanisms.sensitivity.SensitivitySetup`: its options, states,
        parameter groups); default: the generic declaration (trajectory, random workspace
        states, every numeric parameter)."""
        from compare.mechanisms.sensitivity import GENERIC

        return GENERIC

    # ------------------------------------------------------------ inverse
    def actuators(self, params) -> tuple[str, ...]:
        """Names of the actuators in the order of the driving forces: the closure file's
        actuated joints."""
        return tuple(self.description(params)[1].actuated_joints)

    def inverse(self, model: str, params, x, xdot=None, xddot=None, *, friction: bool = False,
                backend: str = "compiled") -> Batch:
        """One model (``reference`` or a variant) at N states, every declared term
        (``pkm-xval inverse``); override where a model has outputs of its own to add."""
        x, xd, xdd = self.as_states(x, xdot, xddot)
        if model == "reference":
            return self.reference_batch(params, x, xd, xdd, friction=friction, backend=backend)
        if model in self.variants:
            return self.evaluate(model, params, x, xd, xdd, friction=friction)
        raise InputShapeError(f"--model {model!r}: {self.name} has 'reference' and the variants "
                                 f"{list(self.variants)}{did_you_mean(model, ('reference', *self.variants))}")

    def open_tree_state(self, params, x, xdot=None, xddot=None) -> dict:
        """The assembled open tree at one state (reference kinematics,
        :func:`pinmodel.solve_state`): ``{"q", "v", "a"}``, each joint name -> value (a
        list for a joint of several coordinates), SI."""
        from pinmodel import ClosedLoopModel, solve_state

        x, xd, xdd = self.as_states(x, xdot, xddot)
        m = ClosedLoopModel(*self.description(params))
        st = solve_state(m, x[0], xd[0], xdd[0])
        model = m.model
        out: dict = {"q": {}, "v": {}, "a": {}}
        for j in range(1, model.njoints):
            name = model.names[j]
            for key, vec, idx, n in (("q", st.q, model.idx_qs[j], model.nqs[j]),
                                     ("v", st.qdot, model.idx_vs[j], model.nvs[j]),
                                     ("a", st.qddot, model.idx_vs[j], model.nvs[j])):
                vals = [float(v) for v in np.asarray(vec)[idx:idx + n]]
                out[key][name] = vals[0] if n == 1 else vals
        return out

    def figures(self, params, states: States, batches: dict, out_dir, backend: str = "compiled") -> list[Path]:
        """The figures of ``check`` (PNG paths): by default each of :attr:`figure_terms` along
        the trajectory, every model overlaid (``batches``: model name -> :class:`Batch`).
        ``backend``: the reference backend of the run, for figures that evaluate states of
        their own (``check`` passes it to overrides that declare it)."""
        from compare.plots import trajectory_figures

        return trajectory_figures(self, states, batches, out_dir)

    def figure_files(self) -> tuple[str, ...]:
        """File names :meth:`figures` writes into the report directory, known before the run
        so that ``check`` refuses a foreign file of the same name before writing anything.
        Override together with :meth:`figures`."""
        return tuple(f"{self.name}_{n}_trajectory.png" for n in self.figure_terms)

    def check_files(self) -> tuple[str, ...]:
        """Every figure file ``check`` may write: :meth:`figure_files` and the studies'."""
        return tuple(dict.fromkeys(self.figure_files() + tuple(f for s in self.studies for f in s.figure_files)))

    def check_options(self) -> dict:
        """The ``check`` options the studies declare: name -> :class:`compare.mechanisms.study.StudyOption`."""
        return {o.name: o for s in self.studies for o in s.options}

    def figure_captions(self, paths: list[Path]) -> dict[str, str]:
        """A caption per figure (file stem -> text) saying what to see."""
        by = {f"{self.name}_{n}_trajectory": n for n in self.figure_terms}
        terms = {t.name: t for t in self.terms}
        out = {}
        for p in paths:
            name = by.get(p.stem)
            if name is not None:
                t = terms[name]
                out[p.stem] = (f"{name} ({t.meaning}, {t.unit or 'dimensionless'}) along the trajectory, one panel "
                               "per component: the reference solid black, each variant dashed or dotted; where a "
                               "variant leaves the black curve it differs, by the relative error of the Terms table.")
        return out

    def terms_spec(self):
        """The declarations of :mod:`compare.own_terms` (states and terms files of one's own model)."""
        from compare.mechanisms.terms_spec import mechanism_spec

        return mechanism_spec(self)

    # ------------------------------------------------------------ listing
    def describe(self) -> dict:
        """Name, citation, coordinates, variants and terms (``pkm-xval mechanisms --json``)."""
        return {
            "name": self.name, "title": self.title, "citation": self.citation,
            "coordinates": [{"name": c.name, "unit": c.unit, "meaning": c.meaning} for c in self.coordinates],
            "variants": list(self.variants), "check_variant": self.check_variant,
            "terms": [{"name": t.name, "key": t.key, "meaning": t.meaning, "unit": t.unit, "eq": t.eq,
                       "depends": list(t.depends)} for t in self.terms],
        }

    # ------------------------------------------------------------ dataset (``pkm-xval dataset``, compare.dataset)
    # Columns: ``sample``, ``t`` (timed samplings), the coordinates and their rates, then per
    # model (``ref`` and each of ``--models``) every entry of the :attr:`dataset_terms`
    # (``docs/datasets.md``). What a mechanism adds: samplings, terms written but not
    # compared, units of a variant that differ from the term's, a faster reference.

    #: terms ``dataset`` writes beyond :attr:`terms` (not compared by ``check``); name them in
    #: :attr:`dataset_terms` to write them
    dataset_only_terms: ClassVar[tuple[Term, ...]] = ()
    #: (variant, term name) -> unit of that variant's value where it is not the term's (a printed
    #: model whose formula has another dimension)
    variant_units: ClassVar[dict[tuple[str, str], str]] = {}

    def dataset_samplings(self) -> tuple:
        """The samplings ``dataset`` offers (:class:`compare.mechanisms.sampling.Sampling`):
        by default the trajectory and the random workspace states."""
        from compare.mechanisms.sampling import GENERIC_SAMPLINGS

        return GENERIC_SAMPLINGS

    def dataset_shapes(self, params) -> dict[str, tuple[int, ...]]:
        """Per-state shape of each dataset term (term name -> shape), which names its columns
        before any chunk is computed. Default: the reference at the first trajectory state;
        a mechanism that knows them declares them (no reference to build)."""
        st = self.trajectory(2, params)
        by = {t.name: t for t in (*self.terms, *self.dataset_only_terms)}
        vals, ok, errors = self.dataset_reference(params, st.x[:1], st.xdot[:1], st.xddot[:1])
        if not ok[0]:
            raise PkmXvalError(f"{self.name}: the reference cannot evaluate the first trajectory state "
                               f"({errors[0]}), which gives the shapes of the dataset terms")
        return {n: tuple(np.shape(vals[by[n].key])[1:]) for n in self.dataset_terms}

    def dataset_reference(self, params, x, xdot, xddot, *, ref=None, friction: bool = False,
                          backend: str = "compiled", path: bool = False) -> tuple[dict, np.ndarray, list[str]]:
        """The reference values of the dataset terms at N states, states the reference cannot
        evaluate left out: (term key -> (N, ...) array, NaN where not evaluated; (N,) ok
        mask; the error class name of each state, "" where ok).

        Default: :meth:`reference_batch` on the whole batch; a batch with a rejected state is
        halved until the rejected states stand alone (O(bad log n) batches). ``path``: the
        states follow a path (a mechanism's faster override may warm-start along it).
        """
        from pinmodel.dynamics import FrictionDivergedError

        by = {t.name: t for t in (*self.terms, *self.dataset_only_terms)}
        keys = [by[n].key for n in self.dataset_terms]
        n = len(x)
        ok = np.zeros(n, bool)
        errors = [""] * n
        pieces: list[tuple[int, Batch]] = []
        extra = {"decompose": False} if "decompose" in _parameters(self.reference_batch) else {}

        def evaluate(lo: int, hi: int) -> None:
            try:
                pieces.append((lo, self.reference_batch(params, x[lo:hi], xdot[lo:hi], xddot[lo:hi], ref=ref,
                                                        friction=friction, backend=backend, **extra)))
            except (PoseError, FrictionDivergedError) as exc:
                if hi - lo == 1:
                    errors[lo] = type(exc).__name__
                    return
                evaluate(lo, (lo + hi) // 2)
                evaluate((lo + hi) // 2, hi)

        if n:
            evaluate(0, n)
        values: dict[str, np.ndarray] = {}
        for lo, b in pieces:
            ok[lo:lo + b.n] = True
            for k in keys:
                v = np.asarray(b[k], float)
                if k not in values:
                    values[k] = np.full((n, *v.shape[1:]), np.nan)
                values[k][lo:lo + b.n] = v
        return values, ok, errors


def _parameters(fn) -> tuple[str, ...]:
    import inspect

    return tuple(inspect.signature(fn).parameters)


def _python_states(dyn, x, xd, xdd, friction, check: bool = True):
    """The Python reference's StateTerms at each state, solved in order: each Newton solve
    from the previous state's first-order prediction when it is near (paths), from the
    home pose otherwise."""
    from pinmodel import solve_state
    from pinmodel.terms import StateTerms

    prev = None
    for k in range(len(x)):
        near = prev is not None and np.abs(x[k] - prev.x).max() < 0.05
        prev = solve_state(dyn.m, x[k], xd[k], xdd[k], previous=prev if near else None, check=check)
        yield StateTerms.at(dyn, prev, friction=friction)
