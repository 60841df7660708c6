"""Errors and argument rules of ``pkm-xval dataset`` (:mod:`compare.dataset`), in the engine
layer so that the samplings a mechanism declares (:mod:`compare.mechanisms.sampling`)
can raise them too.
"""

from __future__ import annotations

from urdf.errors import PkmXvalError


class DatasetError(PkmXvalError, ValueError):
    """Bad dataset arguments, an unusable output path, or a refused resume."""


class EmptyDatasetError(DatasetError):
    """Every sample was skipped: a dataset of 0 rows is not written."""


def check_models_once(models, given: str) -> None:
    """DatasetError naming a model listed twice in ``--models`` (``given``: as the user wrote
    it): its columns would be written twice, which Arrow refuses mid-run."""
    models = list(models)
    twice = sorted({m for m in models if models.count(m) > 1})
    if twice:
        raise DatasetError(f"--models {given!r}: a model is listed twice ({', '.join(twice)}); list each model once")
