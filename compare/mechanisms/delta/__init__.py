"""The Delta robot: declaration, pick-and-place cycle, lumping study, figures."""

from compare.mechanisms.delta.mechanism import MECHANISM, Delta

__all__ = ["MECHANISM", "Delta"]
