# Two entry points (see README): `make book` builds the whole book, `make test` runs every test.
# Both create the virtual environment from environment.txt on first use; `make env` does only that.
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(CURDIR)/$(VENV)/bin/python
STAMP := $(VENV)/.installed
NOTEBOOKS := $(sort $(wildcard notebooks/[0-9]*.ipynb))
export PYDEVD_DISABLE_FILE_VALIDATION := 1

.PHONY: book test env benchmarks clean

env: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(PY) -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $@

# Unit tests, doctests and every chapter notebook (fast `quality=test` configuration) under nbval, on
# TEST_JOBS processes (pytest-xdist; each test file, and each notebook's cells, stay on one process,
# the longest files first: tests/conftest.py), then the reproduction page, which reads the claims that
# all the chapters recorded; the 20 slowest tests are listed (issue 24's profile). `make test TEST_JOBS=0`
# runs everything in one process.
TEST_JOBS ?= 2
XDIST := $(if $(filter-out 0,$(TEST_JOBS)),-n $(TEST_JOBS) --dist loadfile --no-loadscope-reorder)
test: $(STAMP)
	rm -rf _build/nbtest && mkdir -p _build/nbtest
	$(PY) -c 'import sys; from shimmylib.compendium.nbrun import prepare; \
	  [prepare(nb, "_build/nbtest/" + nb.rsplit("/", 1)[-1], {"quality": "test"}) for nb in sys.argv[1:]]; \
	  prepare("notebooks/reproduction.ipynb", "_build/nbtest/reproduction.ipynb", {})' $(NOTEBOOKS)
	SHIMMYLIB_RESULTS=$(CURDIR)/_build/nbtest/results \
	  $(PY) -m pytest tests shimmylib --nbval-lax $(addprefix _build/nbtest/,$(notdir $(NOTEBOOKS))) \
	    -p no:cacheprovider --durations=20 $(XDIST) $(PYTEST_ARGS)
	SHIMMYLIB_RESULTS=$(CURDIR)/_build/nbtest/results \
	  $(PY) -m pytest --nbval-lax _build/nbtest/reproduction.ipynb -p no:cacheprovider

# Execute every notebook with its default (book-quality) parameters into _build/book-run, BOOK_JOBS
# at a time (make's own -j, below), copying each back over notebooks/ only when it ran to the end (a
# failing notebook never replaces the committed one, and stops the build: no other notebook starts,
# those running finish, the HTML is not built), then build the HTML from notebooks/ (book/notebooks
# links to it). The committed notebooks carry these outputs, so `jupyter-book build book/` alone
# publishes the same book. `make book BOOK_JOBS=1` runs them one at a time, with progress bars.
BOOK_RUN := _build/book-run
BOOK_JOBS ?= 2
BOOK_NOTEBOOKS := $(addprefix $(BOOK_RUN)/,$(notdir $(NOTEBOOKS)))
book: $(STAMP)
	rm -rf $(BOOK_RUN) _build/results && mkdir -p $(BOOK_RUN)
	$(MAKE) --no-print-directory -j $(BOOK_JOBS) $(BOOK_RUN)/reproduction.ipynb
	$(VENV)/bin/jupyter-book build book -W -n --keep-going
	@echo "book: open _build/html/index.html"

# One notebook of the book run. Chapters that read results another chapter caches at the same
# settings run after it, not beside it (they would compute them twice): chapter 5 reuses chapter 4's
# cycle branches and NS locus, chapter 6 its fold-of-cycles loci, chapter 8 chapter 6's LIM grid. The
# reproduction page reads the claims every chapter recorded, so it runs last.
$(BOOK_RUN)/%.ipynb:
	@echo "book: executing $*"
	SHIMMYLIB_RESULTS=$(CURDIR)/_build/results $(PY) -m papermill --cwd notebooks \
	  $(if $(filter 1,$(BOOK_JOBS)),--progress-bar,--no-progress-bar) notebooks/$*.ipynb $@
	cp $@ notebooks/$*.ipynb
	@echo "book: $* done"
$(addprefix $(BOOK_RUN)/,05_quasiperiodicity.ipynb 06_integrity.ipynb): $(BOOK_RUN)/04_continuation.ipynb
$(BOOK_RUN)/08_tyre_models.ipynb: $(BOOK_RUN)/06_integrity.ipynb
$(BOOK_RUN)/reproduction.ipynb: $(BOOK_NOTEBOOKS)

benchmarks: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf _build

# Headless Chromium and its chromedriver (selenium drives it) for tests/test_book_browser.py,
# apt-installed when missing: as root (as in CI, .ci/run) or with sudo without a password,
# non-interactively, after an apt-get update, the log in $(BROWSER_LOG). Where that fails the layout
# tests skip and the test run ends with a banner saying the layout was not checked (tests/conftest.py).
.PHONY: browser-deps
BROWSER_LOG := _build/browser-deps.log
browser-deps:
	@{ command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; } && \
	  command -v chromedriver >/dev/null 2>&1 || \
	  { mkdir -p $(dir $(BROWSER_LOG)) && \
	    $(if $(filter 0,$(shell id -u)),,sudo -n) env DEBIAN_FRONTEND=noninteractive sh -c \
	      'apt-get update -qq && apt-get install -y -qq -o DPkg::Lock::Timeout=300 chromium chromium-driver' \
	      >$(BROWSER_LOG) 2>&1 && echo "browser-deps: installed chromium and chromedriver" || \
	    echo "browser-deps: could not install chromium and chromedriver (see $(BROWSER_LOG));" \
	      "the layout tests will be skipped and the run will say so" >&2; }

test: browser-deps

# The property-based fault campaign at full size: 10,000 examples per cheap property (tests/test_fuzz.py;
# `make test` runs the same module with a small, derandomized budget).
.PHONY: fuzz
fuzz: $(STAMP)
	HYPOTHESIS_PROFILE=fuzz $(PY) -m pytest tests/test_fuzz.py -p no:cacheprovider -W ignore::RuntimeWarning $(PYTEST_ARGS)
