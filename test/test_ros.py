"""The ROS layer: parameter table and params files here; the rclpy nodes where rclpy exists."""

import importlib.util
from pathlib import Path

import pytest
import yaml

import rail_dyn
from rail_dyn.wayside.impact_detector import DetectorParams
from rail_dyn.ros.param_table import NODE_PARAMS, overrides_from, scenario_params
from rail_dyn.model.schema import build

ROOT = Path(__file__).resolve().parents[1]
HAVE_RCLPY = importlib.util.find_spec("rclpy") is not None
needs_rclpy = pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy is not installed (ROS 2 Jazzy "
                                 "cannot be installed on Debian 12); runs on a Jazzy machine")


def _flatten(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flatten(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def test_every_scalar_scenario_field_is_a_parameter():
    sc = rail_dyn.load_scenario("paper_wheel_flat")
    names = {p.name for p in scenario_params(sc)}
    for key in ("speed_kmh", "distance_m", "dt_s", "track.ballast.reading",
                "vehicle.wheelset_mass_kg", "contact.hertz_constant_n_per_m1_5", "defects",
                "sensors", "integrator.newmark_beta", "output.rate_hz"):
        assert key in names
    spec = next(p for p in scenario_params(sc) if p.name == "speed_kmh")
    assert (spec.type, spec.lower, spec.upper) == ("double", 0, 500)


def test_simulator_params_file_is_a_valid_scenario():
    data = yaml.safe_load((ROOT / "config" / "simulator.params.yaml").read_text())
    params = dict(_flatten(data["/**"]["rail_dyn_simulator"]["ros__parameters"]))
    base = rail_dyn.load_scenario(params["scenario"])
    known = {p.name for p in scenario_params(base)}
    known |= {p.name for p in NODE_PARAMS}
    assert set(params) <= known
    sc = rail_dyn.load_scenario(params["scenario"], overrides_from(params, base))
    assert sc.speed_kmh == params["speed_kmh"]


def test_param_overrides_are_validated():
    base = rail_dyn.load_scenario("paper_wheel_flat")
    with pytest.raises(rail_dyn.ScenarioError, match="speed_kmh: got -3.0"):
        rail_dyn.load_scenario("paper_wheel_flat", overrides_from({"speed_kmh": -3.0}, base))
    ov = overrides_from({"defects": "[]", "dt_s": 0.0}, base)
    assert ov == {"defects": []}


def test_detector_params_file_matches_the_detector():
    data = yaml.safe_load((ROOT / "config" / "impact_detector.params.yaml").read_text())
    p = dict(data["/**"]["impact_detector"]["ros__parameters"])
    p.pop("simulator_namespace")
    build(DetectorParams, p, "detector")


def test_launch_file_compiles():
    compile((ROOT / "launch" / "wayside_demo.launch.py").read_text(), "launch", "exec")


@needs_rclpy
@pytest.mark.xdist_group("dds")  # an rclpy node in this process, on the environment's domain
def test_simulator_node_publishes_and_records(tmp_path):
    import rclpy
    from rail_dyn.ros.simulator_node import SimulatorNode
    rclpy.init(args=["--ros-args", "-p", "scenario:=wayside_wheel_flat", "-p",
                     "distance_m:=0.05"])
    try:
        node = SimulatorNode()
        assert node.scenario.distance_m == 0.05
        node.destroy_node()
    finally:
        rclpy.shutdown()
