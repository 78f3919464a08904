"""Faults a user meets, each end to end: so far a run that blows up numerically."""

import math
import subprocess
import sys
from pathlib import Path

import pytest

from msg_adapters.bag import read_bag
from msg_adapters.typestore import deserialize
from rail_dyn import Simulation, load_scenario
from rail_dyn.model.errors import SimulationDiverged
from rail_dyn.stepping.kernels import have_numba
from rail_dyn.stepping.simulation import DIVERGED_FORCE_RATIO

ROOT = Path(__file__).resolve().parents[1]
#: a 0.4 m flat hit early: the sub-spring contact cannot follow it and the forces grow without
#: bound (2e299 kN in the issue's run). Validation refuses it now (over 0.2 m); the guard tests
#: lift that bound to reach the guard behind it
BLOW_UP = {"defects.0.length_m": 0.4, "defects.0.first_contact_m": 0.05, "distance_m": 0.5}


def test_simulation_stops_with_the_step_time_and_likely_cause(monkeypatch):
    import rail_dyn.model.scenario
    monkeypatch.setattr(rail_dyn.model.scenario, "MAX_FLAT_LENGTH_M", 1.0)  # past validation
    sim = Simulation(load_scenario("paper_wheel_flat", BLOW_UP))
    with pytest.raises(SimulationDiverged) as info:
        sim.run()
    msg = str(info.value)
    assert "diverged by step" in msg and "t = " in msg and "dt_s" in msg
    assert not math.isinf(float(max(sim.peak_force))) or "non-finite" in msg


def test_rail_dyn_run_exits_3_with_one_line_and_a_complete_bag_of_good_samples(tmp_path):
    out = tmp_path / "bag"
    sets = [a for k, v in BLOW_UP.items() for a in ("--set", f"{k}={v}")]
    # validation now refuses this flat: lift its bound, as a case it misses would
    code = ("import sys, rail_dyn.model.scenario as s; s.MAX_FLAT_LENGTH_M = 1.0; "
            "from rail_dyn.service.cli import main; sys.exit(main(sys.argv[1:]))")
    p = subprocess.run([sys.executable, "-c", code, "run", "paper_wheel_flat", *sets,
                        "--out", str(out)], capture_output=True, text=True, cwd=ROOT,
                       timeout=600)
    assert p.returncode == 3, p.stderr
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("rail-dyn: error:")]
    assert len(errors) == 1 and "diverged" in errors[0] and "Traceback" not in p.stderr
    msgs = list(read_bag(out))  # complete: summary, indexes
    static = load_scenario("paper_wheel_flat").vehicle.static_wheel_load()
    forces = [deserialize(m.type, m.data).wrench.force.z for m in msgs
              if m.type.endswith("WrenchStamped")]
    assert forces and all(math.isfinite(f) and f <= DIVERGED_FORCE_RATIO * static
                          for f in forces)
    diags = [deserialize(m.type, m.data) for m in msgs if m.topic == "/diagnostics"]
    last = diags[-1].status[0]
    level = last.level if isinstance(last.level, int) else last.level[0]
    assert level == 2 and "diverged" in last.message  # ERROR
    assert msgs[-1].log_time_ns == max(m.log_time_ns for m in msgs)


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "rail_dyn", *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=timeout)


def test_existing_output_bag_is_refused_in_one_line(tmp_path):
    out = tmp_path / "bag"
    out.mkdir()
    p = _cli("run", "wayside_wheel_flat", "--out", str(out))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().startswith("rail-dyn: error:") and "exists" in p.stderr
    assert "outputs every" not in p.stdout  # refused before the set-up


def test_a_damaged_chunk_is_an_error_never_data(tmp_path):
    from mcap.reader import make_reader

    from msg_adapters.bag import BagError, mcap_path
    bag = tmp_path / "bag"
    assert _cli("run", "wayside_wheel_flat", "--set", "distance_m=0.6", "--out",
                str(bag)).returncode == 0
    path = mcap_path(bag)
    with open(path, "rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[2]
    raw = bytearray(path.read_bytes())
    raw[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0x10  # one bit, mid-chunk
    path.write_bytes(bytes(raw))
    with pytest.raises(BagError, match="damaged"):
        list(read_bag(bag))
    p = _cli("detect", str(bag))
    assert p.returncode == 2 and "Traceback" not in p.stderr and "damaged" in p.stderr


BOMB = """description: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]
b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]
e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]
f: [*e, *e, *e, *e, *e, *e, *e, *e, *e]
"""


@pytest.mark.parametrize("content,match", [
    (BOMB, "alias"),
    ("description: " + "x" * 20_000 + "\n", "at most 10000"),
    ("", "empty"),
    ("speed_kmh: [1\n", "not valid YAML"),
    (b"\x89PNG\r\n\x1a\n\x00\x00", "UTF-8"),
])
def test_scenario_files_within_limits_or_one_clear_error(tmp_path, content, match):
    from rail_dyn.model.errors import ScenarioError
    path = tmp_path / "s.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    with pytest.raises(ScenarioError, match=match) as info:
        load_scenario(str(path))
    assert len(str(info.value)) < 600  # never the whole value


def test_a_directory_or_a_bad_set_value_is_one_line(tmp_path):
    from rail_dyn.model.errors import ScenarioError
    with pytest.raises(ScenarioError, match="directory"):
        load_scenario(str(tmp_path))
    p = _cli("run", "wayside_wheel_flat", "--set", "speed_kmh=[1", "--out",
             str(tmp_path / "b"))
    assert p.returncode == 2 and "Traceback" not in p.stderr and "--set speed_kmh" in p.stderr


@pytest.mark.parametrize("name", ["a b", "x/../y", "", "3crib", "crib__3", "c-1"])
def test_sensor_names_are_ros_name_tokens(name):
    from rail_dyn.model.errors import ScenarioError
    with pytest.raises(ScenarioError, match=r"sensors\[0\]\.name"):
        load_scenario("paper_wheel_flat", {"sensors": [
            {"name": name, "kind": "rail", "rail": "left", "chainage_m": 1.0}]})


@pytest.mark.parametrize("ns", ["a b/../x", "/rail_dyn//x", "1site", "a__b"])
def test_bad_namespaces_are_refused_before_any_work(tmp_path, ns):
    p = _cli("run", "wayside_wheel_flat", "--namespace", ns, "--out", str(tmp_path / "b"))
    assert p.returncode == 2 and "--namespace" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "b").exists()


def test_good_namespaces_pass():
    from msg_adapters.topics import namespace_problem
    assert all(namespace_problem(n) is None for n in ("rail_dyn", "/rail_dyn", "/site_2/a", ""))


def test_a_copied_bag_is_found_by_its_metadata(tmp_path):
    import shutil
    src = ROOT / "bags" / "wayside_wheel_flat"
    copy = tmp_path / "copied"
    shutil.copytree(src, copy)
    assert sum(1 for _ in read_bag(copy)) == sum(1 for _ in read_bag(src))
    p = _cli("detect", str(copy), "--json")
    assert p.returncode == 0, p.stderr
    (copy / "metadata.yaml").unlink()  # no metadata: the only .mcap there
    assert sum(1 for _ in read_bag(copy)) > 10000


def test_silent_accepts_are_refused_or_said():
    from rail_dyn.model.errors import ScenarioError, ScenarioWarning
    from rail_dyn.service.sim_service import SimulatorService
    sc = load_scenario("wayside_wheel_flat")
    with pytest.raises(ScenarioError, match=r"output_rate_hz: got 1e\+06; allowed: <= 1/dt_s"):
        SimulatorService(sc, output_rate_hz=1e6)
    with pytest.raises(ScenarioError, match="list index -1"):
        load_scenario("paper_wheel_flat", {"defects.-1.length_m": 0.03})
    with pytest.raises(ScenarioError, match=r"defects\[0\]\.type: got \['wheel_flat'\]"):
        load_scenario("paper_wheel_flat", {"defects.0.type": ["wheel_flat"]})
    with pytest.warns(ScenarioWarning, match="never reaches"):
        load_scenario("paper_wheel_flat", {"distance_m": 0.5})


def test_output_paths_are_checked_before_the_run(tmp_path):
    p = _cli("simulate", "paper_wheel_flat", "--npz", str(tmp_path / "no" / "r.npz"))
    assert p.returncode == 2 and "--npz" in p.stderr and "steps in" not in p.stdout
    a_file = tmp_path / "f"
    a_file.write_text("x")
    p = _cli("run", "wayside_wheel_flat", "--out", str(a_file / "bag"))
    assert p.returncode == 2 and "not writable" in p.stderr and "outputs every" not in p.stdout
    p = _cli("simulate", "paper_wheel_flat", "--set", "distance_m=0.3")
    assert p.returncode == 0 and "rail-dyn: warning:" in p.stderr and "never reaches" in p.stderr


@pytest.mark.slow
@pytest.mark.skipif(not have_numba(), reason="numba is not installed: the compiled kernel "
                    "this run asks for needs it (pip install numba, the fast extra)")
def test_double_ctrl_c_leaves_metadata_true(tmp_path):
    import signal
    import time

    import yaml
    out = tmp_path / "bag"
    p = subprocess.Popen([sys.executable, "-m", "rail_dyn", "run", "wayside_wheel_flat",
                          "--set", "integrator.kernel=compiled", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    from msg_adapters.bag import mcap_path
    t0 = time.monotonic()
    while not (mcap_path(out).exists() and mcap_path(out).stat().st_size > 300_000):
        assert time.monotonic() - t0 < 120 and p.poll() is None
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    time.sleep(0.005)
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=60)
    assert p.returncode == 130
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == sum(1 for _ in read_bag(out)) > 0


def test_a_crib_is_named_by_its_place():
    from rail_dyn.model.errors import ScenarioError
    with pytest.raises(ScenarioError, match=r"sensors\[0\]\.name: got 'c'.*'crib_1_left'"):
        load_scenario("wayside_wheel_flat", {"sensors": [
            {"name": "c", "kind": "crib", "rail": "left", "sleeper_index": 1}]})


def _damaged_copy(tmp_path, chunk_no=10):
    """The example bag with one bit flipped in the middle of chunk ``chunk_no``: (bag, the
    original file's bytes, messages in that chunk's time range)."""
    import shutil

    from mcap.reader import make_reader

    from msg_adapters.bag import find_mcap
    bag = tmp_path / "bag"
    shutil.copytree(ROOT / "bags" / "wayside_wheel_flat", bag)
    path = find_mcap(bag)
    with open(path, "rb") as f:
        ci = make_reader(f).get_summary().chunk_indexes[chunk_no]
    raw = bytearray(path.read_bytes())
    # the first bit from the chunk's middle whose flip its CRC sees (a flip in zstd's
    # padding or an unused code can decompress to the same records)
    at = ci.chunk_start_offset + ci.chunk_length // 2
    while not _chunk_damaged(raw, ci, at):
        at += 1
    raw[at] ^= 0x04
    path.write_bytes(bytes(raw))
    return bag, bytes(raw), ci


def _chunk_damaged(raw: bytearray, ci, at: int) -> bool:
    """Whether flipping bit 2 of byte ``at`` makes chunk ``ci`` fail its CRC (or not
    decompress)."""
    import struct
    import zlib

    import zstandard
    rec = bytearray(raw[ci.chunk_start_offset:ci.chunk_start_offset + ci.chunk_length])
    rec[at - ci.chunk_start_offset] ^= 0x04
    body = bytes(rec[9:])
    size, crc = struct.unpack_from("<QI", body, 16)
    n = struct.unpack_from("<I", body, 28)[0]
    data = body[32 + n + 8:]
    try:
        out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    except zstandard.ZstdError:
        return True
    return zlib.crc32(out) != crc


def test_recover_keeps_every_intact_chunk_after_a_bad_one_and_says_what_it_dropped(tmp_path):
    bag, damaged, ci = _damaged_copy(tmp_path)
    total = sum(1 for _ in read_bag(ROOT / "bags" / "wayside_wheel_flat"))
    p = _cli("recover", str(bag))
    assert p.returncode == 1, p.stderr  # something was lost: not 0
    assert "dropped: damaged chunk" in p.stderr and f"{ci.message_start_time / 1e9:.6f}" \
        in p.stderr
    kept = list(read_bag(bag))  # complete again: summary, CRCs
    assert total - 2000 < len(kept) < total  # one chunk's messages (~870) lost, no more
    assert (bag / "wayside_wheel_flat_0.mcap.broken").read_bytes() == damaged
    # a second recover finds the bag intact: it touches nothing, the backup stays
    before = {f.name: f.read_bytes() for f in bag.iterdir()}
    p = _cli("recover", str(bag))
    assert p.returncode == 0 and "intact" in p.stdout and "left as it is" in p.stdout
    assert {f.name: f.read_bytes() for f in bag.iterdir()} == before
    assert (bag / "wayside_wheel_flat_0.mcap.broken").read_bytes() == damaged


def test_recover_stopped_before_the_swap_leaves_the_original_and_can_rerun(tmp_path,
                                                                           monkeypatch):
    import msg_adapters.bag as bagmod
    bag, damaged, _ = _damaged_copy(tmp_path, 3)
    path = bagmod.find_mcap(bag)

    def killed(*a, **k):
        raise KeyboardInterrupt  # as a kill would land between writing and swapping
    monkeypatch.setattr(bagmod.os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        bagmod.recover(bag)
    assert path.read_bytes() == damaged  # untouched
    monkeypatch.undo()
    rep = bagmod.recover(bag)
    assert rep.kept > 40_000 and len(rep.dropped) == 1
    assert sum(1 for _ in read_bag(bag)) == rep.kept


def test_a_damaged_summary_is_an_error(tmp_path):
    import shutil

    from msg_adapters.bag import BagError, find_mcap
    bag = tmp_path / "bag"
    shutil.copytree(ROOT / "bags" / "wayside_wheel_flat", bag)
    path = find_mcap(bag)
    raw = bytearray(path.read_bytes())
    raw[-8 - 29 - 200] ^= 0x01  # inside the summary, before the footer
    path.write_bytes(bytes(raw))
    with pytest.raises(BagError, match="damaged summary"):
        list(read_bag(bag))


@pytest.mark.parametrize("content", [b"", b"not an mcap file at all", b"\x89MCAP0\r\n"])
def test_recover_of_an_empty_or_foreign_file_is_one_line_and_leaves_it(tmp_path, content):
    bag = tmp_path / "bag"
    bag.mkdir()
    f = bag / "bag_0.mcap"
    f.write_bytes(content)
    p = _cli("recover", str(bag))
    assert p.returncode in (0, 2) and "Traceback" not in p.stderr, p.stderr  # 0: magic only
    assert f.read_bytes() == content or (bag / "bag_0.mcap.broken").read_bytes() == content


def _state_history(scenario: str, pieces: int, shift: int) -> list:
    """Hashes of the vehicle and modal state after each kernel call of the service's stepping
    (blocks of 256 outputs), with ``shift`` arrays of junk allocated first so that the arrays
    of this run lie elsewhere in memory."""
    import hashlib
    import numpy as np
    junk = [np.empty(1 + 97 * k) for k in range(shift)]
    sim = Simulation(load_scenario(scenario))
    seen = []
    check = sim._check_finite

    def record_state():
        check()
        md = sim._md
        seen.append(hashlib.sha1(b"".join(np.ascontiguousarray(a).tobytes() for a in (
            sim.uv, sim.vv, md.er, md.ei, md.br, md.bi))).hexdigest())
    sim._check_finite = record_state
    every = 18
    for _ in range(pieces):
        sim.record(256 * every, every, ("sensors",))
    del junk
    return seen


@pytest.mark.skipif(not have_numba(), reason="numba is not installed: the modal block "
                    "kernel needs it (pip install numba, the fast extra)")
def test_the_block_kernel_does_not_depend_on_where_its_arrays_lie():
    """Identical inputs, arrays at other addresses: the same numbers, bit for bit. (Before the
    fix, 4 of 5 repeats in one process differed from the first after one kernel call.)"""
    runs = [_state_history("wayside_wheel_flat", 2, shift) for shift in (0, 1, 3, 7, 12, 30)]
    assert Simulation(load_scenario("wayside_wheel_flat")).kernel == "modal"
    assert all(r == runs[0] for r in runs[1:]), [sum(a != b for a, b in zip(runs[0], r))
                                                 for r in runs[1:]]


@pytest.mark.slow
def test_identical_runs_give_byte_identical_bags(tmp_path):
    """`rail-dyn run` twice with numba's cache and once compiling its kernels afresh (the
    compiled-in-process kernel gave other numbers than the cached one before the fix): the
    bag directories are equal byte for byte, metadata.yaml included."""
    import os
    bags = []
    for i, env in enumerate(({}, {}, {"NUMBA_CACHE_DIR": str(tmp_path / "fresh_cache")})):
        out = tmp_path / f"run{i}" / "bag"
        out.parent.mkdir()
        p = subprocess.run([sys.executable, "-m", "rail_dyn", "run", "wayside_wheel_flat",
                            "--set", "distance_m=1.0", "--out", str(out)], capture_output=True,
                           text=True, cwd=ROOT, timeout=900, env=dict(os.environ, **env))
        assert p.returncode == 0, p.stderr
        bags.append({f.name: f.read_bytes() for f in sorted(out.iterdir())})
    assert sorted(bags[0]) == ["bag_0.mcap", "metadata.yaml"]
    for other in bags[1:]:
        assert other == bags[0]


def test_a_foreign_bag_or_one_without_sensors_is_one_line_for_detect(tmp_path):
    from msg_adapters import messages as mk
    from msg_adapters.bag import BagError, BagWriter
    from msg_adapters.qos import reliable
    from msg_adapters.topics import Topic
    from msg_adapters.typestore import serialize
    from rail_dyn.model.errors import RailDynError
    assert issubclass(BagError, RailDynError)  # one project base error
    foreign = tmp_path / "foreign"
    topic = Topic("/other/status", "diagnostic_msgs/msg/DiagnosticArray", reliable(10))
    w = BagWriter(foreign)
    w.open([topic])
    for i in range(3):
        w.write(topic, serialize(topic.type, mk.diagnostic_array(i * 1000, [])), i * 1000)
    w.close()
    p = _cli("detect", str(foreign))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "not a rail_dyn bag" in p.stderr and "/other/status" in p.stderr
    plain = tmp_path / "plain"  # a rail_dyn bag of a scenario without wayside sensors
    assert _cli("run", "paper_wheel_flat", "--set", "distance_m=0.02", "--out",
                str(plain)).returncode == 0
    p = _cli("detect", str(plain))
    assert p.returncode == 2 and "Traceback" not in p.stderr and "no such sensors" in p.stderr


def test_a_step_beyond_the_contact_bound_is_refused_before_any_work():
    """dt_s = 1e-4 (the schema's old maximum) gave 1,130 kN on round wheels: refused now,
    naming the bound; the bound itself gives the default step's peaks (measured 0.2 %)."""
    from rail_dyn.model.errors import ScenarioError
    from rail_dyn.model.scenario import default_dt
    sc = load_scenario("wayside_wheel_flat")
    from rail_dyn.model.contact import step_limit_s
    limit = step_limit_s(sc.vehicle, sc.contact, sc.track)
    assert 4e-5 < limit < 8e-5 and sc.dt == default_dt(100.0)
    with pytest.raises(ScenarioError, match=r"dt_s: got 0.0001; allowed: <= 6.01e-05"):
        load_scenario("wayside_wheel_flat", {"dt_s": 1e-4})
    p = _cli("run", "paper_steady_state", "--set", "dt_s=1e-4", "--out", "/nonexistent/x")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "dt_s" in p.stderr
    slow = load_scenario("paper_steady_state", {"speed_kmh": 5})
    assert slow.dt == pytest.approx(limit, abs=1e-9)  # the paper's rule capped
    peaks = []
    for dt in (None, 0.999 * limit):
        sim = Simulation(load_scenario("paper_steady_state", {"dt_s": dt, "distance_m": 1.0,
                                                              "speed_kmh": 100}))
        sim.run()
        peaks.append(max(sim.peak_force))
    assert abs(peaks[1] / peaks[0] - 1) < 0.005, peaks


def test_a_flat_beyond_the_model_is_refused():
    from rail_dyn.model.errors import ScenarioError
    with pytest.raises(ScenarioError, match=r"defects\[0\].length_m: got 0.4; allowed: <= 0.2"):
        load_scenario("paper_wheel_flat", {"defects.0.length_m": 0.4})
    load_scenario("paper_wheel_flat", {"defects.0.length_m": 0.2})


@pytest.mark.parametrize("stage", ["fsync", "link", "replace", "write_metadata"])
def test_recover_killed_at_each_stage_loses_nothing_and_reruns(tmp_path, monkeypatch, stage):
    """recover stopped (as by a kill) after writing the new file, before the backup link,
    before the swap, before metadata.yaml: the original bytes are kept (as the bag's file or
    its backup) and a rerun gives the whole recovered bag."""
    import msg_adapters.bag as bagmod
    bag, damaged, _ = _damaged_copy(tmp_path, 3)
    clean = bagmod.recover(_damaged_copy(tmp_path / "ref", 3)[0]).kept

    def killed(*a, **k):
        raise KeyboardInterrupt
    target = bagmod if stage == "write_metadata" else bagmod.os
    monkeypatch.setattr(target, stage, killed)
    with pytest.raises(KeyboardInterrupt):
        bagmod.recover(bag)
    monkeypatch.undo()
    originals = [p for p in bag.iterdir() if p.read_bytes() == damaged]
    assert originals, sorted(p.name for p in bag.iterdir())  # never lost
    rep = bagmod.recover(bag)
    assert rep.kept == clean == sum(1 for _ in read_bag(bag)) > 40_000
    assert any(p.read_bytes() == damaged for p in bag.iterdir())


@pytest.mark.slow
def test_recover_sigkilled_at_several_moments_reruns(tmp_path):
    """A real SIGKILL of `rail-dyn recover` at several moments: the rerun completes the bag
    with every intact message and the original's bytes are still there."""
    import signal
    import time

    from msg_adapters.bag import recover
    clean = recover(_damaged_copy(tmp_path / "ref", 3)[0]).kept
    for i, delay in enumerate((0.8, 1.1, 1.4, 1.7, 2.0)):  # the run takes about 2 s
        bag, damaged, _ = _damaged_copy(tmp_path / f"k{i}", 3)
        p = subprocess.Popen([sys.executable, "-m", "rail_dyn", "recover", str(bag)],
                             cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=30)
        assert any(q.read_bytes() == damaged for q in bag.iterdir()), delay
        again = _cli("recover", str(bag))
        assert again.returncode in (0, 1), again.stderr
        assert sum(1 for _ in read_bag(bag)) == clean, delay


def test_a_closed_pipe_ends_the_output_quietly():
    """`rail-dyn detect BAG | head -1`: the reader has gone when the report is written; the
    command ends with status 0 and no traceback (a read end closed before the start makes the
    first write fail, every time)."""
    import os
    r, w = os.pipe()
    os.close(r)
    try:
        p = subprocess.run([sys.executable, "-m", "rail_dyn", "detect",
                            str(ROOT / "bags" / "wayside_wheel_flat")], stdout=w,
                           stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=120)
    finally:
        os.close(w)
    assert p.returncode == 0 and "Traceback" not in p.stderr and "Error" not in p.stderr, \
        p.stderr


# ---- the newer surfaces: trains, campaigns, plugins, instruments; jobs that cannot finish


def _one_error(p, *texts):
    """Exit 2, one `rail-dyn: error:` line holding every text, no traceback."""
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("rail-dyn: error:")]
    assert p.returncode == 2 and len(errors) == 1, p.stderr
    assert "Traceback" not in p.stderr, p.stderr
    for t in texts:
        assert t in errors[0], errors[0]
    return errors[0]


def test_bad_scenario_files_are_one_line_before_any_work(tmp_path):
    cases = {
        # the same flat twice on one wheel: a train refuses it, one truck does too
        "dup": ("extends: wayside_wheel_flat\ndefects:\n"
                "  - {type: wheel_flat, wheel: w1_left, length_m: 0.05, first_contact_m: 0.1}\n"
                "  - {type: wheel_flat, wheel: w1_left, length_m: 0.05, first_contact_m: 0.1}\n",
                ["defects[1]: overlaps defects[0] on w1_left"]),
        # YAML 1.1 reads a bare `on` as true: beside a misspelt key it was a traceback
        "onkey": ("extends: wayside_wheel_flat\n"
                  "defects: [{type: wheel_flat, on: w1_left, lenght_m: 0.05}]\n",
                  ["defects[0]: key True is not a name", "quote it"]),
        "extlist": ("extends: listed.yaml\n", ["extends:", "holds a list", "a mapping"]),
        "oversample": ("extends: wayside_wheel_flat\ndistance_m: 0.1\n"
                       "instruments: {enabled: true, oversample: 32}\n",
                       ["instruments.oversample: got 32; allowed: <= 18"]),
        "longname": ("extends: wayside_wheel_flat\nsensors:\n  - {kind: rail, name: "
                     + "a" * 300 + ", rail: left, chainage_m: 2.1}\n",
                     ["sensors[0].name: 300 characters; allowed: at most 64"]),
    }
    (tmp_path / "listed.yaml").write_text("- a\n- b\n")
    for name, (text, want) in cases.items():
        f = tmp_path / f"{name}.yaml"
        f.write_text(text)
        out = tmp_path / f"{name}_bag"
        _one_error(_cli("run", str(f), "--out", str(out)), *want)
        assert not out.exists(), name  # nothing written
    _one_error(_cli("run", "wayside_wheel_flat", "--out", ""), "--out: got ''")


def test_a_train_beyond_half_an_hour_is_refused_with_its_estimate(tmp_path):
    """Two `repeat: 1000` entries get round the 1-1000 limit: 2,000 cars, beyond half an
    hour of CPU (its round groups are stepped once, but each sample of its passage is encoded).
    The run says its estimate and refuses without --allow-long; nothing is written."""
    (tmp_path / "big.yaml").write_text("cars:\n  - {type: coal_286k, load: loaded, repeat: "
                                       "1000}\n  - {type: coal_286k, load: empty, repeat: "
                                       "1000}\n")
    sc = tmp_path / "sc.yaml"
    sc.write_text(f"extends: wayside_wheel_flat\ntrain: {tmp_path / 'big.yaml'}\ndefects: []\n"
                  f"vehicle_start_m: -3.0\ndistance_m: 40000.0\n")
    err = _one_error(_cli("run", str(sc), "--out", str(tmp_path / "bag"), timeout=120),
                     "estimated", "of CPU", "--allow-long")
    import re
    value, unit = re.search(r"estimated ([\d.]+) (min|h) of CPU", err).groups()
    assert float(value) * (1 if unit == "min" else 60) > 30, err
    assert not (tmp_path / "bag").exists()


def test_campaign_jobs_that_cannot_finish_or_outputs_that_are_not_a_campaigns(tmp_path):
    grid = tmp_path / "grid.yaml"
    grid.write_text("base: wayside_wheel_flat\naxes:\n  speed_kmh: {range: [60.0, 140.0], "
                    "num: 1000}\n  track.sleeper.spacing_m: {range: [0.55, 0.65], num: "
                    "1000}\n")
    # refused from the axes' sizes, before checking a single case (it took 90 s in silence)
    _one_error(_cli("campaign", str(grid), "--out", str(tmp_path / "g"), timeout=60),
               "1,000,000 cases", "--allow-long")
    rate = tmp_path / "rate.yaml"
    rate.write_text("base: wayside_wheel_flat\noutput_rate_hz: 1.0e9\naxes:\n"
                    "  speed_kmh: [80.0]\n")
    _one_error(_cli("campaign", str(rate), "--out", str(tmp_path / "r")),
               "output_rate_hz: got 1e+09; allowed: <= 1/dt_s")
    one = tmp_path / "one.yaml"
    one.write_text("base: wayside_wheel_flat\naxes:\n  speed_kmh: [80.0]\n")
    (tmp_path / "afile").write_text("x")
    bag = tmp_path / "bag"
    p = _cli("run", "wayside_wheel_flat", "--set", "distance_m=0.05", "--out", str(bag))
    assert p.returncode == 0, p.stderr
    before = sorted(x.name for x in bag.iterdir())
    for out, text in ((tmp_path / "afile", "is a file"), (bag, "is a bag directory"),
                      ("", "--out: got ''")):
        _one_error(_cli("campaign", str(one), "--out", str(out), "--serial"), text)
    assert sorted(x.name for x in bag.iterdir()) == before  # the bag untouched
    for address, text in (("tcp://127.0.0.1:1", "no Dask scheduler answers"),
                          ("notaurl", "no Dask scheduler answers")):
        _one_error(_cli("campaign", str(one), "--out", str(tmp_path / "s"), "--scheduler",
                        address, timeout=120), f"--scheduler: got {address!r}", text)


@pytest.mark.slow
def test_a_campaign_with_bags_interrupted_between_bag_and_rows_completes(tmp_path):
    """The state an interrupt leaves between a case's bag and its Parquet (a bag and no
    rows; a partial bag beside it): the rerun runs the case again and completes, bags and
    rows; it once failed on the existing bag directory forever."""
    spec = tmp_path / "c.yaml"
    spec.write_text("base: wayside_wheel_flat\naxes:\n  speed_kmh: [80.0, 100.0]\n"
                    "  distance_m: [2.0]\nrecord: {bags: true}\n")
    out = tmp_path / "c"
    p = _cli("campaign", str(spec), "--out", str(out), "--serial")
    assert p.returncode == 0, p.stderr
    ids = sorted(x.stem for x in (out / "cases").glob("*.parquet"))
    assert len(ids) == 2 and sorted(x.name for x in (out / "bags").iterdir()) == ids
    (out / "cases" / f"{ids[0]}.parquet").unlink()          # its rows never written
    (out / "bags" / f".{ids[1]}.partial").mkdir()           # an attempt cut short
    p = _cli("campaign", str(spec), "--out", str(out), "--serial")
    assert p.returncode == 0, p.stderr
    assert "1 cases run, 1 already done, 0 failed" in p.stdout, p.stdout
    assert sorted(x.stem for x in (out / "cases").glob("*.parquet")) == ids
    assert sum(1 for _ in read_bag(out / "bags" / ids[0])) > 0


def test_detect_live_with_no_simulator_stops_after_the_idle_timeout():
    import os
    if importlib_missing("cyclonedds"):
        pytest.skip("detect --live needs cyclonedds: pip install -e '.[dds]'")
    env = dict(os.environ, ROS_DOMAIN_ID=str(100 + os.getpid() % 25),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "detect", "--live",
                        "--idle-timeout", "3", "--wait-for-publisher", "4"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120, env=env)
    _one_error(p, "--live: no simulator published", "within --wait-for-publisher 4 s")


def importlib_missing(name: str) -> bool:
    import importlib.util
    return importlib.util.find_spec(name) is None


def test_a_bag_whose_metadata_names_a_missing_file_says_so(tmp_path):
    bag = tmp_path / "bag"
    p = _cli("run", "wayside_wheel_flat", "--set", "distance_m=0.05", "--out", str(bag))
    assert p.returncode == 0, p.stderr
    next(bag.glob("*.mcap")).unlink()
    _one_error(_cli("detect", str(bag)), "metadata.yaml names bag_0.mcap, which is missing")
    _one_error(_cli("info", str(bag)), "which is missing")


def test_resuming_a_campaign_with_a_changed_detector_is_refused(tmp_path):
    spec = tmp_path / "d.yaml"
    text = ("base: wayside_wheel_flat\naxes:\n  speed_kmh: [80.0]\n  distance_m: [1.0]\n"
            "detectors:\n  - {name: crib, params: {warn_n: WARN}}\n")
    spec.write_text(text.replace("WARN", "289000.0"))
    out = tmp_path / "c"
    p = _cli("campaign", str(spec), "--out", str(out), "--serial")
    assert p.returncode == 0, p.stderr
    rows = sorted(x.read_bytes() for x in (out / "cases").glob("*.parquet"))
    spec.write_text(text.replace("WARN", "250000.0"))  # the old rows do not hold this one
    _one_error(_cli("campaign", str(spec), "--out", str(out), "--serial"),
               "holds another campaign", "detectors")
    assert sorted(x.read_bytes() for x in (out / "cases").glob("*.parquet")) == rows


def test_recover_on_a_full_disk_is_one_line_and_leaves_nothing_behind(tmp_path, monkeypatch):
    """ENOSPC while the recovered file is written (a real full disk: OSError 28 from the
    write): one line, no `.recovering` file left, the original untouched; recover reruns."""
    import errno

    import msg_adapters.bag as bagmod
    from msg_adapters.bag import BagError
    bag, damaged, _ = _damaged_copy(tmp_path, 3)
    path = bagmod.find_mcap(bag)

    def full(self):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(bagmod.McapWriter, "finish", full)
    with pytest.raises(BagError, match="cannot write the recovered file \\(No space left on "
                                       "device\\); the bag is left as it was"):
        bagmod.recover(bag)
    assert path.read_bytes() == damaged
    assert sorted(p.name for p in bag.iterdir()) == sorted(["metadata.yaml", path.name])
    monkeypatch.undo()
    assert bagmod.recover(bag).action == "rewritten"
