"""Campaign benchmark (``rail-dyn bench --campaign N``): ``flat_speed_sweep`` on a grid of
about N cases (:func:`sweep_spec`: the same ranges, so the same mix of run lengths) in one
process, then on a 2-worker LocalCluster, cases per minute and
their ratio, wall time (the claim of >= 1.8x on 2 cores), and the scheduler's
overhead per task (empty tasks). A measurement, never a test assertion."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

__all__ = ["run_campaign_bench", "run_scaling_bench", "scaling_grid", "sweep_spec"]


def run_campaign_bench(n: int, workers: int = 2, say=print) -> dict:
    from dask.distributed import Client, LocalCluster

    from .campaign_runner import _ONE_THREAD, run_campaign
    import os
    spec = sweep_spec(n)
    out = {}
    with tempfile.TemporaryDirectory(prefix="rail_dyn_bench_campaign_") as tmp:
        s = run_campaign(spec, Path(tmp) / "serial", serial=True, progress=False,
                         say=lambda m: None)
        p = run_campaign(spec, Path(tmp) / "dask", workers=workers, progress=False,
                         say=lambda m: None)
    out.update(cases=len(spec.cases), serial_per_min=s["cases_per_min"],
               dask_per_min=p["cases_per_min"], serial_s=s["wall_s"], dask_s=p["wall_s"])
    out["ratio"] = out["dask_per_min"] / out["serial_per_min"]
    os.environ.update(_ONE_THREAD)
    with LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=":0",
                      silence_logs=40) as cluster, Client(cluster) as client:
        client.gather(client.map(lambda i: i, range(50), pure=False))  # warm
        t0 = time.perf_counter()
        client.gather(client.map(lambda i: i, range(1000), pure=False))
        out["overhead_ms_per_task"] = (time.perf_counter() - t0) / 1000 * 1e3
    say(f"  {out['cases']} cases of flat_speed_sweep: one process {out['serial_s']:.1f} s "
        f"({out['serial_per_min']:.1f} cases/min); LocalCluster {workers} workers "
        f"{out['dask_s']:.1f} s ({out['dask_per_min']:.1f} cases/min): x{out['ratio']:.2f}; "
        f"scheduler overhead {out['overhead_ms_per_task']:.2f} ms a task (empty tasks)")
    return out


def _builtin_sweep() -> dict:
    from ..model.yaml_input import load_yaml_file
    from .campaign import CAMPAIGN_DIR
    return load_yaml_file(CAMPAIGN_DIR / "flat_speed_sweep.yaml")


def scaling_grid(n: int, aspect: float = 8 / 10) -> tuple[int, int]:
    """(flat lengths, speeds) of a grid of about ``n`` cases with the built-in's aspect
    (speeds / lengths), so that the mix of run lengths (they grow as 1/speed) is the same at
    every n."""
    speeds = max(2, round((n * aspect) ** 0.5))
    return max(1, round(n / speeds)), speeds


def sweep_spec(n: int):
    """flat_speed_sweep (its ranges, base and detector, from the built-in's file) on a grid of
    about ``n`` cases (:func:`scaling_grid`)."""
    from .campaign import spec_from_mapping
    data = _builtin_sweep()
    axes = data["axes"]
    lk, vk = "defects.0.length_m", "speed_kmh"
    lengths, speeds = scaling_grid(n, axes[vk]["num"] / axes[lk]["num"])
    data["axes"] = {lk: dict(axes[lk], num=lengths), vk: dict(axes[vk], num=speeds)}
    return spec_from_mapping(data, name=f"flat_speed_sweep_{n}")


def run_scaling_bench(ns, workers: int = 2, say=print) -> list[dict]:
    """The LocalCluster on flat_speed_sweep grids of each size in ``ns``: wall time a case,
    the cluster's start included (cost per case flat from 10 to 1,000 cases)."""
    from .campaign_runner import run_campaign
    rows = []
    with tempfile.TemporaryDirectory(prefix="rail_dyn_bench_scaling_") as tmp:
        for n in ns:
            spec = sweep_spec(n)
            s = run_campaign(spec, Path(tmp) / str(n), workers=workers, progress=False,
                             say=lambda m: None)
            row = {"cases": len(spec.cases), "wall_s": s["wall_s"],
                   "per_case_s": s["wall_s"] / len(spec.cases),
                   "cases_per_min": s["cases_per_min"], "failed": len(s["failed"])}
            rows.append(row)
            say(f"  {row['cases']:5d} cases  {row['wall_s']:7.1f} s  {row['per_case_s']:.3f} s "
                f"a case  {row['cases_per_min']:6.1f} cases/min")
    return rows
