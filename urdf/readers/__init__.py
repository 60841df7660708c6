"""Readers: each convention's robot files -> the one internal description.

One module per input convention, all producing :class:`~urdf.readers.description.RobotDescription`
(a URDF of the open tree + a closure spec, :mod:`urdf.closure`):

- :mod:`~urdf.readers.closures_json`: (a) URDF + the project's closure JSON;
- :mod:`~urdf.readers.gepetto`: (b) URDF + Gepetto-style ``robot.yaml``;
- :mod:`~urdf.readers.onshape`: (c) onshape-to-robot URDF with ``closing_`` frames;
- :mod:`~urdf.readers.mjcf`: (d) MJCF with ``<equality>`` connect/weld;
- :mod:`~urdf.readers.sdf_reader`: (e) SDF with loop joints (:mod:`urdf.sdf`).

:func:`urdf.readers.read.read_robot` picks the reader from the path. The generic parts
(safe XML/YAML, URDF normalisation) are :mod:`~urdf.readers.xmlsafe` and
:mod:`~urdf.readers.urdf_tree`; nothing here knows a particular robot.
"""
