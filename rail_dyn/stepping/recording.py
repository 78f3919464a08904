"""Outputs recorded by the stepping kernels, and the output samples rebuilt from them.

At each output step a kernel copies, into preallocated rows (:class:`Recording`), the contact
and vehicle outputs (38 numbers a truck) and its track state: u, v, a at the DOFs the outputs read
(nodal kernel) or the whole modal state eta, b and the wheel loads (modal kernel). It never
returns to Python per step or per sample.

Every track output is linear in the track state: a channel is ``Ou u + Ov v + Oa a``
(:class:`Channels`; the operators of ``Simulation.sample``). After a kernel call, the rows of
all its output steps become channel values in one matrix product (:func:`channel_values`): with the
modal state, the channels are first mapped to modal coordinates (u = sum w Re(P eta), v = sum
w Re(P s eta), a = sum w Re(P s (s eta + b)), ``modal_track.py``), plus the residual
flexibility of the recorded loads where modes are truncated. The rail under each wheel moves
with the wheel: its element's u-DOFs are channels of their own, weighted per sample.

Pure NumPy/SciPy; knows nothing of ROS. ``Simulation.sample`` stays the reference the tests
compare these arrays with.
"""

from __future__ import annotations

import weakref
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..model.contact import rail_of_wheel
from ..model.elements.timoshenko_rail import alpha

__all__ = ["Recording", "Recorder", "Channels", "window_channels", "dof_channels",
           "channel_values", "OUT_WIDTH", "MODAL_LOADS", "GROUPS", "out_width", "modal_loads"]


def out_width(n_wheels: int, n_vdof: int) -> int:
    """Columns of a recorded output row: contact force and overlap (a column a wheel),
    vehicle u, v, a (a column a DOF each)."""
    return 2 * n_wheels + 3 * n_vdof


def modal_loads(n_wheels: int) -> int:
    """Columns after the modal state: the load count, 8 DOFs a wheel (-1 unused), their
    values."""
    return 1 + 16 * n_wheels


#: one truck's: 38 and 65
OUT_WIDTH = out_width(4, 10)
MODAL_LOADS = modal_loads(4)
#: output groups: 'rail' (the rail under each wheel), 'sleepers' (every window unit, where the
#: scenario's output.sleepers asks for them), 'sensors' (the scenario's sensors)
GROUPS = ("rail", "sleepers", "sensors")
_U_SLOTS = np.array([0, 2, 4, 6])  # the u-DOFs of an element's 8 (alpha is zero elsewhere)


class Recording:
    """Rows a kernel fills at its output steps (``kernels.common.record_row``).

    ``ctl`` = (next output step, interval, rows filled, 1 where the track state is recorded
    too); ``dofs``: the DOFs whose u, v, a the
    nodal kernel records (``state`` columns [u | v | a]); the modal kernel records eta, b and
    its loads (``4 m + MODAL_LOADS`` columns)."""

    def __init__(self, capacity: int, state_width: int, dofs=None, width: int = OUT_WIDTH):
        self.capacity = capacity
        self.ctl = np.array([-1, 1, 0, 0], dtype=np.int64)
        self.step = np.zeros(capacity, dtype=np.int64)
        self.out = np.zeros((capacity, width))
        self.state = np.zeros((capacity, max(1, state_width)))
        self.dofs = np.zeros(0, dtype=np.int64) if dofs is None else np.asarray(dofs, np.int64)

    def arm(self, next_step: int, every: int, with_state: bool = True) -> None:
        self.ctl[:] = (next_step, every, 0, int(with_state))

    def disarm(self) -> None:
        self.ctl[:] = (-1, 1, 0, 0)

    @property
    def with_state(self) -> bool:
        return bool(self.ctl[3])

    @property
    def rows(self) -> int:
        return int(self.ctl[2])


@dataclass
class Channels:
    """Linear track outputs: ``values = Ou u + Ov v + Oa a`` (C channels), grouped into named
    fields of a per-sample shape; ``missing``: fields of sensors outside the window (NaN)."""
    fields: list          # (name, per-sample shape, first channel)
    Ou: sp.csr_matrix
    Ov: sp.csr_matrix
    Oa: sp.csr_matrix
    missing: list

    @property
    def size(self) -> int:
        return self.Ou.shape[0]

    def dofs(self) -> np.ndarray:
        """The DOFs any channel reads."""
        cols = [A.tocoo().col for A in (self.Ou, self.Ov, self.Oa)]
        return np.unique(np.concatenate(cols).astype(np.int64))

    def split(self, values: np.ndarray) -> dict:
        """Channel values (S, C) -> {field: (S,) + shape}."""
        return split_fields(self.fields, values)


def split_fields(fields: list, values: np.ndarray) -> dict:
    """Channel values (S, C) -> {field: (S,) + shape} for ``Channels.fields``."""
    out = {}
    S = values.shape[0]
    for name, shape, c0 in fields:
        k = int(np.prod(shape, dtype=np.int64))
        out[name] = values[:, c0:c0 + k].reshape((S,) + tuple(shape))
    return out


class _Builder:
    def __init__(self, n: int):
        self.n = n
        self.blocks = {"u": [], "v": [], "a": []}
        self.fields, self.missing = [], []
        self.c = 0

    def add(self, name, shape, u=None, v=None, a=None):
        k = int(np.prod(shape, dtype=np.int64))
        zero = sp.csr_matrix((k, self.n))
        for key, A in (("u", u), ("v", v), ("a", a)):
            self.blocks[key].append(zero if A is None else sp.csr_matrix(A))
        self.fields.append((name, shape, self.c))
        self.c += k

    def unit(self, dofs):
        """Rows selecting ``dofs`` (any shape, flattened)."""
        d = np.asarray(dofs, dtype=np.int64).ravel()
        return sp.csr_matrix((np.ones(d.size), (np.arange(d.size), d)), shape=(d.size, self.n))

    def point(self, dofs, weights):
        row = np.zeros((1, self.n))
        np.add.at(row[0], dofs, weights)
        return row

    def build(self) -> Channels:
        def stack(key):
            parts = self.blocks[key]
            return (sp.vstack(parts, format="csr") if parts
                    else sp.csr_matrix((0, self.n)))
        return Channels(self.fields, stack("u"), stack("v"), stack("a"), self.missing)


def window_channels(sim, groups=GROUPS) -> Channels:
    """The track outputs of ``Simulation.sample`` that do not move with the wheels, at the
    window position ``sim.j0``: every unit's sleeper outputs ('sleepers', where the scenario
    records them) and the sensors ('sensors'), with the same operators as ``sample``."""
    return track_channels(sim.system, sim.j0, groups)


def track_channels(sysm, j0: int, groups=GROUPS) -> Channels:
    """``window_channels`` of a ``CoupledSystem`` whose first unit is sleeper ``j0`` (a window,
    or a long fixed track: ``stepping/site_statics.py``)."""
    sc = sysm.scenario
    n_u = sysm.n_units
    B = _Builder(sysm.layout.n_dof)
    if "sleepers" in groups and sc.output.sleepers:
        seat = sysm.seat_w_dofs
        B.add("sleeper_displacement", (n_u, 2), u=B.unit(seat))
        B.add("sleeper_velocity", (n_u, 2), v=B.unit(seat))
        B.add("sleeper_centre_displacement", (n_u,), u=B.unit(sysm.sleeper_w[:, 3]))
        B.add("pad_force", (n_u, 2), u=sysm.pad_K, v=sysm.pad_C)
        # ballast_force[j] = sum_i u[sleeper_w[j, i]] k[i] + v[...] c[i]
        nw = sysm.sleeper_w.shape[1]
        rows = np.repeat(np.arange(n_u), nw)
        cols = sysm.sleeper_w.ravel()

        def op(vals):
            return sp.csr_matrix((np.tile(vals, n_u), (rows, cols)), shape=(n_u, B.n))
        B.add("ballast_force", (n_u,), u=op(sysm.ballast_k), v=op(sysm.ballast_c))
    if "sensors" not in groups:
        return B.build()
    for s in sc.sensors:
        rail = 0 if s.rail == "left" else 1
        pre = f"sensor.{s.name}."
        if s.kind == "rail":
            p = sysm.rail_point(s.chainage_m, rail, j0)
            if p is None:
                B.missing += [(pre + "displacement", ()), (pre + "acceleration", ())]
                continue
            row = B.point(*p)
            B.add(pre + "displacement", (), u=row)
            B.add(pre + "acceleration", (), a=row)
        elif s.kind == "crib":
            op = sysm.crib_operator(s.sleeper_index, rail, j0)
            pt = sysm.rail_point((s.sleeper_index + 0.5) * sysm.spacing, rail, j0)
            if op is None or pt is None:
                B.missing += [(pre + "force", ()), (pre + "acceleration", ())]
                continue
            B.add(pre + "force", (), u=np.atleast_2d(op[0]), v=np.atleast_2d(op[1]),
                  a=np.atleast_2d(op[2]))
            B.add(pre + "acceleration", (), a=B.point(*pt))
        elif s.kind == "sleeper":
            k = s.sleeper_index - j0
            if not 0 <= k < n_u:
                B.missing += [(pre + q, (2,)) for q in ("displacement", "velocity", "force")]
                continue
            seat = B.unit(sysm.seat_w_dofs[k])
            pk, pc = sysm.pad_K[2 * k:2 * k + 2], sysm.pad_C[2 * k:2 * k + 2]
            B.add(pre + "displacement", (2,), u=seat)
            B.add(pre + "velocity", (2,), v=seat)
            B.add(pre + "force", (2,), u=pk, v=pc)
    return B.build()


_SHARED: "OrderedDict" = OrderedDict()


def _shared_window(sim, groups) -> Channels:
    """``window_channels``, from a cache keyed by what they depend on (the track's
    parameters, the window's size and position, the sensors)."""
    sc, sysm = sim.scenario, sim.system
    key = (sc.track, sc.sensors, sc.output.sleepers, sysm.n_units, sim.j0, groups)
    try:
        hit = _SHARED.get(key)
    except TypeError:  # an unhashable parameter: no sharing
        return window_channels(sim, groups)
    if hit is None:
        hit = _SHARED[key] = window_channels(sim, groups)
        # a train's windows over the site: ~15 positions each for its lone and paired
        # trucks, ~45 for a flat's long window; 64 made a flat's group evict the rest
        while len(_SHARED) > 128:
            _SHARED.popitem(last=False)
    _SHARED.move_to_end(key)
    return hit


def dof_channels(n_dof: int, dofs: np.ndarray) -> Channels:
    """u, v and a at ``dofs`` (fields 'u', 'v', 'a', each (len(dofs),))."""
    B = _Builder(n_dof)
    sel = B.unit(dofs)
    d = len(dofs)
    B.add("u", (d,), u=sel)
    B.add("v", (d,), v=sel)
    B.add("a", (d,), a=sel)
    return B.build()


def modal_readout(basis, channels: Channels):
    """(W, acc, Wb, Wr) of the modal state: channel values of recorded rows
    X = [Re eta | Im eta | Re b | Im b] are ``X[:, :2m] @ W``, plus ``X[:, 2m:4m] @ Wb`` in
    the channels ``acc`` that read accelerations (the only ones b enters), plus with truncated
    modes the residual flexibility ``loads @ Wr`` (loads on ``basis.zone``; Wr None with all
    modes)."""
    D = channels.dofs()
    C = channels.size
    m = basis.n_modes
    acc = np.flatnonzero(np.diff(channels.Oa.tocsr().indptr))
    if D.size == 0:
        return np.zeros((2 * m, C)), acc, np.zeros((2 * m, acc.size)), None
    Ou, Ov, Oa = (A.tocsc()[:, D] for A in (channels.Ou, channels.Ov, channels.Oa))
    P = _weighted_rows(basis, D)                # (D, m): w P
    s = basis.s
    A = Ou @ P + Ov @ (P * s) + Oa @ (P * s * s)
    Bm = (Oa @ (P * s))[acc]
    W = np.ascontiguousarray(np.vstack([A.real.T, -A.imag.T]))
    Wb = np.ascontiguousarray(np.vstack([Bm.real.T, -Bm.imag.T]))
    Wr = None
    if basis.R is not None:  # u only, as in ModalStepper.fill
        Wr = np.ascontiguousarray(np.asarray(channels.Ou.tocsr() @ basis.R).T)
    return W, acc, Wb, Wr


def _weighted_rows(basis, D: np.ndarray) -> np.ndarray:
    """w P[D], the rows of the residual zone (where the wheels run) computed once a basis."""
    cache = basis.__dict__.setdefault("_zone_rows", {})
    if "rows" not in cache:
        cache["rows"] = basis.rows(basis.zone) * basis.weight
    pos = np.searchsorted(basis.zone, D)
    inside = (pos < basis.zone.size) & (basis.zone[np.minimum(pos, basis.zone.size - 1)] == D)
    if inside.all():
        return cache["rows"][pos]
    return basis.rows(D) * basis.weight


def channel_values(sim, channels: Channels, X: np.ndarray, rec_dofs: np.ndarray):
    """(S, C) values of ``channels`` at recorded rows X of ``sim``'s kernel."""
    S = X.shape[0]
    if channels.size == 0:
        return np.zeros((S, 0))
    if sim.kernel == "modal":
        basis = sim._md.basis
        key = id(basis)
        cache = channels.__dict__.setdefault("_modal", {})
        hit = cache.get(key)
        if hit is None or hit[0]() is not basis:  # (an id may be reused once a basis is gone)
            hit = cache[key] = (weakref.ref(basis), modal_readout(basis, channels))
        W, acc, Wb, Wr = hit[1]
        m2, m4 = 2 * basis.n_modes, 4 * basis.n_modes
        vals = X[:, :m2] @ W
        if acc.size:
            vals[:, acc] += X[:, m2:m4] @ Wb
        if Wr is not None:
            nl = modal_loads(sim.system.n_wheels)
            vals += residual_loads(basis.zone, X[:, m4:m4 + nl]) @ Wr
        return vals
    n, nd = channels.Ou.shape[1], rec_dofs.size
    vals = np.zeros((S, channels.size))
    for j, A in enumerate((channels.Ou, channels.Ov, channels.Oa)):
        if A.nnz:
            full = np.zeros((S, n))
            full[:, rec_dofs] = X[:, j * nd:(j + 1) * nd]
            vals += np.asarray(A @ full.T).T
    return vals


def residual_loads(zone: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(S, len(zone)) wheel loads on the residual zone from the recorded load columns."""
    S = rows.shape[0]
    k = (rows.shape[1] - 1) // 2
    dof = rows[:, 1:1 + k].astype(np.int64)
    val = rows[:, 1 + k:1 + 2 * k]
    L = np.zeros((S, zone.size))
    ok = dof >= 0
    r, j = np.nonzero(ok)
    np.add.at(L, (r, np.searchsorted(zone, dof[r, j])), val[r, j])
    return L


def wheel_rail_weights(sim, steps: np.ndarray):
    """(dofs (S, w, 4), weights (S, w, 4)): the rail u-DOFs under each wheel centre at each
    output step and their interpolation weights (eq. 4), as ``Simulation.sample`` reads them."""
    sysm = sim.system
    travel = sim.scenario.speed * steps * sim.dt
    loc = (sysm.wheel_x(travel[:, None]) - sysm.x_start(sim.j0)) / sysm.h      # (S, 4)
    e = np.clip(np.floor(loc).astype(np.int64), 0, sysm.elem_dofs.shape[1] - 1)
    xi = 2.0 * (loc - e) - 1.0
    a, _ = alpha(xi.ravel(), sysm.h)                                           # (8, S*4)
    w = a[_U_SLOTS].T.reshape(xi.shape + (4,))
    dofs = sysm.elem_dofs[rail_of_wheel(e.shape[1])[None, :], e][..., _U_SLOTS]
    return dofs, w


class Recorder:
    """Output recording of one ``Simulation`` at one interval: arms its kernel calls
    (``prepare``) and turns each call's rows into sample arrays (``flush``)."""

    def __init__(self, sim, every: int, groups=GROUPS, capacity: int = 256):
        unknown = set(groups) - set(GROUPS)
        if unknown:
            raise ValueError(f"groups: got {sorted(unknown)}; allowed: {list(GROUPS)}")
        self.sim, self.every, self.groups = sim, int(every), tuple(groups)
        sc = sim.scenario
        self.with_state = ("rail" in groups or ("sleepers" in groups and sc.output.sleepers)
                           or ("sensors" in groups and bool(sc.sensors)))
        nw, nv = sim.system.n_wheels, sim.uv.size
        width = (4 * sim._md.basis.n_modes + modal_loads(nw) if sim.kernel == "modal"
                 else 1)
        self.rec = Recording(capacity, width, width=out_width(nw, nv))
        self._cols = (nw, nv)
        self._windows: dict = {}
        self._units = None
        self._wheel: dict = {}

    def window(self) -> list:
        """The channels that stay with the window: the sleepers' (window-relative, built
        once) and the sensors' (at ground positions: per window position j0, shared by the
        simulations of one track, window and sensors: a train's groups of trucks)."""
        j0 = self.sim.j0
        ch = self._windows.get(j0)
        if ch is None:
            if len(self._windows) > 4:
                self._windows.clear()
            ch = self._windows[j0] = _shared_window(
                self.sim, tuple(g for g in self.groups if g == "sensors"))
        if self._units is None:
            self._units = window_channels(self.sim, tuple(g for g in self.groups
                                                          if g == "sleepers"))
        return [self._units, ch]

    def _wheel_channels(self, dofs: np.ndarray) -> Channels:
        key = dofs.tobytes()
        ch = self._wheel.get(key)
        if ch is None:
            if len(self._wheel) > 16:
                self._wheel.clear()
            ch = self._wheel[key] = dof_channels(self.sim.system.layout.n_dof, dofs)
        return ch

    def limit(self, m: int, next_step: int) -> int:
        """Steps of a call of at most m from now that records at most ``capacity`` rows and,
        where it records, ends at an output step (so that the modal kernel's blocks fall as
        they do when stepping ``every`` steps a call)."""
        first = next_step - self.sim.step_index
        if m < first:
            return m
        rows = min(self.rec.capacity, (m - first) // self.every + 1)
        return first + (rows - 1) * self.every

    def prepare(self, m: int, next_step: int) -> None:
        """Arm the recording of the next kernel call of m steps (the nodal kernel: the DOFs
        its outputs read at those steps)."""
        rec, sim = self.rec, self.sim
        rec.arm(next_step, self.every, self.with_state)
        if sim.kernel == "modal":
            return
        parts = [ch.dofs() for ch in self.window()]
        if "rail" in self.groups:
            steps = np.arange(next_step, sim.step_index + m + 1, self.every)
            if steps.size:
                parts.append(wheel_rail_weights(sim, steps)[0].ravel())
        rec.dofs = np.unique(np.concatenate(parts).astype(np.int64))
        if rec.state.shape[1] < 3 * rec.dofs.size:
            rec.state = np.zeros((rec.capacity, 3 * rec.dofs.size))

    def flush(self) -> dict:
        """The recorded rows as arrays with a leading sample axis (keys of ``sample``)."""
        sim, rec = self.sim, self.rec
        S = rec.rows
        if S == 0:
            rec.disarm()
            return {"t": np.zeros(0)}
        steps = rec.step[:S].copy()
        out, X = rec.out[:S], rec.state[:S]
        t = steps * sim.dt
        nw, nv = self._cols
        o = 2 * nw
        res = {"step": steps, "t": t, "travel": sim.scenario.speed * t,
               "contact_force": out[:, 0:nw].copy(), "contact_overlap": out[:, nw:o].copy(),
               "wheel_displacement": out[:, o:o + nv] @ sim.system.vehicle.contact.T}
        if "rail" in self.groups:
            dofs, w = wheel_rail_weights(sim, steps)
            Dw = np.unique(dofs)
            vals = self._wheel_channels(Dw).split(
                channel_values(sim, self._wheel_channels(Dw), X, rec.dofs))
            idx = np.searchsorted(Dw, dofs)                           # (S, w, 4)
            for q, name in (("u", "displacement"), ("v", "velocity"), ("a", "acceleration")):
                at = np.take_along_axis(vals[q], idx.reshape(S, -1), 1).reshape(idx.shape)
                res["rail_" + name] = np.einsum("swk,swk->sw", w, at)
        res["vehicle_displacement"] = out[:, o:o + nv].copy()
        res["vehicle_velocity"] = out[:, o + nv:o + 2 * nv].copy()
        res["vehicle_acceleration"] = out[:, o + 2 * nv:o + 3 * nv].copy()
        if "sleepers" in self.groups and sim.scenario.output.sleepers:
            n_u = sim.system.n_units
            res["sleeper_index"] = np.broadcast_to(np.arange(sim.j0, sim.j0 + n_u),
                                                   (S, n_u)).copy()
        for ch in self.window():
            res.update(ch.split(channel_values(sim, ch, X, rec.dofs)))
            for name, shape in ch.missing:
                res[name] = np.full((S,) + shape, np.nan)
        rec.disarm()
        return res
