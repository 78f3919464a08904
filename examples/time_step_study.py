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
    python examples/time_step_study.py --defects > defects.jsonl   # shelling, out of round, joint
    python examples/time_step_study.py --train > train.jsonl       # a 2-car train by groups
    python examples/time_step_study.py --train 10000   # the stepped runs' modes below 10 kHz

A case whose sets hold ``train`` runs ``unit_train_100``'s site with that train (the train's
groups of trucks, stepping/passage.py): its wheels' true peaks (every step) and the site's
crib forces, sampled every 6 paper steps, take the place of the truck's.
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
SHELL = {"type": "wheel_shelling", "wheel": "w1_left", "length_m": 0.03, "depth_m": 0.5e-3,
         "first_contact_m": 1.2}
OOR = {"type": "out_of_round", "wheel": "w1_left", "orders": [1, 3, 20],
       "amplitudes_m": [0.5e-3, 0.2e-3, 0.05e-3], "phases_deg": [0.0, 40.0, 90.0]}
JOINT = {"type": "rail_joint", "rail": "left", "position_m": 2.1, "gap_m": 0.01,
         "dip_depth_m": 1e-3, "dip_length_m": 0.5}
DEFECT_GRID = [[name, {"speed_kmh": v, "defects": [d]}]
               for name, d in (("shelling30", SHELL), ("oor_1_3_20", OOR), ("joint", JOINT))
               for v in (40.0, 100.0, 160.0)]
#: two loaded 286k cars, an 80 mm flat on the leading car's third axle (in the coupled group)
TRAIN = {"name": "study_2", "cars": [{"type": "coal_286k", "load": "loaded", "repeat": 2}],
         "defects": [{"car": 1, "axle": 3, "side": "left", "type": "wheel_flat",
                      "length_m": 0.08, "first_contact_m": 1.0}]}
TRAIN_GRID = [["train2_flat80", {"speed_kmh": v, "train": TRAIN}] for v in (60.0, 100.0)]
STEPS = (1, 2, 3, 4, 6, 8)
TRAIN_STEPS = (1, 2, 3)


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


def run_train(sets: dict, dt: float, every: int):
    """The train's passage at step dt, the site sampled every ``every`` steps: (wheel true
    peaks, crib forces (samples, cribs), sample times, CPU s)."""
    from rail_dyn.model.passage_plan import train_distance_m
    from rail_dyn.stepping.passage import plan_passage
    sc = load_scenario("unit_train_100", {**sets, "dt_s": dt})
    train = sc.load_train()
    sc = load_scenario("unit_train_100", {**sets, "dt_s": dt,
                                          "distance_m": train_distance_m(sc, train) + 0.1})
    cribs = [s.name for s in sc.sensors if s.kind == "crib"]
    keys = {f"sensor.{c}.force" for c in cribs}
    t0 = time.process_time()
    peaks, F, t = {}, [], []
    for kind, item in plan_passage(sc, train, every).stream(keys=keys):
        if kind == "group":
            peaks.update({w.key: w.peak_n for w in item[1]})
            continue
        F.append(np.stack([item[f"sensor.{c}.force"] for c in cribs], 1))
        t.append(item["step"] * dt)
    keys = sorted(peaks)
    return (np.array([peaks[k] for k in keys]), np.concatenate(F), np.concatenate(t),
            time.process_time() - t0)


def study_train(name: str, sets: dict, run_cut: dict):
    v = sets["speed_kmh"]
    p = round(default_dt(v) * 1e9 / 2) * 2e-9
    fs = 1 / (6 * p)   # every 6 paper steps: a common sample grid of all the steps
    P, F, T, ref_cpu = run_train(sets, p / 2, 12)
    Fb = band(F, fs)
    for k in TRAIN_STEPS:
        peaks, f, t, cpu = run_train({**sets, **run_cut}, p * k, 6 // k)
        # the two runs' samples at the same times (ns: the grids are whole steps apart)
        common, ia, ib = np.intersect1d(np.round(t * 1e9), np.round(T * 1e9),
                                        return_indices=True)
        fb = band(f, fs)
        yield {"case": name, "speed_kmh": v, "k": k, "dt_us": round(p * k * 1e6, 3),
               "cpu_s": round(cpu, 2), "ref_cpu_s": round(ref_cpu, 2),
               "samples": int(common.size),
               "contact_peak_pct": rel(peaks, P),
               "crib_force_peak_pct": rel(f[ia].max(0), F[ib].max(0)),
               "crib_force_rms_pct": rms(fb[ia], Fb[ib])}


def study(name: str, sets: dict):
    """Rows of one case. ``sets["cutoff_hz"]``: the stepped runs (not the reference) keep
    only the track's modes below it (``integrator.modal_cutoff_hz``)."""
    sets = dict(sets)
    cut = sets.pop("cutoff_hz", None)
    for row in _study(name, sets, cut):
        yield {**row, "cutoff_hz": cut}


def _study(name: str, sets: dict, cut):
    run_cut = {} if cut is None else {"integrator.modal_cutoff_hz": cut}
    if "train" in sets:
        yield from study_train(name, sets, run_cut)
        return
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
        sim, blk, cpu = run({**sets, **run_cut}, dt)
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
    arg = sys.argv[1] if len(sys.argv) > 1 else None
    grid = {None: GRID, "--defects": DEFECT_GRID, "--train": TRAIN_GRID}.get(arg)
    cut = float(sys.argv[2]) if len(sys.argv) > 2 else None   # e.g. --train 10000
    for name, sets in (json.loads(arg) if grid is None else grid):
        sets = sets if cut is None else {**sets, "cutoff_hz": cut}
        for row in study(name, sets):
            print(json.dumps(row), flush=True)
