# Two commands on a fresh machine: `make run` (the app on the demo project) and `make test` (the whole suite).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: install run test test-fast bench demo screenshots package clean

# Extra pytest arguments, e.g. `make test PYTEST_ARGS="-k exiftool"`.
PYTEST_ARGS ?=

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[gui,test]'
	rm -f $(VENV)/.installed-* && touch $@

install: $(STAMP)

# On a desktop the window opens; without a screen the app says so and runs offscreen.
run: $(STAMP)
	$(VENV)/bin/georig gui --demo

# The whole suite, offscreen, on both cores.
test: $(STAMP)
	QT_QPA_PLATFORM=offscreen $(PY) -m pytest -q -n 2 --dist loadgroup $(PYTEST_ARGS)

# Without the slow end-to-end tests.
test-fast: $(STAMP)
	QT_QPA_PLATFORM=offscreen $(PY) -m pytest -q -n 2 --dist loadgroup -m "not slow"

bench: $(STAMP)
	@for script in bench/*.py; do echo "== $$script"; QT_QPA_PLATFORM=offscreen $(PY) $$script || exit 1; done

demo: $(STAMP)
	$(VENV)/bin/georig demo demo-out

screenshots: $(STAMP)
	$(VENV)/bin/georig gui --demo --screenshots docs/screenshots

package: $(STAMP)
	$(PY) -m pip install -q -e '.[gui,package]'
	$(PY) -m PyInstaller --noconfirm --distpath build/dist --workpath build/work packaging/georig.spec
	QT_QPA_PLATFORM=offscreen build/dist/georig/georig gui --demo --screenshots build/package-screenshots

clean:
	rm -rf build dist .pytest_cache
