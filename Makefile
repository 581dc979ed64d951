# Reproduction of Haris, Franzius & Bauer-Wersing (IROS 2019). `make help` lists the verbs.
# Every step is a real file target (an executed notebook, a dataset manifest or a stamp) whose
# prerequisites are everything it depends on, so only what is out of date reruns.

SHELL := /bin/bash
.DELETE_ON_ERROR:
.SUFFIXES:

PYTHON ?= python3.11
VENV := .venv
VPY := $(VENV)/bin/python
VENV_STAMP := $(VENV)/.installed
UV_VERSION := 0.13.15
UV := $(VENV)/installer/bin/uv
PIP_INSTALL = $(VPY) -m pip install --quiet --disable-pip-version-check --no-deps
SRC := $(sort $(shell find src -name '*.py')) pyproject.toml
NOTEBOOKS := $(sort $(wildcard notebooks/[0-9][0-9]-*.ipynb))
NB_NAMES := $(notdir $(NOTEBOOKS))
# Every params/<name>.yaml is a profile (quick and paper are ours; copy one to add your own).
PROFILES := $(basename $(notdir $(wildcard params/*.yaml)))
PROFILE ?= quick
export SOURCE_DATE_EPOCH := 1572825600
export MDP_DISABLE_SKLEARN := 1
export PYTHONHASHSEED := 0
# Python's default, bytecode cached in __pycache__/ (ignored by git), also where the environment
# turns it off (PYTHONDONTWRITEBYTECODE): otherwise every process compiles the package again and
# pytest rewrites every test module again, about a fifth of `make test-fast` here. A folder that
# cannot be written is simply not cached.
unexport PYTHONDONTWRITEBYTECODE

.PHONY: help reproduce quick run compare reference test test-fast test-notebooks bench lab student grade report-solutions lock readme release prune-cache clean distclean

help:  ## list the verbs
	@echo "make reproduce  the whole paper (paper profile): dataset, notebooks, figures, tables, report"
	@echo "make quick      the same chain on the quick profile (minutes), into build/quick/"
	@echo "make run PROFILE=name   the chain on your own params/<name>.yaml, into build/<name>/"
	@echo "make test       unit tests + every notebook and its student copy on quick defaults (what CI runs)"
	@echo "make test-fast  the unit tests that render nothing (about a minute: the edit-test loop)"
	@echo "make bench      benchmarks: rendering (where a frame's time goes), a cluster's views/s, the dataset step vs an old revision, unwrap, SFA vs MDP, the numeric pins' cost"
	@echo "make lab        JupyterLab on the repository, opening 00-overview (LAB_ARGS='--port 8899' passes options)"
	@echo "make student    student copies of the notebooks (solutions and hidden tests removed) in build/student/"
	@echo "make grade SUBMISSIONS=dir   grade dir/<student>/<NN-name>.ipynb into build/grades.csv (docs/teachers.md)"
	@echo "make report-solutions [PROFILE=quick]   the report with the exercises' solutions, build/<profile>/report-solutions/"
	@echo "make compare    compare figures/ with the published reference results, reference/paper/ (after make reproduce)"
	@echo "make reference  publish figures/ as the reference results (after make reproduce)"
	@echo "make readme     fill the README's headline, docs/results.md, docs/performance.md and ARTIFACT.md (after make reproduce, make bench)"
	@echo "make prune-cache remove the experiment cache's entries that today's code cannot reach"
	@echo "make release    source archive, SHA256SUMS and .zenodo.json in build/release/ (for a DOI deposit)"
	@echo "make lock       re-pin requirements.lock and environment.yml from requirements.in"
	@echo "make clean      remove build/ (executed notebooks, report); keeps data/ and figures/"
	@echo "make distclean  remove build/, data/, figures/ outputs and .venv/"

# --- environment ---------------------------------------------------------------------------
# The venv is rebuilt whenever the lock file or the package metadata changes.
$(VENV_STAMP): requirements.lock pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { \
	  echo "error: $(PYTHON) not found. This project needs Python 3.11 exactly (bpy 5.0.1 is built for it)."; \
	  echo "       Install it (e.g. 'pyenv install 3.11', 'apt-get install python3.11 python3.11-venv',"; \
	  echo "       or 'conda env create -f environment.yml') or pass PYTHON=/path/to/python3.11."; exit 1; }
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || { \
	  echo "error: $(PYTHON) is $$($(PYTHON) --version 2>&1), but Python 3.11 is required (bpy 5.0.1)."; exit 1; }
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	@# The installer is uv (pinned; in its own folder, so the venv holds the lock and nothing else):
	@# it fetches, unpacks and compiles the bytecode in parallel. Measured here: 15 s for the lock,
	@# against 75 s for pip, and the same wheels, file for file (sha256 of every installed file).
	@# The bytecode is compiled now, as pip does, because this environment's PYTHONDONTWRITEBYTECODE
	@# reaches the processes that the tests start with it set, which would otherwise compile it again.
	@# uv reads UV_INDEX_URL, not pip's configuration: where only pip reaches the packages (a mirror
	@# set in pip.conf, no uv for this platform) pip installs the same lock, slower.
	@# --no-deps: the lock is the whole environment (a pip freeze), so it is installed exactly and
	@# nothing is resolved; that also keeps out the two packages `make lock` leaves out (below).
	@# The project itself (-e .: an editable install, src/ on the path) in the same call: uv builds
	@# it with the same setuptools backend as pip, in 2-3 s against pip's 5-7 s here.
	$(PIP_INSTALL) --target $(VENV)/installer uv==$(UV_VERSION) \
	  && $(UV) pip install --quiet --compile-bytecode --python $(VPY) --no-deps -r requirements.lock -e . \
	  || { echo "note: uv could not install the lock; pip installs it instead (a few minutes)"; \
	       $(PIP_INSTALL) -r requirements.lock -e .; }
	@# The notebooks' kernel imports sfaloc before anything else: the numeric pins (sfaloc.numerics)
	$(VPY) -m sfaloc.kernel --install >/dev/null
	@# Notebooks are committed without outputs: nbstripout as this clone's git filter (.gitattributes
	@# names it; without this config git simply does not filter).
	@if git rev-parse --git-dir >/dev/null 2>&1; then \
	  git config filter.nbstripout.clean "'$(CURDIR)/$(VENV)/bin/python' -m nbstripout --keep-id --extra-keys 'metadata.papermill cell.metadata.papermill cell.metadata.execution metadata.widgets'" && \
	  git config filter.nbstripout.smudge cat && git config diff.ipynb.textconv "'$(CURDIR)/$(VENV)/bin/python' -m nbstripout -t --keep-id"; fi
	touch $@

venv: $(VENV_STAMP)
.PHONY: venv

# By default the packages already pinned keep their versions (the lock is the constraint) and only
# what requirements.in adds is resolved; UPGRADE=1 resolves everything afresh.
lock:  ## re-pin from requirements.in (needs the registry); UPGRADE=1 lets every package move
	rm -rf /tmp/sfaloc-lock && $(PYTHON) -m venv /tmp/sfaloc-lock
	/tmp/sfaloc-lock/bin/pip install --quiet -r requirements.in $(if $(UPGRADE),,-c requirements.lock)
	@# Left out: rfc3987-syntax (and lark, which only it needs), pulled in by jupyter-events through
	@# jsonschema[format-nongpl]. jsonschema imports it whenever it is installed and it compiles an
	@# IRI grammar at import: about 2 s added to every process that imports nbformat (each notebook
	@# run, each command-line tool, each test that starts one). Without it jsonschema skips the
	@# "iri" format check of Jupyter's event schemas, and nothing else changes.
	/tmp/sfaloc-lock/bin/pip freeze --exclude-editable | grep -v '^#' | grep -v -E '^(rfc3987-syntax|lark)==' > requirements.lock.tmp
	mv requirements.lock.tmp requirements.lock
	$(PYTHON) tools/write_environment_yml.py

# --- the chain: dataset -> notebooks -> figures/tables -> report -----------------------------
# One set of rules per profile: data/<profile>/ holds the dataset, build/<profile>/ the executed
# notebooks and the report; the paper profile's figures go to figures/, the quick one's to
# build/quick/figures/.
GEN_SRC := $(sort $(shell find src/sfaloc/world -name '*.py')) src/sfaloc/profiles.py
# Where the dataset is rendered (the bytes are the same either way): here by default;
# DATASET_ARGS="--workers 2" or "--scheduler tcp://host:8786" renders on a Dask cluster (docs/cluster.md).
DATASET_ARGS ?=

# The order in which a chain starts its notebooks: the longest first (their times in a paper run:
# 09 ~850 s, 06 ~600, 11 ~400, 10 ~350, 08 ~350, 05 ~55, 07 ~40, the rest under 20 s), so that the
# last to finish are short ones. 10 and 11 wait for 06 (below), and GNU make runs a prerequisite
# whose own prerequisite is still running when make reaches it after all the others, so 08 stands
# between: by the time a slot frees after it, 06 is done. What it buys is small (docs/measurements.md).
# make test orders its notebooks for pytest-xdist instead (NB_HALF1, NB_HALF2 below).
# 07, which times the models, comes after all the others (NB_UNTIMED) and alone (below).
CHAIN_FIRST := 09-year.ipynb 06-incremental.ipynb 08-dataset-seeds.ipynb 10-readout.ipynb 11-harder-tests.ipynb \
  05-hierarchical.ipynb
NB_UNTIMED := $(filter-out 00-overview.ipynb 07-timing.ipynb,$(NB_NAMES))
CHAIN_ORDER := $(CHAIN_FIRST) $(filter-out $(CHAIN_FIRST),$(NB_UNTIMED)) 07-timing.ipynb
define PROFILE_RULES
# The dataset: rendered (or resumed) by the CLI, which reads the dataset's name and spec from the
# profile and leaves a complete, current dataset alone; the stamp records that it was checked. A
# stale one (same parameters, another renderer version) is rendered again; a folder holding a
# dataset of other parameters is refused (a profile of your own gives its dataset its own name).
# An edit to params/$(1).yaml reruns every notebook of the profile (cheaply: the expensive
# results are cached by their inputs under data/, so only what the edit changes is recomputed).
build/$(1)/dataset.stamp: params/$(1).yaml $(GEN_SRC) $(VENV_STAMP)
	@echo "[step] dataset ($(1))"
	@mkdir -p $$(@D)
	$(VPY) -m sfaloc.artefact.steps --profile $(1) --step dataset -- $(VPY) -m sfaloc.world.dataset --profile $(1) $(DATASET_ARGS)
	@touch $$@

# One of the profile's other worlds (its datasets: section), by name, rendered the same way. The
# notebooks that read one render it themselves where it is missing; `make test` asks for one here.
build/$(1)/dataset-%.stamp: params/$(1).yaml $(GEN_SRC) $(VENV_STAMP)
	$(VPY) -m sfaloc.world.dataset --profile $(1) --dataset $$* $(DATASET_ARGS)
	@touch $$@

# Every numbered notebook, executed with the profile's parameters (temp file + rename).
build/$(1)/%.ipynb: notebooks/%.ipynb params/$(1).yaml $(SRC) $(VENV_STAMP) build/$(1)/dataset.stamp
	@$(VPY) -m sfaloc.artefact.runbook $$< --profile $(1) --out $$@

# The overview reads the results of every other notebook.
build/$(1)/00-overview.ipynb: $(addprefix build/$(1)/,$(CHAIN_ORDER))
# Notebooks 10 and 11 read notebook 06's trained networks from the cache (11: those of the natural
# order at the largest n): after it, not beside it, where each would hold a slot while it waited for
# 06 to finish an entry (the cache computes an entry once; whoever else wants it waits, then reads it).
build/$(1)/10-readout.ipynb: build/$(1)/06-incremental.ipynb
build/$(1)/11-harder-tests.ipynb: build/$(1)/06-incremental.ipynb
# Notebook 07 times both models with one and with two threads: after every other notebook, so that
# none shares the cores while it measures (beside one, its two-thread times were up to 3x longer).
build/$(1)/07-timing.ipynb: $(addprefix build/$(1)/,$(NB_UNTIMED))

build/$(1)/report/index.html: $(addprefix build/$(1)/,$(NB_NAMES)) $(SRC)
	@echo "[step] report ($(1))"
	$(VPY) -m sfaloc.artefact.report --profile $(1)
endef
$(foreach p,$(PROFILES),$(eval $(call PROFILE_RULES,$(p))))

# The notebooks of a chain run JOBS at a time once the dataset is there (each computes on one
# core: the numeric pins fix one BLAS thread, so JOBS changes no number, only the wall time;
# sfaloc.numerics). Every progress line of a notebook carries its number (lines of two notebooks interleave; make's
# --output-sync would hold each step's lines until it ends). JOBS=1: one at a time.
JOBS ?= 2
CHAIN = $(MAKE) --no-print-directory -j$(JOBS)

# A chain as one step: its wall time, start to end, kept beside its steps' (sfaloc.artefact.steps).
# (Three recipe lines each, not a macro: under make -n only the $(MAKE) line may run.)
CHAIN_START = mkdir -p build/$(1) && date +%s > build/$(1)/.chain-start
CHAIN_END = $(VPY) -m sfaloc.artefact.steps --profile $(1) --step chain --since build/$(1)/.chain-start

reproduce: $(VENV_STAMP)  ## the whole paper, paper profile
	@$(call CHAIN_START,paper)
	+@$(CHAIN) build/paper/report/index.html
	@$(call CHAIN_END,paper)
	@# what a reader meets on the report's pages: a figure under every save, tables shown, no warning
	@# box, machine path or progress log, the exercises' checks correct (tests/executed)
	@$(VPY) -m pytest tests/executed -q -p no:cacheprovider --executed=build/paper -k "not student" \
	  || { echo "error: the paper report's pages fail the reader checks above; see build/paper/"; exit 1; }
	@echo "done: figures/ (figures and tables), build/paper/report/index.html (report)"

quick: $(VENV_STAMP)  ## the whole chain on the quick profile
	@$(call CHAIN_START,quick)
	+@$(CHAIN) build/quick/report/index.html
	@$(call CHAIN_END,quick)
	@echo "done: build/quick/figures/, build/quick/report/index.html"

run:  ## the whole chain on params/$(PROFILE).yaml
	$(if $(and $(filter 1,$(words $(PROFILE))),$(filter $(PROFILE),$(PROFILES))),,$(error PROFILE '$(PROFILE)' is not a profile; profiles: $(PROFILES) (copy params/quick.yaml to params/<name>.yaml to add one)))
	@$(call CHAIN_START,$(PROFILE))
	+@$(CHAIN) build/$(PROFILE)/report/index.html
	@$(call CHAIN_END,$(PROFILE))
	@echo "done: $(if $(filter paper,$(PROFILE)),figures/,build/$(PROFILE)/figures/), build/$(PROFILE)/report/index.html"

# JupyterLab on the repository root (README, notebooks, build/ and figures/ all in its file
# browser), opening the overview. Containers often run as root, which Jupyter refuses unless told.
LAB_ARGS ?=
lab: $(VENV_STAMP)  ## JupyterLab on the repository, opening the overview
	$(VENV)/bin/jupyter lab --ServerApp.root_dir=$(CURDIR) $(if $(filter 0,$(shell id -u)),--allow-root) $(LAB_ARGS) notebooks/00-overview.ipynb

student: $(VENV_STAMP)  ## student copies with solution cells blanked and hidden tests removed
	$(VPY) -m sfaloc.artefact.student --out build/student

# Grading a class: every submitted notebook runs alone (time-limited, no network) in the grader's
# copy, notebooks/; the scores per student and exercise go to build/grades.csv.
SUBMISSIONS ?=
GRADE_TIMEOUT ?= 900
export SUBMISSIONS GRADE_TIMEOUT
grade: $(VENV_STAMP)  ## grade SUBMISSIONS=dir (dir/<student>/<NN-name>.ipynb) into build/grades.csv
	$(if $(strip $(SUBMISSIONS)),,$(error give the folder of submissions: make grade SUBMISSIONS=dir, with dir/<student>/<NN-name>.ipynb))
	@# the folder reaches the command through the environment, never through the shell line
	$(VPY) -m sfaloc.artefact.grade "$$SUBMISSIONS" --out build/grades.csv --timeout "$$GRADE_TIMEOUT"

# A teacher's report: the same pages with the solutions and the checks' verdicts (after make quick
# or make reproduce; the executed notebooks are the teacher's copies).
report-solutions: $(VENV_STAMP)  ## the report with solutions, build/<PROFILE>/report-solutions/ (PROFILE=quick by default; after make quick or make run)
	$(if $(and $(filter 1,$(words $(PROFILE))),$(filter $(PROFILE),$(PROFILES))),,$(error PROFILE '$(PROFILE)' is not a profile; profiles: $(PROFILES)))
	$(VPY) -m sfaloc.artefact.report --profile "$(PROFILE)" --with-solutions

# The benchmark extras (sklearn-sfa, scikit-learn) go into the same venv, constrained by the
# lock so that numpy/scipy stay pinned.
$(VENV)/.bench-installed: $(VENV_STAMP) benchmarks/requirements-bench.txt
	$(VPY) -m pip install --quiet --disable-pip-version-check -c requirements.lock -r benchmarks/requirements-bench.txt
	touch $@

bench: $(VENV)/.bench-installed  ## benchmarks (print figures and ratios; also to build/bench/*.json for make readme)
	$(VPY) benchmarks/bench_render.py --json build/bench/render.json
	$(VPY) benchmarks/bench_sfa.py --json build/bench/sfa.json
	$(VPY) benchmarks/bench_cluster.py --json build/bench/cluster.json
	$(VPY) benchmarks/bench_dataset_step.py --json build/bench/dataset_step.json
	$(VPY) benchmarks/bench_numerics.py --json build/bench/numerics.json

compare: $(VENV_STAMP)  ## compare figures/ with the published reference results (after make reproduce)
	$(VPY) tools/compare_results.py

# Publishing a run: its tables and where they come from (commit, machine, datasets) into reference/paper/.
reference: $(VENV_STAMP)  ## publish figures/ as the reference results (after make reproduce; then commit reference/)
	$(VPY) tools/compare_results.py --write-reference

readme: $(VENV_STAMP)  ## fill the README's headline, docs/results.md, docs/performance.md and ARTIFACT.md (after make reproduce and make bench)
	$(VPY) tools/update_readme.py --artifact ARTIFACT.md

# --- tests ---------------------------------------------------------------------------------
# The notebooks run through nbmake on copies (nbmake --overwrite keeps their outputs there, and
# the committed notebooks stay clean), together with the student copies; tests/executed/ then
# checks what a reader sees in them: a figure under every save_figure, the exercises' verdicts.
NBTEST := build/test-notebooks
# The tests run TEST_JOBS at a time (pytest-xdist; each on one BLAS thread, so the count changes
# no number, only the wall time); TEST_JOBS=0 runs them in one process.
TEST_JOBS ?= 2
XDIST = -n $(TEST_JOBS) --dist worksteal
# The unit tests train and test on the quick profile's world and year (tests/conftest.py): rendered
# here first, into data/ as the notebooks render them, the tests copy them from there instead of
# rendering worlds of their own, and the notebooks (08's seeds aside) find every world they read.
test: $(VENV_STAMP)  ## unit tests, then the notebooks and their student copies on their quick defaults
	@# The quick world and the quick year first, side by side: a render leaves part of a core idle
	@# (its Python between the frames), so two together took 45 against 59 s one after the other
	@# here. Each prints a plain line per 10 % (SFALOC_BATCH), named by its dataset.
	+@SFALOC_BATCH=1 $(MAKE) --no-print-directory -j2 build/quick/dataset.stamp build/quick/dataset-quick-year.stamp
	$(VPY) -m pytest tests/ --ignore=tests/executed -p no:cacheprovider $(XDIST)
	$(MAKE) --no-print-directory test-notebooks

# The edit-test loop: every unit test that renders nothing (tests/conftest.py marks the ones that
# do as `blender`). Not a substitute for `make test`, which CI runs.
test-fast: $(VENV_STAMP)  ## unit tests that need no Blender render
	$(VPY) -m pytest tests/ --ignore=tests/executed -p no:cacheprovider -m "not blender" -q $(XDIST)

# pytest-xdist's worksteal gives the first half of the list to one worker and the second half to
# the other, each run in order; a worker that runs out takes from the end of the other's queue. So
# each half starts with long notebooks (09 the longest on quick, then 06 and 08) and ends with short
# ones to be taken; 10 right after 06, on the same worker, as it reads 06's trained networks from the
# cache. Measured on quick with a cold cache: 133 s for the 11 notebooks, against 160 s with 06, 10
# and 09 all in the first half. A notebook not named here goes at the end.
NB_HALF1 := 06-incremental.ipynb 10-readout.ipynb 08-dataset-seeds.ipynb 03-reordering.ipynb 04-fourier.ipynb
NB_HALF2 := 09-year.ipynb 05-hierarchical.ipynb 07-timing.ipynb 11-harder-tests.ipynb 02-sfa.ipynb 01-dataset.ipynb
NB_ORDER := $(NB_HALF1) $(NB_HALF2) $(filter-out 00-overview.ipynb $(NB_HALF1) $(NB_HALF2),$(NB_NAMES))
# sfaloc.artefact.kernels: a kernel that dies as it starts (a port another process took
# meanwhile) is started once more; a failing cell is never rerun.
NBMAKE = $(VPY) -m pytest --nbmake --nbmake-kernel=python3 --nbmake-timeout=1200 --overwrite -p no:cacheprovider \
  -p sfaloc.artefact.kernels $(XDIST)
# The quick world is rendered first, as in the chain (build/quick/dataset.stamp): the notebooks
# that run side by side would otherwise each find it missing and start to render it at once.
test-notebooks: $(VENV_STAMP) build/quick/dataset.stamp
	rm -rf $(NBTEST) && mkdir -p $(NBTEST)
	cp $(NOTEBOOKS) $(NBTEST)/
	$(VPY) -m sfaloc.artefact.student --out $(NBTEST)/student >/dev/null
	@# First every numbered notebook, then the overview (its exercises read the results the others
	@# write) beside the student copies (which compute the same results again, from the cache).
	$(NBMAKE) $(addprefix $(NBTEST)/,$(NB_ORDER))
	$(NBMAKE) $(NBTEST)/00-overview.ipynb $(addprefix $(NBTEST)/student/,$(NB_ORDER)) $(NBTEST)/student/00-overview.ipynb
	$(VPY) -m pytest tests/executed -p no:cacheprovider --executed=$(NBTEST)

prune-cache: $(VENV_STAMP)  ## remove experiment cache entries that today's code cannot reach (says the bytes freed)
	$(VPY) -m sfaloc.localization.prune

# An archive-ready release of the committed tree (tools/release.py): archive, SHA256SUMS, .zenodo.json.
release: $(VENV_STAMP)  ## source archive + SHA256SUMS + .zenodo.json in build/release/ (a clean, committed tree)
	$(VPY) tools/release.py

clean:
	rm -rf build/

distclean: clean
	find data figures -mindepth 1 ! -name README.md -exec rm -rf {} +
	rm -rf $(VENV)
