# skyrisk: two commands on a fresh machine with Python 3.11 and make.
#   make app    set up, then serve the dashboard with Voila on 127.0.0.1:$(PORT)
#   make test   set up, then run every test, on every core
#   make test-fast   the quick tier while developing (no browser, notebook or slow test, fewer seeds)
PYTHON ?= python3
VENV   ?= .venv
PORT   ?= 8866
HOST   ?= 127.0.0.1
VOILA_ARGS ?=
# make app: POOL kernels are started and run the notebook before anyone asks (0: none).
# A kernel that has exchanged no message for CULL_IDLE s is shut down, page open or not
# (checked every CULL_INTERVAL s); a closed page's kernel is shut down at once, or 30 s after its
# websocket closed when the page's shutdown beacon never came (--SkyriskKernelManager.disconnect_timeout).
# Voila waits up to 60 s (nbclient's default: 4 s) for a cell's output once the cell has run:
# with many pages starting at once the output came later, was dropped, and no map ever showed.
# Once a visitor takes a pooled kernel, Voila refills the pool FILL_DELAY s later: a refill is a
# kernel start (imports, the notebook), and started at once it takes the cores from the pages
# being drawn (5 pooled pages at once: 15 s to the map with 30 s, 35-48 s with Voila's 1 s).
# The numerics run in one compute worker shared by every page (dashboard/worker.py): a kernel then
# holds the widgets and the results, about 180 MiB, instead of the whole numerical stack (about
# 400 MiB). WORKER=0: each kernel computes itself.
POOL          ?= 1
FILL_DELAY    ?= 10
WORKER        ?= 1
CULL_IDLE     ?= 600
CULL_INTERVAL ?= 60
# A visitor's kernel that no page has connected to (a link preview, curl) is shut down once it has
# exchanged no message for CONNECT_TIMEOUT s, i.e. that long after its page was sent (0: left to the
# idle culler); a client that fetched the page's scripts is a browser, slow to connect under load,
# and gets 300 s (--SkyriskKernelManager.browser_connect_timeout in VOILA_ARGS). At most MAX_KERNELS visitors' kernels at once (the POOL comes on top): the next visitor
# gets "the server is full, try again in a minute" (HTTP 503). 12 kernels hold about 2.2 GiB with the
# worker (4.8 GiB without), and leave room for benchmarks/app_load.py's 10 pages at once.
# The server is dashboard/serve.py: Voila with these two rules; every other option is Voila's own.
# make app runs `skyrisk app` (core/app_cli.py) with these variables: the same command serves the
# dashboard from an installed wheel, without this Makefile (skyrisk app --help).
CONNECT_TIMEOUT ?= 40
MAX_KERNELS   ?= 12
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install app test test-fast bench clean

install: $(STAMP)

# Re-install only when the project's metadata changes: quick the second time.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,docs]'
	# numba compiles at first use: fill its caches now, not when the first visitor comes
	$(BIN)/python -m skyrisk.dashboard.warmup
	touch $(STAMP)

app: install
	exec $(BIN)/skyrisk app --port $(PORT) --host $(HOST) --pool $(POOL) --fill-delay $(FILL_DELAY) \
	    --cull-idle $(CULL_IDLE) --cull-interval $(CULL_INTERVAL) --connect-timeout $(CONNECT_TIMEOUT) \
	    --max-kernels $(MAX_KERNELS) $(if $(filter 0,$(WORKER)),--no-worker) -- $(VOILA_ARGS)

# make test: pytest-xdist with one worker more than the cores, as many of its tests wait (on a
# server's timeout, a kernel's start, a browser): on 2 cores 3 workers took 8 min 47 s where 2 took
# 10 min 18 s. make test-fast, whose tests compute, runs one worker per core (3 workers: 93 s
# instead of 75 s). The tests that share a server or the docs build carry an xdist_group mark and
# stay on one worker (--dist loadgroup). docs/about/tests.md has the times.
TEST_WORKERS    ?= $(shell echo $$(( $$(nproc 2>/dev/null || echo 1) + 1 )))
PYTEST_PARALLEL ?= -n $(TEST_WORKERS) --dist loadgroup
FAST_PARALLEL   ?= -n auto --dist loadgroup

# Where PYTHONDONTWRITEBYTECODE is set (as on the shared machine), Python keeps no bytecode: each
# test worker then rewrote every test module's asserts afresh (collection 7.8 s instead of 3.0 s)
# and each `skyrisk` a test starts compiled the project again. The tests write theirs, into the
# __pycache__ folders where numba keeps its caches.
TEST_ENV := env -u PYTHONDONTWRITEBYTECODE

test: install
	$(TEST_ENV) $(BIN)/python -m pytest $(PYTEST_PARALLEL)

# tests/conftest.py's --fast: every test but those marked slow, browser or notebook, the first
# seeds of each seeded test and a few hypothesis examples each.
test-fast: install
	$(TEST_ENV) $(BIN)/python -m pytest $(FAST_PARALLEL) --fast

# make docs: the documentation site into docs/_build/html, offline, warnings as errors; the
# notebooks run once per change of their code (the cache is in docs/_build/.jupyter_cache).
DOCS_STAMP := $(VENV)/.installed-docs

.PHONY: docs

$(DOCS_STAMP): pyproject.toml $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	$(BIN)/python -m sphinx -W --keep-going -b html docs docs/_build/html

bench: install
	@for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache
