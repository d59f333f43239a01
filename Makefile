# Set-up and the two main commands (see README).
PY ?= python3

.PHONY: install demo test test-slow bench

install:
	$(PY) -m pip install --quiet -e ".[train,demos,dev,sweep,plan]"

demo: install
	$(PY) scripts/demo.py --env LMRobot-R3-v0

test: install
	$(PY) -m pytest -q -n 2

test-slow: install
	$(PY) -m pytest -q -m slow

bench: install
	$(PY) scripts/benchmark_envs.py
