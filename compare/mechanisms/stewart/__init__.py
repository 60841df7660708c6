"""The 6-UPS Gough-Stewart platform: declaration, studies, figures."""

from compare.mechanisms.stewart.mechanism import MECHANISM, Stewart

__all__ = ["MECHANISM", "Stewart"]
