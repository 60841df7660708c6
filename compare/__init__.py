"""The only package that knows both the reference (pinmodel) and the explicit models.

Layers, lowest first (docs/architecture.md; enforced by ``lint-imports``):

- engine: ``models`` (Batch), ``registry`` (terms, comparison), ``engine`` (one variant's
  verdicts, root causes, input attribution), ``rootcause`` (the one rule),
  ``own_terms`` (the terms-file contract), ``tables``, ``terminal``, ``inputs``,
  ``plots``, ``provenance``, ``dataset_errors``; no mechanism;
- ``mechanisms``: the ``Mechanism`` interface (``base``), its extension points
  ``study`` and ``sampling``, the registry, one subpackage per mechanism (``pkm_3ups_up``: the paper's
  study, claims, attribution, figures; ``stewart``);
- documents and files: ``report``, ``dataset`` (package: one implementation for every
  mechanism), ``generic_sensitivity``;
- commands: ``cli`` (dispatch), ``check``, ``commands`` (``check --terms``, ``states``),
  ``sensitivity``, ``entry`` (the console script).
"""
