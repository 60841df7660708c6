"""A planar five-bar linkage as a pkm-xval mechanism plugin (worked example).

- :mod:`pkm_xval_fivebar.params`: the parameter dataclass (validated, SI);
- :mod:`pkm_xval_fivebar.description`: parameters -> URDF of the open tree + closure file;
- :mod:`pkm_xval_fivebar.explicit`: the hand-derived model (numpy only), with a variant
  that carries a deliberate sign error in one term;
- :mod:`pkm_xval_fivebar.mechanism`: the declaration pkm-xval reads (entry point
  ``pkm_xval.mechanisms`` -> ``fivebar``).
"""
