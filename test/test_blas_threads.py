"""The kernels step on one BLAS thread whatever the process's setting (stepping/blas_threads.py:
OpenBLAS threads only slow the modal kernel's small block products, 12:23 against 4:49 of
wall time for unit_train_100 on this 2-core machine, and change their round-off)."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from rail_dyn.stepping.kernels import have_numba

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip("threadpoolctl")

CODE = textwrap.dedent("""
    import json
    from threadpoolctl import threadpool_info
    from rail_dyn import Simulation, load_scenario
    from rail_dyn.stepping import modal_stepper

    def blas_threads():
        return sorted({i["num_threads"] for i in threadpool_info()
                       if i["user_api"] == "blas"})

    seen = []
    run = modal_stepper.ModalStepper.run

    def observed(self, *a):  # the kernel itself runs unchanged
        seen.append(blas_threads())
        return run(self, *a)

    modal_stepper.ModalStepper.run = observed
    sim = Simulation(load_scenario("wayside_wheel_flat", {"distance_m": 0.3}))
    before = blas_threads()
    sim.record(2000, 18, ("sensors",))
    print(json.dumps({"before": before, "stepping": seen, "after": blas_threads()}))
""")


@pytest.mark.skipif(not have_numba(), reason="numba is not installed")
def test_the_kernels_step_on_one_blas_thread_whatever_the_process_has():
    env = {"OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2", "PATH": "/usr/bin:/bin"}
    p = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                       cwd=ROOT, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert got["before"] == [2] and got["after"] == [2], got   # the process keeps its own
    assert got["stepping"] and all(s == [1] for s in got["stepping"]), got
