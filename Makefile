# fmkernel developer entry points.  `make demo` and `make test` are the README's two commands.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.fmkernel-installed
APT_PACKAGES := libcdd-dev libgmp-dev graphviz

.PHONY: install demo test lint typecheck bench clean sysdeps

install: $(STAMP)

sysdeps:
	@missing=""; for p in $(APT_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
	    echo "installing system packages:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	  else \
	    echo "fmkernel needs the system packages:$$missing"; \
	    echo "run:  sudo apt-get install -y$$missing   and then 'make install' again"; \
	    exit 1; \
	  fi; \
	fi

$(STAMP): pyproject.toml | sysdeps
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[dev]"
	@touch $(STAMP)

DEMO_PLAN := examples/box_peg_rim_verify.toml
DEMO_CERT := out/box_peg_rim.cert.json

demo: install
	@mkdir -p out
	$(BIN)/fmkernel plan $(DEMO_PLAN)
	$(BIN)/fmkernel certify $(DEMO_PLAN) -o $(DEMO_CERT)
	$(BIN)/fmkernel check-certificate $(DEMO_CERT)

test: install
	$(BIN)/python -m pytest -q

lint: install
	$(BIN)/ruff check fmkernel plugins tests benchmarks

typecheck: install
	$(BIN)/mypy

bench: install
	$(BIN)/python benchmarks/lp_throughput.py
	$(BIN)/python benchmarks/enumerate_mesh.py
	$(BIN)/python benchmarks/lattice.py
	$(BIN)/python benchmarks/exact_resolve.py

clean:
	rm -rf $(VENV) build dist *.egg-info
