"""DOF numbering of the FE track window (paper section 2.2).

A unit is one sleeper bay centred on its sleeper: on each rail n Timoshenko elements (h =
spacing/n, ``elements_per_bay``; the paper's 4 by default) whose nodes sit at -n/2 h .. (n/2 -
1) h, the sleeper at 0; the sleeper's 7 beam nodes (w, theta) and a rigid-rotation DOF psi at
each rail seat. 2 x n x 4 + 7 x 2 + 2 DOFs a unit (48 for n = 4); the window ends with one more
rail node on each rail: ``48 N + 8`` DOFs for N units (968 for 20).

Within a unit the DOFs follow ``unit_order(n)``; a unit occupies one contiguous block, so
cutting and merging (Fig. 4) is a shift of the state by one unit. The order keeps each
sleeper's DOFs among the rail nodes above it and interleaves the rails: half bandwidth 22 for
n = 4 (paper: 23), with distributed or point pads; a test asserts it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["UNIT_DOFS", "NODE_DOFS", "UNIT_ORDER", "TrackLayout", "sleeper_node_y",
           "unit_order", "unit_dofs"]

UNIT_DOFS = 48  # for the paper's 4 elements a bay; unit_dofs(n) in general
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


def unit_order(n: int = 4) -> tuple:
    """The DOF order of a unit with ``n`` elements a bay (n a multiple of 4): the rails'
    nodes interleaved, with UNIT_ORDER's pattern of sleeper DOFs around the sleeper's node
    n/2 (for n = 4 it is UNIT_ORDER)."""
    if n < 4 or n % 4:
        raise ValueError(f"elements per bay: got {n}; allowed: a multiple of 4")
    k = n // 2 - 1
    head = tuple(t for j in range(k) for t in (("R", 0, j), ("R", 1, j)))
    core = tuple(("R", tok[1], tok[2] + k - 1) if tok[0] == "R" else tok
                 for tok in UNIT_ORDER[2:])
    tail = tuple(t for j in range(k + 3, n) for t in (("R", 0, j), ("R", 1, j)))
    return head + core + tail


def unit_dofs(n: int = 4) -> int:
    """DOFs of one unit with ``n`` elements a bay: 2 rails x n nodes x 4, 7 x 2 sleeper, 2 psi."""
    return 8 * n + 16


def sleeper_node_y(length, rail_centre_distance):
    """Cross-track coordinates of the 7 sleeper nodes (m), left negative."""
    g = rail_centre_distance / 2
    return np.array([-length / 2, -g, -g / 2, 0.0, g / 2, g, length / 2])


class TrackLayout:
    """Index maps from physical DOFs to global equation numbers for ``n_units`` units."""

    def __init__(self, n_units: int, elements_per_bay: int = 4, order=None):
        n = elements_per_bay
        order = unit_order(n) if order is None else order
        ud = unit_dofs(n)
        self.n_units = n_units
        self.elements_per_bay = n
        self.unit_dofs = ud
        self.n_nodes = n * n_units + 1  # rail nodes per rail
        self.n_dof = ud * n_units + 2 * NODE_DOFS
        offs = {}
        k = 0
        for tok in order:
            offs[tok] = k
            k += _SIZES[tok[0]]
        if k != ud:
            raise ValueError(f"unit order has {k} DOFs, expected {ud}")
        u = np.arange(n_units)[:, None]
        self.rail = np.empty((2, self.n_nodes, NODE_DOFS), dtype=np.int64)
        for r in (0, 1):
            for j in range(n):
                base = u[:, 0] * ud + offs[("R", r, j)]
                self.rail[r, j:n * n_units:n] = base[:, None] + np.arange(NODE_DOFS)
        # the closing rail node of each rail, in the order of the units' first nodes
        first = sorted((0, 1), key=lambda r: offs[("R", r, 0)])
        for i, r in enumerate(first):
            self.rail[r, -1] = ud * n_units + NODE_DOFS * i + np.arange(NODE_DOFS)
        self.sleeper = np.stack([u[:, 0] * ud + offs[("S", s)] for s in range(7)], 1)
        self.sleeper = self.sleeper[:, :, None] + np.arange(2)  # (units, 7, [w, theta])
        self.psi = np.stack([u[:, 0] * ud + offs[("P", s)] for s in (0, 1)], 1)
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

    def sleeper_node(self, unit: int) -> int:
        """The rail node over sleeper ``unit`` (on both rails)."""
        return self.elements_per_bay * unit + self.elements_per_bay // 2

    def seat_w(self, unit, side):
        return self.sleeper[unit, self.seat_nodes[side], 0]

    def element_dofs(self, rail, element):
        """The 8 global DOFs of rail element ``element`` (between nodes e and e+1)."""
        return np.concatenate([self.rail[rail, element], self.rail[rail, element + 1]])
