"""Robots from their own description files, as mechanisms of every command (``--robot PATH``).

:mod:`~compare.mechanisms.from_files.inputs`: the ``--robot`` options (``--closures``,
``--actuated``, ``--fastened``, ``--task``) and reading them into a
:class:`urdf.readers.description.RobotDescription`;
:mod:`~compare.mechanisms.from_files.mechanism`: the generic :class:`Mechanism` of a
description (no explicit variants; the reference and its terms, for ``check --terms``).
Nothing here knows a particular robot.
"""
