"""``pkm-xval inverse``: one state of any mechanism through one model, one document for all.

The document (``--json``; ``docs/json.md``), the same keys for every mechanism and model:

- ``mechanism``, ``model``, ``schema_version``;
- ``coordinates``: ``[{"name", "unit", "value", "rate", "rate_unit", "accel", "accel_unit"}]``
  (the task coordinates and the given state, SI);
- ``actuators``: the actuator names, in the order of ``F`` (the closure file's actuated
  joints);
- ``F``, ``M_red``, ``M_CI``, ``MCI``: the driving forces or torques, the task-space
  inertia, the joint-space inertia and the coupling indices (``null`` where the model
  cannot compute them or the mechanism declares no such term); ``units``: their units;
- ``q``, ``v``, ``a``: the assembled open-tree configuration, rates and accelerations of
  the reference kinematics, keyed by joint name (a joint of several coordinates gives a
  list; Pinocchio's order, a spherical joint's q a quaternion x, y, z, w);
- ``diagnostics``: why something is ``null``;
- ``extras``: the mechanism's other declared terms (and the model's own outputs, e.g. the
  paper's leg rates), by name.

Which declared term is ``F``, ``M_red``, ``M_CI``, ``MCI`` is the mechanism's
:attr:`~compare.mechanisms.Mechanism.inverse_terms`; the values come from
:meth:`~compare.mechanisms.Mechanism.inverse`.
"""

from __future__ import annotations

import contextlib
import json
import math

import numpy as np

from compare.document import json_ready
from compare.inputs import mechanism_metres_hint, nonfinite_keys, overflow_error
from compare.models import backend_of
from urdf.errors import InputShapeError, PkmXvalError, PoseError, did_you_mean

SCHEMA_VERSION = 2
HEADLINE = ("F", "MCI")  # the terminal's lines; --json has every value


def _lists(x):
    """``x`` with arrays as lists and NaN/inf kept (unlike :func:`compare.document.json_ready`)."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, dict):
        return {k: _lists(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_lists(v) for v in x]
    return x


def values(mech, model: str, params, x, xdot, xddot, friction: bool, backend: str = "compiled") -> dict:
    """The model's values at one state: ``F``, ``M_red``, ``M_CI``, ``MCI`` and ``extras``
    (arrays, None where undefined), ``diagnostics``."""
    if model != "reference" and model not in mech.variants:
        raise InputShapeError(f"--model {model!r}: {mech.name} has 'reference' and the variants "
                                 f"{list(mech.variants)}{did_you_mean(model, ('reference', *mech.variants))}")
    b = mech.inverse(model, params, x, xdot, xddot, friction=friction, backend=backend)
    by_name = {t.name: t for t in mech.terms}
    out: dict = {}
    used = set()
    for key, name in mech.inverse_terms.items():
        t = by_name.get(name)
        if t is None or t.key not in b.values:
            out[key] = None
            continue
        used.add(t.key)
        out[key] = b[t.key][0] if b.mask(t.key)[0] else None
    extras = {}
    for t in mech.terms:
        if t.key in b.values and t.key not in used:
            extras[t.name] = b[t.key][0] if b.mask(t.key)[0] else None
            used.add(t.key)
    for key in sorted(set(b.values) - used):  # the model's outputs beyond the declared terms
        extras[key] = b[key][0] if b.mask(key)[0] else None
    out["extras"] = extras
    out["diagnostics"] = list(b.diagnostics)
    return out


def _flat(v: dict) -> dict:
    return {k: val for k, val in {**v, **v["extras"]}.items() if k not in ("extras", "diagnostics")}


def document(mech, model: str, params, x, xdot, xddot, vals: dict) -> dict:
    """The ``inverse`` document (module docstring) from :func:`values`."""
    by_name = {t.name: t for t in mech.terms}
    rate, accel = zip(*(c.rate_units() for c in mech.coordinates), strict=True)
    doc: dict = {
        "schema_version": SCHEMA_VERSION, "mechanism": mech.name, "model": model,
        "coordinates": [{"name": c.name, "unit": c.unit, "value": float(x[k]), "rate": float(xdot[k]),
                         "rate_unit": rate[k], "accel": float(xddot[k]), "accel_unit": accel[k]}
                        for k, c in enumerate(mech.coordinates)],
        "actuators": list(mech.actuators(params)),
    }
    for key in mech.inverse_terms:
        doc[key] = vals[key]
    doc["units"] = {key: by_name[name].unit if name in by_name else "" for key, name in mech.inverse_terms.items()}
    diagnostics = list(vals["diagnostics"])
    try:
        doc.update(mech.open_tree_state(params, x, xdot, xddot))
    except PkmXvalError as exc:  # an explicit model may evaluate where the reference cannot assemble
        doc.update(q=None, v=None, a=None)
        diagnostics.append(f"open tree not assembled: {' '.join(str(exc).split())}")
    doc["diagnostics"] = diagnostics
    doc["extras"] = vals["extras"]
    return doc


@contextlib.contextmanager
def _metres_hint(pose, hint):
    """Re-raise a PoseError of the block with ``hint()`` (computed only then: e.g. "inputs are
    in metres (SI): did you mean ...?") when it is not empty."""
    try:
        yield
    except PoseError as exc:
        h = hint()
        if not h:
            raise
        raise PoseError(f"--pose {' '.join(f'{x:g}' for x in pose)}: {exc}{h}") from exc


def _fmt(v) -> str:
    """The one number format of the terminal: 4 significant digits."""
    return "undefined" if v is None else "  ".join(f"{x:.4g}" for x in np.ravel(np.asarray(v, float)))


def run_inverse(args, mech) -> int:
    """``pkm-xval inverse`` (parsed ``args``) for ``mech``: 0, or an exception (exit 2)."""
    for name in ("pose", "velocity", "acceleration"):
        vec = getattr(args, name)
        if vec is not None and not all(math.isfinite(x) for x in vec):
            raise InputShapeError(f"--{name} {' '.join(f'{x:g}' for x in vec)}: components must be finite")
    params = mech.load_params(args.params)
    n = len(mech.coordinates)
    coords = ", ".join(f"{c.name} [{c.unit}]" for c in mech.coordinates)
    for name in ("pose", "velocity", "acceleration"):
        v = getattr(args, name)
        if v is not None and len(v) != n:
            raise InputShapeError(f"--{name}: {mech.name} has {n} task coordinates ({coords}), got {len(v)} numbers")
    vel, acc = list(args.velocity or [0.0] * n), list(args.acceleration or [0.0] * n)
    # an explicit model needs no reference backend (nor the compiled core)
    backend = backend_of(args) if args.model == "reference" else args.backend

    def evaluate(v, a):
        return values(mech, args.model, params, args.pose, v, a, args.friction, backend=backend)

    with _metres_hint(args.pose, lambda: mechanism_metres_hint(mech, params, args.pose)):
        vals = evaluate(vel, acc)
    bad = nonfinite_keys(_lists(_flat(vals)))
    if bad:  # an overflow is bad input, not a result: name the input that causes it
        raise overflow_error(lambda v, a: _lists(_flat(evaluate(v, a))), vel, acc, bad)
    x, xd, xdd = (np.asarray(a, float) for a in (args.pose, vel, acc))
    doc = json_ready(document(mech, args.model, params, x, xd, xdd, vals))
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"model: {doc['model']} ({mech.name})")
    for key in HEADLINE:
        unit = doc["units"].get(key) or "1"
        print(f"{key} [{unit}]: {_fmt(doc[key])}")
    for d in doc["diagnostics"]:
        print(f"note: {' '.join(str(d).split())}")
    print("every value (M_red, M_CI, open tree q v a, extras): --json")
    return 0
