"""Errors and argument rules shared by the dataset implementations (the paper's columns in
:mod:`compare.dataset`, any mechanism's in :mod:`compare.dataset_mechanism`).

A module of its own so that neither implementation imports the other for them.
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
