# kanechain developer entry points.  `make test` is the README's test command
# and what .ci/run runs; `make demo` is the README's main job.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
VPIP    := $(VENV)/bin/pip

.PHONY: install install-run test demo check-derivation derive bench scenarios clean

# The venv's own pip (Python 3.11's) installs all of this; no upgrade, which
# would cost a download on every fresh clone.
$(VENV)/bin/activate:
	PIP_NO_COMPILE=1 $(PY) -m venv $(VENV)

# An editable install: the package's Python files are imported from this
# working tree, so plain `pytest` tests what is checked out.  The compiled
# extensions are built in place (next to their sources, in generated/ and
# runtime/simulation/); rebuild only when their sources or the build
# settings changed.
COMPILED := pyproject.toml setup.py templates/build.py $(shell find runtime generated \
	-name '*.pyx' -o -name '*.pxd' -o -name '*.c' -o -name '*.h' 2>/dev/null)

# What a run needs and nothing else (pyproject.toml's dependencies), as a
# user installs it (a plain, not editable, install): make demo.
# Two things keep a fresh clone's install short:
# - pip byte-compiles every module it installs on one core (itself in the venv,
#   the throw-away build environment, every dependency); PIP_NO_COMPILE skips
#   that and compileall then compiles the installed modules on every core, all
#   but the packages' own test suites, which nothing imports;
# - what `pip install .` does one after the other, building the package's
#   wheel (mostly the C compiler) and installing its dependencies (mostly
#   unpacking), runs side by side, and then the wheel is installed.
SITE = $(VENV)/lib/python3.*/site-packages
# (pip, too, goes on past a module it cannot compile)
COMPILE_SITE = $(VPY) -m compileall -qq -j 0 -x '/tests?/' $(SITE) || true
# [project] dependencies, each quoted for the shell
RUN_DEPS = $(shell $(PY) -c "import tomllib; print(' '.join(repr(d) for d in \
	tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))")
WHEELS := build/wheel
$(VENV)/.installed-run: $(VENV)/bin/activate $(COMPILED)
	rm -rf $(WHEELS)
	PIP_NO_COMPILE=1 $(VPIP) wheel -q --no-deps -w $(WHEELS) . & wheel=$$!; \
	PIP_NO_COMPILE=1 $(VPIP) install -q $(RUN_DEPS); deps=$$?; \
	wait $$wheel && test $$deps = 0
	PIP_NO_COMPILE=1 $(VPIP) install -q --force-reinstall --no-deps $(WHEELS)/kanechain-*.whl
	$(VPIP) check -q >/dev/null
	$(COMPILE_SITE)
	touch $@

# Everything the suite uses on top (the test extra: SciPy, SymPy, Jinja2,
# pytest, hypothesis, Basilisk, Pinocchio); it covers the runtime install.
$(VENV)/.installed: $(VENV)/bin/activate $(COMPILED)
	PIP_NO_COMPILE=1 $(VPIP) install -q -e ".[test]"
	$(COMPILE_SITE)
	touch $@ $(VENV)/.installed-run

install-run: $(VENV)/.installed-run
install: $(VENV)/.installed

test: install
	$(VPY) -m pytest -q tests

# the paper's robotic-arm scenario end to end: run, summary, figures in out/demo
demo: install-run
	$(VPY) scenarios/paper.py arm --out out/demo

check-derivation: install
	$(VPY) -m kanechain.derivation.check

# The generator runs from the editable install (order-only: a template change
# that breaks the build must not stop the next derive from fixing it).
derive: | $(VENV)/.installed
	$(VPY) -m kanechain.templates.render generated

# the bench extra (Pinocchio, Basilisk, Eigen headers) on top of the test install
$(VENV)/.bench-installed: $(VENV)/.installed
	PIP_NO_COMPILE=1 $(VPIP) install -q -e ".[bench]"
	$(COMPILE_SITE)
	touch $@

bench: $(VENV)/.bench-installed
	$(VPY) -m benchmarks.bench_kernels
	$(VPY) -m benchmarks.bench_jacobian
	$(VPY) -m benchmarks.basilisk_step
	$(VPY) -m benchmarks.actuator_step
	$(VPY) -m benchmarks.interface_cost
	$(VPY) -m benchmarks.bench_mc
	$(VPY) -m benchmarks.implicit_step
	$(VPY) -m benchmarks.report

# both paper scenarios (Sec. VI): runs, summaries, figures in out/scenarios
scenarios: install
	$(VPY) scenarios/paper.py all --out out/scenarios

clean:
	rm -rf build *.egg-info
	find runtime generated -name '*.so' -delete
