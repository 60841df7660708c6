"""The own-terms declarations (:class:`compare.own_terms.TermsSpec`) of any mechanism, made by
one rule from what it declares: ``Mechanism.terms_spec()`` for every mechanism, the paper's
included (``states`` and ``check --terms``, ``docs/own-terms.md``).
"""

from __future__ import annotations

import numpy as np

from compare.own_terms import MAX_STATES, Coordinate, OwnTermsError, TermInfo, TermsSpec
from urdf.errors import PoseError

__all__ = ["mechanism_spec"]


def mechanism_spec(mech) -> TermsSpec:
    """The :class:`TermsSpec` of any :class:`compare.mechanisms.Mechanism`, the paper's included.

    Coordinates ``c`` get the rate and acceleration columns the mechanism declares
    (``Coordinate.rate_column``, default ``c_dot``, ``c_ddot``); each term's per-state shape is
    read off a reference evaluation at the first trajectory state, its axes named by
    ``Mechanism.term_axes`` (``index`` where undeclared); units and dependencies are the
    terms' own. Sampling: ``trajectory`` (the mechanism's: ``--trajectory default`` or its
    declared name), ``random`` and, where the mechanism declares one, ``grid``
    (:meth:`Mechanism.grid_states`).
    """
    coords = tuple(Coordinate(c.name, c.unit, c.rate_column, c.rate_units()[0], c.accel_column,
                              c.rate_units()[1], c.meaning) for c in mech.coordinates)
    params0 = mech.default_params()
    first = mech.trajectory(2, params0)
    probe = mech.reference_batch(params0, first.x[:1], first.xdot[:1], first.xddot[:1])

    def axes(t) -> tuple[tuple[str, int], ...]:
        shape = probe[t.key].shape[1:]
        named = mech.term_axes.get(t.name)
        if named is not None and tuple(n for _, n in named) == shape:
            return tuple(named)
        return tuple(("index", n) for n in shape)

    terms = tuple(TermInfo(t, axes(t), t.unit, t.depends) for t in mech.terms if t.key in probe.values)

    def reference(params, q, qd, qdd, *, friction=False, keys=None, progress=None):
        q = np.asarray(q, float)
        try:
            return mech.reference_batch(params, q, qd, qdd, friction=friction, progress=progress)
        except PoseError as exc:  # name the row
            bad = np.flatnonzero(~np.asarray(mech.in_workspace(params, q), bool))
            if not bad.size:
                raise
            k = int(bad[0])
            names = ", ".join(c.name for c in mech.coordinates)
            from compare.inputs import mechanism_metres_hint

            hint = mechanism_metres_hint(mech, params, q[k])
            raise OwnTermsError(f"state in row {k + 1} ({names} = {q[k].tolist()}) is outside "
                                f"the workspace of {mech.name} ({exc}); the reference cannot be evaluated "
                                f"there{hint}") from exc

    trajectories = tuple(dict.fromkeys(("default", mech.trajectory_name)))

    def sample(params, mode, **opt):
        if mode == "trajectory":
            if opt["trajectory"] not in (*trajectories, mech.name):
                raise OwnTermsError(f"--trajectory {opt['trajectory']!r}: {mech.name} declares one trajectory, "
                                    + " or ".join(repr(n) for n in trajectories))
            if not 2 <= opt["samples"] <= MAX_STATES:
                raise OwnTermsError(f"--samples {opt['samples']}: must be in 2..{MAX_STATES}")
            st = mech.trajectory(opt["samples"], params)
        elif mode == "random":
            if not 1 <= opt["n"] <= MAX_STATES:
                raise OwnTermsError(f"--random {opt['n']}: must be in 1..{MAX_STATES}")
            if opt["seed"] < 0:
                raise OwnTermsError(f"--seed {opt['seed']}: must be >= 0")
            st = mech.random_states(params, opt["n"], opt["seed"])
        elif mode == "grid":
            st = mech.grid_states(params, tuple(opt.get("planes") or ()), float(opt["step"]))
        else:
            raise OwnTermsError(f"sampling {mode!r}: must be trajectory, grid or random")
        return st.x, st.xdot, st.xddot, st.description

    return TermsSpec(name=mech.name, mechanism=mech.title, coordinates=coords, terms=terms, reference=reference,
                     sample=sample, params_from_dict=mech.params_from_dict, default_params=mech.default_params,
                     former_ids=tuple(mech.former_ids), idle_rates=tuple(mech.idle_rate_columns))
