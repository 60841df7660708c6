"""Explicit (closed-form, numpy-only) dynamic models of the 3UPS/UP manipulator.

``explicit.pkm_3ups_up.geometry``: exact position maps shared by all variants.
``explicit.pkm_3ups_up.published``: the Newton-Euler model of [Guo2022] as printed (docs/mechanism.md section 5).
"""
