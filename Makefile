# The two set-up commands of the README. Both create .venv when it is missing
# and install the project into it, so a fresh machine needs only Python 3.11.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test bench install clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(PY) -m discretizer demo

test: $(STAMP)
	$(PY) -m pytest

bench: $(STAMP)
	$(PY) -m neuromod bench

clean:
	rm -rf $(VENV) runs
