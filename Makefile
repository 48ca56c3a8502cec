# Two entry points: `make demo` runs a thesis scenario with its pictures, `make test` runs the tests.
# Both create .venv and install hetcov into it first.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup demo test clean

$(BIN)/hetcov: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -qq --upgrade pip
	$(BIN)/pip install -qq -e '.[test]'
	touch $(BIN)/hetcov

setup: $(BIN)/hetcov

demo: setup
	$(BIN)/hetcov run configs/thesis/ch3_uniform_random.yaml --out runs/ch3_uniform_random --plot --force

test: setup
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) runs build
