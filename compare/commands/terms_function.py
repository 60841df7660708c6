"""``check --terms FILE.py[:function]``: term values from a Python function (trusted code).

The route of a SymPy derivation (``sympy.physics.mechanics`` + ``lambdify``) or any
Python model: ``function(x, xdot, xddot, params) -> {term: array}`` is called once
with the states of ``--states FILE`` (arrays (N, nt), SI; a robot with idle DOFs has its
idle rates as the last columns of xdot, (N, nt + ni); ``params`` the mechanism's
parameters as a dict) and returns, per term name of ``pkm-xval mechanisms --terms``,
an array of shape (N, *term shape), checked as the values of a terms file would be.
``function`` defaults to ``terms``.

The file is *executed*: give only code you trust (your own derivation).
"""

from __future__ import annotations

import difflib
import importlib.util
import re
import sys
from pathlib import Path

import numpy as np

from compare.models import Batch
from compare.own_terms import OwnTerms, OwnTermsError, read_states

TARGET = re.compile(r"^(?P<file>.+\.py)(?::(?P<func>[A-Za-z_][A-Za-z0-9_]*))?$")


def is_python_target(text: str | None) -> bool:
    return text is not None and TARGET.match(text) is not None


def _load(path: Path, func: str):
    if not path.is_file():
        raise OwnTermsError(f"--terms {str(path)!r}: no such Python file")
    spec = importlib.util.spec_from_file_location(f"pkm_xval_user_terms_{abs(hash(str(path)))}", path)
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(path.parent))  # the user's helper modules beside the file
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # noqa: BLE001 - the user's code: say which file failed and how
        raise OwnTermsError(f"--terms {path.name}: importing it raised {type(exc).__name__}: {exc}") from exc
    finally:
        sys.path.remove(str(path.parent))
    fn = getattr(module, func, None)
    if not callable(fn):
        raise OwnTermsError(f"--terms {path.name}:{func}: the file defines no function {func!r}")
    return fn


def own_terms_from_function(target: str, spec, states_path, params) -> OwnTerms:
    """Call the function at the states of ``states_path``; its values as :class:`OwnTerms`
    (the same rules as a terms file: known term names, shapes, all-NaN = undefined)."""
    m = TARGET.match(target)
    path, func = Path(m["file"]), m["func"] or "terms"
    if states_path is None:
        raise OwnTermsError(f"--terms {target}: a Python function needs --states FILE (from pkm-xval states)")
    st = read_states(states_path, spec)
    fn = _load(path, func)
    pdict = params.to_dict() if hasattr(params, "to_dict") else dict(getattr(params, "__dict__", {}))
    try:
        out = fn(st.q.copy(), st.qd.copy(), st.qdd.copy(), pdict)
    except Exception as exc:  # noqa: BLE001 - the user's code
        raise OwnTermsError(f"--terms {path.name}:{func} raised {type(exc).__name__}: {exc}") from exc
    if not isinstance(out, dict) or not out:
        raise OwnTermsError(f"--terms {path.name}:{func} returned {type(out).__name__}; it must return a non-empty "
                            "dict {term name: array (N, ...)}")
    names = {t.name for t in spec.terms}
    values, defined = {}, {}
    for name, arr in out.items():
        if name not in names:
            close = difflib.get_close_matches(str(name), sorted(names), n=1)
            raise OwnTermsError(f"--terms {path.name}:{func}: {name!r} is not a term of {spec.name}"
                                + (f" (did you mean {close[0]!r}?)" if close else "")
                                + "; `pkm-xval mechanisms --terms` lists them")
        info = spec.term(name)
        try:
            a = np.asarray(arr, dtype=float)
        except (TypeError, ValueError) as exc:
            raise OwnTermsError(f"--terms {path.name}:{func}: term {name!r} is not numeric") from exc
        want = (st.n, *info.shape)
        if a.shape != want:
            raise OwnTermsError(f"--terms {path.name}:{func}: term {name!r} has shape {a.shape}, expected {want} "
                                f"({st.n} states)")
        flat = a.reshape(st.n, -1)
        if np.isinf(flat).any():
            raise OwnTermsError(f"--terms {path.name}:{func}: term {name!r} has infinite values")
        values[info.term.key] = a
        defined[info.term.key] = ~np.isnan(flat).all(axis=1)
    supplied = tuple(t.name for t in spec.terms if t.name in out)  # declaration order, as a terms file
    batch = Batch(path.stem, st.q, st.qd, st.qdd, values, defined)
    return OwnTerms(Path(target), path.stem, st, batch, supplied, {})
