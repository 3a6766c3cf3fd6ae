# The bench's entry points. `make demo` and `make test` do all set-up first.
SHELL := /bin/bash
ENV := source ros2_ws/env.sh &&
PYTEST_ARGS ?=

.PHONY: setup demo test test-all bench compare studies clean-bags clean

setup:
	@bash ros2_ws/setup.sh

# The main job: the example-2 stage move (lockstep, three processes) without
# and with the MNN compensator, both recorded to bags/; prints the two
# summaries side by side with their ratio and writes the paper-style figure
# (figures 10-13) next to the bags (well under a minute after set-up).
demo: setup
	@$(ENV) hyst_demo

# The default test run (long experiments are marked `slow` and skipped).
test: setup
	@$(ENV) python -m pytest tests -m "not slow" $(PYTEST_ARGS)

# Everything, including the long experiments.
test-all: setup
	@$(ENV) python -m pytest tests $(PYTEST_ARGS)

# Every benchmark side by side in one run; writes docs/PERFORMANCE.md. The study
# engine's row runs the full LATM matrix twice (directly and on Dask); see the
# header of docs/PERFORMANCE.md for the last run's duration. BENCH_ARGS=--quick
# for a short smoke run (the quick matrix).
BENCH_ARGS ?=
bench: setup
	@$(ENV) HYST_BENCHMARK_COMMAND="make bench $(BENCH_ARGS)" hyst_benchmark $(BENCH_ARGS)


# The comparison of the hysteresis compensators (docs/results/compare.md):
# identify and tune every compensator for every plant, writing the model files
# and config/compare_*.yaml into the package on purpose (--install; without it
# they go to a new folder), install them, run every case (about 6 min on 2 cores).
compare: setup
	@$(ENV) OPENBLAS_NUM_THREADS=1 nice -n 10 hyst_compare --identify --install --docs docs/results
	@bash ros2_ws/setup.sh
	@$(ENV) nice -n 10 hyst_compare --report docs/results

# The two shipped studies on the Dask engine (a local cluster of a worker per
# core; STUDIES_ARGS="--scheduler tcp://HOST:8786" for a cluster) and their
# document docs/results/studies.md (tables in bags/studies/, resumable).
STUDIES_ARGS ?=
studies: setup
	@$(ENV) OPENBLAS_NUM_THREADS=1 nice -n 10 hyst_results_studies --docs docs/results $(STUDIES_ARGS)

clean-bags:
	rm -rf bags/*/

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log ros2_ws/.stamp-build
