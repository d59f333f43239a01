# Set-up and the main commands (see README). `make demo` installs only what the demo
# needs; `make test` everything. On an "externally managed" Python (PEP 668, e.g.
# Debian's) outside a virtual environment, both first make one in .venv and use it.
SYSTEM_PY ?= python3
PY ?= $(shell $(SYSTEM_PY) -c 'import os, sys, sysconfig; managed = os.path.exists(os.path.join(sysconfig.get_path("stdlib"), "EXTERNALLY-MANAGED")); print(".venv/bin/python" if managed and sys.prefix == sys.base_prefix else "$(SYSTEM_PY)")')
ALL_EXTRAS = train,demo,demos,video,dev,sweep,plan,docs

.PHONY: install install-demo demo test test-slow bench docs

.venv/bin/python:
	$(SYSTEM_PY) -m venv .venv


install: $(filter .venv/bin/python,$(PY))
	$(PY) -m pip install --quiet -e ".[$(ALL_EXTRAS)]"

install-demo: $(filter .venv/bin/python,$(PY))
	$(PY) -m pip install --quiet -e ".[demo]"

demo: install-demo
	$(PY) -m agents.cli demo --env LMRobot-R3-v0 --gif docs/r3_demo.gif

test: install
	$(PY) -m pytest -q -n 2 --dist worksteal --durations=12

test-slow: install
	$(PY) -m pytest -q -m slow

bench: install
	$(PY) -m agents.cli bench

docs: install
	$(PY) -m sphinx -W --keep-going -b html docs docs/_build/html
