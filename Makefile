# Two commands matter: `make train` (set up, then train MAPLE on Lift with the default preset)
# and `make test` (set up with the ray and robomimic extras too, then lint and run the test suite,
# whose Ray backend and robomimic tests need them). Both create .venv on first use; `make test` adds
# the extras to an existing one (robomimic's egl_probe builds with cmake and a C++ compiler).
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
RAY_STAMP := $(VENV)/.installed-ray
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: venv train test lint format clean

# tcmalloc (optional, about 10 % faster updates; the CLI preloads it when present): installed when
# this runs as root on Debian/Ubuntu, otherwise a hint is printed.
$(STAMP): pyproject.toml constraints.txt
	@ldconfig -p | grep -q libtcmalloc_minimal.so.4 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	  { apt-get install -y -qq libtcmalloc-minimal4 >/dev/null 2>&1 || \
	    { apt-get update -qq && apt-get install -y -qq libtcmalloc-minimal4 >/dev/null; }; }; } || \
	  echo "note: apt-get install libtcmalloc-minimal4 makes training about 10 % faster (optional)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -c constraints.txt -e '.[dev]'
	touch $(STAMP)

# After $(STAMP): a changed pyproject.toml/constraints.txt reinstalls the base, then this again.
$(RAY_STAMP): $(STAMP)
	$(BIN)/pip install -q -c constraints.txt -e '.[dev,ray,robomimic]'
	touch $(RAY_STAMP)

venv: $(STAMP)

train: $(STAMP)
	$(BIN)/maple-rl train --task lift --preset maple

lint: $(STAMP)
	$(BIN)/ruff check src tests examples
	$(BIN)/ruff format --check src tests examples

test: $(RAY_STAMP) lint
	$(BIN)/python -m pytest

format: $(STAMP)
	$(BIN)/ruff format src tests examples
	$(BIN)/ruff check --fix src tests examples

clean:
	rm -rf $(VENV) .pytest_cache
