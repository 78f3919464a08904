"""The ways to step a :class:`~rail_dyn.stepping.simulation.Simulation`, one class each behind one
small interface (the kernels were set up and dispatched by ``Simulation`` itself).

A stepper advances the Simulation's state (track ``u, v, a``, vehicles ``uv, vv, av``, the
running peak and minimum forces) and owns whatever else its kernel needs:

* ``step(n)``: advance n steps;
* ``run(m, offsets, slot, recording)``: m steps from ``sim.step_index`` with no cut among
  them (the numba kernels; ``Simulation._step_chunks`` cuts the run into such chunks and
  supplies the surface geometry and the output recording);
* ``before_shift()`` before a cut: ``sim.u, sim.v`` then hold the physical track state;
  ``after_shift(u, v, shift)`` after it: the state has moved by ``shift`` DOFs;
* ``samples``: True where outputs are sampled step by step (``Simulation.sample``) rather
  than recorded by the kernel.

:class:`ReferenceStepper` is the NumPy/SciPy path (the one the others are checked against),
:class:`CompiledStepper` the same algorithm in numba, ``modal_stepper.ModalStepper`` the
track in modal coordinates. ``kernel_inputs`` are the arrays both numba kernels share.
"""

from __future__ import annotations

import numpy as np

from ..model.contact import _U_SLOTS, hermite_powers
from .integrators import NewmarkConstants

__all__ = ["ReferenceStepper", "CompiledStepper", "kernel_inputs", "make_stepper"]


def _union_csr(M, C) -> dict:
    """M and C on their union CSR pattern (values aligned entry by entry)."""
    import scipy.sparse as sp
    pattern = (abs(sp.csr_matrix(M)) + abs(sp.csr_matrix(C))).tocsr()
    pattern.sort_indices()
    rows = np.repeat(np.arange(pattern.shape[0]), np.diff(pattern.indptr))
    cols = pattern.indices
    mv = np.asarray(sp.csr_matrix(M)[rows, cols]).ravel()
    cv = np.asarray(sp.csr_matrix(C)[rows, cols]).ravel()
    return {"indptr": pattern.indptr.astype(np.int64), "indices": cols.astype(np.int64),
            "mvals": mv, "cvals": cv}


def kernel_inputs(sim, nm: NewmarkConstants) -> dict:
    """The arrays and constants the numba kernels take (vehicle, contact, geometry,
    Newmark), shared by the compiled and the modal kernel."""
    ti, sysm = sim._track_int, sim.system
    return dict(
        chol=np.ascontiguousarray(ti.chol.T), b=ti.bandwidth, **_union_csr(ti.M, ti.C),
        veh_inv=sim._veh_int.inv, veh_M=sim._veh_int.M, veh_C=sim._veh_int.C,
        gravity=sysm.vehicle.gravity, G=np.ascontiguousarray(sysm.vehicle.contact),
        s=sysm.contact.s, circle_gap=sysm.contact.circle_gap,
        elem_u=np.ascontiguousarray(sysm.elem_dofs[:, :, _U_SLOTS]),
        rail_of_wheel=sysm.contact.rail_of_wheel.astype(np.int64),
        pow_h=hermite_powers(sysm.h),
        x0=float(sim.scenario.vehicle_start_m), x_offset=sysm.vehicle.x_offset,
        h=float(sysm.h), V=float(sim.scenario.speed), dt=float(sim.dt),
        k_spring=np.ascontiguousarray(np.broadcast_to(sysm.contact.k_spring,
                                                      (sysm.n_wheels,)), dtype=float),
        nm=np.array([nm.a0, nm.a1, nm.a2, nm.a3, nm.a4, nm.a5, nm.a6, nm.a7]),
        predict=bool(sim.scenario.integrator.contact_predictor),
        centre=int(sysm.contact.centre))


class ReferenceStepper:
    """NumPy/SciPy, one step at a time: the banded Newmark solve of the track, the dense one
    of the vehicles, the contact evaluated by ``ContactModel`` (paper Fig. 7)."""

    name = "reference"
    samples = True

    def __init__(self, sim):
        self.sim = sim

    def step(self, n: int) -> None:
        sim = self.sim
        sysm = sim.system
        dt = sim.dt
        V = sim.scenario.speed
        n_dof = sysm.layout.n_dof
        G = sysm.vehicle.contact
        gravity = sysm.vehicle.gravity
        for _ in range(n):
            travel = V * (sim.step_index + 1) * dt
            while sysm.shift_due(travel, sim.j0):
                sim._cut_and_merge()
            if sim._predict:
                half = 0.5 * dt * dt
                u_p = sim.u + dt * sim.v + half * sim.a
                uv_p = sim.uv + dt * sim.vv + half * sim.av
            else:
                u_p, uv_p = sim.u, sim.uv
            cs = sysm.contact_at(travel, uv_p, u_p, sim.j0)
            sim._track_int.step(sim.u, sim.v, sim.a, cs.rail_load(n_dof))
            sim._veh_int.step(sim.uv, sim.vv, sim.av, gravity - G.T @ cs.force)
            sim.contact_state = cs
            sim.step_index += 1
            np.maximum(sim.peak_force, cs.force, out=sim.peak_force)
            np.minimum(sim.min_force, cs.force, out=sim.min_force)
        sim._check_finite()

    def before_shift(self) -> None:
        pass

    def after_shift(self, u, v, shift: int) -> None:
        pass


class CompiledStepper:
    """The reference algorithm as one numba loop over many steps (``kernels/compiled.py``):
    the banded Cholesky factor of the track's effective matrix, the contact by Horner on the
    two rail elements under each wheel."""

    name = "compiled"
    samples = False

    def __init__(self, sim):
        self.sim = sim

    def step(self, n: int) -> None:
        self.sim._step_chunks(n, self.run)

    def run(self, m: int, off, slot, rec) -> None:
        from .kernels.compiled import run_steps
        sim = self.sim
        kw = sim._k
        run_steps(m, sim.step_index, sim.u, sim.v, sim.a, sim.uv, sim.vv, sim.av,
                  kw["chol"], kw["indptr"], kw["indices"], kw["mvals"], kw["cvals"],
                  kw["b"], kw["veh_inv"], kw["veh_M"], kw["veh_C"], kw["gravity"], kw["G"],
                  kw["s"], kw["circle_gap"], off, slot, kw["elem_u"], kw["rail_of_wheel"],
                  kw["pow_h"], kw["x0"], kw["x_offset"], sim.system.x_start(sim.j0),
                  kw["h"], kw["V"], kw["dt"], kw["k_spring"], kw["nm"], kw["predict"],
                  kw["centre"], sim.peak_force, sim.min_force, sim._last_force,
                  sim._last_overlap, rec.ctl, rec.step, rec.out, rec.state, rec.dofs)

    def before_shift(self) -> None:
        pass

    def after_shift(self, u, v, shift: int) -> None:
        pass


def make_stepper(sim, kind: str):
    """The stepper of kernel ``kind`` ('reference', 'compiled', 'modal') for ``sim``."""
    if kind == "reference":
        return ReferenceStepper(sim)
    if kind == "compiled":
        return CompiledStepper(sim)
    from .modal_stepper import ModalStepper
    return ModalStepper(sim)
