# `make serve` and `make test` work on a fresh clone: each sets up .venv when needed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: serve test lint format screenshots setup clean

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

serve: $(STAMP)
	$(BIN)/labyrinth serve $(ARGS)

test: $(STAMP)
	$(BIN)/python -m pytest $(ARGS)

# ruff's lint and its formatter's check, as CI runs them; `make format` rewrites what they flag.
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

# The README's pictures of the app, taken by the browser tests that open each view. A picture is
# rewritten only when more than 1% of its pixels changed (the clock and the marble move every run).
SCREENSHOT_TESTS := tests/app/test_browser.py::test_drag_tilts_the_board_and_the_ball_moves \
	tests/app/test_segmentation.py::test_segmentation_view_in_the_browser \
	tests/app/test_watch.py::test_watch_the_agent_in_the_browser \
	tests/app/test_practice_browser.py::test_compare_the_agent_against_the_baseline

screenshots: $(STAMP)
	LABYRINTH_SCREENSHOTS=$(CURDIR)/static/screenshots $(BIN)/python -m pytest $(SCREENSHOT_TESTS) $(ARGS)

clean:
	rm -rf $(VENV) build *.egg-info
