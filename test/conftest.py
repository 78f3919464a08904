"""Shared by the test modules: reference-kernel runs, computed once a session (the slow pure
Python/scipy path that the compiled and modal kernels are checked against)."""

import pytest

from rail_dyn import Simulation, load_scenario

_REFERENCE: dict = {}


def reference_run(name: str, every: int = 5, **overrides):
    """The reference kernel's :class:`~rail_dyn.outputs.Result` of scenario ``name`` with
    ``overrides`` (and no sleeper outputs), run once a session; callers must not modify it."""
    key = (name, every, tuple(sorted(overrides.items())))
    if key not in _REFERENCE:
        ov = dict(overrides, **{"integrator.kernel": "reference", "output.sleepers": False})
        _REFERENCE[key] = Simulation(load_scenario(name, ov)).run(every=every)
    return _REFERENCE[key]


@pytest.fixture(scope="session")
def reference():
    return reference_run
