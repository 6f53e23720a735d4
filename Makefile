# vswt: one-command setup, tests, demo and benchmarks. See docs/install.md.
ROOT := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
VENV ?= $(ROOT)/.venv
PY := $(VENV)/bin/python
PYTEST_ARGS ?=
# Per-test wall-clock limit [s] (pytest-timeout): a hung test fails, naming itself.
TEST_TIMEOUT ?= 900
# pytest-xdist workers of the unit tests (`auto`: one per core).
UNIT_WORKERS ?= auto
# pytest-xdist workers of `make test` (1: one test at a time). Each worker runs whole test
# modules (`--dist loadscope`: a module's fixtures once); a graph reserves a free ROS
# domain of its own, and a test checks that the processes of its own session are gone.
TEST_WORKERS ?= 2

# Every recipe: discovery on loopback only, an isolated domain, Fast DDS, ament index in the venv.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
ROS_DOMAIN_ID ?= 42
export ROS_DOMAIN_ID
export RMW_IMPLEMENTATION := rmw_fastrtps_cpp
export AMENT_PREFIX_PATH := $(VENV)
export PYTHONUNBUFFERED := 1
export VENV

.PHONY: setup lock lint test test-unit test-loaded fuzz chaos demo bench clean distclean

setup:
	@bash $(ROOT)/tools/setup_workspace.sh

# The locks `make setup` installs: every transitive dependency of requirements*.txt pinned
# with its hashes (Linux x86_64, Python 3.11), made by the locked uv of the venv. Run it
# after changing a requirements file, then `make setup`.
UV_COMPILE = $(VENV)/bin/uv pip compile --quiet --generate-hashes --python-version 3.11 \
	--python-platform x86_64-manylinux_2_28 --custom-compile-command "make lock"
lock:
	@test -x $(VENV)/bin/uv || { echo "error: $(VENV)/bin/uv missing; run make setup first" >&2; exit 1; }
	cd $(ROOT) && $(UV_COMPILE) -o requirements.lock requirements-build.txt requirements.txt \
	  requirements-dev.txt
	cd $(ROOT) && $(UV_COMPILE) --no-deps -o requirements-nodeps.lock requirements-nodeps.txt

# ruff (style, imports, docstrings, bugbear, pyupgrade, simplify) and mypy (the ROS-free modules, every node module and
# the bring-up package); both configured in pyproject.toml.
lint: setup
	@cd $(ROOT) && $(VENV)/bin/ruff check && $(VENV)/bin/mypy

# pytest exit 5 (no test collected) fails this target like any other failure.
# -rs prints why anything was skipped; VSWT_REQUIRE_ALL=1 (set by .ci/run) fails instead,
# unless the reason is on tests/allowed_skips.txt (tests/skip_policy.py).
# The lint runs first: the suite does not start when it fails.
test: setup lint
	@cd $(ROOT) && $(PY) -m pytest -q -rs --timeout=$(TEST_TIMEOUT) --durations=10 tests \
	  $(if $(filter-out 1,$(TEST_WORKERS)),-n $(TEST_WORKERS) --dist loadscope) \
	  $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "error: pytest collected no tests" >&2; fi; exit $$rc

# The ROS-free unit tests (tests/unit) without the ones marked slow: no process, no graph.
test-unit: setup
	@cd $(ROOT) && $(PY) -m pytest -q -rs --timeout=$(TEST_TIMEOUT) --durations=5 tests/unit \
	  -n $(UNIT_WORKERS) -m 'not slow' $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "error: pytest collected no tests" >&2; fi; exit $$rc

# The fuzz of every reader of outside input (tests/fuzz, docs/reliability.md): FUZZ_EXAMPLES
# generated inputs a reader, each ending in success or one line with exit 2 (never a
# traceback, a hang past FUZZ_DEADLINE_S or a peak RSS growth past FUZZ_RSS_MB). `make test`
# runs the same tests as a smoke of a few inputs each. The counts: $(FUZZ_COUNTS).
FUZZ_EXAMPLES ?= 10000
FUZZ_DEADLINE_S ?= 30
FUZZ_RSS_MB ?= 1024
FUZZ_COUNTS ?= $(ROOT)/build/fuzz-counts.json
fuzz: setup
	@mkdir -p $(dir $(FUZZ_COUNTS)) && cd $(ROOT) && VSWT_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) \
	  VSWT_FUZZ_DEADLINE_S=$(FUZZ_DEADLINE_S) VSWT_FUZZ_RSS_MB=$(FUZZ_RSS_MB) \
	  VSWT_FUZZ_COUNTS=$(FUZZ_COUNTS) $(PY) -m pytest -q -rs --timeout=0 \
	  --durations=0 tests/fuzz $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "error: pytest collected no tests" >&2; fi; exit $$rc

# The suite while two CPU-bound processes compete for the cores (tools/with_cpu_hogs.sh).
test-loaded: setup
	@cd $(ROOT) && tools/with_cpu_hogs.sh -n 2 $(MAKE) --no-print-directory test

# N seeded-random faults (SIGKILL, SIGTERM, SIGSTOP of a node, the clock, the recorder or
# the launcher) on running graphs, each checked (tools/chaos.py, docs/reliability.md).
# One failure re-runs alone with `tools/chaos.py --one SEED`. CHAOS_ARGS: further options.
N ?= 100
SEED ?= 1
CHAOS_ARGS ?=
chaos: setup
	@cd $(ROOT) && $(PY) tools/chaos.py -n $(N) --seed $(SEED) $(CHAOS_ARGS)

# An earlier runs/demo is kept, renamed with its time, never overwritten.
demo: setup
	@cd $(ROOT) && if [ -e runs/demo ]; then old=runs/demo-$$(date -r runs/demo +%Y%m%d-%H%M%S); \
	mv runs/demo $$old && echo "earlier demo run kept in $$old"; fi
	cd $(ROOT) && $(VENV)/bin/vswt run --scenario config/scenarios/region2.yaml --out runs/demo

bench: setup
	@cd $(ROOT) && if [ -f bench/run.py ]; then $(PY) bench/run.py; \
	else echo "bench/run.py not found: nothing to run"; fi

# Build trees, setup stamps and build leftovers in src/; the venv's packages are kept,
# but the next `make setup` reinstalls everything from src/ and re-checks requirements.
clean:
	rm -rf $(ROOT)/build $(VENV)/.vswt-stamps
	rm -rf $(ROOT)/src/*/build $(ROOT)/src/*/*.egg-info

# clean, and also the venv (the next setup starts from nothing).
distclean: clean
	rm -rf $(VENV)
