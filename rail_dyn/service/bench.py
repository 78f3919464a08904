"""Stepping benchmark (``rail-dyn bench``): steps/s, us/step, real-time factor and peak memory
of the stepping paths, same process, same machine. A measurement, never a test assertion.

Paths: the reference (NumPy/SciPy, banded Cholesky per step) and, where numba imports, the
compiled kernel (the same algorithm), the modal kernel with all modes (the same step in modal
coordinates: the default) and truncated at 10 kHz; each case reports all, their ratio to the
reference and the set-up time (matrices, static equilibrium, modal decomposition).
"""

from __future__ import annotations

import platform
import resource
import time
import tracemalloc
from typing import Callable

from dataclasses import replace

from ..stepping.kernels import have_numba
from ..model.scenario import load_scenario
from ..stepping.simulation import Simulation

__all__ = ["CASES", "PATHS", "run_bench", "markdown"]

#: (label, window sleepers, speed km/h, with the 50 mm flat)
CASES = [("paper 54 km/h smooth", 20, 54.0, False), ("paper 54 km/h flat", 20, 54.0, True),
         ("paper 160 km/h smooth", 20, 160.0, False), ("paper 160 km/h flat", 20, 160.0, True),
         ("window 40, 160 km/h", 40, 160.0, False), ("window 80, 160 km/h", 80, 160.0, False),
         ("window 160, 160 km/h", 160, 160.0, False)]


def _with_kernel(kernel: str, **options) -> Callable:
    def make(sc):
        return Simulation(replace(sc, integrator=replace(sc.integrator, kernel=kernel,
                                                         **options)))
    return make


#: path name -> factory(scenario) returning an object with .step(n) and .dt
PATHS: dict[str, Callable] = {"reference": _with_kernel("reference")}
if have_numba():
    PATHS["compiled"] = _with_kernel("compiled")
    PATHS["modal"] = _with_kernel("modal")
    PATHS["modal 10 kHz"] = _with_kernel("modal", modal_cutoff_hz=10_000.0)

#: largest window a path is benchmarked on: the all-modes decomposition is dense, O(n^3)
#: (about 1 min at 80 sleepers here, several at 160)
MAX_WINDOW = {"modal": 80}


def _scenario(window: int, speed: float, flat: bool):
    ov = {"speed_kmh": speed, "track.window_sleepers": window, "output.sleepers": False,
          "distance_m": 5.0}
    if flat:  # the flat strikes once in the timed steps (after the warm-up, within 20000)
        return load_scenario("paper_wheel_flat", dict(ov, **{"defects.0.first_contact_m": 0.5}))
    return load_scenario("paper_steady_state", ov)


def run_bench(steps: int = 20_000, warmup: int = 200, cases=CASES, say=print) -> list[dict]:
    rows = []
    for label, window, speed, flat in cases:
        row = {"case": label, "window": window, "speed_kmh": speed, "flat": flat}
        for name, factory in PATHS.items():
            if window > MAX_WINDOW.get(name, window):
                continue
            sc = _scenario(window, speed, flat)
            t0 = time.perf_counter()
            sim = factory(sc)
            setup = time.perf_counter() - t0
            sim.step(warmup)
            t0 = time.perf_counter()
            sim.step(steps)
            wall = time.perf_counter() - t0
            # memory in a separate, short traced pass (tracing slows stepping several times),
            # decomposition included (not taken from the in-process cache)
            from ..stepping.modal_stepper import _BASES
            _BASES.clear()
            tracemalloc.start()
            traced = factory(sc)
            traced.step(min(steps, 200))
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            row[name] = {"steps_per_s": steps / wall, "us_per_step": wall / steps * 1e6,
                         "rtf": steps * sim.dt / wall, "peak_mib": peak / 2**20,
                         "setup_s": setup}
        done = [n for n in PATHS if n in row]
        for name in done:
            row[name]["ratio"] = row[name]["steps_per_s"] / row["reference"]["steps_per_s"]
            v = row[name]
            say(f"  {label:24s} {name:13s} {v['steps_per_s']:9,.0f} steps/s "
                f"{v['us_per_step']:8.1f} us  RTF {v['rtf']:.4f}  x{v['ratio']:.2f}  "
                f"set-up {v['setup_s']:.1f} s")
        rows.append(row)
    return rows


_INTRO = """# Stepping performance

Made by `rail-dyn bench --steps {steps} --markdown docs/performance.md`: stepping only (no
output sampling), one process pinned to one CPU with single-threaded BLAS (the machine line
says so). {steps} steps are about one wheel revolution at the paper's steps (0.15 mm a step at
both speeds), so in the flat cases the flat strikes once in the timed steps, as it does once a
revolution in a long run.

Paths, same process: **reference** (NumPy/SciPy: one banded Cholesky solve a step),
**compiled** (the same algorithm in one numba loop), **modal** (the default where numba
imports: the track window in complex modal coordinates with all modes kept, i.e. the same
Newmark step in other coordinates, stepped in blocks of up to 32 steps whose work over the
modes is two matrix products; `rail_dyn/stepping/modal_track.py`,
`rail_dyn/stepping/kernels/modal_block.py`) and **modal 10 kHz** (modes above 10 kHz replaced
by their static response, `integrator.modal_cutoff_hz: 10000`). The modal set-up (a dense
eigendecomposition of each mirror half of the window, O(n^3)) is in the set-up column; 'auto'
therefore uses it for endless windows up to 40 sleepers. The all-modes path is not run above
80 sleepers (set-up of minutes). The machine is shared and noisy: compare numbers of one run only.

"""


def markdown(rows: list[dict], steps: int, pinned: str = "not pinned") -> str:
    cpu = platform.processor() or platform.machine()
    lines = [_INTRO.format(steps=steps).rstrip("\n"), "",
             f"Machine: {platform.node()} ({cpu}), Python {platform.python_version()}, "
             f"{steps} timed steps a case after a warm-up, one process ({pinned}), "
             f"max RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB.",
             "", "| case | path | steps/s | us/step | real-time factor | ratio to reference "
             "| set-up (s) | peak traced memory (MiB, build + 200 steps) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        for n in (n for n in PATHS if n in r):
            v = r[n]
            lines.append(f"| {r['case']} | {n} | {v['steps_per_s']:,.0f} | "
                         f"{v['us_per_step']:.1f} | {v['rtf']:.4f} | {v['ratio']:.2f} | "
                         f"{v['setup_s']:.1f} | {v['peak_mib']:.1f} |")
    return "\n".join(lines) + "\n"
