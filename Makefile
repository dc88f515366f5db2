# The README's two commands: `make run` and `make test`. Both bootstrap .venv themselves.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
CHROMIUM ?= /usr/bin/chromium
NGINX    ?= /usr/sbin/nginx
NODE     ?= node

.PHONY: run docs test test-fast test-js lint bench mutation mutation-sample reproduce clean chromium nginx node docker

# A failed `venv` (Debian without python3-venv) leaves a half-made .venv: remove it, so the
# next run retries and shows the same cause instead of "No module named pip".
$(BIN)/python:
	$(PYTHON) -m venv $(VENV) || { rm -rf $(VENV); exit 1; }
	$(BIN)/python -m pip install --quiet --upgrade pip

# One stamp per install flavour; re-installs when pyproject.toml changes.
$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-docs: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[docs]"
	touch $@ $(VENV)/.installed

# The test flavour includes the docs extra: `make test` runs the strict site build.
$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,docs]"
	touch $@ $(VENV)/.installed-docs $(VENV)/.installed

$(VENV)/.installed-bench: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,docs,bench]"
	touch $@ $(VENV)/.installed-test $(VENV)/.installed-docs $(VENV)/.installed

$(VENV)/.installed-mutation: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,docs,mutation]"
	touch $@ $(VENV)/.installed-test $(VENV)/.installed-docs $(VENV)/.installed

# A first `make run` builds the guide (served at /guide/) when site/ has none. A failed build
# does not stop the service: the dashboard and API do not need the guide, and /guide/ then
# says how to build it. The notebooks are executed (as in `make docs`) unless
# UR5_DOCS_EXECUTE=false, which makes the first start quicker and shows them without outputs.
run: $(VENV)/.installed
	@if [ ! -f site/index.html ]; then \
		echo "Building the guide (site/, served at /guide/) with make docs..."; \
		$(MAKE) --no-print-directory docs || \
		echo "The guide could not be built (above); the service starts without it: /guide/ says how to build it."; \
	fi
	$(BIN)/ur5 serve

# The documentation site, strict (a broken link or reference, or a notebook cell that
# raises, fails it): mkdocs.yml, tools/docs_figures.py, tools/docs_hooks.py.
docs: $(VENV)/.installed-docs
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

chromium:
	@if [ -x "$(CHROMIUM)" ]; then :; \
	elif [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
		echo "Installing Debian's chromium for the browser tests..."; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	else \
		echo "The browser tests need Debian's chromium at $(CHROMIUM)."; \
		echo "Install it with: sudo apt-get install -y chromium  (or set CHROMIUM=/path/to/chromium)"; \
		exit 1; \
	fi

# The reverse-proxy test runs docs/deployment.md's nginx snippet (tests/deploy/test_reverse_proxy.py).
nginx:
	@if [ -x "$(NGINX)" ]; then :; \
	elif [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
		echo "Installing Debian's nginx for the reverse-proxy test..."; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nginx-light >/dev/null; \
	else \
		echo "The reverse-proxy test needs nginx at $(NGINX)."; \
		echo "Install it with: sudo apt-get install -y nginx-light  (or set NGINX=/path/to/nginx)"; \
		exit 1; \
	fi

# The dashboard's unit tests (tests/js/) need node and nothing from npm.
node:
	@if command -v "$(NODE)" >/dev/null; then :; \
	elif [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
		echo "Installing Debian's nodejs for the dashboard's unit tests..."; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs >/dev/null; \
	else \
		echo "The dashboard's unit tests need node ($(NODE) was not found)."; \
		echo "Install it with: sudo apt-get install -y nodejs  (or set NODE=/path/to/node)"; \
		exit 1; \
	fi

# The files, not the folder: node 21 and later read --test's arguments as patterns.
test-js: node
	$(NODE) --test tests/js/*.test.mjs


# The image test (tests/deploy/test_image.py) builds and runs the image on a Docker engine: it
# starts its own dockerd as root when none runs, builds a stand-in for python:3.11-slim with
# debootstrap when no registry serves it, and brings compose.yaml up with docker-compose.
# Optional: without them (and not root) the test is skipped, with the reason.
docker:
	@missing=""; \
	command -v dockerd >/dev/null || [ -x /usr/sbin/dockerd ] || docker info >/dev/null 2>&1 || missing=" docker.io"; \
	command -v debootstrap >/dev/null || [ -x /usr/sbin/debootstrap ] || missing="$$missing debootstrap"; \
	command -v docker-compose >/dev/null || docker compose version >/dev/null 2>&1 || missing="$$missing docker-compose"; \
	if [ -z "$$missing" ]; then :; \
	elif [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
		echo "Installing Debian's$$missing for the image test..."; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	else \
		echo "The image test (tests/deploy/test_image.py) needs$$missing; it will be skipped."; \
		echo "Install with: sudo apt-get install -y$$missing"; \
	fi

lint: $(VENV)/.installed-test
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	@if [ -f Dockerfile ]; then $(BIN)/hadolint Dockerfile; fi

test: $(VENV)/.installed-test chromium nginx docker lint test-js
	UR5_CHROMIUM=$(CHROMIUM) UR5_NGINX=$(NGINX) $(BIN)/python -m pytest

# The quick loop: lint, the JS unit tests, then the library and API tests without the browser,
# deployment and slow tests (tests/e2e, tests/deploy and everything marked e2e or slow).
test-fast: $(VENV)/.installed-test lint test-js
	$(BIN)/python -m pytest --ignore=tests/e2e --ignore=tests/deploy -m "not e2e and not slow"

bench: $(VENV)/.installed-bench
	@for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

# Mutation testing of the numeric core with mutmut (docs/testing.md; not part of `make test`).
# MUTATE: the modules or folders whose mutants run, e.g. make mutation MUTATE="ur5core/collision.py".
# One child: the fast library tests judge every mutant, and the machine is shared.
# The default is what finishes in about 30 minutes here (docs/testing.md has the scope and why).
MUTATE ?= ur5core/metrics.py ur5core/branches.py ur5core/simulation/schedule.py \
	ur5core/singularity.py ur5core/transforms.py ur5core/ik.py
MUTATION_CHILDREN ?= 1
mutation: $(VENV)/.installed-mutation
	$(BIN)/mutmut run --max-children $(MUTATION_CHILDREN) \
		$(foreach m,$(MUTATE),"$(subst /,.,$(patsubst %.py,%,$(patsubst %/,%,$(m)))).*")
	$(BIN)/mutmut results --all true | $(BIN)/python tools/mutation_score.py $(MUTATE)

# A seeded random sample of the mutants of all of ur5core/, stratified by area, and the
# whole package's estimated score with 95 % intervals (tools/mutation_sample.py; docs/testing.md):
# judged by the fast tests, then with the survivors of the closed-loop areas judged by their own.
SAMPLE ?= 300
SEED ?= 1
mutation-sample: $(VENV)/.installed-mutation
	$(BIN)/python tools/mutation_sample.py generate --children $(MUTATION_CHILDREN)
	mkdir -p mutants
	$(BIN)/python tools/mutation_sample.py draw --sample $(SAMPLE) --seed $(SEED) > mutants/sample.txt
	test -s mutants/sample.txt  # an empty list would make mutmut run every mutant
	$(BIN)/mutmut run --max-children $(MUTATION_CHILDREN) $$(cat mutants/sample.txt)
	$(BIN)/mutmut results --all true | $(BIN)/python tools/mutation_sample.py report mutants/sample.txt
	$(BIN)/mutmut results --all true | $(BIN)/python tools/mutation_sample.py rejudge mutants/sample.txt \
		| $(BIN)/python tools/mutation_sample.py report --own-tests mutants/sample.txt

reproduce: $(VENV)/.installed
	$(BIN)/ur5 reproduce

clean:
	rm -rf $(VENV) site mutants .pytest_cache .ruff_cache .mypy_cache .hypothesis
