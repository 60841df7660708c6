"""The paper's 3UPS/UP manipulator: its mechanism declaration and what belongs to it
alone (studies, claims, attribution, figures, structure, own-terms spec)."""

from compare.mechanisms.pkm_3ups_up.mechanism import MECHANISM, Pkm3UpsUp

__all__ = ["MECHANISM", "Pkm3UpsUp"]
