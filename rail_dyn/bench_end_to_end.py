"""End-to-end benchmark (``rail-dyn bench --end-to-end``): the paths users run, each against
stepping-only (``Simulation.step``, no outputs) of the same scenario measured just before it in
the same process, CPU time. A measurement, never a test assertion.

Paths: ``Simulation.run()`` with every output at every step (its default) and at 10 kHz, the
service to a bag (``rail-dyn run --out``), to Cyclone DDS (``--transport dds``) and to the rclpy
node's publishers. Outer layer: drives the service and the sinks of ``msg_adapters``.
"""

from __future__ import annotations

import time

from .scenario import load_scenario
from .simulation import Simulation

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
        return [BagWriter(out_dir / "bag")], lambda: None
    if kind == "dds":
        try:
            from msg_adapters.dds import DdsSink
        except ImportError:
            return None
        return [DdsSink(namespace="/rail_dyn_bench")], lambda: None
    if kind == "rclpy":
        try:
            import rclpy
            from .ros.simulator_node import RclpySink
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
             ("--transport dds", "wayside_wheel_flat", {}, "dds"),
             ("rclpy node publishers", "wayside_wheel_flat", {}, "rclpy")]


def run_end_to_end(steps: int = 20_000, say=print, cases=E2E_CASES) -> list[dict]:
    """CPU time of each user path over ``steps`` steps against stepping-only (``step``) of the
    same scenario measured just before it in this process: the ratio is the figure."""
    import tempfile
    from pathlib import Path

    from .sim_service import SimulatorService
    rows = []
    for label, name, ov, what in cases:
        sc = load_scenario(name, ov)
        with tempfile.TemporaryDirectory() as tmp:
            if what == "run":
                sim = Simulation(sc)
                sim.run(distance=sc.speed * 200 * sim.dt)  # compile and warm up
                base = _cpu(lambda: sim.step(steps))
                sim2 = Simulation(sc)
                res = {}
                cpu = _cpu(lambda: res.setdefault("r", sim2.run(distance=sc.speed * steps
                                                                * sim2.dt)))
                samples = res["r"].t.size
                messages = 0
            else:
                svc = SimulatorService(sc, namespace="/rail_dyn_bench")
                made = _service_sinks(what, Path(tmp), list(svc.topics.values()))
                if made is None:
                    say(f"  {label:24s} skipped (not installed here)")
                    continue
                sinks, done = made
                svc.sim.step(200)
                base = _cpu(lambda: svc.sim.step(steps))
                svc2 = SimulatorService(sc, namespace="/rail_dyn_bench")
                summ = {}
                cpu = _cpu(lambda: summ.setdefault("s", svc2.run(
                    sinks, distance=sc.speed * steps * svc2.sim.dt)))
                done()
                samples = summ["s"].steps // svc2.every + 1
                messages = summ["s"].messages
        row = {"case": label, "scenario": name, "steps": steps, "samples": samples,
               "messages": messages, "stepping_steps_per_s": steps / base,
               "steps_per_s": steps / cpu, "ratio": base / cpu,
               "us_per_message": cpu / messages * 1e6 if messages else None}
        rows.append(row)
        say(f"  {label:24s} {row['steps_per_s']:9,.0f} steps/s against stepping-only "
            f"{row['stepping_steps_per_s']:9,.0f}: x{row['ratio']:.2f}"
            + (f", {messages} messages" if messages else f", {samples} samples"))
    return rows


def markdown_end_to_end(rows: list[dict], steps: int, pinned: str) -> str:
    lines = ["## End to end", "",
             f"Made by `rail-dyn bench --end-to-end`: CPU time of {steps} steps of each path "
             f"users run, and stepping-only (`Simulation.step`, no outputs) of the same "
             f"scenario just before it in the same process ({pinned}). The ratio is the "
             f"figure: the machine is shared and noisy, absolute rates move by 2x between "
             f"runs.", "",
             "| path | scenario | steps/s | stepping-only steps/s | ratio | samples | messages "
             "| us/message (all costs) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        um = f"{r['us_per_message']:.1f}" if r["us_per_message"] else ""
        lines.append(f"| {r['case']} | {r['scenario']} | {r['steps_per_s']:,.0f} | "
                     f"{r['stepping_steps_per_s']:,.0f} | {r['ratio']:.2f} | {r['samples']} | "
                     f"{r['messages'] or ''} | {um} |")
    return "\n".join(lines) + "\n"
