# PoI Swarm: 'make demo' runs the main job on defaults, 'make test' runs the tests.
# Both set everything up first (tools/setup.sh is idempotent and fast when nothing changed).
SHELL := /bin/bash
VENV := .venv
ACTIVATE := source $(VENV)/bin/activate
DEMO_OUT ?= results/demo
PYTEST_ARGS ?=

.PHONY: setup demo test test-fast colcon-check bench lock clean fuzz mutation lint

setup:
	@bash tools/setup.sh

demo: setup
	@$(ACTIVATE) && ros2 run experiment_manager sweep --config config/sweeps/quick.yaml --out $(DEMO_OUT) \
	  && ros2 run experiment_manager report $(DEMO_OUT)

# The colcon route and the linter (ruff.toml) first, so that pytest's summary is the last line of the output.
test: setup
	@bash tools/colcon_check.sh
	@$(ACTIVATE) && ruff check .
	@$(ACTIVATE) && python -m pytest test $(PYTEST_ARGS)

# colcon (PyPI) builds a clean copy of the tree; one short sweep runs from its install space.
colcon-check: setup
	@bash tools/colcon_check.sh

# 'make bench' (about 15 min on 2 idle cores): chain costs, real-time factor of 10 and 20 robots,
# bag sizes, and the thesis sweep projected from 3 measured runs. The big cases by flags:
#   make bench BENCH_ROBOTS=10,20,50,100 BENCH_SIM_TIME=60 BENCH_CELLS=all
BENCH_ROBOTS ?= 10,20
BENCH_SIM_TIME ?= 30
BENCH_CELLS ?= 3
# A bench measures the code it sits next to: the packages of src/ come first on PYTHONPATH,
# for the bench and for the node processes it starts.
SOURCE_PATH := $(subst $(eval) ,:,$(patsubst %/setup.py,$(CURDIR)/%,$(wildcard src/*/setup.py)))
bench: setup
	@$(ACTIVATE) && export PYTHONPATH="$(SOURCE_PATH)$${PYTHONPATH:+:$$PYTHONPATH}" \
	  && python bench/chain.py \
	  && python bench/realtime.py --robots $(BENCH_ROBOTS) --sim-time $(BENCH_SIM_TIME) \
	  && python bench/bags.py \
	  && python bench/clock_cost.py \
	  && python bench/dds_roundtrip.py \
	  && python bench/inprocess.py --robots 20 --sim-time $(BENCH_SIM_TIME) \
	  && python bench/sweep_time.py --cells $(BENCH_CELLS)

# 'make fuzz': every fuzz target explores with random seeds for FUZZ_SECONDS each (about
# 12 min at 60 s); failing examples land in test/fuzz-regressions/, which make test replays.
FUZZ_SECONDS ?= 60
fuzz: setup
	@$(ACTIVATE) && python tools/fuzz_explore.py --seconds $(FUZZ_SECONDS)

# 'make mutation': mutmut over the modules of tools/mutation.py, each against its own tests in
# a copy of the tree (MUTATION_BUDGET_S per module), then the broken contracts of
# test/data/strobel_mutants.yaml against the rules table; writes docs/testing.md. Not in make test.
MUTATION_BUDGET_S ?= 900
mutation: setup
	@$(ACTIVATE) && python tools/mutation.py --budget-s $(MUTATION_BUDGET_S) \
	  && POI_CONTRACT_MUTANTS=1 python -m pytest -q test/poi_chain/test_contract_mutants.py

lint: setup
	@$(ACTIVATE) && ruff check .

lock:
	@$(ACTIVATE) && mkdir -p build && pip freeze --exclude-editable > build/freeze.txt && echo "review build/freeze.txt and update requirements.lock"

clean:
	rm -rf build $(VENV) .ros results .pytest_cache
