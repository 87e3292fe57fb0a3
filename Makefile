# wmr_exp — every target sets itself up: a local .venv with the package and its test tools.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: run paper test bench docs docs-serve sysdeps clean-outputs constraints

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[dev,dask,tune,docs,mlflow]'
	touch $(STAMP)

# constraints.txt: the versions the tests passed with (run after `make test` on upgraded packages)
constraints: $(STAMP)
	{ sed -n '1,2p' constraints.txt; $(PY) -m pip freeze --exclude-editable | grep -iv '^wmr.exp'; } > constraints.txt.new
	mv constraints.txt.new constraints.txt

# Debian tools used by the report tests (headless Chromium, poppler, DejaVu fonts); skipped when not root.
sysdeps:
	@if command -v chromium >/dev/null && command -v pdftoppm >/dev/null && [ -d /usr/share/fonts/truetype/dejavu ]; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium poppler-utils fonts-dejavu-core >/dev/null) \
	  || echo "sysdeps: could not install chromium/poppler-utils; the tests that need them will skip"; \
	else echo "sysdeps: chromium/poppler-utils missing and not root; the tests that need them will skip"; fi

# The main job: the default disturbance sweep (joblib on all cores), its metrics.parquet
# and its report, in outputs/sweeps/disturbance. Re-running reuses finished runs.
run: $(STAMP)
	$(PY) -m wmr_exp +sweep=disturbance

paper: $(STAMP)
	$(PY) -m wmr_exp.pipeline paper

test: $(STAMP) sysdeps
	$(PY) -m pytest -q -n 2

# The manual (docs/, mkdocs-material) into site/; --strict: a broken link or anchor fails the build.
# Its reference tables are generated from the code by docs/hooks/reference.py.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict

docs-serve: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs serve

bench: $(STAMP)
	$(PY) benchmarks/bench.py

clean-outputs:
	find outputs -mindepth 1 ! -name .gitkeep -exec rm -rf {} +
