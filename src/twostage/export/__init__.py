"""Export of tuned controllers to other targets (C99 for 1 kHz real-time loops)."""

from .c import export_c

__all__ = ["export_c"]
