"""Time stepping of the coupled system (paper section 3, Fig. 7) with cutting and merging.

Each step: (1) move the wheels, cutting the trailing unit and merging a new one at the leading
end after every sleeper spacing of travel (Fig. 4); (2) evaluate the contact explicitly, at the
Newmark-predicted positions of the step's end by default; (3) solve the track and the vehicle
separately with their own Newmark integrators. :class:`Simulation` exposes a step-wise interface
(``step``, ``sample``) for the ROS node, ``stream`` (a generator of samples: bounded memory) and
``run`` (collects a :class:`~rail_dyn.stepping.outputs.Result`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Iterator, Optional

import numpy as np

from ..model.contact import ContactState
from .blas_threads import one_blas_thread
from .integrators import BandedNewmark, DenseNewmark, NewmarkConstants
from .outputs import Result
from .recording import GROUPS, Recorder, Recording
from ..model.scenario import Scenario
from ..model.statics import StaticState, solve_static
from .steppers import kernel_inputs, make_stepper
from ..model.system import CoupledSystem

__all__ = ["Simulation", "AUTO_MODAL_MAX_DOF", "DIVERGED_FORCE_RATIO", "as_block"]

#: a contact force beyond this many static wheel loads is taken as a numerical blow-up: the
#: paper's flats reach 2-4 (Figs. 10-11), the largest wheel-flat impacts measured in service
#: about 5-6 (wayside-detector-notes: alarm levels 2-3x); 20 leaves room for any defect the
#: model represents and still stops a run hours before it reaches inf
DIVERGED_FORCE_RATIO = 20.0

#: 'auto' uses the modal kernel for endless windows up to this size (40 sleepers): its dense
#: O(n^3) set-up (1.3 s at 20 sleepers, ~10 s at 40 here) is then repaid within a few metres
AUTO_MODAL_MAX_DOF = 3500
#: half the spread of the static states whose differences give the rolling start's
#: velocities and accelerations (m): the static solve's residual (1e-6 of the load) is
#: ~1e-9 m, ~0.02 m/s^2 in V^2 d2u/ds2 at 100 km/h and this spread; the basin's shape varies
#: over a metre
ROLL_DS_M = 0.01


class Simulation:
    """A vehicle running over the track of ``scenario`` from static equilibrium.

    Attributes after construction: ``dt`` (s), ``step_index`` (int), ``t`` (s), ``travel`` (m),
    ``static`` (the initial :class:`~rail_dyn.model.statics.StaticState`).
    """

    def __init__(self, scenario: Scenario, trucks=None, roll_offset_m: float = 0.0):
        """``trucks``: the vehicles on the window (``system.TruckPlacement`` list; default the
        scenario's one truck); ``roll_offset_m``: travel rolled before the start (:
        a group of a train's trucks started near the site keeps its defects' phases)."""
        if scenario.train is not None and trucks is None:
            from ..model.errors import ScenarioError
            raise ScenarioError(f"train: got {scenario.train!r}; a Simulation steps one window "
                                f"of trucks: run a train's passage with `rail-dyn run` (or "
                                f"rail_dyn.stepping.passage.plan_passage, "
                                f"rail_dyn.service.train_service.TrainService)")
        self.scenario = sc = scenario
        self.system = sysm = CoupledSystem(scenario, trucks, roll_offset_m)
        self.dt = sc.dt
        nm = NewmarkConstants(self.dt, sc.integrator.newmark_beta, sc.integrator.newmark_gamma)
        self._track_int = BandedNewmark(sysm.track.M, sysm.track.C, sysm.track.K, nm)
        veh = sysm.vehicle
        self._veh_int = DenseNewmark(veh.M, veh.C, veh.K, nm)
        self.static: StaticState = solve_static(sysm)
        self.j0 = sysm.j0_start
        n = sysm.layout.n_dof
        self.u = self.static.u_track.copy()
        self.v = np.zeros(n)
        self.a = np.zeros(n)
        self.uv = self.static.u_vehicle.copy()
        self.vv = np.zeros(self.uv.size)
        self.av = np.zeros(self.uv.size)
        if sc.integrator.start_state == "rolling" or (sc.integrator.start_state == "auto"
                                                      and sc.train is not None):
            self._roll_start()
        ud = self._unit = sysm.layout.unit_dofs  # a unit's DOFs: one cut shifts by them
        self._merge_u = (self.static.u_track[-ud:].copy()
                         if sc.track.merge_state == "static" else np.zeros(ud))
        # quasi-static continuation of the end node b into the merged DOFs: K_nn x_n = -K_nb x_b
        K = sysm.track.K.tocsr()
        nd = n
        new = np.arange(nd - ud, nd)
        bnd = np.arange(nd - ud - 8, nd - ud)
        self._merge_bnd = bnd
        self._merge_T = -np.linalg.solve(K[new][:, new].toarray(), K[new][:, bnd].toarray())
        self.step_index = 0
        self.contact_state = sysm.contact_at(0.0, self.uv, self.u, self.j0)
        self.peak_force = self.contact_state.force.copy()
        self.min_force = self.contact_state.force.copy()
        self.cuts = 0
        self._predict = sc.integrator.contact_predictor
        self._sensor_cache: dict = {}
        self.kernel = sc.integrator.resolved_kernel()
        if sc.integrator.kernel == "auto" and self.kernel == "modal" and (
                sc.track.mode != "endless" or sysm.layout.n_dof > AUTO_MODAL_MAX_DOF):
            self.kernel = "compiled"  # the decomposition would cost more than it saves
        self._idle = Recording(1, 1)  # a kernel call that records nothing
        if self.kernel in ("compiled", "modal"):
            self._k = kernel_inputs(self, nm)
            self._last_force = np.zeros(sysm.n_wheels)
            self._last_overlap = np.zeros(sysm.n_wheels)
        self.stepper = make_stepper(self, self.kernel)

    def _roll_start(self) -> None:
        """The static state moving at V (``integrator.start_state`` 'rolling'): steady rolling
        over the track is the static state convected, u(t) = u_s(V t), so u' = V du_s/ds and
        u'' = V^2 d2u_s/ds2, taken by central differences of the static states
        ``ROLL_DS_M`` either side of the start."""
        ds, V = ROLL_DS_M, self.scenario.speed
        b = solve_static(self.system, -ds, guess=self.static)
        c = self.static
        f = solve_static(self.system, ds, guess=self.static)
        self.v = V * (f.u_track - b.u_track) / (2 * ds)
        self.a = V * V * (f.u_track - 2 * c.u_track + b.u_track) / ds ** 2
        self.vv = V * (f.u_vehicle - b.u_vehicle) / (2 * ds)
        self.av = V * V * (f.u_vehicle - 2 * c.u_vehicle + b.u_vehicle) / ds ** 2

    @property
    def _md(self):
        """The modal kernel's stepper (``modal_stepper.ModalStepper``)."""
        return self.stepper if self.kernel == "modal" else None

    # ------------------------------------------------------------------ state
    @property
    def t(self) -> float:
        return self.step_index * self.dt

    @property
    def travel(self) -> float:
        return self.scenario.speed * self.t

    def _cut_and_merge(self) -> None:
        """Fig. 4: drop the trailing unit, append a new one at the leading end."""
        self.stepper.before_shift()  # the modal kernel: on the physical state, then back
        ud = self._unit
        for x in (self.u, self.v, self.a):
            x[:-ud] = x[ud:]
        if self.scenario.track.merge_state == "extend":
            T, b = self._merge_T, self._merge_bnd
            for x in (self.u, self.v, self.a):
                x[-ud:] = T @ x[b]
        else:
            self.u[-ud:] = self._merge_u
            self.v[-ud:] = 0.0
            self.a[-ud:] = 0.0
        self.j0 += 1
        self.cuts += 1
        self._sensor_cache.clear()
        self.stepper.after_shift(self.u, self.v, ud)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` time steps (with the scenario's kernel: ``steppers.py``)."""
        self.stepper.step(n)

    def warm_up(self, every: int = 1, groups=GROUPS) -> None:
        """Compile the stepping kernels this simulation will call, on a throwaway copy of it
        (its state and results are untouched). numba compiles a kernel on its first call,
        ~30 s on a machine without its cache, <1 s from the cache: a live run calls this
        before its clock starts, so its samples do not stall after the first one."""
        if self.kernel == "reference":
            return
        import copy
        copy.deepcopy(self).record(2 * every, every, groups)

    def record(self, n: int, every: int = 1, groups=GROUPS) -> dict:
        """Advance ``n`` steps; return the outputs at steps ``step_index + every``, ``+ 2
        every``, ... (those within the n steps) as arrays with a leading sample axis: the
        keys and values of :meth:`sample`, the track outputs limited to ``groups`` (of
        'rail', 'sleepers', 'sensors'). The kernels record them as they step
        (``recording.py``); the reference kernel samples."""
        if n < 1 or every < 1:
            raise ValueError(f"n, every: got {n}, {every}; allowed: >= 1")
        if self.stepper.samples:
            return self._record_by_sampling(n, every, groups)
        recorder = getattr(self, "_recorder", None)
        if recorder is None or (recorder.every, recorder.groups) != (every, tuple(groups)):
            recorder = self._recorder = Recorder(self, every, groups)
        blocks = self._step_chunks(n, self.stepper.run, recorder)
        blocks = [b for b in blocks if b["t"].size]
        if not blocks:
            return {}
        if len(blocks) == 1:
            return blocks[0]
        return {k: np.concatenate([b[k] for b in blocks]) for k in blocks[0]}

    def _record_by_sampling(self, n: int, every: int, groups) -> dict:
        samples = []
        done = 0
        while done + every <= n:
            self.step(every)
            done += every
            samples.append(self.sample())
        if done < n:
            self.step(n - done)
        if not samples:
            return {}
        keep = _group_filter(self.scenario, groups)
        return {k: np.array([s[k] for s in samples]) for k in samples[0] if keep(k)}

    # ---------------------------------------------------------------- outputs
    def _output_dofs(self) -> np.ndarray:
        """Track DOFs that :meth:`sample` reads (modal kernel: only these are reconstructed)."""
        key = ("dofs", self.j0)
        hit = self._sensor_cache.get(key)
        if hit is not None:
            return hit
        sysm = self.system
        parts = [np.zeros(0, dtype=np.int64)]  # (the wheels' DOFs are filled apart)
        if self.scenario.output.sleepers:
            parts += [sysm.seat_w_dofs.ravel(), sysm.sleeper_w.ravel(),
                      np.unique(sysm.pad_K.tocoo().col), np.unique(sysm.pad_C.tocoo().col)]
        for s in self.scenario.sensors:
            if s.kind == "sleeper" and 0 <= s.sleeper_index - self.j0 < sysm.n_units:
                k = s.sleeper_index - self.j0
                pk, pc = self._pad_rows(k)
                parts += [sysm.seat_w_dofs[k], pk.indices, pc.indices]
            rail = 0 if s.rail == "left" else 1
            if s.kind == "rail":
                p = sysm.rail_point(s.chainage_m, rail, self.j0)
                parts += [] if p is None else [p[0]]
            elif s.kind == "crib":
                op = sysm.crib_operator(s.sleeper_index, rail, self.j0)
                pt = sysm.rail_point((s.sleeper_index + 0.5) * sysm.spacing, rail, self.j0)
                parts += [] if op is None else [np.flatnonzero(np.any(np.stack(op), 0))]
                parts += [] if pt is None else [pt[0]]
        dofs = np.unique(np.concatenate(parts).astype(np.int64))
        self._sensor_cache[key] = dofs
        return dofs

    def _pad_rows(self, k: int):
        """The rows of the pad force operators (pad_K, pad_C) of window unit k (its two rail
        seats), cached: a sleeper sensor reads only those."""
        key = ("pad", k)
        hit = self._sensor_cache.get(key)
        if hit is None:
            sysm = self.system
            hit = self._sensor_cache[key] = (sysm.pad_K[2 * k:2 * k + 2].tocsr(),
                                             sysm.pad_C[2 * k:2 * k + 2].tocsr())
        return hit

    # ------------------------------------------------------------- stepping
    def _geometry(self, first_step: int, m: int):
        """(offsets (k, n, ns), slot (w,), k): wheel gap + rail depth at every sub-spring for
        the first k <= m steps of the chunk, for the n wheels near a defect (wheel w's are
        offsets[:, slot[w]]; slot -1: the round-wheel gap on a smooth rail). The chunk is cut
        where a defect comes near or leaves, so that steps with round wheels on smooth rails
        are not paid for at the rate of those near a defect."""
        sysm = self.system
        con = sysm.contact
        nw = sysm.n_wheels
        from .kernels.wheel_gap import compiled_wheel_gap  # (numba: the kernels' geometry)
        wheels = [i for i in range(nw) if not con.wheels[i].empty]
        rails = [i for i in range(nw) if not con.rails[con.rail_of_wheel[i]].empty]
        slot = np.full(nw, -1, dtype=np.int64)
        empty = np.zeros((1, 1, con.s.size))
        if not wheels and not rails:
            return empty, slot, m
        R = con.R
        steps = first_step + np.arange(m)
        travel = self.scenario.speed * steps * self.dt
        th = sysm.rolled(travel)
        half = con.s[-1] / R
        near = {}
        for i in wheels:
            near[("w", i)] = con.wheels[i].near(th, half)
        for i in rails:
            xw = self.scenario.vehicle_start_m + travel + sysm.vehicle.x_offset[i]
            lo, hi = xw + con.s[0], xw + con.s[-1]
            hit = np.zeros(m, dtype=bool)
            for d in con.rails[con.rail_of_wheel[i]].defects:
                a, b = d.extent()
                hit |= (hi >= a) & (lo <= b)
            near[("r", i)] = hit
        any_near = np.any(np.stack(list(near.values())), 0)
        change = np.flatnonzero(any_near != any_near[0])
        k = int(change[0]) if change.size else m
        if not any_near[0]:
            return empty, slot, k
        touched = sorted({i for (_, i), hit in near.items() if hit[:k].any()})
        slot[touched] = np.arange(len(touched))
        off = np.broadcast_to(con.circle_gap, (k, len(touched), con.s.size)).copy()
        for i in wheels:
            sel = near[("w", i)][:k]
            if sel.any():
                off[sel, slot[i]] = compiled_wheel_gap(con, i, th[:k][sel])
        for i in rails:
            rail = con.rails[con.rail_of_wheel[i]]
            xw = self.scenario.vehicle_start_m + travel[:k] + sysm.vehicle.x_offset[i]
            sel = np.flatnonzero(near[("r", i)][:k])
            if sel.size:
                off[sel, slot[i]] += rail.depth(xw[sel, None] + con.s[None, :])
        return off, slot, k

    def _steps_to_next_cut(self, limit: int) -> int:
        sysm = self.system
        V, dt = self.scenario.speed, self.dt
        if self.scenario.track.mode != "endless":
            return limit
        c_th = (self.j0 + sysm.n_units / 2) * sysm.spacing  # Fig. 4
        travel_th = c_th - self.scenario.vehicle_start_m + sysm.half_wheelbase
        first_cut = int(np.ceil(travel_th / (V * dt))) - 1
        while first_cut > self.step_index and sysm.shift_due(V * first_cut * dt, self.j0):
            first_cut -= 1
        while not sysm.shift_due(V * (first_cut + 1) * dt, self.j0):
            first_cut += 1
        return max(1, min(limit, first_cut - self.step_index))

    def _step_chunks(self, n: int, run_chunk, recorder: Optional[Recorder] = None) -> list:
        """Steps in chunks between cuts; ``run_chunk(m, offsets, slot, recording)`` steps m
        times. With a ``recorder``, its output steps are recorded; returns a block of sample
        arrays a chunk (``Recorder.flush``). BLAS runs on one thread meanwhile
        (``blas_threads.py``: its threads only slow the kernels' small products)."""
        with one_blas_thread():
            return self._step_chunks_blas1(n, run_chunk, recorder)

    def _step_chunks_blas1(self, n: int, run_chunk, recorder: Optional[Recorder]) -> list:
        sysm = self.system
        V, dt = self.scenario.speed, self.dt
        blocks = []
        next_step = self.step_index + (recorder.every if recorder else 0)
        while n > 0:
            while sysm.shift_due(V * (self.step_index + 1) * dt, self.j0):
                self._cut_and_merge()
            m = min(n, 2000)
            if recorder is not None:
                m = recorder.limit(m, next_step)
            m = self._steps_to_next_cut(m)
            off, slot, m = self._geometry(self.step_index + 1, m)
            if recorder is not None:
                recorder.prepare(m, next_step)
                run_chunk(m, off, slot, recorder.rec)
                next_step = int(recorder.rec.ctl[0])
            else:
                run_chunk(m, off, slot, self._idle)
            self.step_index += m
            n -= m
            self._check_finite()
            if recorder is not None:
                blocks.append(recorder.flush())
        # a contact state for sample(): the force and overlap of the last step as the kernel
        # computed them, and the element under each wheel centre (all sample() needs)
        con = sysm.contact
        loc = (sysm.wheel_x(self.travel) - sysm.x_start(self.j0)) / sysm.h
        e = np.clip(np.floor(loc).astype(np.int64), 0, sysm.elem_dofs.shape[1] - 1)
        nw = sysm.n_wheels
        element = np.zeros((nw, con.s.size), dtype=np.int64)
        xi = np.zeros((nw, con.s.size))
        element[:, con.centre] = e
        xi[:, con.centre] = 2.0 * (loc - e) - 1.0
        self.contact_state = ContactState(
            force=self._last_force.copy(), overlap_centre=self._last_overlap.copy(),
            spring_force=np.zeros((nw, con.s.size)), element=element, xi=xi,
            u_dofs=np.zeros((nw, 2, 4), dtype=np.int64), moments=np.zeros((nw, 2, 4)),
            pow_h=self._k["pow_h"], elem_dofs=sysm.elem_dofs)
        return blocks

    def _check_finite(self) -> None:
        """Stop a run that has blown up (after each kernel call: cheap, 30 numbers), before
        its outputs reach a caller, a bag or a topic."""
        bound = DIVERGED_FORCE_RATIO * self.system.static_load
        peak = float(np.max(self.peak_force))
        if np.isfinite(self.uv).all() and np.isfinite(self.vv).all() and peak <= bound:
            return
        from ..model.errors import SimulationDiverged
        what = (f"contact force {peak / 1e3:.4g} kN, over {DIVERGED_FORCE_RATIO:g} static "
                f"wheel loads ({bound / 1e3:.4g} kN)" if np.isfinite(peak)
                else "a non-finite vehicle state")
        sc = self.scenario
        raise SimulationDiverged(
            f"the run diverged by step {self.step_index} (t = {self.t:.6f} s, travel "
            f"{self.travel:.4f} m): {what}. Likely cause: dt_s = {sc.dt:.3g} s too large for "
            f"the speed ({sc.speed_kmh:g} km/h: {sc.speed * sc.dt * 1e3:.3g} mm a step) or a "
            f"defect beyond what the contact window follows; try a smaller dt_s or defect")

    # ---------------------------------------------------------------- outputs
    def _rail_interp(self, x_list, rails):
        key = ("rail", tuple(x_list), tuple(rails), self.j0)
        hit = self._sensor_cache.get(key)
        if hit is None:
            hit = [self.system.rail_point(x, r, self.j0) for x, r in zip(x_list, rails)]
            self._sensor_cache[key] = hit
        return hit

    def sample(self) -> dict:
        """Outputs at the current time as a dict of scalars and arrays (SI units)."""
        sysm = self.system
        cs = self.contact_state
        dofs, al = cs.centre_view(sysm.contact.centre)
        if self.kernel == "modal":  # the track state where the outputs read it
            self._md.fill(self._output_dofs(), self.u, self.v, self.a)
            self._md.fill(np.unique(dofs), self.u, self.v, self.a)
        out = {
            "step": self.step_index,
            "t": self.t,
            "travel": self.travel,
            "contact_force": cs.force.copy(),
            "contact_overlap": cs.overlap_centre.copy(),
            "wheel_displacement": sysm.vehicle.contact @ self.uv,
            "rail_displacement": np.einsum("wk,wk->w", al, self.u[dofs]),
            "rail_velocity": np.einsum("wk,wk->w", al, self.v[dofs]),
            "rail_acceleration": np.einsum("wk,wk->w", al, self.a[dofs]),
            "vehicle_displacement": self.uv.copy(),
            "vehicle_velocity": self.vv.copy(),
            "vehicle_acceleration": self.av.copy(),
        }
        n_u = sysm.n_units
        sleeper_sensors = [s for s in self.scenario.sensors if s.kind == "sleeper"]
        if self.scenario.output.sleepers:
            pad = (sysm.pad_K @ self.u + sysm.pad_C @ self.v).reshape(n_u, 2)

            seat = sysm.seat_w_dofs
            out["sleeper_index"] = np.arange(self.j0, self.j0 + n_u)
            out["sleeper_displacement"] = self.u[seat]
            out["sleeper_velocity"] = self.v[seat]
            out["sleeper_centre_displacement"] = self.u[sysm.sleeper_w[:, 3]]
            out["pad_force"] = pad
            out["ballast_force"] = (self.u[sysm.sleeper_w] @ sysm.ballast_k
                                    + self.v[sysm.sleeper_w] @ sysm.ballast_c)
        rails = [s for s in self.scenario.sensors if s.kind == "rail"]
        if rails:
            pts = self._rail_interp([s.chainage_m for s in rails],
                                    [0 if s.rail == "left" else 1 for s in rails])
            for s, p in zip(rails, pts):
                if p is None:
                    out[f"sensor.{s.name}.displacement"] = math.nan
                    out[f"sensor.{s.name}.acceleration"] = math.nan
                else:
                    out[f"sensor.{s.name}.displacement"] = float(p[1] @ self.u[p[0]])
                    out[f"sensor.{s.name}.acceleration"] = float(p[1] @ self.a[p[0]])
        for s in self.scenario.sensors:
            if s.kind != "crib":
                continue
            key = ("crib", s.name, self.j0)
            hit = self._sensor_cache.get(key)
            if hit is None:
                rail = 0 if s.rail == "left" else 1
                x_c = (s.sleeper_index + 0.5) * sysm.spacing
                hit = (sysm.crib_operator(s.sleeper_index, rail, self.j0),
                       sysm.rail_point(x_c, rail, self.j0))
                self._sensor_cache[key] = hit
            op, pt = hit
            if op is None or pt is None:
                out[f"sensor.{s.name}.force"] = out[f"sensor.{s.name}.acceleration"] = math.nan
            else:  # load between the gauges; rail acceleration at the crib centre
                out[f"sensor.{s.name}.force"] = float(op[0] @ self.u + op[1] @ self.v
                                                      + op[2] @ self.a)
                out[f"sensor.{s.name}.acceleration"] = float(pt[1] @ self.a[pt[0]])
        for s in sleeper_sensors:
            k = s.sleeper_index - self.j0
            if 0 <= k < n_u:
                seat = sysm.seat_w_dofs[k]
                pk, pc = self._pad_rows(k)
                disp, vel, force = self.u[seat], self.v[seat], pk @ self.u + pc @ self.v
            else:
                disp = vel = force = np.full(2, math.nan)
            out[f"sensor.{s.name}.displacement"] = np.asarray(disp, float).copy()
            out[f"sensor.{s.name}.velocity"] = np.asarray(vel, float).copy()
            out[f"sensor.{s.name}.force"] = np.asarray(force, float)
        return out

    # ------------------------------------------------------------------- runs
    def _steps_for(self, distance: Optional[float], duration: Optional[float]) -> int:
        if distance is not None and duration is not None:
            raise ValueError("give distance or duration, not both")
        if duration is None:
            distance = self.scenario.distance_m if distance is None else distance
            duration = distance / self.scenario.speed
        if not duration > 0:
            raise ValueError(f"duration: got {duration}; allowed: > 0")
        return int(round(duration / self.dt))

    def output_every(self) -> int:
        rate = self.scenario.output.rate_hz
        return 1 if rate is None else max(1, int(round(1.0 / (rate * self.dt))))

    def _pieces(self, n: int, every: int, piece_samples: int) -> Iterator[dict]:
        """Blocks of sample arrays over the next n steps: every ``every`` steps, the last at
        step n, about ``piece_samples`` samples a block (recorded by the kernels)."""
        done = 0
        while done < n:
            k = min(n - done, every * piece_samples)
            if k >= every:
                k -= k % every
                block = self.record(k, every)
            else:  # the end of the run between two output steps
                self.step(k)
                block = as_block(self.sample())
            done += k
            yield block

    def stream(self, distance: Optional[float] = None, duration: Optional[float] = None,
               every: Optional[int] = None) -> Iterator[dict]:
        """Yield a sample (a :meth:`sample` dict) every ``every`` steps (default: the
        scenario's output rate), starting with the initial state, the last at the end; stops
        after ``distance`` m (default: the scenario's) or ``duration`` s of further travel.
        Bounded memory: the kernels record a few hundred samples at a time."""
        n = self._steps_for(distance, duration)
        every = every or self.output_every()
        yield self.sample()
        for block in self._pieces(n, every, 256):
            keys = list(block)
            for i in range(block["t"].size):
                yield {k: block[k][i] for k in keys}

    def run(self, distance: Optional[float] = None, duration: Optional[float] = None,
            every: Optional[int] = None,
            progress: Optional[Callable[[float], None]] = None,
            store: Optional[str | Path] = None) -> Result:
        """Run and collect every output sample into a :class:`Result`; ``progress(fraction)``
        is called about 100 times. With ``store`` (a directory) the outputs go to ``.npy``
        files there as they come and the Result holds read-only memory maps of them: memory
        stays at one block whatever the travel (``rail-dyn simulate``)."""
        n = self._steps_for(distance, duration)
        every = every or self.output_every()
        total = 1 + n // every + (1 if n % every else 0)  # the start, each interval, the end
        first = as_block(self.sample())
        if store is not None:
            from .npy_store import NpyStore
            sink = NpyStore(store, first, total)
        else:  # the arrays at their final size, filled block by block (no second copy)
            data = {k: np.empty((total,) + v.shape[1:], dtype=v.dtype) for k, v in first.items()}
            for k, v in first.items():
                data[k][0] = v[0]
        got = 1
        for block in self._pieces(n, every, max(256, min(4096, total // 100))):
            S = block["t"].size
            if store is not None:
                sink.append(block)
            else:
                for k in data:
                    data[k][got:got + S] = block[k]
            got += S
            if progress is not None and got < total:
                progress(got / total)
        if got != total:
            raise RuntimeError(f"run: {got} samples recorded, {total} expected")
        if store is not None:
            data = sink.arrays()
        if progress is not None:
            progress(1.0)
        return Result.from_arrays(data, self, peak=self.peak_force.copy(),
                                  minimum=self.min_force.copy())

    def __repr__(self) -> str:
        sc = self.scenario
        return (f"Simulation({sc.name!r}, V={sc.speed_kmh:g} km/h, dt={self.dt:.3e} s, "
                f"{self.system.layout.n_dof} track DOFs, step {self.step_index})")


def _group_filter(scenario, groups) -> Callable[[str], bool]:
    """Which keys of ``Simulation.sample`` the output ``groups`` keep (the contact and vehicle
    outputs always)."""
    rail = {"rail_displacement", "rail_velocity", "rail_acceleration"}
    sleepers = {"sleeper_index", "sleeper_displacement", "sleeper_velocity", "pad_force",
                "sleeper_centre_displacement", "ballast_force"}

    def keep(k: str) -> bool:
        if k in rail:
            return "rail" in groups
        if k in sleepers:
            return "sleepers" in groups
        if k.startswith("sensor."):
            return "sensors" in groups
        return True
    return keep


def as_block(sample: dict) -> dict:
    """A :meth:`Simulation.sample` dict as a block of one sample."""
    return {k: np.asarray(v)[None] for k, v in sample.items()}
