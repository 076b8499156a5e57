# Every target installs what it needs into .venv first, so a fresh clone needs only python3.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install test test-baseline-cpu lint bench bench-cpu clean

install: $(STAMP)

BINDING := methods/toppra_cpp/binding
$(STAMP): pyproject.toml $(BINDING)/pyproject.toml $(BINDING)/CMakeLists.txt $(BINDING)/src/binding.cpp
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,lint,peers]'
	@# The C++ toppra binding of toppra-cpp (about 1.5 CPU minutes of compiling), where a C++ compiler and
	@# CMake are; without them toppra-cpp answers unsupported. A failing build fails the install.
	@if command -v c++ >/dev/null 2>&1 && command -v cmake >/dev/null 2>&1; then \
		echo "building the C++ toppra binding ($(BINDING))"; \
		$(PY) -m pip install --quiet --no-build-isolation ./$(BINDING); \
	else echo "no C++ compiler or CMake: the C++ toppra binding is not built (toppra-cpp: unsupported)"; fi
	@# Compile the engine's numba kernels into numba's disk cache now, once (tens of CPU seconds),
	@# so that the first solve after an install loads them instead of compiling for a minute.
	OMP_NUM_THREADS=1 $(PY) -c "from toppbench.methods.phase_plane.integrator import warm_up; warm_up()"
	touch $(STAMP)

# pytest exits 5 when it collected no test; make treats any non-zero exit as failure.
test: $(STAMP)
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 $(PY) -m pytest -q

# Static checks: ruff on the sources, mypy on a non-editable installed copy (the package-dir
# mapping hides the package from static tools in a checkout).
LINT_SITE := build/lint-site
lint: $(STAMP)
	$(VENV)/bin/ruff check bench methods robots tests
	rm -rf $(LINT_SITE)
	$(PY) -m pip install --quiet --no-deps --no-build-isolation --no-compile --target $(LINT_SITE) .
	rm -rf build/lib build/bdist.* *.egg-info
	cd $(LINT_SITE) && $(CURDIR)/$(VENV)/bin/mypy --config-file $(CURDIR)/pyproject.toml toppbench

# tests/test_methods again on an emulated baseline x86-64 CPU, where last bits differ from the
# host's: numpy's SIMD dispatch at its X86_V2 baseline (no AVX2/FMA, no AVX-512), OpenBLAS's
# Nehalem kernels, numba's generic target. numba keys its cache by CPU target: its own directory.
BASELINE_CPU := NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4 AVX512_ICL AVX512_SPR" OPENBLAS_CORETYPE=Nehalem \
	NUMBA_CPU_NAME=generic NUMBA_CACHE_DIR=$(abspath $(VENV))/numba-cache-baseline-cpu
test-baseline-cpu: $(STAMP)
	@$(BASELINE_CPU) $(PY) -c "import sys, numba; from numpy._core._multiarray_umath import __cpu_features__ as f; \
	print('baseline CPU: numpy X86_V3', f['X86_V3'], '| numba target', numba.config.CPU_NAME); \
	sys.exit(f['X86_V3'] or numba.config.CPU_NAME != 'generic')"
	@start=$$(date +%s); \
	$(BASELINE_CPU) OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 $(PY) -m pytest -q tests/test_methods && \
	echo "make test-baseline-cpu: $$(( $$(date +%s) - start )) s"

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
