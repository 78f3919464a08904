"""Element definitions: local matrices from section properties, no assembly, no state."""

from . import sleeper_beam, supports, timoshenko_rail

__all__ = ["timoshenko_rail", "sleeper_beam", "supports"]
