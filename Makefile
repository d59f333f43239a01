# Set-up and the two main commands (see README).
PY ?= python3

.PHONY: install demo test test-slow bench

install:
	$(PY) -m pip install --quiet -e ".[train,demos,dev]"

demo: install
	$(PY) scripts/run_oracle.py --env LMRobot-R3-v0 --method stroke --episodes 5 --video docs/r3_oracle.gif

test: install
	$(PY) -m pytest -q -n 2

test-slow: install
	$(PY) -m pytest -q -m slow

bench: install
	$(PY) scripts/benchmark_envs.py
