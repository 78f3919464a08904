"""Train benchmark (``rail-dyn bench --train 10,30,100``): unit trains of N loaded 286k
cars (unit_train_100's cars and defect population) past the wayside site at 100 km/h,
``rail-dyn run``'s path to a bag, at the default output rate; CPU time per car (the claim of
constant from 10 to 100 cars). A measurement, never a test assertion. Outer layer:
drives the train service and a bag writer."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from ..model.consist import TRAIN_DIR
from ..model.yaml_input import load_yaml_file

__all__ = ["run_train_bench", "markdown_train"]


def _scenario(cars: int, out: Path):
    """The unit_train_100 scenario with its train cut to ``cars`` cars."""
    import yaml

    from ..model.scenario import load_scenario
    data = load_yaml_file(TRAIN_DIR / "unit_train_100.yaml")
    data["cars"] = [dict(data["cars"][0], repeat=cars)]
    (out / f"train_{cars}.yaml").write_text(yaml.safe_dump(data))
    base = load_scenario("unit_train_100", {"train": str(out / f"train_{cars}.yaml"),
                                            "distance_m": 1e5})
    from dataclasses import replace

    from ..stepping.passage import plan_passage
    need = plan_passage(base, base.load_train(), 1)
    return replace(base, distance_m=need.travel(need.steps) + 1.0)


def _baseline_s(tmp: Path, warm: bool = True) -> float:
    """CPU seconds of the yardstick run in the same process: one truck's passage of
    ``wayside_wheel_flat`` (6.6 m at 100 km/h, 4 wheels) into a bag, as ``rail-dyn run``
    does it. The machine's speed varies by a quarter from session to session (the same code's
    10-car train: 45.3 s one day, 58.2 s another) and by 10 % within minutes, so the cost per
    car is also given in these passages, run before and after each train, a figure that
    compares across machines and days."""
    from msg_adapters.bag import BagWriter

    from ..model.scenario import load_scenario
    from .sim_service import SimulatorService
    if warm:  # compiled kernels and the modal basis: loaded once
        svc = SimulatorService(load_scenario("wayside_wheel_flat"),
                               wall_clock_diagnostics=False)
        svc.run([BagWriter(tmp / "warm")])
    out = Path(tempfile.mkdtemp(dir=tmp)) / "baseline"
    c0 = time.process_time()
    svc = SimulatorService(load_scenario("wayside_wheel_flat"), wall_clock_diagnostics=False)
    svc.run([BagWriter(out)])
    cpu = time.process_time() - c0
    for p in out.iterdir():
        p.unlink()
    return cpu


def run_train_bench(cars_list=(10, 30, 100), say=print, workers: int = 2) -> list[dict]:
    """Each train run serially, then (``workers`` > 1) on that many worker processes:
    its wall time against the serial run's just before it (the parallel run's CPU is spread
    over processes, so wall time is its measure; the bags are the same to the byte)."""
    from msg_adapters.bag import BagWriter

    from .train_service import TrainService
    rows = []
    with tempfile.TemporaryDirectory(prefix="rail_dyn_bench_train_") as tmp:
        tmp = Path(tmp)
        before = _baseline_s(tmp)
        say(f"  yardstick: one truck's wayside_wheel_flat passage to a bag, CPU {before:.2f} s "
            f"(again after each train; a car's yardsticks use the mean of the two around it)")
        for cars in cars_list:
            sc = _scenario(cars, tmp)
            c0, w0 = time.process_time(), time.perf_counter()
            svc = TrainService(sc, wall_clock_diagnostics=False)
            bag = BagWriter(tmp / f"bag_{cars}")
            summ = svc.run([bag])
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            after = _baseline_s(tmp, warm=False)
            base, before = (before + after) / 2, after
            size = sum(p.stat().st_size for p in (tmp / f"bag_{cars}").iterdir())
            row = {"cars": cars, "wheels": 8 * cars, "groups": len(svc.passage.groups),
                   "steps": sum(svc.passage.counts),
                   "stepped": svc.passage.stepped_truck_steps(), "messages": summ.messages,
                   "cpu_s": cpu, "wall_s": wall, "cpu_per_car_s": cpu / cars,
                   "bag_mb": size / 2**20, "baseline_cpu_s": base,
                   "car_in_baselines": cpu / cars / base}
            rows.append(row)
            say(f"  {cars:4d} cars {row['groups']:4d} groups {row['steps']:>11,} steps "
                f"({row['stepped']:,} truck steps stepped, the rest replayed) "
                f"{summ.messages:>11,} messages  CPU {cpu:7.1f} s  wall {wall:7.1f} s  "
                f"{cpu / cars:5.2f} s/car = {cpu / cars / base:5.2f} yardsticks  "
                f"bag {row['bag_mb']:6.0f} MB  (yardstick after it {after:.2f} s)")
            for p in (tmp / f"bag_{cars}").iterdir():
                p.unlink()
            if workers > 1:
                w0 = time.perf_counter()
                svc = TrainService(sc, wall_clock_diagnostics=False, workers=workers)
                svc.run([BagWriter(tmp / f"bag_{cars}_w")])
                pwall = time.perf_counter() - w0
                row.update(workers=workers, parallel_wall_s=pwall,
                           parallel_wall_ratio=pwall / wall)
                say(f"  {cars:4d} cars on {workers} workers: wall {pwall:7.1f} s = "
                    f"{pwall / wall:.2f}x the serial run's")
                for p in (tmp / f"bag_{cars}_w").iterdir():
                    p.unlink()
    return rows


def markdown_train(rows: list[dict], pinned: str) -> str:
    lines = [f"Train benchmark: unit trains of loaded 286k cars past the wayside site at 100 "
             f"km/h to a bag, 10 kHz outputs, {pinned}; CPU time.", "",
             f"A car's cost is also given in yardsticks: CPU time of one truck's "
             f"wayside_wheel_flat passage to a bag in the same run, the mean of its runs "
             f"before and after the train ({rows[0]['baseline_cpu_s']:.2f} s for the first)."
             if rows else "", "",
             "| cars | wheels | groups | steps | truck steps stepped | messages | CPU s | wall s "
             "| s/car | car / yardstick | bag MB | wall on N workers / serial |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        par = (f"{r['parallel_wall_ratio']:.2f} (N = {r['workers']})"
               if "parallel_wall_ratio" in r else "-")
        lines.append(f"| {r['cars']} | {r['wheels']} | {r['groups']} | {r['steps']:,} | "
                     f"{r['stepped']:,} | "
                     f"{r['messages']:,} | {r['cpu_s']:.1f} | {r['wall_s']:.1f} | "
                     f"{r['cpu_per_car_s']:.2f} | {r['car_in_baselines']:.2f} | "
                     f"{r['bag_mb']:.0f} | {par} |")
    return "\n".join(lines) + "\n"
