# Two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-test

.PHONY: demo test docs lint bench clean
DOCS_STAMP := $(VENV)/.installed-docs

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "furutalab needs Python >= 3.11, found " + sys.version.split()[0])'
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/furutalab warmup --quiet
	$(VENV)/bin/furutalab reproduce --out out/report
	@echo "open out/report/index.html in a browser"

test: $(STAMP)
	$(VENV)/bin/furutalab warmup --quiet
	$(PY) -m pytest

$(DOCS_STAMP): pyproject.toml $(STAMP)
	$(PY) -m pip install --quiet -e '.[docs]'
	@touch $(DOCS_STAMP)

# Offline and strict: warnings are errors, the tutorials (examples/tutorials/) and the theory pages' figures run
# during the build, MathJax is served from build/docs/_static, and a page that loads a remote script or style
# sheet fails the build.
docs: $(DOCS_STAMP)
	$(PY) -m sphinx -W --keep-going -q -b html docs build/docs
	@! grep -rlE '<(script|link)[^>]+(src|href)="(https?:)?//' build/docs --include='*.html' \
		|| { echo "the pages above load a remote script or style sheet: the docs must build and read offline"; exit 1; }
	@echo "open build/docs/index.html"

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	$(VENV)/bin/lint-imports

bench: $(STAMP)
	$(PY) benchmarks/bench_python_control.py
	$(PY) benchmarks/bench_rig.py
	$(PY) benchmarks/bench_engine.py
	$(PY) benchmarks/bench_loop.py
	$(PY) benchmarks/bench_cold_start.py
	$(PY) benchmarks/bench_campaign.py
	$(PY) benchmarks/bench_envs.py

clean:
	rm -rf $(VENV) out build dist src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
