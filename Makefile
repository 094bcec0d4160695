# Two commands do their own set-up on a fresh machine:
#   make demo   creates .venv, installs itd-pin, runs the main job
#   make test   same .venv, runs the whole test suite
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test lint format urdf reproduction clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/itd-pin reproduce --out out/reproduce

test: $(STAMP)
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/ruff check .

format: $(STAMP)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

# Regenerate the committed URDF after changing RobotParams.itd2()
urdf: $(STAMP)
	$(VENV)/bin/itd-pin urdf --out urdf/itd2.urdf

# Regenerate the committed reproduction (figures, results, docs/REPRODUCTION.md)
reproduction: $(STAMP)
	$(VENV)/bin/itd-pin reproduce --out docs/reproduction --report docs/REPRODUCTION.md

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
