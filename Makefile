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

# The test install is editable (tests and numba's cache use the source tree); it is redone when
# pyproject.toml changes.
$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test,distributed]'
	touch $@

# The demo installs the package as a user would (`pip install .`, not editable), so it also shows
# that the embedded default scene ships inside the package.
demo: | $(BIN)/python
	$(BIN)/python -m pip install --quiet .
	rm -f $(VENV)/.installed-test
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
