# Two commands matter: `make demo` (the main job) and `make test` (the whole suite).
# Both create .venv/ on first use. Every ROS-touching process gets
# ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a ROS_DOMAIN_ID of its own (tools/ros_env.sh).

PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
PY := $(VENV)/bin/python
SETUP_FILES := requirements.txt constraints.txt $(wildcard src/*/setup.py src/*/setup.cfg src/*/package.xml)

.PHONY: venv kernels bytecode demo test bench bags paper lint clean soak

venv: $(STAMP)

$(STAMP): $(SETUP_FILES) tools/bootstrap.sh
	PYTHON=$(PYTHON) bash tools/bootstrap.sh $(VENV)
	touch $(STAMP)

# The compiled kernels follow their sources (a hash in the module's name): after an edit of a
# kernel they no longer match and the processes fall back to numba's JIT, correct but slower
# to start. This rebuilds them then, and is a 0.3-s check per set while they are up to date.
kernels: $(STAMP)
	@bash tools/build_kernels.sh $(VENV)

# The packages' byte-code, kept up to date with their sources (tools/compile_bytecode.sh): the
# commands then start without compiling ~100 modules, also where PYTHONDONTWRITEBYTECODE is set.
bytecode: $(STAMP)
	@bash tools/compile_bytecode.sh $(VENV)

demo: kernels bytecode
	bash tools/ros_env.sh $(PY) tools/demo.py

test: kernels bytecode
	bash tools/ros_env.sh $(PY) -m pytest

bench: $(STAMP)
	bash tools/ros_env.sh bash bench/run_all.sh

soak: $(STAMP)
	bash tools/ros_env.sh $(PY) tools/soak.py --duration $(or $(SOAK_S),600) --out soak

bags: $(STAMP)
	bash tools/ros_env.sh $(PY) tools/make_bags.py

paper: $(STAMP)
	bash tools/ros_env.sh $(PY) tools/make_paper.py

clean:
	rm -rf $(VENV) build install log .pytest_cache

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests bench tools
