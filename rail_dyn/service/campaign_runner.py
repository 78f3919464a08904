"""Running a campaign's cases on Dask into a Parquet dataset, resumable.

``run_campaign(spec, out_dir)`` starts a ``dask.distributed.LocalCluster`` (one worker
process per core, one thread each, BLAS single-threaded), or connects to ``scheduler``
(``tcp://host:8786``: the same code on a cluster). Each case is one task. Results are
written by this process as the tasks finish, one file a case, atomically (written to a
temporary name in the same directory, then renamed):

    DIR/cases/<case_id>.parquet     one row per wheel passage (swept values, truth,
                                    detected peak/nominal/ratio/level, errors, run metadata)
    DIR/failed/<case_id>.json       a case that raised: its overrides and the error
    DIR/campaign.json               the spec's cases (what a resume compares against)

A campaign killed halfway is resumed by the same command: the cases with a file are skipped,
so none is done twice and nothing written is lost or half-written. A worker killed
mid-campaign: Dask reruns its tasks on the other workers (its results were not written:
the driver writes). ``pyarrow.dataset.dataset(DIR / "cases")`` reads the dataset.
"""

from __future__ import annotations

import json
import shutil
import traceback
import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable, Optional

from ..model.errors import RailDynError
from ..stepping.blas_threads import one_blas_thread
from .campaign import CampaignSpec, run_case

__all__ = ["run_campaign", "CampaignSummary", "read_results", "ROW_COLUMNS", "COLUMN_DOCS"]

#: a worker's BLAS and numba: one thread (one worker a core)
_ONE_THREAD = {v: "1" for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                                "NUMBA_NUM_THREADS")}


def _spawn_environ() -> dict:
    """Dask's environment for new worker processes, less its ``MALLOC_TRIM_THRESHOLD_``:
    glibc then returns every freed large array to the system and faults it in again on the
    next (a case allocates and frees its track matrices and sample blocks): a case cost 14 %
    more CPU in a worker than in a plain process, 15x the page faults (measured: 16 cases,
    17.15 s against 15.7 s); without it the same as in a plain process (15.83 s)."""
    import dask
    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    return env


class CampaignSummary(dict):
    """done, skipped (already there), failed (id -> error), wall_s, cases_per_min."""


def _need():
    try:
        import dask.distributed  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError as exc:
        raise RailDynError(f"campaigns need Dask and pyarrow ({exc}): pip install -e "
                           f"'.[campaign]'") from None


def _write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    write(tmp)
    os.replace(tmp, path)  # atomic on POSIX: the file is whole or absent


def _rows_table(spec: CampaignSpec, case, result: dict):
    import pyarrow as pa
    meta = result["meta"]
    rows = []
    for r in result["rows"] or [{}]:  # a case with no passage still leaves its row
        row = {"case_id": case.id, "case_index": case.index}
        for k in spec.axes:
            row[f"axis.{k}"] = case.overrides.get(k)
        row.update({f"traffic.{k}": v for k, v in (case.tags or {}).items()})
        row.update({k: r.get(k) for k in ROW_COLUMNS})
        row.update({k: v for k, v in r.items() if k.startswith("detector.")})
        skip = ("case_id", "case_index")
        row.update({f"run.{k}": v for k, v in meta.items() if k not in skip})
        rows.append(row)
    return pa.Table.from_pylist(rows)


#: a row's columns (``evaluation.scoring.score``'s keys, the detector that made it)
ROW_COLUMNS = ("detector", "detector_name", "key", "car", "axle", "side", "car_type", "load",
               "wheel", "level", "peak_kn", "nominal_kn", "impact_ratio", "speed_kmh",
               "time_s", "true_peak_kn", "true_nominal_kn", "error_pct", "true_load_level",
               "true_condition", "defects", "defect_count", "defect_kind", "defect_size_m",
               "coverage", "defect_observable", "defect_struck_in", "true_circuit_peak_kn",
               "circuit_error_pct")


#: what each column holds (docs/reference/columns.md is made from it; ``*``: a family)
COLUMN_DOCS = {
    "case_id": "the case's identity: a hash of its scenario overrides, detectors and scoring",
    "case_index": "the case's place in the spec's expansion",
    "detector": "the detector's label (a variant of a swept detector parameter: "
                "label[param=value])",
    "detector_name": "the detector as named in the spec (crib, or path.py:Class, "
                     "package.module:Class)",
    "key": "the wheel as reports name it: axle_<k>/<side> for one truck, car/axle/side for a "
           "train; empty for a phantom passage",
    "car": "a train's car, 1 = the leading car (null for one truck)",
    "axle": "the axle: 1-2 of one truck, 1-4 within a train's car",
    "side": "left or right",
    "car_type": "a train's car type (consist.CAR_TYPES)",
    "load": "a train's car: loaded or empty",
    "wheel": "the detector's own name for the wheel",
    "level": "what the detector said: OK, WARN, ERROR, or MISSED (no passage for this wheel)",
    "peak_kn": "the detector's peak load, kN",
    "nominal_kn": "the detector's nominal (static) load, kN",
    "impact_ratio": "peak / nominal as the detector read them",
    "speed_kmh": "the detector's speed estimate, km/h",
    "time_s": "when the detector saw the wheel, s of simulated time",
    "true_peak_kn": "load truth: the wheel's largest contact force while in the zone, kN",
    "true_nominal_kn": "the wheel's static load, kN",
    "error_pct": "(peak_kn - true_peak_kn) / true_peak_kn, %",
    "true_load_level": "the level true_peak_kn deserves (OK, WARN >= 65 kips, ERROR >= 90 "
                       "kips)",
    "true_condition": "condition truth: sound, below_limit or condemnable by the wheel's "
                      "defects against their limits; no_wheel for a phantom",
    "defects": "the wheel's defects in words",
    "defect_count": "how many defects the wheel has",
    "defect_kind": "the kind of its largest defect (wheel_flat, wheel_shelling, "
                   "out_of_round, ...; empty when sound)",
    "defect_size_m": "its largest defect's size, m (a flat's length, shelling's length, "
                     "out-of-round amplitude)",
    "coverage": "the share of the wheel's circumference that rolled inside a measuring "
                "circuit",
    "defect_observable": "whether its flat or shelling struck inside a circuit at this site",
    "defect_struck_in": "which circuits its flat or shelling struck in",
    "true_circuit_peak_kn": "the most the circuits read of the wheel's own force alone (its "
                            "force x the circuit's static weight at its place), kN",
    "circuit_error_pct": "(peak_kn - true_circuit_peak_kn) / true_circuit_peak_kn, %",
    "axis.*": "the case's value of a swept scenario key (the spec's axes)",
    "detector.*": "the value of a swept detector parameter (axes detector.<label>.<param>)",
    "traffic.*": "a traffic day's train: train_index (0-based, in order of arrival), "
                 "train_kind (unit, manifest), cars, loaded_cars, hour (arrival, h)",
    "run.*": "the case's run: steps, dt_s, kernel, wall_s, cpu_s, sim_cpu_s, detect_cpu_s, "
             "speed_kmh (the scenario's), true_peak_kn_any (largest force anywhere)",
}


def _write_case(out: Path, spec: CampaignSpec, case, result: dict) -> None:
    import pyarrow.parquet as pq
    table = _rows_table(spec, case, result)
    _write_atomic(out / "cases" / f"{case.id}.parquet", lambda p: pq.write_table(table, p))


def read_results(out_dir: str | Path):
    """The campaign's rows as a pyarrow Table (every finished case)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    files = sorted((Path(out_dir) / "cases").glob("*.parquet"))
    if not files:
        return pa.table({})
    tables = []
    for f in files:
        try:
            tables.append(pq.read_table(f))
        except (OSError, pa.ArrowException) as exc:
            raise RailDynError(f"{f}: not a readable Parquet file ({str(exc).splitlines()[0]}"
                               f"); delete it and run the campaign again to redo that case")
    return pa.concat_tables(tables, promote_options="default")


def _worker_case(spec: CampaignSpec, case, bag_root: Optional[str]):
    """The task: run one case; an exception comes back as a value (recorded, not retried)."""
    try:
        if bag_root is None:
            return {"ok": True, **run_case(spec, case, None)}
        # the bag is written beside its place and moved there once the case is done: a run
        # interrupted between a case's bag and its rows leaves no directory in the way (the
        # case is run again, and its bag, the same bytes, replaces any earlier one)
        final = Path(bag_root) / case.id
        partial = Path(bag_root) / f".{case.id}.partial"
        shutil.rmtree(partial, ignore_errors=True)  # an interrupted attempt's
        res = run_case(spec, case, str(partial))
        shutil.rmtree(final, ignore_errors=True)
        os.replace(partial, final)
        return {"ok": True, **res}
    except Exception as exc:  # noqa: BLE001 - recorded in failed/, the campaign goes on
        return {"ok": False, "error": _case_error(exc)}


def _case_error(exc: BaseException) -> str:
    """One line for failed/<id>.json and the summary: our errors as they are; anything else
    (a plugin's bug) its type, first line and the place it was raised."""
    if isinstance(exc, RailDynError):
        return str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    first = (str(exc).splitlines() or [""])[0]
    where = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    at = f" (raised at {Path(where[0].filename).name}:{where[0].lineno})" if where else ""
    return f"{type(exc).__name__}: {first}{at}"


def _connect(Client, address: str):
    """A Dask client on ``address``, or one line why not (bad address, nothing there)."""
    try:
        return Client(address, timeout=10)
    except (OSError, ValueError, TypeError, TimeoutError) as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise RailDynError(f"--scheduler: got {address!r}; no Dask scheduler answers there "
                           f"within 10 s ({first}); allowed: the address a running "
                           f"`dask scheduler` prints, e.g. tcp://10.0.0.5:8786") from None


def _probe_detectors(variants) -> str:
    """On a worker: every detector variant resolves and builds ('' if so, else why)."""
    for v in variants:
        try:
            v.spec()
        except Exception as exc:  # noqa: BLE001 - reported to the client in one line
            return f"{v.label} ({v.name}): {exc}"
    return ""


def _check_workers(client, spec: CampaignSpec) -> None:
    """Before the first case: every worker resolves every detector (a file plugin travels
    with the spec; a 'package.module:Class' must be importable there)."""
    bad = {w: why for w, why in client.run(_probe_detectors, spec.detectors).items() if why}
    if bad:
        w, why = next(iter(bad.items()))
        raise RailDynError(f"--scheduler: detector does not load on {len(bad)} of "
                           f"{len(client.scheduler_info()['workers'])} workers (e.g. {w}): "
                           f"{why}; install it there, or give it as a file plugin "
                           f"'path/to/file.py:Class' (shipped with each case)")


def _campaign_dir(out_dir: str | Path) -> Path:
    """``--out`` made ready (cases/, failed/), or one line why it cannot be: empty, a file,
    another kind of directory (a bag), not writable."""
    if not str(out_dir).strip():
        raise RailDynError(f"--out: got {str(out_dir)!r}; allowed: a directory for the "
                           f"campaign's results")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise RailDynError(f"--out {out}: is a file; allowed: a new or campaign directory")
    if out.is_dir() and any(out.iterdir()) and not (out / "campaign.json").exists():
        kind = ("a bag directory" if (out / "metadata.yaml").exists()
                or any(out.glob("*.mcap")) else "a directory of other files")
        raise RailDynError(f"--out {out}: is {kind}, not a campaign's; allowed: a new "
                           f"directory or one a campaign wrote")
    try:
        (out / "cases").mkdir(parents=True, exist_ok=True)
        (out / "failed").mkdir(exist_ok=True)
        probe = out / f".write_test.{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise RailDynError(f"--out {out}: cannot write there ({exc.strerror or exc})") \
            from None
    return out


def run_campaign(spec: CampaignSpec, out_dir: str | Path, *, scheduler: Optional[str] = None,
                 workers: Optional[int] = None, say: Callable[[str], None] = print,
                 progress: bool = True, serial: bool = False) -> CampaignSummary:
    """Run the cases of ``spec`` not yet in ``out_dir``; ``serial``: in this process, one
    after the other (the baseline the benchmark compares with; no Dask)."""
    out = _campaign_dir(out_dir)
    listing = {"name": spec.name, "base": spec.base,
               "detectors": [v.signature() for v in spec.detectors],
               "scoring": spec.scoring,
               "cases": {c.id: c.overrides for c in spec.cases}}
    old = out / "campaign.json"
    if old.exists():
        prev = json.loads(old.read_text())
        if prev.get("base") != spec.base or set(prev.get("cases", {})) - set(listing["cases"]):
            what = []
            if prev.get("base") != spec.base:
                what.append(f"base {prev.get('base')!r} -> {spec.base!r}")
            if prev.get("detectors") != listing["detectors"]:
                what.append("detectors (" + ", ".join(
                    d.get("label", "?") for d in prev.get("detectors") or [{}]) + " -> "
                    + spec.detector + "; names, parameters or a plugin's source)")
            if prev.get("scoring") != listing["scoring"]:
                what.append(f"scoring {prev.get('scoring')} -> {spec.scoring}")
            if not what:
                what.append("its cases (axes or values)")
            raise RailDynError(f"{out}: holds another campaign ({prev.get('name')!r}, "
                               f"{len(prev.get('cases', {}))} cases) whose rows this spec "
                               f"would not reproduce: {'; '.join(what)}; use another --out "
                               f"(or delete it)")
    _write_atomic(old, lambda p: p.write_text(json.dumps(listing, indent=1)))
    done_ids = {p.stem for p in (out / "cases").glob("*.parquet")}
    todo = [c for c in spec.cases if c.id not in done_ids]
    for c in todo:  # a case that failed before is tried again
        (out / "failed" / f"{c.id}.json").unlink(missing_ok=True)
    summary = CampaignSummary(done=0, skipped=len(spec.cases) - len(todo), failed={},
                              total=len(spec.cases))
    bag_root = str(out / "bags") if spec.bags else None
    t0 = time.perf_counter()
    say(f"campaign {spec.name}: {len(spec.cases)} cases, {summary['skipped']} already done, "
        f"{len(todo)} to run")
    bar = _Bar(len(todo), enabled=progress)

    def finished(case, res):
        if res["ok"]:
            _write_case(out, spec, case, res)
            summary["done"] += 1
        else:
            summary["failed"][case.id] = res["error"]
            _write_atomic(out / "failed" / f"{case.id}.json", lambda p: p.write_text(
                json.dumps({"case": case.overrides, "error": res["error"]}, indent=1)))
        bar.tick()

    if serial or not todo:
        # BLAS single-threaded, as on the workers: the modal kernel's block tables come from
        # BLAS products whose round-off depends on the thread count (1e-10 of a peak after a
        # run: measured), and a campaign's rows must not
        with one_blas_thread():
            for c in todo:
                finished(c, _worker_case(spec, c, bag_root))
    else:
        _need()
        import dask
        from dask.distributed import Client, LocalCluster, as_completed
        cluster = None
        if scheduler:
            client = _connect(Client, scheduler)
        else:
            n = workers or os.cpu_count() or 1
            os.environ.update(_ONE_THREAD)  # inherited by the worker processes
            with dask.config.set({"distributed.nanny.pre-spawn-environ": _spawn_environ()}):
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=40)
            client = Client(cluster)
        say(f"  dask: {len(client.scheduler_info()['workers'])} workers, dashboard "
            f"{client.dashboard_link}")
        try:
            _check_workers(client, spec)
            # each task carries the spec without its case list: with it, N tasks would ship
            # N cases each (N^2: 200 MB of pickles for 1,000 cases)
            light = replace(spec, cases=())
            futs = {client.submit(_worker_case, light, c, bag_root, pure=False,
                                  key=f"case-{c.id}"): c for c in todo}
            for fut in as_completed(futs):
                finished(futs[fut], fut.result())
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    wall = time.perf_counter() - t0
    summary["wall_s"] = wall
    summary["cases_per_min"] = 60 * summary["done"] / wall if wall > 0 else 0.0
    return summary


class _Bar:
    """cases done / total and the ETA, on one line of stderr."""

    def __init__(self, total: int, enabled: bool = True):
        self.total, self.n, self.t0 = total, 0, time.perf_counter()
        self.enabled = enabled and total > 0

    def tick(self) -> None:
        self.n += 1
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        eta = el / self.n * (self.total - self.n)
        end = "\n" if self.n == self.total else ""
        print(f"\r  {self.n}/{self.total} cases, {el:.0f} s, ETA {eta:.0f} s", end=end,
              file=sys.stderr, flush=True)
