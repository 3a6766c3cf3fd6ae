# The bench's entry points. `make demo` and `make test` do all set-up first.
SHELL := /bin/bash
ENV := source ros2_ws/env.sh &&
PYTEST_ARGS ?=

.PHONY: setup demo test test-all clean-bags clean

setup:
	@bash ros2_ws/setup.sh

# The main job: the default experiment (example-2 stage move, baseline
# controller, lockstep, three processes), recorded to bags/.
demo: setup
	@$(ENV) hyst_experiment reluctance_stage_move

# The default test run (long experiments are marked `slow` and skipped).
test: setup
	@$(ENV) python -m pytest tests -m "not slow" $(PYTEST_ARGS)

# Everything, including the long experiments.
test-all: setup
	@$(ENV) python -m pytest tests $(PYTEST_ARGS)

clean-bags:
	rm -rf bags/*/

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log ros2_ws/.stamp-build
