# Two entry points do all the set-up: `make demo` and `make test`.
VENV   := .venv
STAMP  := $(VENV)/.installed
ARGS   ?=

.PHONY: setup demo test bench clean

$(STAMP): pyproject.toml scripts/setup.sh
	@bash scripts/setup.sh

setup: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/lightsq $(ARGS)

test: $(STAMP)
	$(VENV)/bin/python -m pytest $(ARGS)

bench: $(STAMP)
	$(VENV)/bin/python -m experiments.devset $(ARGS)

clean:
	rm -rf outputs
