# Two commands do all the set-up: `make paper` (the main job) and `make test`.
# Each creates .venv and installs the project into it the first time.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT ?= results/paper

.PHONY: venv paper quick readings test lint bench clean browser docs media

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# torch first and exact: 2.13.0 is the CPU build this machine kind serves.
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# Only the virtual environment (make paper and make test make it too, the first time).
venv: $(STAMP)
	@echo "ready: source $(BIN)/activate (or call $(BIN)/robotsim, $(BIN)/python)"

paper: $(STAMP)
	$(BIN)/robotsim paper --out $(OUT)

quick: $(STAMP)
	$(BIN)/robotsim paper --quick --out results/quick

# Which claims hold under which reading of the paper (about 21 minutes; reuses the
# runs of `make paper` in the same folder and adds the matrix to its report).
readings: $(STAMP)
	$(BIN)/robotsim readings --out $(OUT)

# The documentation site: the user guide and results (docs/*.md, MyST) and the API
# reference from the docstrings (Sphinx; fails on a warning or a broken cross-reference).
docs: $(STAMP)
	$(BIN)/python -m sphinx -b html -n -W --keep-going -q docs results/docs
	@echo "documentation: results/docs/index.html"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

# The video and report tests open pages in headless Chromium, the live viewer's test
# runs it under Xvfb (Debian's packages).
browser:
	@command -v chromium >/dev/null 2>&1 || { echo "installing chromium (for the browser tests)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }
	@command -v Xvfb >/dev/null 2>&1 || { echo "installing xvfb (for the live viewer's test)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq xvfb >/dev/null; }

# The test files spread over the cores (pytest-xdist; a file's tests stay on one worker,
# so a module's fixture is made once); TEST_WORKERS=0 runs them in this process.
TEST_WORKERS ?= auto
test: lint browser
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

# The sample clips in media/ and the last frame of each (the outcome cards), a frame of
# the brain's layers and one of Fig. 8's pair, with the commands of docs/videos.md
# ("Videos and pictures"); about 10 minutes.
media: $(STAMP)
	$(BIN)/robotsim video --select escapes --best 1 --title "Escape by hiding" --size 1280x720 --crf 32 \
	  --out media/escape_physics.mp4 --still media/escape_frame.png
	$(BIN)/robotsim video --compare pav,mf,mb mf --train-episodes 300 --select contrast --best 1 \
	  --max-steps 20 --pool 100 --crf 32 --title "What the planner adds" --size 1280x720 \
	  --out media/compare_planner.mp4 --still media/compare_frame.png
	$(BIN)/robotsim video --select escapes --best 1 --show planner,policy,percept,switches,sight \
	  --size 1280x720 --still media/brain_layers.png --still-at 9
	$(BIN)/robotsim video --compare ocd healthy --reversal --select contrast --best 1 --max-steps 20 \
	  --pool 80 --size 1280x720 --still media/fig8_pair.png --still-at 16

# MPE2 (timed beside the worlds) in a virtual environment of its own: it installs
# pygame-ce, which would overwrite the project's pygame (benchmarks/mpe.py).
MPE2_VENV := .venv-mpe2
$(MPE2_VENV)/.installed-stamp:
	test -x $(MPE2_VENV)/bin/python || $(PYTHON) -m venv $(MPE2_VENV)
	$(MPE2_VENV)/bin/python -m pip install --quiet "mpe2>=1.1,<2"
	touch $@

bench: $(STAMP) $(MPE2_VENV)/.installed-stamp
	ROBOTSIM_MPE2_PYTHON=$(MPE2_VENV)/bin/python $(BIN)/python -m benchmarks.run_all

clean:
	rm -rf $(VENV) $(MPE2_VENV) results .pytest_cache .mypy_cache .ruff_cache
