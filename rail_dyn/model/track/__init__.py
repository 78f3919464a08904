"""The FE track: DOF layout and assembly of the global matrices."""

from .assembly import TrackMatrices, assemble, ballast_springs, end_damping
from .layout import UNIT_DOFS, TrackLayout, sleeper_node_y

__all__ = ["TrackLayout", "TrackMatrices", "UNIT_DOFS", "assemble", "ballast_springs",
           "end_damping", "sleeper_node_y"]
