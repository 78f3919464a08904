# Two entry points for a new user (README): `make demo` and `make test`.
# Each creates its own virtual environment in .venv (needs python3 >= 3.11 with venv).
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= out

.PHONY: demo test test-fast validation params clean

$(VENV)/.installed: setup.py
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,plots]'
	touch $@

demo: $(VENV)/.installed
	$(VENV)/bin/rail-dyn simulate paper_wheel_flat --plots $(OUT)/paper_wheel_flat

test: $(VENV)/.installed
	$(PY) -m pytest -q -ra

test-fast: $(VENV)/.installed
	$(PY) -m pytest -q -ra -m "not slow"

validation: $(VENV)/.installed
	$(PY) -m rail_dyn.validation.report --out docs

params: $(VENV)/.installed
	$(VENV)/bin/rail-dyn params > config/paper_parameters.yaml

clean:
	rm -rf $(VENV) $(OUT) *.egg-info
