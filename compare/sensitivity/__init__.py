"""``pkm-xval sensitivity``: normalised parameter sensitivities of a mechanism's reference,
one implementation for every mechanism (issue 21).

S = (dy/dp)(p / y) of the outputs y (peak driving forces along a trajectory, the mean MCI
over a set of states, F and M_CI at one state) to every parameter p the mechanism
declares. What differs between mechanisms is declared, not branched on:
:meth:`compare.mechanisms.Mechanism.sensitivity_setup` returns a
:class:`compare.mechanisms.sensitivity.SensitivitySetup` (the options beyond the generic
ones, the states, friction, the parameter groups), e.g. the paper's grid plane and pose.

Modules (one concern each):

- :mod:`.parameters`: the parameters' names, values and perturbed copies;
- :mod:`.routes`: the regressor route (inertial parameters, exact) and differences;
- :mod:`.evaluate`: the outputs at the declared states (Python with derivatives, compiled);
- :mod:`.table`: the table of every output x parameter, and the comparison of two tables;
- :mod:`.output`: JSON, CSV, markdown, the terminal table, the tornado plot;
- :mod:`.command`: the parser and the run of ``pkm-xval sensitivity``.
"""

from __future__ import annotations

from compare.sensitivity.command import build_sensitivity_parser, run_sensitivity, sensitivity_main
from compare.sensitivity.output import COLUMNS, format_table, print_table, tornado_plot
from compare.sensitivity.parameters import SensitivityError, param_value, parameter_names, with_param
from compare.sensitivity.table import S_FLOOR, check_rel_steps, disagreements, sensitivity_table

__all__ = [
    "COLUMNS", "S_FLOOR", "SensitivityError", "build_sensitivity_parser", "check_rel_steps", "disagreements",
    "format_table", "param_value", "parameter_names", "print_table", "run_sensitivity", "sensitivity_main",
    "sensitivity_table", "tornado_plot", "with_param",
]
