# The two set-up commands of the README. Both create .venv when it is missing
# and install the project into it, so a fresh machine needs only Python 3.11.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo study test test-quick bench hostile install browser clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	@# numba compiles the kernels once and caches them beside the sources: a few-step demo in a scratch folder
	@# does it here, so the first `make demo` or test does not pay for it (about 30 s of CPU).
	tmp=$$(mktemp -d) && $(PY) -m discretizer demo --steps 4 --episodes 2 --out $$tmp/demo --video $$tmp/demo.mp4 \
	  >/dev/null; status=$$?; rm -rf $$tmp; exit $$status
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(PY) -m discretizer demo

# A small study and its report page (runs/study/report.html); run again, it finishes or rewrites it.
study: $(STAMP)
	if [ -f runs/study/study.json ]; then $(PY) -m discretizer study --resume runs/study --workers 2; \
	else $(PY) -m discretizer study --preset small --out runs/study --workers 2; fi

# Debian's chromium, for the test that opens a study's report page in a real browser
# (tests/discretizer/test_study_page.py, through Playwright from the test extra). Nothing to do when it is there;
# apt-get update only if the plain install cannot find the package.
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ]; then SUDO=""; elif command -v sudo >/dev/null 2>&1; then SUDO="sudo"; \
	  else echo "error: Debian's chromium is missing and neither root nor sudo can install it: run" \
	    "'apt-get install -y chromium' as root (the report page's browser test needs it)" >&2; exit 1; fi; \
	  if ! command -v apt-get >/dev/null 2>&1; then echo "error: no apt-get here: install a Chromium at" \
	    "/usr/bin/chromium by hand (the report page's browser test needs it)" >&2; exit 1; fi; \
	  echo "installing Debian's chromium for the report page's browser test (a few minutes)"; \
	  $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null 2>&1 || \
	  { $$SUDO apt-get update -q >/dev/null && \
	    $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null; } || \
	  { echo "error: could not install Debian's chromium (apt-get install -y chromium failed): install it" \
	    "by hand; the report page's browser test needs it" >&2; exit 1; }; }

test: $(STAMP) browser
	$(PY) -m pytest

# The suite without its end-to-end runs (@pytest.mark.slow), for a quick look while working; CI runs `make test`.
test-quick: $(STAMP) browser
	$(PY) -m pytest -m "not slow"

bench: $(STAMP)
	$(PY) -m neuromod bench

# The hostile-input corpus of issue 22 (every entry point fed bad files, flags and signals; docs/LIMITS.md):
# about 12 minutes on the 2-core container under load. `$(PY) tools/hostile_corpus.py --sample 60` is a quick look.
hostile: $(STAMP)
	$(PY) tools/hostile_corpus.py --quiet

clean:
	rm -rf $(VENV) runs
