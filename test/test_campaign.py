"""Campaigns: SPEC checks before any work, a 2-worker LocalCluster run equal to the
serial one, resume after the driver is killed, a worker killed mid-campaign, a failing case
recorded while the campaign goes on. Real processes, real Dask, real Parquet files."""

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("dask.distributed", reason="the campaign extra: pip install -e "
                    "'.[campaign]'")
pytest.importorskip("pyarrow")

from rail_dyn import ScenarioError  # noqa: E402
from rail_dyn.service.campaign import spec_from_mapping  # noqa: E402
from rail_dyn.service.campaign_runner import read_results, run_campaign  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

SMALL = {"base": "wayside_wheel_flat",
         "axes": {"speed_kmh": [70.0, 100.0, 130.0, 160.0],
                  "defects.0.length_m": {"range": [0.03, 0.06], "num": 2}}}


def _rows(out):
    t = read_results(out)
    keep = [c for c in t.column_names if not c.startswith("run.") or c == "run.steps"]
    return sorted((tuple(r[c] for c in keep) for r in t.select(keep).to_pylist()),
                  key=lambda r: (r[0], str(r[4]), str(r[5])))


@pytest.mark.parametrize("axes, match", [
    ({"speed_kmhh": [50.0]}, r"unknown key 'speed_kmhh'; allowed keys: "),
    ({"speed_kmh": {"range": [40.0, 80.0], "num": 0}},
     r"axes\.speed_kmh\.num: got 0; allowed: an integer >= 1"),
    ({"speed_kmh": []}, r"axes\.speed_kmh: got \[\]"),
    ({"speed_kmh": [50.0, 600.0]}, r"speed_kmh: got 600.*allowed"),
])
def test_a_bad_spec_fails_before_any_work(tmp_path, axes, match):
    with pytest.raises(ScenarioError, match=match):
        spec_from_mapping({"base": "wayside_wheel_flat", "axes": axes})
    spec = _spec_file(tmp_path, {"base": "wayside_wheel_flat", "axes": axes})
    run = subprocess.run([sys.executable, "-m", "rail_dyn", "campaign", str(spec), "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 2 and re.search(match, run.stderr), run.stderr
    assert not (tmp_path / "out").exists()  # nothing written


@pytest.mark.slow
def test_a_two_worker_local_cluster_equals_the_serial_run(tmp_path):
    spec = spec_from_mapping(SMALL, "small")
    assert len(spec.cases) == 8
    # serial: `rail-dyn campaign --serial` in a process of its own (this one holds other
    # tests' caches, built with other BLAS threads: round-off, see campaign_runner)
    run = subprocess.run([sys.executable, "-m", "rail_dyn", "campaign",
                          str(_spec_file(tmp_path, SMALL)), "--out", str(tmp_path / "serial"),
                          "--serial"], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 0 and "8 cases run" in run.stdout, run.stderr
    par = run_campaign(spec, tmp_path / "dask", workers=2, progress=False)
    assert par["done"] == 8 and not par["failed"]
    a, b = _rows(tmp_path / "serial"), _rows(tmp_path / "dask")
    assert a == b and len(a) == 8 * 4  # four wheel passages a case
    # the flat read by the detector, scored against the truth, in every case
    t = read_results(tmp_path / "dask").to_pylist()
    assert all(r["true_peak_kn"] > 0 and r["level"] in ("OK", "WARN", "ERROR") for r in t)
    again = run_campaign(spec, tmp_path / "dask", workers=2, progress=False)
    assert again["done"] == 0 and again["skipped"] == 8  # nothing is done twice


def _spec_file(tmp_path, data):
    import yaml
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def _case_files(out):
    return sorted((Path(out) / "cases").glob("*.parquet"))


@pytest.mark.slow
def test_a_killed_campaign_resumes_where_it_stopped(tmp_path):
    spec = _spec_file(tmp_path, SMALL)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "rail_dyn", "campaign", str(spec), "--out", str(out),
           "--serial"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=ROOT)
    t0 = time.monotonic()
    while len(_case_files(out)) < 3 and time.monotonic() - t0 < 300:
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    first = {f.name: f.read_bytes() for f in _case_files(out)}
    assert 3 <= len(first) < 8
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 0, run.stderr
    assert f"{8 - len(first)} cases run, {len(first)} already done" in run.stdout
    files = _case_files(out)
    assert len(files) == 8
    assert all(first[n] == (out / "cases" / n).read_bytes() for n in first)  # untouched
    assert len(read_results(out)) == 8 * 4


@pytest.mark.slow
def test_a_worker_killed_mid_campaign_its_cases_rerun_elsewhere(tmp_path):
    import psutil
    spec = _spec_file(tmp_path, dict(SMALL, axes=dict(SMALL["axes"], **{
        "track.pad.stiffness_n_per_m": [1.8e8, 2.2e8]})))  # 16 cases
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "rail_dyn", "campaign", str(spec),
                          "--out", str(out), "--workers", "2"], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, cwd=ROOT, text=True)
    t0 = time.monotonic()
    while len(_case_files(out)) < 2 and time.monotonic() - t0 < 300:
        time.sleep(0.05)
    workers = [c for c in psutil.Process(p.pid).children(recursive=True)
               if "multiprocessing" in " ".join(c.cmdline())]
    assert workers, [c.cmdline() for c in psutil.Process(p.pid).children(recursive=True)]
    victim = max(workers, key=lambda c: c.cpu_percent(0.2))
    victim.send_signal(signal.SIGKILL)
    text, _ = p.communicate(timeout=600)
    assert p.returncode == 0, text
    assert "16 cases run, 0 already done, 0 failed" in text
    assert len(_case_files(out)) == 16 and len(read_results(out)) == 16 * 4


BOOM = '''
from rail_dyn.wayside.impact_detector import DetectorParams, StreamingDetector


class Boom(StreamingDetector):
    """The built-in, raising on a crib load above 250 kN (a hard impact)."""
    Params = DetectorParams

    def feed(self, t, load, accel):
        if max(load) > 250e3:
            raise RuntimeError("boom: load over 250 kN")
        return super().feed(t, load, accel)
'''


@pytest.mark.slow
def test_a_case_that_raises_is_recorded_and_the_campaign_goes_on(tmp_path):
    (tmp_path / "boom.py").write_text(BOOM)
    data = dict(SMALL, detector=f"{tmp_path / 'boom.py'}:Boom")
    spec = spec_from_mapping(data, "boom")
    summ = run_campaign(spec, tmp_path / "out", serial=True, progress=False)
    assert summ["failed"] and summ["done"] + len(summ["failed"]) == 8
    assert all("boom: load over 250 kN" in e for e in summ["failed"].values())
    failed = list((tmp_path / "out" / "failed").glob("*.json"))
    assert {f.stem for f in failed} == set(summ["failed"])
    assert json.loads(failed[0].read_text())["case"]
    assert len(_case_files(tmp_path / "out")) == summ["done"] > 0


def test_the_builtin_campaigns_expand_and_check():
    from rail_dyn.service.campaign import load_spec
    fs = load_spec("flat_speed_sweep")
    assert len(fs.cases) == 80 and fs.axes == ("defects.0.length_m", "speed_kmh")
    dc = load_spec("detector_calibration")
    assert len(dc.cases) == 48
    speeds = [c.overrides["speed_kmh"] for c in dc.cases]
    assert 40 <= min(speeds) and max(speeds) <= 140 and len(set(speeds)) == 48
    assert load_spec("detector_calibration").cases == dc.cases  # seeded
