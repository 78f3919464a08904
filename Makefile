# Two entry points for a new user (README): `make demo` and `make test`.
# Each creates its own virtual environment in .venv (needs python3 >= 3.11 with venv).
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= out

.PHONY: demo test test-fast validation params reference clean example-bag

$(VENV)/.installed: setup.py
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,plots,dds,fast,campaign,foxglove]'
	$(PY) -m pip install --quiet -e '.[ros]' || echo "rail_dyn: ROS 2 Jazzy wheels (the ros \
	extra) did not install here: the rclpy nodes are skipped; the rest runs without ROS"
	touch $@

# The main job, no ROS install needed (Jazzy's rclpy comes as wheels into .venv): the rclpy
# simulator and impact detector nodes on the paper's flat over a wayside zone -> live
# wayside/impacts + MCAP bag -> scored report -> PNG plots (and the paper-style plots of the
# flat run). Where the wheels cannot install, the same without ROS: rail-dyn run + detect.
demo: $(VENV)/.installed
	rm -rf $(OUT)/wayside_wheel_flat_bag
	if $(PY) -c 'import rclpy' 2>/dev/null; then \
	  $(VENV)/bin/rail-dyn wayside wayside_wheel_flat --out $(OUT)/wayside_wheel_flat_bag \
	    --plots $(OUT)/plots; \
	else \
	  $(VENV)/bin/rail-dyn run wayside_wheel_flat --out $(OUT)/wayside_wheel_flat_bag && \
	  $(VENV)/bin/rail-dyn detect $(OUT)/wayside_wheel_flat_bag --plots $(OUT)/plots; \
	fi
	$(VENV)/bin/rail-dyn simulate paper_wheel_flat --plots $(OUT)/plots

# The example bag in bags/ (a test regenerates it and compares every message)
example-bag: $(VENV)/.installed
	rm -rf bags/wayside_wheel_flat
	$(VENV)/bin/rail-dyn run wayside_wheel_flat --set integrator.kernel=reference --out bags/wayside_wheel_flat
	$(PY) -c 'import json, platform, numpy, scipy; print(json.dumps({"numpy": numpy.__version__, "scipy": scipy.__version__, "machine": platform.machine()}))' > bags/wayside_wheel_flat.made_with.json

# two pytest-xdist workers: half the suite waits on DDS discovery, paced runs and process
# start-ups, so the other core runs the numerical tests meanwhile; every test with DDS traffic
# is in the group "dds", which one worker runs in order (setup.cfg). BLAS single-threaded: two
# workers already use both cores, and OpenBLAS threads spinning against them made the train
# tests' eigensolves 10x slower (155 s for a 16 s fixture, measured)
TEST_WORKERS ?= 2
test: $(VENV)/.installed
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 $(PY) -m pytest -q -ra --run-slow -n $(TEST_WORKERS) --dist loadgroup --durations=25

test-fast: $(VENV)/.installed
	$(PY) -m pytest -q -ra

validation: $(VENV)/.installed
	$(PY) -m rail_dyn.validation.report --out docs

# the generated reference pages (a test checks them current)
reference: $(VENV)/.installed
	$(PY) -m rail_dyn.service.reference_docs docs/reference

params: $(VENV)/.installed
	$(VENV)/bin/rail-dyn params > config/paper_parameters.yaml

clean:
	rm -rf $(VENV) $(OUT) *.egg-info
