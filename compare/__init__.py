"""The only package that knows both the reference (pinmodel) and the explicit models.

Layers, lowest first (docs/architecture.md; enforced by ``lint-imports``):

- engine: ``models`` (Batch), ``registry`` (terms, comparison), ``engine`` (one variant's
  verdicts, root causes, input attribution), ``rootcause`` (the one rule),
  ``own_terms`` (the terms-file contract), ``tables``, ``terminal``, ``inputs``,
  ``plots``, ``provenance``, ``dataset_errors``; no mechanism;
- ``mechanisms``: the ``Mechanism`` interface (``base``), its extension points
  ``study``, ``sensitivity`` (what ``pkm-xval sensitivity`` evaluates) and ``sampling``
  (what ``dataset`` samples), the registry, one subpackage per mechanism (``pkm_3ups_up``:
  the paper's study, claims, attribution, figures, samplings; ``stewart``; ``delta``;
  ``from_files``: any robot from its own files);
- documents and files: ``report``, ``dataset`` (package: one implementation for every
  mechanism);
- ``sensitivity`` (package: one implementation of ``pkm-xval sensitivity`` for every
  mechanism, from parameters and routes to its documents and command);
- commands: ``cli`` (dispatch), ``check``, ``commands`` (``check --terms``, ``states``),
  ``entry`` (the console script).
"""
