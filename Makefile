# The two set-up commands: `make reproduce` and `make test`. Both work on a fresh machine
# that has only python3 and make.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
# Re-install only when the project's metadata changes.
STAMP  := $(VENV)/.installed

.PHONY: reproduce test bench mutants mutation-score install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# `lab compile`: the numba kernels compiled once here (~2 min) rather than in every worker of
# the first sweep or test run.
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	OPENBLAS_NUM_THREADS=1 $(BIN)/lab compile
	touch $(STAMP)

install: $(STAMP)

reproduce: $(STAMP)
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/lab reproduce --quick --jobs 2

# One BLAS thread per process: the lab's matrices are small, parallelism comes from jobs, and
# multi-threaded OpenBLAS on small matrices is 10-100x slower on a shared 2-core machine.
# Two test workers: the machine's 2 cores (CI's too). The import-linter contracts (the layers of
# docs/architecture.md, in pyproject.toml) are one of the tests (tests/test_layers.py).
test: $(STAMP)
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q -n 2

# The benchmarks at full size (side by side, >= 5 interleaved rounds; takes a while), then
# README's Performance table regenerated from results/bench/metrics.json.
bench: $(STAMP)
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/lab bench
	$(BIN)/lab bench --readme

# The hand-written mutants (tools/mutants/catalogue.py) applied one at a time to a scratch copy,
# each expected to fail some test it names; not part of `make test` (~15 min).
mutants: $(STAMP)
	$(BIN)/python tools/mutants/run.py

# mutmut's generated mutants of the scope in pyproject.toml's [tool.mutmut]; the score is
# killed / all of `mutmut results` (about 2 h on 2 cores for the learners' scope).
mutation-score: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,mutation]'
	rm -rf mutants
	OPENBLAS_NUM_THREADS=1 $(BIN)/mutmut run --max-children 2
	$(BIN)/mutmut results | awk '{print $$NF}' | sort | uniq -c

clean:
	rm -rf $(VENV) results build dist *.egg-info mutants
