"""End-to-end benchmark (``rail-dyn bench --end-to-end``): the paths users run, each against
stepping-only (``Simulation.step``, no outputs) of the same scenario measured just before it in
the same process, CPU time. A measurement, never a test assertion.

Paths: ``Simulation.run()`` with every output at every step (its default) and at 10 kHz, the
service to a bag (``rail-dyn run --out``), to Cyclone DDS (``--transport dds``) and to the rclpy
node's publishers. Outer layer: drives the service and the sinks of ``msg_adapters``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

from ..model.scenario import load_scenario
from ..stepping.simulation import Simulation

__all__ = ["E2E_CASES", "run_end_to_end", "markdown_end_to_end"]


def _cpu(f) -> float:
    t0 = time.process_time()
    f()
    return time.process_time() - t0


def _service_sinks(kind: str, out_dir, topics):
    """Sinks of one end-to-end path: 'bag' (rail-dyn run --out), 'dds' (--transport dds,
    Cyclone DDS), 'rclpy' (the simulator node's publishers); None where not installed."""
    from msg_adapters.bag import BagWriter
    if kind == "bag":
        return [BagWriter(Path(out_dir) / "bag")], lambda: None
    if kind == "dds":
        try:
            from msg_adapters.dds import DdsSink
        except ImportError:
            return None
        return [DdsSink(namespace="/rail_dyn_bench", match_wait_s=0.0)], lambda: None
    if kind == "rclpy":
        try:
            import rclpy
            from ..ros.simulator_node import RclpySink
        except ImportError:
            return None
        rclpy.init()
        node = rclpy.create_node("rail_dyn_bench", namespace="/rail_dyn_bench")
        return [RclpySink(node, topics)], lambda: (node.destroy_node(), rclpy.shutdown())
    raise ValueError(kind)


#: (label, scenario, overrides, what): the paper's flat at 160 km/h for run() (every output at
#: every step, the default, and at 10 kHz), the wayside zone at its 10 kHz service rate
E2E_CASES = [("run() every step", "paper_wheel_flat", {"speed_kmh": 160.0}, "run"),
             ("run() 10 kHz", "paper_wheel_flat",
              {"speed_kmh": 160.0, "output.rate_hz": 10_000.0}, "run"),
             ("rail-dyn run -> bag", "wayside_wheel_flat", {}, "bag"),
             # the accuracy-chosen step (twice the paper's): the same messages a simulated
             # second for half the steps, so the messages' share of a run grows
             ("bag, dt_rule accuracy", "wayside_wheel_flat",
              {"integrator.dt_rule": "accuracy"}, "bag"),
             ("--transport dds", "wayside_wheel_flat", {}, "dds"),
             ("rclpy node publishers", "wayside_wheel_flat", {}, "rclpy")]


def _stepping(sc, steps: int) -> float:
    """CPU seconds of ``steps`` steps without outputs (after a warm-up)."""
    sim = Simulation(sc)
    sim.step(200)
    return _cpu(lambda: sim.step(steps))


def _path_once(sc, what: str, steps: int, tmp: Path) -> Optional[tuple]:
    """(CPU seconds, samples, messages) of one run of a user path, None if not installed."""
    from .sim_service import SimulatorService
    if what == "run":
        sim = Simulation(sc)
        res = {}
        cpu = _cpu(lambda: res.setdefault("r", sim.run(distance=sc.speed * steps * sim.dt)))
        return cpu, res["r"].t.size, 0
    svc = SimulatorService(sc, namespace="/rail_dyn_bench")
    made = _service_sinks(what, tmp, list(svc.topics.values()))
    if made is None:
        return None
    sinks, done = made
    summ = {}
    try:
        cpu = _cpu(lambda: summ.setdefault("s", svc.run(
            sinks, distance=sc.speed * steps * svc.sim.dt)))
    finally:
        done()
    return cpu, summ["s"].steps // svc.every + 1, summ["s"].messages


def run_end_to_end(steps: int = 44_000, say=print, cases=E2E_CASES,
                   rounds: int = 3) -> list[dict]:
    """CPU time of each user path over ``steps`` steps against stepping-only (``step``) of the
    same scenario in this process, alternated ``rounds`` times, the best of each kept (the
    machine's noise only ever adds time); after a warm-up run of each (imports, the type
    store, compiled kernels, the modal basis): the ratio is the figure."""
    import tempfile
    rows = []
    for label, name, ov, what in cases:
        sc = load_scenario(name, ov)
        with tempfile.TemporaryDirectory() as tmp:
            if _path_once(sc, what, 200, Path(tmp) / "warm") is None:
                say(f"  {label:24s} skipped (not installed here)")
                continue
            base, cpu = [], []
            for r in range(rounds):
                base.append(_stepping(sc, steps))
                cpu_r, samples, messages = _path_once(sc, what, steps, Path(tmp) / f"r{r}")
                cpu.append(cpu_r)
        b, c = min(base), min(cpu)
        row = {"case": label, "scenario": name, "steps": steps, "samples": samples,
               "messages": messages, "stepping_steps_per_s": steps / b,
               "steps_per_s": steps / c, "ratio": b / c,
               "ratio_spread": (min(base) / max(cpu), max(base) / min(cpu)),
               "us_per_message": c / messages * 1e6 if messages else None}
        rows.append(row)
        say(f"  {label:24s} {row['steps_per_s']:9,.0f} steps/s against stepping-only "
            f"{row['stepping_steps_per_s']:9,.0f}: x{row['ratio']:.2f}"
            + (f", {messages} messages" if messages else f", {samples} samples"))
    return rows


def markdown_end_to_end(rows: list[dict], steps: int, pinned: str) -> str:
    lines = ["## End to end", "",
             f"Made by `rail-dyn bench --end-to-end --steps {steps}`: CPU time of {steps} "
             f"steps of each path users run (44000: the whole wayside run) and of "
             f"stepping-only (`Simulation.step`, no outputs) of the same scenario, alternated "
             f"three times in one process ({pinned}), best of each, after a warm-up run of "
             f"each. The ratio is the figure: the machine is shared and noisy, absolute rates "
             f"move by up to 2x between runs. The CPU time a message includes the stepping.",
             "", "| path | scenario | steps/s | stepping-only steps/s | ratio | samples | "
             "messages | CPU us/message |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        um = f"{r['us_per_message']:.1f}" if r["us_per_message"] else ""
        lines.append(f"| {r['case']} | {r['scenario']} | {r['steps_per_s']:,.0f} | "
                     f"{r['stepping_steps_per_s']:,.0f} | {r['ratio']:.2f} | {r['samples']} | "
                     f"{r['messages'] or ''} | {um} |")
    return "\n".join(lines) + "\n"
