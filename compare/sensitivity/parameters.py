"""The parameters p of ``pkm-xval sensitivity``: names, values, perturbed copies.

A parameter is a numeric scalar field of the mechanism's parameter dataclass or a
diagonal entry of a 3 x 3 inertia field, ``<field>_xx``, ``_yy``, ``_zz`` (the body frame
of that field). The mechanism's declaration (:class:`compare.mechanisms.sensitivity.
SensitivitySetup`) may list them in groups with a kind each; else every one is a
parameter, in field order.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from urdf.errors import PkmXvalError

_AX = {"xx": 0, "yy": 1, "zz": 2}


class SensitivityError(PkmXvalError, ValueError):
    """Bad arguments of ``pkm-xval sensitivity`` (one line, exit 2)."""


def numeric_fields(params) -> tuple[str, ...]:
    """Numeric scalar fields and diagonal entries of 3 x 3 inertia fields, in field order."""
    names = []
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if isinstance(v, bool):
            continue
        if isinstance(v, (int, float)):
            names.append(f.name)
        elif np.shape(v) == (3, 3):
            names += [f"{f.name}_{ax}" for ax in _AX]
    return tuple(names)


def parameter_names(params, setup) -> tuple[tuple[str, ...], dict[str, str] | None]:
    """(names in order, declared kind of each or None) of ``setup``'s parameters."""
    kinds = setup.kinds()
    return (tuple(kinds) if kinds is not None else numeric_fields(params)), kinds


def selected(mech, allowed: tuple[str, ...], names) -> tuple[str, ...]:
    """``names`` (None: all of ``allowed``), refusing none, an unknown one and one listed twice."""
    if names is None:
        return allowed
    names = tuple(names)
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        raise SensitivityError(f"--only: unknown parameter(s) {bad} of {mech.name}; choose from {', '.join(allowed)}")
    twice = [n for i, n in enumerate(names) if n in names[:i]]
    if twice:
        raise SensitivityError(f"--only: {twice[0]} is listed twice")
    return names


def _diagonal(params, name: str) -> tuple[str, int] | None:
    if name[-3:] in ("_xx", "_yy", "_zz") and hasattr(params, name[:-3]):
        return name[:-3], _AX[name[-2:]]
    return None


def param_value(params, name: str) -> float:
    """Value (SI) of parameter ``name`` of ``params``."""
    diag = _diagonal(params, name)
    if diag is not None:
        return float(np.asarray(getattr(params, diag[0]), float)[diag[1], diag[1]])
    return float(getattr(params, name))


def with_param(params, name: str, value: float):
    """``params`` with parameter ``name`` set to ``value`` (validated again by the dataclass)."""
    diag = _diagonal(params, name)
    with warnings.catch_warnings():
        # a copy warns again what the nominal parameters warned of (e.g. the paper's Table 3 I_u)
        warnings.simplefilter("ignore")
        if diag is not None:
            I = np.array(getattr(params, diag[0]), float)
            I[diag[1], diag[1]] = value
            return dataclasses.replace(params, **{diag[0]: tuple(map(tuple, I))})
        return dataclasses.replace(params, **{name: value})
