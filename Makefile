# gyrowheel: the two commands of README.md, and a few more.
PY ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out

.PHONY: venv browser demo test models codegen bench clean

# A virtual environment with the project and all four engines; re-made when pyproject changes.
$(BIN)/.installed: pyproject.toml
	@command -v $(PY) >/dev/null 2>&1 || { echo "need $(PY) (set PY=python3.x)"; exit 2; }
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[engines,test,derive]" -c constraints.txt
	touch $@

venv: $(BIN)/.installed

# The main job on the built-in default scenario (see README.md).
demo: venv
	$(BIN)/gyrowheel demo --out $(OUT)

# a headless Chromium for the report's browser test, from the system packages when missing
browser:
	bash scripts/ensure-chromium

test: venv browser
	GYROWHEEL_REQUIRE_ENGINES=1 $(BIN)/python -m pytest -q

models: venv
	$(BIN)/gyrowheel models

codegen: venv
	$(BIN)/gyrowheel codegen

bench: venv
	$(BIN)/python bench/bench_kane.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
