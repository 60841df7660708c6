"""Explicit (closed-form, numpy-only, batched) dynamic models of the mechanisms pkm-xval
checks, one package per mechanism, independent of each other and of Pinocchio.

``explicit.pkm_3ups_up``: the 3UPS/UP manipulator of [Guo2022]: ``geometry`` (exact
position maps shared by its variants), ``published`` (the Newton-Euler model as printed,
docs/mechanism.md section 5), ``exact`` (the same structure, corrected).
``explicit.stewart``: the 6-UPS Gough-Stewart platform: ``exact``, ``massless_legs``.
``explicit.delta``: the Delta robot (Clavel's R-(SS)2): ``exact`` (rigid forearm rods) and
``lumped`` (the usual model: each rod's mass split between its two ends).
``explicit.coupling``: what they share, M_CI (Eq. 32) and its coupling indices (Eq. 33).

Robots read from their own files (URDF, MJCF, SDF) have no explicit model here: the user's
derivation comes as values (``check --terms``) instead.
"""
