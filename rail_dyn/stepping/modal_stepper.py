"""The ``modal`` kernel's side of a :class:`~rail_dyn.Simulation`: the modal state of the track
window, its conversions at cuts, and the track outputs read from it.

The vehicle, the contact geometry, cutting/merging decisions and the output dictionary stay in
``simulation.py``; this object owns only what differs from the nodal paths.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np

from .basis_cache import load_or_compute
from .blas_threads import one_blas_thread
from .modal_track import DiscreteModal, ModalBasis, modal_basis

__all__ = ["ModalStepper", "wheel_zone"]


class TrackLayoutMirror:
    """Whether to use the track's left/right mirror symmetry (tests switch it off to run the
    kernel's path for an asymmetric track)."""
    enabled = True


_BASES: "OrderedDict[str, ModalBasis]" = OrderedDict()  # decompositions, by matrices + options
#: block tables by basis, step and rows: the trucks of a train's groups share them (
#: 1-2 s each to build at a two-truck window)
_TABLES: OrderedDict = OrderedDict()


def _cached_basis(M, C, K, cutoff_hz, zone, mirror) -> tuple[ModalBasis, str]:
    key = hashlib.sha1()
    for A in (M, C, K):
        A = A.tocsr()
        for part in (A.indptr, A.indices, A.data):
            key.update(np.ascontiguousarray(part).tobytes())
    key.update(repr(cutoff_hz).encode())
    key.update(np.asarray(zone, dtype=np.int64).tobytes())
    if mirror is None:
        key.update(b"plain")
    else:
        for part in mirror:
            key.update(np.ascontiguousarray(part).tobytes())
    k = key.hexdigest()
    if k not in _BASES:  # in memory, else on disk (basis_cache.py), else computed
        _BASES[k] = load_or_compute(
            k, lambda: modal_basis(M, C, K, cutoff_hz, zone, mirror))
        while len(_BASES) > 6:  # a train's lone and paired windows, narrow and wide
            _BASES.popitem(last=False)
    _BASES.move_to_end(k)
    return _BASES[k], k


def wheel_zone(system, margin_m: float = 0.1) -> np.ndarray:
    """DOFs of the rail elements (both rails, all 8 DOFs) the wheels' sub-springs can reach:
    for the endless track, the wheel positions between two cuts relative to the window; for a
    fixed track, every rail element."""
    sc = system.scenario
    n_el = system.elem_dofs.shape[1]
    if sc.track.mode != "endless":
        return np.unique(system.elem_dofs.ravel())
    a, h, n_u = system.spacing, system.h, system.n_units
    s = system.contact.s
    # truck centre relative to the window's first node: [(n/2 - 1/2) a, (n/2 + 1/2) a)
    wheel_rel = system.half_wheelbase + system.vehicle.x_offset
    lo = (n_u / 2 - 0.5) * a + wheel_rel.min() + s[0] - margin_m
    hi = (n_u / 2 + 0.5) * a + wheel_rel.max() + s[-1] + margin_m
    e = np.arange(max(0, int(np.floor(lo / h))), min(n_el, int(np.ceil(hi / h)) + 1))
    return np.unique(system.elem_dofs[:, e].ravel())


#: steps per block of the block kernel (round-off level effect only; 32 measured fastest here)
BLOCK_STEPS = 32
#: the per-step kernel where the modal state is recorded more often than every this many steps
PER_STEP_BELOW = 3
#: largest Markov-parameter table of the block kernel, bytes
BLOCK_TABLE_BYTES = 64 * 2**20


class ModalStepper:
    use_blocks = True  # False: the per-step kernel (tests compare the two)

    def __init__(self, sim):
        sc = sim.scenario
        ig = sc.integrator
        tm = sim.system.track
        self.sim = sim
        self.zone = wheel_zone(sim.system)
        lay = sim.system.layout
        mirror = lay.mirror() if TrackLayoutMirror.enabled else None
        self.mirror = mirror
        b, basis_key = _cached_basis(tm.M, tm.C, tm.K, ig.modal_cutoff_hz, self.zone, mirror)
        self.basis = b
        self.disc = d = DiscreteModal.of(b, sim.dt, bool(sc.integrator.contact_predictor))
        n = sim.system.layout.n_dof
        self.n_dof = n
        self.zone_of = np.full(n, -1, dtype=np.int64)
        self.zone_of[self.zone] = np.arange(self.zone.size)
        # rows of P the kernel reads: the zone's, or with a mirror-symmetric track and axles
        # square to it only the left rail's (the right rail's are +-: symmetric/antisymmetric)
        x_off = sim.system.vehicle.x_offset
        rails = sim.system.contact.rail_of_wheel
        self.paired = (b.n_sym is not None and bool(np.all(x_off[0::2] == x_off[1::2]))
                       and bool(np.all(rails[0::2] == 0)) and bool(np.all(rails[1::2] == 1)))
        if self.paired:
            perm, _ = lay.mirror()
            left = np.intersect1d(self.zone, lay.rail[0].ravel())
            row_dofs = left
            self.row_of = np.full(n, -1, dtype=np.int64)
            self.row_of[left] = np.arange(left.size)
            self.row_of[perm[left]] = np.arange(left.size)
        else:
            row_dofs = self.zone
            self.row_of = self.zone_of
        Pz = b.rows(row_dofs)
        self.Pr, self.Pi = np.ascontiguousarray(Pz.real), np.ascontiguousarray(Pz.imag)
        self.Rz = (np.ascontiguousarray(b.R[self.zone]) if b.R is not None
                   else np.zeros((1, 1)))
        split = (lambda z: (np.ascontiguousarray(z.real), np.ascontiguousarray(z.imag)))
        self.lam, self.mu = split(d.lam), split(d.mu)
        self.pred, self.pred_b = split(d.pred), split(d.pred_b)
        # state: eta of the static deflection, b of the static rail load, those loads
        cs = sim.contact_state
        F = cs.rail_load(n)
        dofs = np.flatnonzero(F)
        nw = sim.system.n_wheels
        self.prev_dof = np.zeros(8 * nw, dtype=np.int64)  # (6 a wheel are used)
        self.prev_val = np.zeros(8 * nw)
        self.prev_n = np.array([dofs.size], dtype=np.int64)
        self.prev_dof[:dofs.size], self.prev_val[:dofs.size] = dofs, F[dofs]
        self._set_state(b.to_modal(sim.u, sim.v))
        self._rows_cache: dict = {}
        self.k_mid = int(b.n_sym) if self.paired else self.er.size // 2
        key = (basis_key, sim.dt, bool(sc.integrator.contact_predictor), self.paired,
               self.k_mid, np.asarray(row_dofs).tobytes())
        if key not in _TABLES:
            # one BLAS thread: the tables are BLAS products, and OpenBLAS's blocking, so their
            # round-off, depends on its threads (1e-10 of a peak after a 7 m run, 1 against 2)
            with one_blas_thread():
                _TABLES[key] = self._block_tables(BLOCK_STEPS)
            while len(_TABLES) > 8:
                _TABLES.popitem(last=False)
        _TABLES.move_to_end(key)
        self.tables = _TABLES[key]
        R = 3 * nw if self.paired else 6 * nw
        self._markov = np.zeros((2, R, BLOCK_STEPS * R))  # the block kernel's, between calls
        self._markov_rows = np.full(R, -1, dtype=np.int64)

    def _block_tables(self, N: int):
        """Tables of the block kernel (``kernels/modal_block.py``) for blocks of up to N
        steps, or None where its Markov parameters over all wheel rows would not fit
        ``BLOCK_TABLE_BYTES`` (a long fixed track: the per-step kernel is used)."""
        rows = self.Pr.shape[0]
        if 2 * N * rows * rows * 8 > BLOCK_TABLE_BYTES:
            return None
        d = self.disc
        lam, mu, pred, pred_b = d.lam, d.mu, d.pred, d.pred_b
        pw = lam[None, :] ** np.arange(N + 1)[:, None]          # lam^l, l = 0..N
        w = mu[None, :] * (pw[:N] + np.vstack([np.zeros_like(lam), pw[:N - 1]]))  # w_l
        g = pred[None, :] * w
        g[0] = pred * mu + pred_b
        E = pred[None, :] * pw[:N]                                # pred lam^l
        P = self.Pr + 1j * self.Pi
        parts = []
        for k0, k1 in ((0, self.k_mid), (self.k_mid, lam.size)):
            Ep = E[:, k0:k1]
            Wp = w[:, k0:k1]
            Pp = P[:, k0:k1]
            H = np.stack([(Pp * g[ll, k0:k1]) @ Pp.T for ll in range(N)]).real
            parts.append((np.ascontiguousarray(np.hstack([Ep.real, Ep.imag])),
                          np.ascontiguousarray(np.hstack([Wp.real, Wp.imag])),
                          np.ascontiguousarray(H)))
        return (np.ascontiguousarray(pw.real), np.ascontiguousarray(pw.imag)), parts

    # ---- state
    def _set_state(self, eta: np.ndarray) -> None:
        self.er, self.ei = np.ascontiguousarray(eta.real), np.ascontiguousarray(eta.imag)
        bl = self.basis.input(*self.loads())
        self.br, self.bi = np.ascontiguousarray(bl.real), np.ascontiguousarray(bl.imag)

    @property
    def eta(self) -> np.ndarray:
        return self.er + 1j * self.ei

    @property
    def b_last(self) -> np.ndarray:
        return self.br + 1j * self.bi

    def loads(self) -> tuple[np.ndarray, np.ndarray]:
        k = int(self.prev_n[0])
        return self.prev_dof[:k].copy(), self.prev_val[:k].copy()

    def physical(self) -> tuple[np.ndarray, np.ndarray]:
        """Full (u, v) of the modal part (the residual is not state: it follows the loads)."""
        b = self.basis
        uv = b.physical(self.eta, np.stack([b.weight, b.weight * b.s], 1))
        return uv[:, 0], uv[:, 1]

    def before_shift(self) -> None:
        """A cut is on the physical state: make ``sim.u, sim.v`` that of the modal one."""
        self.sim.u, self.sim.v = self.physical()

    def after_shift(self, u: np.ndarray, v: np.ndarray, shift: int) -> None:
        """Project the cut-and-merged physical state back; the last loads move with it."""
        k = int(self.prev_n[0])
        self.prev_dof[:k] -= shift
        if (self.prev_dof[:k] < 0).any():
            raise RuntimeError("modal kernel: a wheel load left the window at a cut")
        self._set_state(self.basis.to_modal(u, v))
        self._rows_cache.clear()

    # ---- stepping
    name = "modal"
    samples = False

    def step(self, n: int) -> None:
        self.sim._step_chunks(n, self.run)

    def run(self, m: int, off, slot, rec) -> None:
        sim = self.sim
        kw = sim._k
        sysm = sim.system
        self._check_zone(m)
        head = (m, sim.step_index, self.er, self.ei, self.br, self.bi, self.Pr, self.Pi,
                self.row_of, self.paired)
        coeffs = (self.lam[0], self.lam[1], self.mu[0], self.mu[1], self.pred[0], self.pred[1],
                  self.pred_b[0], self.pred_b[1])
        # outputs with the state every few steps end a block each: the per-step kernel is
        # then faster (measured: same speed as blocks at an output every 2-4 steps)
        short = rec.with_state and rec.ctl[1] < PER_STEP_BELOW
        if self.tables is not None and self.use_blocks and not short:
            from .kernels.modal_block import run_steps_block as kernel
            (pw_r, pw_i), ((E0, W0, H0), (E1, W1, H1)) = self.tables
            head = head + (self.k_mid,) + coeffs + (pw_r, pw_i, E0, E1, W0, W1, H0, H1,
                                                    self._markov, self._markov_rows)
        else:
            from .kernels.modal import run_steps_modal as kernel
            head = head + (int(self.basis.n_sym or 0),) + coeffs
        kernel(*head, self.zone_of, self.Rz, self.basis.R is not None, self.prev_dof,
               self.prev_val, self.prev_n, sim.uv, sim.vv, sim.av, kw["veh_inv"], kw["veh_M"],
               kw["veh_C"], kw["gravity"], kw["G"], kw["s"], kw["circle_gap"], off, slot,
               kw["elem_u"], kw["rail_of_wheel"], kw["pow_h"], kw["x0"], kw["x_offset"],
               sysm.x_start(sim.j0), kw["h"], kw["V"], kw["dt"], kw["k_spring"], kw["nm"],
               kw["predict"], kw["centre"], sim.peak_force, sim.min_force, sim._last_force,
               sim._last_overlap, rec.ctl, rec.step, rec.out, rec.state)

    def _check_zone(self, m: int) -> None:
        sim, sysm = self.sim, self.sim.system
        n_el = sysm.elem_dofs.shape[1]
        for step in (sim.step_index + 1, sim.step_index + m):
            x = sysm.wheel_x(sim.scenario.speed * step * sim.dt) - sysm.x_start(sim.j0)
            e = np.clip(np.floor((x + sysm.contact.s[0]) / sysm.h).astype(np.int64), 0,
                        n_el - 2)
            for ee in (e, e + 1):  # the two elements the kernel reads (first_element)
                if (self.zone_of[sysm.elem_dofs[:, ee].ravel()] < 0).any():
                    raise RuntimeError("modal kernel: a wheel left the DOFs it was set up "
                                       "for (the fixed track ends?)")

    # ---- outputs
    def fill(self, dofs: np.ndarray, u: np.ndarray, v: np.ndarray, a: np.ndarray) -> None:
        """Write the track state at ``dofs`` into the full-length arrays u, v, a. With the
        mirror halves a DOF and its mirror image come from the same row of P (image =
        sign x (symmetric part - antisymmetric part)): half the rows for sensors on both
        rails."""
        b = self.basis
        hit = self._rows_cache.get(dofs.tobytes())
        if hit is None:  # [Re P | Im P] of those rows: Re(P x) in real products
            if b.n_sym is not None:
                perm, sign = self.mirror
                rows = np.unique(np.minimum(dofs, perm[dofs]))
                cuts = [0, b.n_sym, b.s.size]
            else:
                rows, cuts = dofs, [0, b.s.size]
            Pd = b.rows(rows)
            RI = [np.hstack([Pd[:, i:j].real, Pd[:, i:j].imag]) for i, j in zip(cuts, cuts[1:])]
            Rd = b.R[dofs] if b.R is not None else None
            hit = self._rows_cache[dofs.tobytes()] = (rows, cuts, RI, Rd)
        rows, cuts, RI, Rd = hit
        eta, bl = self.eta, self.b_last
        we = b.weight * eta
        vecs = np.stack([we, b.s * we, b.weight * b.s * (b.s * eta + bl)], 1)
        parts = [A @ np.vstack([vecs[i:j].real, -vecs[i:j].imag])
                 for A, i, j in zip(RI, cuts, cuts[1:])]
        if len(parts) == 2:
            perm, sign = self.mirror
            img = sign[rows, None] * (parts[0] - parts[1])
            u[perm[rows]], v[perm[rows]], a[perm[rows]] = img[:, 0], img[:, 1], img[:, 2]
            out = parts[0] + parts[1]   # written last: a DOF that is its own image
        else:
            out = parts[0]
        u[rows], v[rows], a[rows] = out[:, 0], out[:, 1], out[:, 2]
        if Rd is not None:
            ld, lv = self.loads()
            if ld.size:
                u[dofs] += Rd[:, np.searchsorted(b.zone, ld)] @ lv
