"""Convergence of the time step (docs/validation.md, "The time step").

``wayside_wheel_flat`` (one truck, crib circuits with their accelerometers) at a speed and
defect, dt = k x the paper's rule against a reference at half the paper's step. Every run
records every step; crib forces and accelerations are low-passed below 2 kHz (4th-order
zero-phase Butterworth) at each run's own rate, then compared at the times both have (every
2k-th reference sample). Printed, one JSON line a run: the four contact-force peaks' largest
difference (every step), the crib forces' peaks and their 2 kHz band's RMS difference
(relative to the reference's RMS), the same for the crib accelerations, all in %.

    python examples/time_step_study.py > study.jsonl
    python examples/time_step_study.py '[["flat50", {"speed_kmh": 100.0}]]'
"""

import json
import sys
import time

import numpy as np
from scipy.signal import butter, sosfiltfilt

from rail_dyn import Simulation, load_scenario
from rail_dyn.model.scenario import default_dt

GRID = ([["round", {"speed_kmh": v, "defects": []}] for v in (40.0, 100.0, 160.0, 250.0)]
        + [[f"flat{int(L * 1e3)}", {"speed_kmh": v, "defects.0.length_m": L}]
           for v in (40.0, 100.0, 160.0) for L in (0.05, 0.1)]
        + [["flat20", {"speed_kmh": 100.0, "defects.0.length_m": 0.02}],
           ["flat50", {"speed_kmh": 250.0, "defects.0.length_m": 0.05}]])
STEPS = (1, 2, 3, 4, 6, 8)


def run(sets: dict, dt: float):
    sc = load_scenario("wayside_wheel_flat", {**sets, "dt_s": dt, "output.sleepers": False})
    sim = Simulation(sc)
    n = int(round(sc.distance_m / sc.speed / sim.dt))
    t0 = time.process_time()
    blk = sim.record(n, 1, ("sensors",))
    return sim, blk, time.process_time() - t0


def band(x: np.ndarray, fs: float, fc: float = 2000.0) -> np.ndarray:
    return sosfiltfilt(butter(4, fc / (fs / 2), output="sos"), x, axis=0)


def rel(a: np.ndarray, b: np.ndarray) -> float:
    """Largest |a / b - 1| over the channels, %."""
    return float(np.max(np.abs(a / b - 1)) * 100)


def rms(a: np.ndarray, b: np.ndarray) -> float:
    """RMS of a - b relative to b's, %."""
    return float(np.sqrt(((a - b) ** 2).mean() / (b ** 2).mean()) * 100)


def study(name: str, sets: dict):
    v = sets["speed_kmh"]
    p = round(default_dt(v) * 1e9 / 2) * 2e-9    # the paper's step, an even number of ns
    limit = load_scenario("wayside_wheel_flat", sets)._step_limit_s()
    ref_sim, ref, ref_cpu = run(sets, p / 2)
    cribs = [k for k in ref if k.startswith("sensor.crib_") and k.endswith(".force")]
    accs = [k.replace(".force", ".acceleration") for k in cribs]
    F = np.stack([ref[k] for k in cribs], 1)
    Fb = band(F, 2 / p)
    Ab = band(np.stack([ref[k] for k in accs], 1), 2 / p)
    for k in STEPS:
        dt = p * k
        if dt > limit:   # beyond the contact's stability limit
            continue
        sim, blk, cpu = run(sets, dt)
        f = np.stack([blk[c] for c in cribs], 1)
        fb = band(f, 1 / dt)
        ab = band(np.stack([blk[c] for c in accs], 1), 1 / dt)
        n = min(len(fb), (len(Fb) - 1) // (2 * k) + 1)
        Fr, Ar = Fb[::2 * k][:n], Ab[::2 * k][:n]
        yield {"case": name, "speed_kmh": v, "k": k, "dt_us": round(dt * 1e6, 3),
               "cpu_s": round(cpu, 2), "ref_cpu_s": round(ref_cpu, 2),
               "contact_peak_pct": rel(sim.peak_force, ref_sim.peak_force),
               "crib_force_peak_pct": rel(f.max(0), F.max(0)),
               "crib_force_rms_pct": rms(fb[:n], Fr),
               "crib_acc_peak_pct": rel(np.abs(ab[:n]).max(0), np.abs(Ar).max(0)),
               "crib_acc_rms_pct": rms(ab[:n], Ar)}


if __name__ == "__main__":
    for name, sets in (json.loads(sys.argv[1]) if len(sys.argv) > 1 else GRID):
        for row in study(name, sets):
            print(json.dumps(row), flush=True)
