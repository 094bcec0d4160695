# Two commands do their own set-up on a fresh machine:
#   make demo   creates .venv, installs itd-pin, runs the main job
#   make test   same .venv, runs the whole test suite
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# The package's module files, listed: the editable install maps each module to its file,
# so when the set changes (a module added, moved, or turned into a package) it reinstalls
MODULES := $(VENV)/.modules

.PHONY: demo test lint format urdf reproduction fit-timing mutants clean browser FORCE

# The compiled modules (src/*.cpp, src/itd2/*.cpp) are built against the Pinocchio the venv
# runs, so the build requirements are installed into the venv first and the build is not
# isolated (and is incremental: build/ keeps CMake's objects).
$(MODULES): FORCE
	@mkdir -p $(VENV)
	@find itd_pin -name '*.py' | LC_ALL=C sort > $@.new
	@if cmp -s $@.new $@; then rm $@.new; else mv $@.new $@; fi

$(STAMP): pyproject.toml CMakeLists.txt $(MODULES) $(wildcard src/*.cpp src/*.hpp src/itd2/*.cpp src/itd2/*.hpp)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -c "import subprocess, sys; from pip._vendor import tomli as tomllib; reqs = tomllib.load(open('pyproject.toml', 'rb'))['build-system']['requires']; subprocess.check_call([sys.executable, '-m', 'pip', 'install', '--quiet', *reqs])"
	$(PY) -m pip install --quiet --no-build-isolation -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/itd-pin reproduce --out out/reproduce

test: $(STAMP) browser
	$(PY) -m pytest -q -n auto --durations=15

# tests/test_viz.py renders the viewer in Debian's headless chromium: install it when missing
# (as root, or through password-less sudo); otherwise say what is needed
browser:
	@if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then \
	  :; \
	elif ! command -v apt-get >/dev/null 2>&1; then \
	  echo "make test: tests/test_viz.py needs a headless chromium on PATH;" \
	    "install it with your package manager and rerun" >&2; exit 1; \
	else \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; \
	  elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then SUDO=sudo; \
	  else echo "make test: tests/test_viz.py needs Debian's chromium; run" \
	    "'sudo apt-get install chromium' (or make test as root) and rerun" >&2; exit 1; fi; \
	  echo "make test: installing Debian's chromium (for tests/test_viz.py)"; \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq chromium >/dev/null; \
	fi

lint: $(STAMP)
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/ruff check .

format: $(STAMP)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

# Regenerate the committed URDF after changing RobotParams.itd2()
urdf: $(STAMP)
	$(VENV)/bin/itd-pin urdf --out urdf/itd2.urdf
	for r in gough-stewart delta five-bar; do $(PY) -c "import sys; from itd_pin.description.examples import example_urdf; sys.stdout.write(example_urdf('$$r'))" > urdf/$$r.urdf; done

# Regenerate the committed reproduction (both profiles: figures, results, docs/REPRODUCTION.md,
# README's table); the timing fit it reports is `make fit-timing` (longer)
reproduction: $(STAMP)
	$(VENV)/bin/itd-pin reproduce --profile device --out docs/reproduction/device
	$(VENV)/bin/itd-pin reproduce --profile paper --out docs/reproduction \
	  --compare docs/reproduction/device/results.json \
	  --fit-results docs/reproduction/fit.json --report docs/REPRODUCTION.md
	$(VENV)/bin/python -c "from itd_pin.experiments.report import splice_readme; \
	  splice_readme('README.md', 'docs/reproduction/results.md')"

fit-timing: $(STAMP)
	nice -n 10 $(VENV)/bin/itd-pin reproduce --fit-timing --out docs/reproduction

# Mutation testing of the functions the loop's physics rests on (issue 23): the controller's
# delay buffers, extrapolation, PD law and the actuators' clip, the closures, the plant's step.
# mutmut copies the package into mutants/ (with the compiled modules, copied into the tree
# first) and runs [tool.mutmut]'s tests against each mutant; the report lists every survivor.
# Long: about an hour on 2 cores (mutmut keeps its results in mutants/, so a rerun resumes).
MUTANT_FUNCTIONS := \
  'itd_pin.control.controller.x_delayed__mutmut_*' \
  'itd_pin.control.controller.xǁControllerǁ_base_paths__mutmut_*' \
  'itd_pin.control.controller.x_extrapolate__mutmut_*' \
  'itd_pin.control.controller.xǁControllerǁpd_law__mutmut_*' \
  'itd_pin.simulation.engine.x_clip_forces__mutmut_*' \
  'itd_pin.model.closures.x_closure_residual__mutmut_*' \
  'itd_pin.model.closures.x_closure_jacobian__mutmut_*' \
  'itd_pin.model.closures.x_closure_drift__mutmut_*' \
  'itd_pin.model.closures.x_project_with_residual__mutmut_*' \
  'itd_pin.model.closures.x_complete_velocity__mutmut_*' \
  'itd_pin.model.closures.x_complete_acceleration__mutmut_*' \
  'itd_pin.simulation.python_steps.xǁPythonStepsǁ_python_step__mutmut_*' \
  'itd_pin.simulation.python_steps.xǁPythonStepsǁ_stage__mutmut_*' \
  'itd_pin.simulation.python_steps.xǁPythonStepsǁ_runge_kutta__mutmut_*'

mutants: $(STAMP)
	@cd $(VENV)/lib/python3*/site-packages && find itd_pin -name '*.so' | while read f; do cp "$$f" "$(CURDIR)/$$f"; done
	PYTEST_ADDOPTS="-p tests.mutmut_isolation" nice -n 10 $(PY) -m mutmut run $(MUTANT_FUNCTIONS)
	@mkdir -p docs/mutants
	$(PY) -m tests.mutants_report $(MUTANT_FUNCTIONS) > docs/mutants/survivors.md

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info itd_pin/_core*.so
