# toolsub: the map of the project. `make` (or `make help`) lists the targets.
# Targets that need the environment or the data depend on them, so any target works on a fresh
# clone with nothing run before.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help setup data test test-fast exp1 exp2 exp3 real-objects models ablation household figures notebooks report bench-esf bench-train bench-sq bench-descriptors bench-chemometric \
	bench-toolmodel bench-rank bench-stability bench-runs bench-tests bench-train-loop bench-first-layer bench-train-walkthrough bench-household fuzz clean

help: ## list the targets with what each does
	@echo "toolsub targets:"
	@grep -E '^[a-zA-Z0-9_-]+:.*## ' $(MAKEFILE_LIST) | \
		awk 'BEGIN {FS = ":.*## "}; {printf "  make %-10s %s\n", $$1, $$2}'

setup: $(STAMP) ## install system packages (as root), create .venv, pip install -e .

$(STAMP): pyproject.toml environment.txt CMakeLists.txt $(wildcard src/esf/*) scripts/install_system_packages.sh
	scripts/install_system_packages.sh
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r environment.txt -e .
	touch $@

data: $(STAMP) ## fetch the released data into data/, verify checksums, convert the models
	$(VENV)/bin/toolsub data

# Tests run on every core (pytest-xdist); tests that share a fixture stay on one worker
# (tests/conftest.py). PYTEST_JOBS=0 runs them in this process.
PYTEST_JOBS ?= auto
# Bytecode is written during the tests even where the environment says not to (a container's
# PYTHONDONTWRITEBYTECODE=1): else every worker, and every command a test runs, compiles the
# package again, and pytest rewrites every test module in every worker (seconds each time).
PYTEST := PYTHONDONTWRITEBYTECODE= $(PY) -m pytest -q -n $(PYTEST_JOBS)

test: data ## run the whole test suite: the fast tier, then (if it passed) the slow tier
	$(PYTEST) -m "not slow"
	$(PYTEST) -m slow

test-fast: data ## the fast tier alone (units, readers, hostile input, contracts)
	$(PYTEST) -m "not slow"

# Experiments (the paper: exp1 exp2 exp3) and studies beyond it: settings from the environment (SEEDS=5, SCHEDULE=fast|paper, QUICK=1, JOBS=2,
# BACKEND=loky|dask, SCHEDULER=host:port, RESULTS=results, METHODS, VARIANTS, DRAWS,
# MATERIAL_SEEDS, FOLDS: see toolsub/experiments/settings.py). Cells are cached, keyed by the
# code that runs them: reruns are cheap, and a change of code recomputes what it touches.
# With TOOLSUB_DATA_DIR set (a data set of one's own) the authors' data is not fetched into it.
EXPDATA := $(if $(TOOLSUB_DATA_DIR),$(STAMP),data)
EXP     := $(PY) -m toolsub.runs

exp1: $(EXPDATA) ## experiment 1, shape matching -> results/exp1/
	$(EXP) exp1

exp2: $(EXPDATA) ## experiment 2, material matching -> results/exp2/
	$(EXP) exp2

exp3: $(EXPDATA) exp1 exp2 ## experiment 3, combined reasoning on the real objects -> results/exp3/
	$(EXP) exp3

# Studies beyond the paper: each reads the paper runs' results and writes a folder of its own.
real-objects: $(EXPDATA) exp1 exp2 ## study: shape scorers for partial clouds, the variant for real objects -> results/real_objects/
	$(EXP) real-objects

models: $(EXPDATA) real-objects ## the variant selected for real objects -> data/toolsub-models/ (toolsub rank --models toolsub)
	$(EXP) models

ablation: $(EXPDATA) ## study: which training factor moves a retrained shape network -> results/ablation/
	$(EXP) ablation

household: $(EXPDATA) ## study: household objects made in code, labelled by simulated tests, seen through the rig -> results/household/
	$(EXP) household

figures: $(STAMP) ## execute the notebooks on results/ -> results/figures/*.png
	$(EXP) figures --docs

# JupyterLab of .venv (its kernel runs on .venv's Python), opened on notebooks/; the notebooks
# read TOOLSUB_RESULTS (RESULTS=... picks another results folder). Ctrl-C stops it. As root
# (a container), JupyterLab needs --allow-root.
notebooks: $(STAMP) ## open the notebooks in JupyterLab, on the results in results/
	TOOLSUB_RESULTS="$(abspath $(or $(RESULTS),results))" TOOLSUB_NOTEBOOKS="$(CURDIR)/notebooks" \
		$(VENV)/bin/jupyter lab --ServerApp.root_dir="$(CURDIR)/notebooks" \
		$(if $(filter 0,$(shell id -u)),--allow-root)

report: $(STAMP) ## write the results of README.md, docs/experiments.md and docs/reproduction.md from results/
	$(EXP) report

bench-esf: data ## ESF speed against stock PCL, and fidelity to the authors' ESF tables
	$(PY) benchmarks/esf_speed.py
	$(PY) benchmarks/esf_fidelity.py

bench-train: data ## training time and accuracy of the shape networks, paper vs fast schedule
	$(PY) benchmarks/train_schedules.py

bench-sq: data ## superquadric fit time and quality over the released clouds
	$(PY) benchmarks/superquadric_fits.py

bench-stability: data ## how released shape scores move with the ESF seed, for K averaged draws
	$(PY) benchmarks/esf_stability.py

bench-toolmodel: data ## scoring speed of the released tool models (features given, clouds, cold start)
	$(PY) benchmarks/tool_model_speed.py

bench-rank: data ## time the whole toolsub rank command (10 and 100 candidates, cold)
	$(PY) benchmarks/rank_speed.py

bench-descriptors: data ## time per cloud and invariance of the shape descriptor blocks (ESF, D2, FPFH, extents, cues, parts)
	$(PY) benchmarks/descriptors.py

bench-chemometric: data ## the chemometric classifier's chain and C, chosen by grouped CV on training readings
	$(PY) benchmarks/chemometric_choice.py

bench-train-loop: data ## the training loop against the earlier one: seconds per fit and bit-identity of the weights
	$(PY) benchmarks/train_loop.py --write

bench-first-layer: data ## the first layer's faster gradient against the earlier formulation: seconds per fit, ms per epoch, bit-identity
	$(PY) benchmarks/train_loop.py --compare first-layer --write

bench-train-walkthrough: data ## time toolsub train on the walkthrough's few examples (default method and --method paper, with and without readings, cold)
	$(PY) benchmarks/train_walkthrough.py

bench-household: $(STAMP) ## what the household study's objects cost: meshes, tests of function, views, features (objects a minute)
	$(PY) benchmarks/household.py

bench-runs: $(STAMP) ## what the paper's command and the studies cost cold, from their run.json (run them first)
	$(PY) benchmarks/run_times.py

bench-tests: data ## what make test costs cold (empty cache, QUICK recomputed): runs the suite, writes docs/benchmarks.md
	$(PY) benchmarks/test_times.py

fuzz: $(STAMP) ## ten minutes of the fuzz harness on every reader and command (found cases -> tests/fuzz_corpus)
	$(PY) tests/fuzz.py --seconds $${FUZZ_SECONDS:-600}

clean: ## remove the environment and build outputs (data/ and results/ stay)
	rm -rf $(VENV) build *.egg-info .pytest_cache
