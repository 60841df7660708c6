"""The generic :class:`Mechanism` of a robot read from its own files (``--robot PATH``).

No explicit variants: the robot's hand derivation is the user's (MATLAB, Maple, SymPy),
checked with ``check --terms`` against the terms generated here for any description.

Coordinates: the description's (:mod:`urdf.readers.description`): the actuated joints
(rad or m), or a point's world position (m). The reference is :class:`pinmodel.Dynamics`
on the independent closure rows (:class:`pinmodel.redundancy.RedundantModel`).

Terms (world frame, SI; ``J_X`` maps xdot to the quantity, ``Jdot_X_v`` is its
acceleration at xddot = 0), each with the terms it is computed from (``depends``, so
that ``check --terms`` names the lowest differing one):

- ``J`` actuated joint rates = J xdot; ``Jdot_v`` their accelerations at xddot = 0;
- per link with mass, by link name: ``J_w_<link>`` / ``Jdot_w_v_<link>`` (angular
  velocity), ``J_C_<link>`` / ``Jdot_C_v_<link>`` (centre of mass);
- ``M_red`` = G^T M G, ``h`` = G^T (M gamma + c), ``g`` = G^T g(q) (J^T F = M_red xddot
  + h + g); ``F`` the driving forces; ``M_CI`` = J^-T M_red J^-1 (Eq. 32), ``lambda``
  and ``MCI`` (Eq. 33);
- ``lam_<closure>``: the closure forces on the independent rows of each closure (force
  on link1, world frame); where rows are redundant also ``lam_ln_<closure>``, the
  least-norm forces over every row, flagged not unique (:func:`closure_terms`).

With idle DOFs the terms are :mod:`compare.mechanisms.from_files.idle`'s, and the idle
rates are part of the state (``idle_rates``, or ``<idle joint>_dot`` columns of a states
file appended to xdot).

Branch: the reference reaches each requested state from the assembled home (the
description's home closed with every joint free, :mod:`pinmodel.redundancy`) along a
continuation: straight segments in the coordinates, from home to the first state and
from each state to the next, cut into steps of at most :data:`CONTINUATION_STEP`, each
solved from the one before. Newton straight from home can land on another assembly
branch when the requested state is far; the continuation keeps the home's branch
(unless a segment crosses a singularity, which is then reported).

Trajectory: every coordinate x_i(t) = home_i + a sin(2 pi t / T + phi_i), T = 2 s,
a = 0.05 rad (0.02 m for prismatic joints, 1 % of the mechanism's size for a point),
phi_i = 2 pi i / nt. Random states: home +- 2a, rates +- 0.5, accelerations +- 2 (SI).
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from compare.mechanisms.base import Coordinate, Mechanism, States
from compare.mechanisms.from_files.terms import NOT_UNIQUE, _ident, closure_terms, link_terms
from compare.registry import Term
from urdf.errors import PkmXvalError
from urdf.readers.description import RobotDescription

PERIOD = 2.0  # s
AMPLITUDE = {"rad": 0.05, "m": 0.02}
# rad or m: continuation steps, below the 0.05 within which both backends start Newton
# from the previous state (compare.mechanisms.base._python_states, pinmodel.compiled.NEAR)
CONTINUATION_STEP = 0.04


def _fmt_num(v: float) -> str:
    return f"{v:.3g}"


class RobotMechanism(Mechanism):
    """A robot from its own description files (see the module docstring)."""

    variants = ()
    check_variant = None
    inverse_terms = {"F": "F", "M_red": "M_red", "M_CI": "M_CI", "MCI": "MCI"}
    figure_terms = ("F",)
    dataset_terms = ("F", "M_CI", "MCI")

    def __init__(self, desc: RobotDescription):
        self.desc = desc
        spec = desc.spec
        self.name = _ident(spec.name or "robot").lower()
        self.title = f"{spec.name} ({desc.kind}, {desc.source})"
        self.citation = desc.source

    # ------------------------------------------------------------ the model
    @cached_property
    def redundant(self):
        from pinmodel.redundancy import RedundantModel

        return RedundantModel(self.desc.urdf, self.desc.spec)

    @property
    def idle(self) -> bool:
        """The robot has idle DOFs (compare.mechanisms.from_files.idle)."""
        return bool(self.redundant.idle_joints)

    @cached_property
    def _dyn(self):
        from pinmodel import Dynamics
        from pinmodel.dynamics import JointPassive

        m, d = self.redundant.model, self.desc
        passive = JointPassive.from_joints(m, d.springs, d.dampers) if (d.springs or d.dampers) else None
        return Dynamics(m, passive=passive)

    @cached_property
    def coordinates(self) -> tuple[Coordinate, ...]:  # type: ignore[override]
        spec = self.desc.spec
        # a coordinate's name is a column of states and terms files, an identifier: a
        # joint's name with other characters as '_' (Cassie's left-knee-op: left_knee_op)
        if spec.coordinate_joints:
            out = tuple(Coordinate(_ident(j), self._unit(j), f"coordinate of joint {j}")
                        for j in spec.coordinate_joints)
        else:
            out = tuple(Coordinate(f"{_ident(spec.reference_link)}_{'xyz'[a]}", "m",
                                   f"world {'xyz'[a]} of point {list(spec.reference_xyz)} of {spec.reference_link}")
                        for a in spec.reference_axes)
        _distinct(self._coordinate_sources(out), self.desc.source)
        return out

    def _coordinate_sources(self, coordinates) -> list[tuple[str, str]]:
        """(column, what it is named after) of each coordinate: its joint, or itself (a task
        point's component)."""
        joints = self.desc.spec.coordinate_joints or [c.name for c in coordinates]
        return list(zip([c.name for c in coordinates], joints, strict=True))

    def _unit(self, joint: str) -> str:
        model = self.redundant.full.model
        j = model.joints[model.getJointId(joint)]
        return "m" if "P" in j.shortname().replace("JointModel", "")[:1] else "rad"

    def _si(self, per_rad: str, per_m: str, actuators: bool = False) -> str:
        """The unit of a quantity per coordinate (``actuators``: per actuated joint, as
        F and M_CI are) in rad or m."""
        units = ({self._unit(j) for j in self.desc.spec.actuated_joints} if actuators
                 else {c.unit for c in self.coordinates})
        return per_rad if units == {"rad"} else per_m if units == {"m"} else f"{per_rad} or {per_m}"

    @property
    def joint_names(self) -> list[str]:
        """The tree's moving joints, the order of the term ``q``."""
        return list(self.redundant.model.model.names[1:])

    @cached_property
    def q_periods(self) -> tuple[float, ...]:
        """Per entry of the tree configuration q: 2 pi for a revolute joint's angle (compared
        modulo 2 pi: the same pose), 0 for a prismatic one or a quaternion / (cos, sin) entry."""
        model = self.redundant.model.model
        out = [0.0] * model.nq
        for j in model.joints[1:]:
            if j.nq == 1 and j.shortname().startswith(("JointModelR", "JointModelRevoluteUnaligned")):
                out[j.idx_q] = 2 * math.pi
        return tuple(out)

    @cached_property
    def terms(self) -> tuple[Term, ...]:  # type: ignore[override]
        if self.idle:
            from compare.mechanisms.from_files.idle import idle_terms

            return idle_terms(self)
        m = self.redundant.model
        links = sorted(m.com_points)
        out = [Term("q", "q", f"tree joint coordinates ({', '.join(self.joint_names)}), the assembly branch",
                    "pinmodel.kinematics", unit="rad or m", ref=lambda s: s.st.q, periods=self.q_periods),
               Term("J", "J", "actuated joint rates = J xdot", "pinmodel.terms", unit="1",
                    ref=lambda s: s.actuator_jacobian()),
               Term("Jdot_v", "Jdot_v", "actuated joint accelerations at xddot = 0", "pinmodel.terms",
                    unit=self._si("rad/s^2", "m/s^2"), depends=("J",), ref=lambda s: s.actuator_drift())]
        out += link_terms(links)
        force, inertia = self._si("N*m", "N"), self._si("kg*m^2", "kg")
        drive, act_inertia = self._si("N*m", "N", actuators=True), self._si("kg*m^2", "kg", actuators=True)
        passive = bool(self.desc.springs or self.desc.dampers)
        jw = tuple(f"J_w_{_ident(k)}" for k in links) + tuple(f"J_C_{_ident(k)}" for k in links)
        jd = tuple(f"Jdot_w_v_{_ident(k)}" for k in links) + tuple(f"Jdot_C_v_{_ident(k)}" for k in links)
        out += [
            Term("M_red", "M_red", "G^T M G: inertia in the coordinates", "pinmodel.dynamics", unit=inertia,
                 depends=jw, ref=lambda s: s.reduced().M_red),
            Term("h", "h", "G^T (M gamma + c): velocity-product forces in the coordinates", "pinmodel.dynamics",
                 unit=force, depends=("M_red", *jd), ref=lambda s: s.reduced().h),
            Term("g", "g", "G^T g(q): gravity forces in the coordinates", "pinmodel.dynamics", unit=force,
                 depends=tuple(f"J_C_{_ident(k)}" for k in links), ref=lambda s: s.reduced().g),
        ]
        if passive:  # J^T F = M_red xddot + h + g - Q_passive
            out.append(Term("Q_passive", "Q_passive", "G^T tau_p: the joint springs' and dampers' generalised "
                            "force in the coordinates, tau_p = -k (q - q_ref) - d qdot", "pinmodel.dynamics",
                            unit=force, ref=lambda s: s.st.G.T @ s.dyn.passive.forces(s.st.q, s.st.qdot)))
        out += [
            Term("F", "F", "driving forces of the actuated joints" + (" (the files' joint springs and dampers "
                 "included)" if passive else ""), "pinmodel.dynamics", unit=drive,
                 depends=("M_red", "h", "g", "J") + (("Q_passive",) if passive else ()),
                 ref=lambda s: s.actuator_forces()),
            Term("M_CI", "M_CI", "J^-T M_red J^-1: joint-space inertia of the actuators", "Eq. 32", unit=act_inertia,
                 depends=("M_red", "J"), ref=lambda s: s.reduced().M_CI),
            Term("lambda", "lam_ci", "coupling ratios lambda_i", "Eq. 33", unit="1", depends=("M_CI",),
                 ref=lambda s: s.reduced().lam),
            Term("MCI", "MCI", "coupling indices ln(1 + lambda_i)", "Eq. 33", unit="1", depends=("lambda",),
                 ref=lambda s: s.reduced().MCI),
        ]
        return tuple(out) + closure_terms(self)

    # ------------------------------------------------------------ Mechanism
    @cached_property
    def _params(self):
        from compare.mechanisms.from_files.params import params_class

        return params_class(self)

    def default_params(self):
        """Every link's inertial parameters and every joint's armature, as read
        (:mod:`compare.mechanisms.from_files.params`)."""
        return self._params[1]

    def _built(self, params):
        """(URDF, closure spec, Dynamics) at ``params`` (None or the defaults: as read)."""
        if params is None or params == self._params[1]:
            return self.desc.urdf, self.redundant.independent_spec, self._dyn
        cache = self.__dict__.setdefault("_builds", {})
        if params not in cache:
            import dataclasses as dc

            from compare.mechanisms.from_files.params import armature_of, urdf_with
            from pinmodel import Dynamics
            from pinmodel.redundancy import RedundantModel

            urdf = urdf_with(self, params)
            spec = dc.replace(self.desc.spec, armature=armature_of(self, params, self._params[2]))
            rm = RedundantModel(urdf, spec)
            if len(cache) > 64:
                cache.clear()
            cache[params] = (urdf, rm.independent_spec, Dynamics(rm.model, passive=self._dyn.passive))
        return cache[params]

    def load_params(self, path):
        if path is None:
            return self.default_params()
        raise PkmXvalError(f"--robot {self.desc.source}: the robot's parameters are its files; --params "
                           f"{str(path)!r} does not apply")

    def description(self, params=None):
        """(URDF of the open tree, closure spec on the independent rows, home = the assembly;
        the description's actuated joints and coordinates, idle joints not among them)."""
        urdf, spec, _ = self._built(params)
        return urdf, spec

    def actuators(self, params=None) -> tuple[str, ...]:
        return tuple(self.desc.spec.actuated_joints)

    def dynamics(self, params=None):
        return self._built(params)[2]

    def reference(self, params=None):
        return self._built(params)[2]

    def evaluate(self, variant, params, x, xdot, xddot, *, friction=False):
        raise PkmXvalError(f"{self.name}: a robot from files has no explicit variants; check your own model's "
                           "values with `check --terms`")

    def _home_x(self) -> np.ndarray:
        m = self.redundant.model
        if self.desc.spec.coordinate_joints:  # with idle DOFs the model's coordinates end with the idle joints
            return self.redundant.rows.q_home[m.coord_v[: self.nt]].copy()
        import pinocchio as pin

        pin.forwardKinematics(m.model, m.data, self.redundant.rows.q_home)
        pin.updateFramePlacements(m.model, m.data)
        return m.data.oMf[m.ref.frame_id].translation[m.ref_axes].copy()

    def _amplitudes(self) -> np.ndarray:
        if self.desc.spec.coordinate_joints:
            return np.array([AMPLITUDE[c.unit] for c in self.coordinates])
        return np.full(self.nt, 0.01 * self.redundant.rows.length)

    @property
    def idle_rate_columns(self) -> tuple[tuple[str, str, str], ...]:
        """(column, unit, meaning) of the idle rates in states files: ``<idle joint>_dot``
        (all or none; none: zero rates)."""
        out = tuple((f"{_ident(j)}_dot", f"{self._unit(j)}/s", f"rate of idle joint {j} (idle DOF; default 0)")
                    for j in self.redundant.idle_joints)
        _distinct(self._coordinate_sources(self.coordinates)
                  + [(_ident(j), j) for j in self.redundant.idle_joints], self.desc.source)
        return out

    def split_idle_rates(self, xdot, idle_rates=None):
        """(xdot, idle rates (N, ni)): rates given as the last ni columns of xdot (a states
        file's ``<idle joint>_dot`` columns, :mod:`compare.own_terms`) are split off."""
        ni = len(self.redundant.idle_joints)
        if xdot is not None and ni:
            xd = np.asarray(xdot, dtype=float)
            if xd.ndim == 2 and xd.shape[1] == self.nt + ni:
                if idle_rates is not None:
                    raise PkmXvalError("idle rates given twice: as columns of xdot and as idle_rates")
                return xd[:, : self.nt], xd[:, self.nt:]
        return xdot, idle_rates

    def reference_batch(self, params, x, xdot=None, xddot=None, *, friction=False, ref=None, progress=None,
                        backend: str = "compiled", idle_rates=None):
        """The generated terms at N states, reached by continuation from the assembled home
        (see the module docstring); the batch holds the requested states only.
        ``idle_rates`` (N, ni): the idle joints' rates (default 0), or as the last ni
        columns of ``xdot``."""
        xdot, idle_rates = self.split_idle_rates(xdot, idle_rates)
        x, xd, xdd = self.as_states(x, xdot, xddot)
        X, XD, XDD, keep = self._continuation(x, xd, xdd)
        # the limits hold at the requested states only: the continuation's poses between
        # them are ours (they may pass outside, e.g. from a home outside the limits)
        if self.idle:
            from compare.mechanisms.from_files import idle

            b = idle.idle_batch(self, X, XD, XDD, self._idle_rows(idle_rates, len(x), len(X), keep), backend,
                                check=False)
        else:
            b = super().reference_batch(params, X, XD, XDD, friction=friction, ref=ref, backend=backend, check=False)
        b = b.take(keep) if len(X) != len(x) else b
        from pinmodel.kinematics import check_limits_batch

        check_limits_batch((ref if ref is not None else self.reference(params)).m, b.values["q"])
        if progress is not None:
            progress(len(x))
        return b

    def _idle_rows(self, idle_rates, n: int, rows: int, keep) -> np.ndarray:
        """Idle rates (n, ni) of the states, validated, on the continuation's rows (zero
        on the intermediate poses, which are at rest)."""
        from urdf.errors import InputShapeError

        ni = len(self.redundant.idle_joints)
        SD = np.zeros((rows, ni))
        if idle_rates is not None:
            r = np.asarray(idle_rates, dtype=float)
            r = r[None] if r.ndim == 1 and n == 1 else r
            if r.shape != (n, ni) or not np.all(np.isfinite(r)):
                raise InputShapeError(f"idle_rates: expected ({n}, {ni}) finite numbers (rates of "
                                      f"{', '.join(self.redundant.idle_joints)}), got shape {r.shape}")
            SD[keep] = r
        return SD

    def describe(self) -> dict:
        """As :meth:`Mechanism.describe`, each term with ``unique`` (False: a least-norm
        choice, :func:`closure_terms`) and the idle-rate state columns."""
        d = super().describe()
        for t in d["terms"]:
            t["unique"] = not t["meaning"].startswith(NOT_UNIQUE)
        d["idle_rates"] = [{"name": n, "unit": u, "meaning": m} for n, u, m in self.idle_rate_columns]
        return d

    def in_workspace(self, params, x, ref=None, backend: str = "compiled") -> np.ndarray:
        if self.idle:
            from compare.mechanisms.from_files.idle import in_workspace

            return in_workspace(self, x)
        return super().in_workspace(params, x, ref, backend)

    def open_tree_state(self, params, x, xdot=None, xddot=None, idle_rates=None) -> dict:
        """The assembled open tree at one state, reached by the continuation of
        :meth:`reference_batch` (the home's branch): joint name -> q, v, a (SI)."""
        from pinmodel.kinematics import check_limits_batch, solve_state

        xdot, idle_rates = self.split_idle_rates(xdot, idle_rates)
        x, xd, xdd = self.as_states(x, xdot, xddot)
        X, XD, XDD, keep = self._continuation(x[:1], xd[:1], xdd[:1])
        m, st = self.redundant.model, None
        if self.idle:
            from compare.mechanisms.from_files.idle import solutions

            rates = None if idle_rates is None else np.asarray(idle_rates, dtype=float).reshape(len(x), -1)[:1]
            st = solutions(self, X, XD, XDD, self._idle_rows(rates, 1, len(X), keep), check=False)[-1].state
        else:
            for k in range(len(X)):
                st = solve_state(m, X[k], XD[k], XDD[k], previous=st, check=False)
        check_limits_batch(m, st.q)  # at the requested state only, as reference_batch
        names = list(m.model.names[1:])
        return {key: {n: float(v) for n, v in zip(names, vec, strict=True)}
                for key, vec in (("q", st.q), ("v", st.qdot), ("a", st.qddot))}

    def _continuation(self, x, xd, xdd):
        rows, vel, acc, keep = [], [], [], []
        prev = self._home_x()
        for k in range(len(x)):
            d = x[k] - prev
            n = int(np.ceil(np.abs(d).max() / CONTINUATION_STEP)) if len(d) else 0
            for i in range(1, n):  # intermediate poses at rest
                rows.append(prev + d * (i / n))
                vel.append(np.zeros_like(d))
                acc.append(np.zeros_like(d))
            keep.append(len(rows))
            rows.append(x[k])
            vel.append(xd[k])
            acc.append(xdd[k])
            prev = x[k]
        return np.array(rows), np.array(vel), np.array(acc), np.array(keep, dtype=int)

    def trajectory(self, n: int, params=None) -> States:
        t = np.linspace(0.0, PERIOD, n)
        a, w = self._amplitudes(), 2 * math.pi / PERIOD
        phi = 2 * math.pi * np.arange(self.nt) / max(self.nt, 1)
        arg = w * t[:, None] + phi
        x = self._home_x() + a * np.sin(arg)
        return States(x, a * w * np.cos(arg), -a * w * w * np.sin(arg), t,
                      f"{n} samples of the generic trajectory (home + a sin(2 pi t / {PERIOD:g} s + phi_i))")

    def random_box(self, params):
        h, a = self._home_x(), self._amplitudes()
        return h - 2 * a, h + 2 * a, 0.5, 2.0

    def random_states(self, params, n: int, seed: int, ref=None) -> States:
        """The generic random states, said with their box: near home, not the whole workspace
        (a robot's files declare no workspace to sample)."""
        st = super().random_states(params, n, seed, ref)
        lo, hi, vmax, amax = self.random_box(params)
        half = ", ".join(f"{_fmt_num((b - a) / 2)} {c.unit}" for a, b, c in zip(lo, hi, self.coordinates, strict=True))
        return States(st.x, st.xdot, st.xddot, st.t, f"{st.description}, within +-({half}) of home, rates within "
                      f"+-{vmax:g}, accelerations within +-{amax:g} per coordinate (SI)")


def _distinct(sources: list[tuple[str, str]], source: str) -> None:
    """Two joints whose names give one column (``a-b`` and ``a_b``) are refused by name;
    ``sources``: (column, joint it is named after)."""
    seen: dict[str, str] = {}
    for col, joint in sources:
        if col in seen and seen[col] != joint:
            from urdf.errors import DescriptionError

            raise DescriptionError(f"{source}: joints {seen[col]!r} and {joint!r} both give the states-file column "
                                   f"{col!r} (names are columns with characters other than letters, digits and "
                                   "'_' written as '_'); rename one")
        seen[col] = joint
