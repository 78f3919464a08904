"""The package as users install it, not as the source tree imports it: a wheel (`pip wheel .`)
installed into a fresh virtual environment outside the source tree, and a plain `colcon
build` (no --symlink-install) of a workspace holding a copy of the package. Both must hold
every module and run the command line and both node executables from where they were
installed. Slow: a venv and its dependencies (pip's cache) take 20-60 s."""

import os
import signal
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# in the DDS group: its nodes talk on DDS, and its pip and colcon load the machine (beside
# the DDS tests a reliable /diagnostics sample was lost once); a domain range of its own
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("dds")]


def _have_rclpy() -> bool:
    import importlib.util
    return importlib.util.find_spec("rclpy") is not None


def _source_modules() -> set[str]:
    """Every module of the two top-level packages, as paths relative to the root."""
    out = set()
    for pkg in ("rail_dyn", "msg_adapters"):
        out |= {str(p.relative_to(ROOT)) for p in (ROOT / pkg).rglob("*.py")
                if "__pycache__" not in p.parts}
    return out


def _run(args, cwd, env=None, timeout=600):
    p = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True,
                       timeout=timeout)
    assert p.returncode == 0, f"{args}: rc {p.returncode}\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv bin directory, wheel path, work directory outside the source tree)."""
    base = tmp_path_factory.mktemp("install")
    wheels = base / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
          "-w", str(wheels), str(ROOT)], cwd=base)
    (wheel,) = wheels.glob("rail_dyn-*.whl")
    env_dir = base / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    extra = "[ros]" if _have_rclpy() else ""
    _run([str(env_dir / "bin" / "python"), "-m", "pip", "install", "-q",
          f"{wheel}{extra}", "colcon-core", "colcon-ros"], cwd=base)
    work = base / "work"
    work.mkdir()
    return env_dir / "bin", wheel, work


def _clean_env(bin_dir: Path, **extra) -> dict:
    """No PYTHONPATH and no source tree on the path: only what was installed."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    env.update(ROS_DOMAIN_ID=str(125 + os.getpid() % 25),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1", **extra)
    return env


def test_the_wheel_holds_every_module(installed):
    _, wheel, _ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = sorted(_source_modules() - names)
    assert not missing, f"{wheel.name} lacks {missing}"
    assert any(n.startswith("rail_dyn/scenarios/") and n.endswith(".yaml") for n in names)
    assert any(n.endswith("share/rail_dyn/package.xml") for n in names)


def test_the_installed_wheel_runs_outside_the_source_tree(installed):
    bin_dir, _, work = installed
    env = _clean_env(bin_dir)
    where = _run([str(bin_dir / "python"), "-c", "import rail_dyn, msg_adapters; "
                  "print(rail_dyn.__file__, msg_adapters.__file__)"], cwd=work, env=env)
    assert str(ROOT) not in where.stdout and "site-packages" in where.stdout, where.stdout
    _run([str(bin_dir / "rail-dyn"), "run", "wayside_wheel_flat", "--set", "distance_m=0.3",
          "--out", "bag"], cwd=work, env=env)
    det = _run([str(bin_dir / "rail-dyn"), "detect", "bag"], cwd=work, env=env)
    assert "wheel passages" in det.stdout
    _run([str(bin_dir / "rail-dyn"), "campaign", "--help"], cwd=work, env=env)


@pytest.mark.skipif(not _have_rclpy(), reason="rclpy (the ros extra) is not installed here")
def test_the_installed_node_executables_start_and_run(installed):
    bin_dir, _, work = installed
    env = _clean_env(bin_dir)
    sim = _run([str(bin_dir / "rail_dyn_simulator"), "--ros-args", "-r", "__ns:=/inst",
                "-p", "distance_m:=0.05", "-p", "match_wait_s:=0.1",
                "-p", "record_bag:=node_bag"], cwd=work, env=env, timeout=300)
    assert (work / "node_bag" / "metadata.yaml").is_file(), sim.stdout + sim.stderr
    det = subprocess.Popen([str(bin_dir / "rail_dyn_impact_detector"), "--ros-args", "-r",
                            "__ns:=/inst"], cwd=work, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    lines = []
    for line in det.stdout:  # its first log line: it imported and built its subscriptions
        lines.append(line)
        if "listening on" in line or "Traceback" in line:
            break
    det.send_signal(signal.SIGINT)
    out = "".join(lines) + det.communicate(timeout=60)[0]
    assert "Traceback" not in out and "ModuleNotFoundError" not in out, out
    assert det.returncode in (0, 130), out


def test_a_plain_colcon_build_installs_every_module(installed, tmp_path):
    """`colcon build` without --symlink-install copies the package into install/: the
    modules, the data and the executables where `ros2 run` looks (lib/rail_dyn)."""
    bin_dir, _, _ = installed
    src = tmp_path / "ws" / "src" / "rail_dyn"
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    for f in files:
        if (ROOT / f).is_file():
            (src / f).parent.mkdir(parents=True, exist_ok=True)
            (src / f).write_bytes((ROOT / f).read_bytes())
    env = _clean_env(bin_dir)
    _run([str(bin_dir / "colcon"), "build"], cwd=tmp_path / "ws", env=env)
    prefix = tmp_path / "ws" / "install" / "rail_dyn"
    (site,) = prefix.glob("lib/python*/site-packages")
    installed_mods = {str(p.relative_to(site)) for p in site.rglob("*.py")}
    missing = sorted(_source_modules() - installed_mods)
    assert not missing, f"colcon build left out {missing}"
    assert (prefix / "lib" / "rail_dyn" / "rail_dyn_simulator").is_file()
    assert (prefix / "share" / "rail_dyn" / "package.xml").is_file()
    run_env = dict(env, PYTHONPATH=str(site))
    _run([str(prefix / "lib" / "rail_dyn" / "rail-dyn"), "run", "wayside_wheel_flat", "--set",
          "distance_m=0.2", "--out", str(tmp_path / "colcon_bag")], cwd=tmp_path, env=run_env)


def test_every_rosdep_key_is_known():
    """package.xml's keys: ROS packages of Jazzy or system keys of rosdep's base/python
    lists. The lists are not reachable from here, so the keys that are not ROS packages are
    checked against the ones verified by hand in the public rosdistro (rosdep/python.yaml,
    2026-08): a new key must be added to this list after checking it there."""
    import xml.etree.ElementTree as ET
    known_system = {"python3-numpy", "python3-scipy", "python3-yaml", "python3-matplotlib",
                    "python3-pytest"}
    deps = [e.text for e in ET.parse(ROOT / "package.xml").getroot()
            if e.tag.endswith("depend")]
    system = [d for d in deps if d.startswith("python3-")]
    assert set(system) <= known_system, sorted(set(system) - known_system)
