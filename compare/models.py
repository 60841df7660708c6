"""Results of a model at N states, the same container for every mechanism.

A :class:`Batch` holds one model's values at N states: a dictionary of arrays keyed
by the mechanism's term keys (:attr:`compare.registry.Term.key`), per-key "defined"
masks (False where a model cannot evaluate a term), the states and the model's
diagnostics. The mechanisms build them (:meth:`compare.mechanisms.Mechanism.evaluate`,
``reference_batch``); the comparison engine (:mod:`compare.registry`,
:mod:`compare.engine`) reads them.

The paper's batch functions (``reference_batch``, ``exact_batch``, ``published_batch``,
``evaluate_batch``, ``inverse_outputs``, ``as_states``, ``KEYS``, ``MODELS``) live in
:mod:`compare.mechanisms.pkm_3ups_up.models` (no longer re-exported here: the lazy
re-export made this engine module and the paper's a hidden import circle).
"""

from __future__ import annotations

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


def backend_of(args) -> str:
    """The ``--backend`` of a command's parsed arguments, checked before any work (one-line
    :class:`pinmodel.compiled.BackendUnavailableError` if unusable)."""
    from pinmodel.compiled import check_backend

    return check_backend(getattr(args, "backend", BACKENDS[0]))
