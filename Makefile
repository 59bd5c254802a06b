# Two entry points for a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: demo test docs lint bench clean

$(BIN)/slewopt: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(BIN)/slewopt

demo: $(BIN)/slewopt
	$(BIN)/slewopt check problems/tamu1991.toml
	$(BIN)/slewopt modes problems/tamu1991.toml --modes 8
	$(BIN)/slewopt mintime problems/tamu1991.toml --modes 2
	$(BIN)/slewopt compare problems/tamu1991.toml
	$(BIN)/slewopt simulate problems/tamu1991.toml --law II
	$(BIN)/slewopt paper problems/tamu1991.toml --out out/paper --quick
	@echo "make demo: the paper's quick reproduction (Figs 4-10, claims.md, claims.json) is in out/paper/"

test: $(BIN)/slewopt
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

# the documentation site, notebooks executed (small settings), into docs/_build/html
docs: $(BIN)/slewopt
	$(BIN)/python -m sphinx -W --keep-going -q -b html docs docs/_build/html
	@echo "make docs: open docs/_build/html/index.html"

bench: $(BIN)/slewopt
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	$(BIN)/python bench/bench_cli.py
	$(BIN)/python bench/bench_model.py
	$(BIN)/python bench/bench_surfaces.py
	$(BIN)/python bench/bench_fig7.py --sample 100
	$(BIN)/python bench/bench_mintime.py 20
	$(BIN)/python bench/bench_loop.py
	$(BIN)/python bench/bench_tune.py --quick
	$(BIN)/python bench/bench_fleet.py --quick
	$(BIN)/python bench/bench_sweep.py --mintime 40 --draws 2000 --tiny 100

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache docs/_build
