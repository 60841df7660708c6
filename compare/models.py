"""Results of a model at N states, the same container for every mechanism.

A :class:`Batch` holds one model's values at N states: a dictionary of arrays keyed
by the mechanism's term keys (:attr:`compare.registry.Term.key`), per-key "defined"
masks (False where a model cannot evaluate a term), the states and the model's
diagnostics. The mechanisms build them (:meth:`compare.mechanisms.Mechanism.evaluate`,
``reference_batch``); the comparison engine (:mod:`compare.registry`,
:mod:`compare.engine`) reads them.

The paper's batch functions (``reference_batch``, ``exact_batch``, ``published_batch``,
``evaluate_batch``, ``inverse_outputs``, ``as_states``, ``KEYS``, ``MODELS``) live in
:mod:`compare.mechanisms.pkm_3ups_up.models`; they are re-exported here for the code
and the scripts written before the mechanism interface.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field

import numpy as np

# pinmodel.compiled.BACKENDS, spelled out so that building a parser does not import Pinocchio
BACKENDS = ("compiled", "python")

@dataclass
class Batch:
    """Results of one model at N states (see module docstring for the keys)."""

    model: str
    r_A: np.ndarray
    v_A: np.ndarray
    vdot_A: np.ndarray
    values: dict = field(default_factory=dict)
    defined: dict = field(default_factory=dict)
    diagnostics: list = field(default_factory=list)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.values[key]

    @property
    def n(self) -> int:
        return self.r_A.shape[0]

    def mask(self, key: str) -> np.ndarray:
        """(N,) True where ``key`` is defined."""
        return self.defined.get(key, np.ones(self.n, bool))

    def take(self, idx) -> Batch:
        """The batch restricted to states ``idx`` (index array or slice)."""
        return Batch(self.model, self.r_A[idx], self.v_A[idx], self.vdot_A[idx],
                     {k: v[idx] for k, v in self.values.items()},
                     {k: np.asarray(m)[idx] for k, m in self.defined.items()}, list(self.diagnostics))


def add_backend_option(parser) -> None:
    """The ``--backend {compiled,python}`` option of every command (argparse parser)."""
    parser.add_argument("--backend", choices=BACKENDS, default=BACKENDS[0],
                        help="reference backend: compiled (the C++ core, default) or python "
                             "(the per-state Python reference, the oracle); same results")


_PAPER = ("MODELS", "KEYS", "as_states", "reference_batch", "reference_batch_skipping", "exact_batch",
          "published_batch", "evaluate_batch", "inverse_outputs")


def __getattr__(name: str):
    # lazily: the paper's module imports this one (Batch)
    if name in _PAPER:
        return getattr(importlib.import_module("compare.mechanisms.pkm_3ups_up.models"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
