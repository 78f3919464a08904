"""The modal basis on disk (basis_cache.py): a second set-up loads what the first computed,
with the same answers; a damaged file is recomputed; RAIL_DYN_CACHE=off writes nothing."""

import numpy as np
import pytest

from rail_dyn.stepping import modal_stepper
from rail_dyn.stepping.kernels import have_numba
from rail_dyn.model.scenario import load_scenario
from rail_dyn.stepping.simulation import Simulation

pytestmark = pytest.mark.skipif(not have_numba(), reason="the modal kernel needs numba")


def _run(steps=400):
    modal_stepper._BASES.clear()  # the in-memory cache would hide the disk
    sim = Simulation(load_scenario("paper_steady_state", {"track.window_sleepers": 12}))
    sim.step(steps)
    return sim


def test_second_set_up_loads_the_basis_and_gives_the_same_answers(tmp_path, monkeypatch):
    monkeypatch.setenv("RAIL_DYN_CACHE", str(tmp_path))
    first = _run()
    files = list(tmp_path.glob("modal-basis-*.npz"))
    assert len(files) == 1
    calls = []
    monkeypatch.setattr(modal_stepper, "modal_basis",
                        lambda *a, **k: calls.append(1) or None)
    second = _run()
    assert not calls, "the basis was recomputed, not loaded"
    b1, b2 = first._md.basis, second._md.basis
    assert np.array_equal(b1.s, b2.s) and np.array_equal(b1.P, b2.P)
    assert np.array_equal(first.peak_force, second.peak_force)
    assert np.array_equal(first.uv, second.uv)


def test_damaged_file_is_recomputed_and_off_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("RAIL_DYN_CACHE", str(tmp_path))
    ref = _run()
    (path,) = tmp_path.glob("modal-basis-*.npz")
    path.write_bytes(path.read_bytes()[:1000])  # a truncated file
    again = _run()
    assert np.array_equal(ref.uv, again.uv)
    assert path.stat().st_size > 100_000  # replaced by a whole one
    off = tmp_path / "off"
    monkeypatch.setenv("RAIL_DYN_CACHE", "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(off))
    _run(10)
    assert not off.exists()
