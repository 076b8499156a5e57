# Every target installs what it needs into .venv first, so a fresh clone needs only python3.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install test bench bench-cpu clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	@# Compile the engine's numba kernels into numba's disk cache now, once (tens of CPU seconds),
	@# so that the first solve after an install loads them instead of compiling for a minute.
	OMP_NUM_THREADS=1 $(PY) -c "from toppbench.methods.integration import warm_up; warm_up()"
	touch $(STAMP)

# pytest exits 5 when it collected no test; make treats any non-zero exit as failure.
test: $(STAMP)
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 $(PY) -m pytest -q

# The default suite on two worker processes, then its report and figures under results/default/.
bench: $(STAMP)
	@start=$$(date +%s); \
	$(VENV)/bin/toppbench run --suite default --jobs 2 && \
	$(VENV)/bin/toppbench plot --suite default && \
	$(VENV)/bin/toppbench report --suite default && \
	echo "make bench: total $$(( $$(date +%s) - start )) s"

# pytest-benchmark CPU cases (tests/benchmarks, not part of make test); JSON and ratios under results/cpu/.
bench-cpu: $(STAMP)
	mkdir -p results/cpu
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 $(PY) -m pytest tests/benchmarks -q -o addopts="" \
		--benchmark-timer=time.process_time --benchmark-json=results/cpu/benchmark.json
	$(PY) -m toppbench.experiments.cpu_ratios results/cpu/benchmark.json

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
