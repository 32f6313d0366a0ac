# Two entry points for a fresh machine: `make tournament` (the main job) and `make test`.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

export SDL_VIDEODRIVER ?= dummy
export MPLBACKEND ?= Agg

.PHONY: install tournament partition test test-fast lint bench clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# CPU torch first, so the [rl] extra finds it satisfied and never downloads a CUDA build.
	$(BIN)/pip install --quiet "torch==2.13.0"
	$(BIN)/pip install --quiet -e ".[rl,test,clients,lint]"
	touch $(STAMP)

install: $(STAMP)

tournament: $(STAMP)
	$(BIN)/vistrack tournament --out runs/tournament

partition: $(STAMP)
	$(BIN)/vistrack partition --out docs/figures

# the full suite; CI runs exactly this (.ci/run)
test: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q

# development loop: everything but the long end-to-end checks (@pytest.mark.slow)
test-fast: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q -m "not slow"

# style (ruff), architecture (import-linter: layers envs <- policies <- baselines, no cycles,
# matplotlib only in baselines.figures) and types (mypy on the library)
lint: $(STAMP)
	$(BIN)/ruff check envs policies baselines scripts tests
	$(BIN)/lint-imports
	mkdir -p .typecheck/vistrack && for p in envs policies baselines; do ln -sfn ../../$$p .typecheck/vistrack/$$p; done
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python scripts/bench_corner.py
	$(BIN)/python scripts/bench_train.py
	# env steps/s beside mpe2 simple_tag and VMAS: mpe2 pulls pygame-ce, which clashes with pygame,
	# so own venv; CPU torch first, so that vmas never pulls a CUDA build
	test -f .venv-bench/.installed || ($(PY) -m venv .venv-bench \
		&& .venv-bench/bin/pip install --quiet "torch==2.13.0" \
		&& .venv-bench/bin/pip install --quiet -e ".[bench]" \
		&& .venv-bench/bin/pip install --quiet --force-reinstall --no-deps pygame-ce \
		&& touch .venv-bench/.installed)
	.venv-bench/bin/python scripts/bench_env.py
	.venv-bench/bin/python scripts/bench_batch.py --opponent greedy field-time
	$(BIN)/python scripts/bench_scale.py --policies greedy waypoints to-corner tangent corner field-distance field-time max-min-escape

clean:
	rm -rf $(VENV) runs
