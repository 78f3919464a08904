"""DOF numbering of the FE track window (paper section 2.2).

A unit is one sleeper bay centred on its sleeper: on each rail four Timoshenko elements
(h = spacing/4) whose nodes sit at -2h, -h, 0 (the sleeper) and +h; the sleeper's 7 beam nodes
(w, theta) and a rigid-rotation DOF psi at each rail seat. 2 x 4 x 4 + 7 x 2 + 2 = 48 DOFs a
unit; the window ends with one more rail node on each rail: ``48 n + 8`` DOFs (968 for 20).

Within a unit the DOFs follow ``UNIT_ORDER``; a unit occupies one contiguous block of 48, so
cutting and merging (Fig. 4) is a shift of the state by 48. The order keeps each sleeper's DOFs
among the rail nodes above it and interleaves the rails: half bandwidth 22 (paper: 23), with
distributed or point pads; a test asserts it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["UNIT_DOFS", "NODE_DOFS", "UNIT_ORDER", "TrackLayout", "sleeper_node_y"]

UNIT_DOFS = 48
NODE_DOFS = 4  # u, Phi, du/dx, dPhi/dx
# Tokens: ("R", rail, local node), ("S", sleeper node), ("P", side) for psi.
# Sleeper nodes 0..6 across the track: left end, left seat, left mid, centre, right mid,
# right seat, right end. Rail 0 = left, 1 = right.
UNIT_ORDER = (
    ("R", 0, 0), ("R", 1, 0),
    ("R", 0, 1), ("S", 0), ("S", 1), ("P", 0), ("S", 2),
    ("R", 0, 2), ("R", 1, 1), ("S", 3), ("R", 0, 3),
    ("S", 4), ("R", 1, 2), ("S", 5), ("P", 1), ("S", 6),
    ("R", 1, 3),
)
_SIZES = {"R": 4, "S": 2, "P": 1}


def sleeper_node_y(length, rail_centre_distance):
    """Cross-track coordinates of the 7 sleeper nodes (m), left negative."""
    g = rail_centre_distance / 2
    return np.array([-length / 2, -g, -g / 2, 0.0, g / 2, g, length / 2])


class TrackLayout:
    """Index maps from physical DOFs to global equation numbers for ``n_units`` units."""

    def __init__(self, n_units: int, order=UNIT_ORDER):
        self.n_units = n_units
        self.n_nodes = 4 * n_units + 1  # rail nodes per rail
        self.n_dof = UNIT_DOFS * n_units + 2 * NODE_DOFS
        offs = {}
        k = 0
        for tok in order:
            offs[tok] = k
            k += _SIZES[tok[0]]
        if k != UNIT_DOFS:
            raise ValueError(f"unit order has {k} DOFs, expected {UNIT_DOFS}")
        u = np.arange(n_units)[:, None]
        self.rail = np.empty((2, self.n_nodes, NODE_DOFS), dtype=np.int64)
        for r in (0, 1):
            for j in range(4):
                base = u[:, 0] * UNIT_DOFS + offs[("R", r, j)]
                self.rail[r, j:4 * n_units:4] = base[:, None] + np.arange(NODE_DOFS)
        # the closing rail node of each rail, in the order of the units' first nodes
        first = sorted((0, 1), key=lambda r: offs[("R", r, 0)])
        for i, r in enumerate(first):
            self.rail[r, -1] = UNIT_DOFS * n_units + NODE_DOFS * i + np.arange(NODE_DOFS)
        self.sleeper = np.stack([u[:, 0] * UNIT_DOFS + offs[("S", s)] for s in range(7)], 1)
        self.sleeper = self.sleeper[:, :, None] + np.arange(2)  # (units, 7, [w, theta])
        self.psi = np.stack([u[:, 0] * UNIT_DOFS + offs[("P", s)] for s in (0, 1)], 1)
        self.seat_nodes = (1, 5)
        all_dofs = np.concatenate([self.rail.ravel(), self.sleeper.ravel(), self.psi.ravel()])
        if np.unique(all_dofs).size != self.n_dof or all_dofs.max() != self.n_dof - 1:
            raise AssertionError("track DOF numbering is not a permutation")

    def mirror(self) -> tuple[np.ndarray, np.ndarray]:
        """(perm, sign): the left/right mirror image of DOF d is sign[d] * DOF perm[d] (rails
        and rail seats swap, sleeper node s <-> 6 - s, the sleeper's slope dw/dy changes sign).
        """
        perm = np.arange(self.n_dof)
        sign = np.ones(self.n_dof)
        perm[self.rail[0].ravel()] = self.rail[1].ravel()
        perm[self.rail[1].ravel()] = self.rail[0].ravel()
        for s in range(7):
            perm[self.sleeper[:, s].ravel()] = self.sleeper[:, 6 - s].ravel()
        sign[self.sleeper[:, :, 1].ravel()] = -1.0
        perm[self.psi[:, 0]], perm[self.psi[:, 1]] = self.psi[:, 1], self.psi[:, 0]
        return perm, sign

    def seat_w(self, unit, side):
        return self.sleeper[unit, self.seat_nodes[side], 0]

    def element_dofs(self, rail, element):
        """The 8 global DOFs of rail element ``element`` (between nodes e and e+1)."""
        return np.concatenate([self.rail[rail, element], self.rail[rail, element + 1]])
