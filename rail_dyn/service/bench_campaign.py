"""Campaign benchmark (``rail-dyn bench --campaign N``): the first N cases of
``flat_speed_sweep`` in one process, then on a 2-worker LocalCluster, cases per minute and
their ratio, wall time (the claim of issue 14: >= 1.8x on 2 cores), and the scheduler's
overhead per task (empty tasks). A measurement, never a test assertion."""

from __future__ import annotations

import tempfile
import time
from dataclasses import replace
from pathlib import Path

__all__ = ["run_campaign_bench"]


def run_campaign_bench(n: int, workers: int = 2, say=print) -> dict:
    from dask.distributed import Client, LocalCluster

    from .campaign import load_spec
    from .campaign_runner import _ONE_THREAD, run_campaign
    import os
    spec = load_spec("flat_speed_sweep")
    spec = replace(spec, cases=spec.cases[:n])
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
