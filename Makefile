# learnfly: `make demo` runs the main job, `make test` runs the tests.
# Both create .venv and install the project into it on first use.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[dev,cluster,mocap]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/gcs fly missions/eight_antx_silc.yaml --spawn

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -c "from fcu_sim.harness import compile_kernels; compile_kernels()"  # fill numba's cache once
	$(PY) -c "from fcu_sim.batch import compile_batch_kernel; compile_batch_kernel()"  # the batch kernel too (~100 s the first time)
	$(PY) -m pytest -q -n 2

bench: $(STAMP)
	$(PY) benchmarks/sim_speed.py

clean:
	rm -rf $(VENV) build *.egg-info
