# The two set-up commands of the README: `make demo` and `make test`. Both create .venv when it is
# missing; nothing else needs to be installed by hand.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT := out

.PHONY: demo test vehicle golden golden-accept clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Both installs are editable (tests and numba's cache use the source tree) and redone when
# pyproject.toml changes. They must not alternate with a plain `pip install .`: its numba cache
# files stay in site-packages after pip removes the package, and the empty rastercli/ left there
# hides the editable one. tests/test_cli.py checks what a plain install's wheel ships.
$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(VENV)/.installed-demo

$(VENV)/.installed-demo: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

demo: $(VENV)/.installed-demo
	mkdir -p $(OUT)
	cd $(OUT) && ../$(BIN)/rastercli render -o default.png
	@echo "The default scene is in $(OUT)/default.png"

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest -q

# Regenerate the embedded vehicle and its maps (deterministic: the files come out identical).
vehicle: | $(BIN)/python
	$(BIN)/python tools/make_vehicle.py rastercli/data

# Golden images: render the candidates into golden-review/ and show how they differ; replacing
# the goldens is the separate, deliberate `make golden-accept`.
golden: $(VENV)/.installed-test
	$(BIN)/python tools/golden.py review

golden-accept: $(VENV)/.installed-test
	$(BIN)/python tools/golden.py accept

clean:
	rm -rf $(OUT) .pytest_cache golden-review test-output
