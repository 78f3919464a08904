"""The documentation a newcomer reads: the generated references are current, every column and
topic is documented, every link between pages resolves, no page speaks of internal work
items, and the commands of the README and the tutorials run (the long ones with a shorter
run, or checked without running where they take minutes or need ROS 2's own tools)."""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md"] + sorted((ROOT / "docs").rglob("*.md"))
TUTORIALS = [ROOT / "README.md"] + sorted((ROOT / "docs" / "tutorials").glob("*.md"))


def test_the_generated_references_are_current():
    from rail_dyn.service.reference_docs import pages
    for name, text in pages().items():
        path = ROOT / "docs" / "reference" / name
        assert path.read_text() == text, f"regenerate with `make reference` ({path})"


def test_every_campaign_column_and_every_topic_is_documented():
    from msg_adapters.topics import TOPIC_DOCS
    from rail_dyn.model.scenario import load_scenario
    from rail_dyn.service.campaign import spec_from_mapping, run_case
    from rail_dyn.service.campaign_runner import COLUMN_DOCS, _rows_table
    from rail_dyn.service.reference_docs import topic_doc
    from rail_dyn.service.sim_service import service_topics
    spec = spec_from_mapping({"base": "wayside_wheel_flat", "axes": {"speed_kmh": [100.0]},
                              "set": {"distance_m": 2.0}})
    case = spec.cases[0]
    table = _rows_table(spec, case, run_case(spec, case))
    for col in table.column_names:  # a real case's columns, each documented
        assert col in COLUMN_DOCS or f"{col.split('.')[0]}.*" in COLUMN_DOCS, col
    for sc in ("wayside_wheel_flat", "unit_train_100"):
        for t in service_topics(load_scenario(sc), "/rail_dyn").values():
            assert topic_doc(TOPIC_DOCS, t.name), t.name


def test_links_between_pages_resolve():
    bad = []
    for page in PAGES:
        text = page.read_text()
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+://", target) or target.startswith("#"):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve()
            if not dest.exists():
                bad.append(f"{page.relative_to(ROOT)}: {target}")
            elif anchor and dest.suffix == ".md":
                heads = {re.sub(r"[^a-z0-9 -]", "", h.lower()).strip().replace(" ", "-")
                         for h in re.findall(r"^#+ (.+)$", dest.read_text(), re.M)}
                if anchor not in heads:
                    bad.append(f"{page.relative_to(ROOT)}: {target} (no such heading)")
    assert not bad, bad


WORK_LOG = re.compile(r"\bissues? \d+|\bthis stop\b|\bearlier stop\b|\bthis session\b|"
                      r"\blast session\b", re.I)


def test_no_page_code_or_message_speaks_of_internal_work_items():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    hits = []
    for f in files:
        if not f.endswith((".md", ".py", ".yaml", ".xml", ".cfg", ".js")) or f.startswith(
                "bags/"):
            continue
        text = (ROOT / f).read_text(errors="replace")
        if f == "test/test_docs.py":
            continue
        hits += [f"{f}: {m.group(0)}" for m in WORK_LOG.finditer(text)]
    assert not hits, hits


def _blocks(page: Path):
    """(line, command) of each shell line in ```sh / ```bash blocks; heredocs kept whole."""
    text = page.read_text()
    for block in re.findall(r"```(?:sh|bash)\n(.*?)```", text, re.S):
        lines = block.splitlines()
        i = 0
        while i < len(lines):
            line = lines[i]
            m = re.search(r"<<'(\w+)'", line)
            if m:  # a heredoc: the lines up to its end marker
                end = lines.index(m.group(1), i)
                yield "\n".join(lines[i:end + 1])
                i = end + 1
                continue
            while line.endswith("\\"):
                i += 1
                line = line[:-1] + lines[i]
            yield line
            i += 1


#: commands shown but not run here: ROS 2's own tools (no wheels), the workspace set-up, make
NOT_HERE = ("ros2 ", "colcon ", "rosdep ", "mkdir -p ~/ws", "cd ~/ws", "source ", "pip ",
            "make ", "git ")
#: minutes of CPU each, or the rclpy nodes (run end to end by test_ros_nodes and
#: test_foxglove): checked (parsed, inputs loaded, every case built) without running
LONG = ("campaign detector_comparison", "campaign site_layout_study", "campaign site_pod_study",
        "campaign site_day", "campaign flat_speed_sweep", "run unit_train_100",
        "run short_mixed_5", "rail-dyn wayside")
#: after a long command: what reads its output
NEEDS_LONG = ("evaluate out/cmp", "plot-campaign out/cmp", "evaluate out/layout",
              "plot-campaign out/layout", "evaluate out/pod", "evaluate out/day",
              "plot-campaign out/day", "evaluate out/sweep", "plot-campaign out/sweep",
              "detect out/unit_train", "detect out/short_train")


def _shorter(cmd: str) -> str:
    """A one-truck run of the wayside zone over a shorter stretch; a paced run unpaced."""
    cmd = re.sub(r"--real-time-factor [0-9.]+", "", cmd)
    if re.search(r"rail-dyn (run|wayside) wayside_wheel_flat", cmd):
        cmd += " --set distance_m=3.0"
    cmd = cmd.replace("--foxglove-wait 60", "").replace("--foxglove ", "--foxglove 127.0.0.1:0 ")
    return cmd


def _check_long(cmd: str) -> None:
    from rail_dyn.model.scenario import load_scenario
    from rail_dyn.service.campaign import load_spec
    from rail_dyn.service.cli import build_parser, parse_sets
    args = build_parser().parse_args(shlex.split(cmd.split("#")[0])[1:])
    if args.command == "campaign":
        load_spec(args.spec, allow_long=True, overrides=parse_sets(args.set))
    else:
        load_scenario(args.scenario, parse_sets(args.set))


@pytest.mark.slow
@pytest.mark.parametrize("page", TUTORIALS, ids=lambda p: p.stem)
def test_the_commands_of_the_readme_and_the_tutorials_run(tmp_path, page):
    for name in ("bags", "examples", "config"):
        (tmp_path / name).symlink_to(ROOT / name)
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}"
                                f"{os.environ.get('PATH', '')}")
    ran = 0
    for cmd in _blocks(page):
        line = cmd.strip()
        if not line or line.startswith("#") or line.startswith(NOT_HERE):
            continue
        if any(k in line for k in NEEDS_LONG):
            continue
        if any(k in line for k in LONG):
            _check_long(line)
            continue
        if line.startswith("rail-dyn campaign"):  # the tutorial's own: one of its points,
            # in this process (the LocalCluster's start is tested by test_campaign)
            line += (" --set repeat=1 --set 'axes.speed_kmh=[80.0]' --set "
                     "'axes.defects.0.length_m=[0.08]' --serial")
        r = subprocess.run(_shorter(line), shell=True, cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, f"{page.name}: {line}\n{r.stdout[-2000:]}{r.stderr[-3000:]}"
        ran += 1
    for code in re.findall(r"```python\n(.*?)```", page.read_text(), re.S):
        if not code.startswith("import"):
            continue  # a fragment (inside a node of your own), not a script
        r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, f"{page.name}: python block\n{r.stderr[-3000:]}"
        ran += 1
    assert ran >= 2, f"{page.name}: only {ran} commands ran"


def test_package_xml_setup_py_the_module_and_the_changelog_carry_one_version():
    import rail_dyn
    xml = re.search(r"<version>([^<]+)</version>", (ROOT / "package.xml").read_text()).group(1)
    setup = re.search(r'version="([^"]+)"', (ROOT / "setup.py").read_text()).group(1)
    top = re.search(r"^## (\S+)", (ROOT / "CHANGELOG.md").read_text(), re.M).group(1)
    assert xml == setup == rail_dyn.__version__ == top, (xml, setup, rail_dyn.__version__, top)
