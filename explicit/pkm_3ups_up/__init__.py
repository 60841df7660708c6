"""The paper's 3UPS/UP manipulator: exact position maps (geometry), the published model
as printed, the exact variant."""
