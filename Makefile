# kanechain developer entry points.  `make test` is the README's test command
# and what .ci/run runs; `make demo` is the README's main job.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
VPIP    := $(VENV)/bin/pip

.PHONY: install install-run test demo check-derivation derive bench scenarios clean

# Every pip command, with pip's own byte-compilation off: on one core it was most
# of the dependency install (COMPILE_SITE does it on every core instead).  On the
# command line, because pip reads PIP_NO_COMPILE=1 the other way round: it set
# compilation on (PIP_NO_COMPILE=0 is what turns it off).  No version check
# either: it is a request to the index at the end of every pip command.
PIP     := $(VPIP) --disable-pip-version-check
INSTALL := $(PIP) install -q --no-compile

# A venv without pip (ensurepip unpacks and byte-compiles pip and setuptools:
# 3 s), then the newest pip from the index into it, by the machine's own pip
# (python3 -m pip, run by the venv's interpreter): 1.5 s; and its resolver takes
# half the CPU time of Python 3.11's bundled pip over the runtime dependencies.
# Where python3 has no pip (or one older than 22.3, without --python), the venv
# gets its bundled one.
$(VENV)/bin/activate:
	$(PY) -m venv --without-pip $(VENV)
	$(PY) -m pip --disable-pip-version-check --python $(VPY) install -q --no-compile pip \
		|| $(VPY) -m ensurepip

# An editable install: the package's Python files are imported from this
# working tree, so plain `pytest` tests what is checked out.  The compiled
# extensions are built in place (next to their sources, in generated/ and
# runtime/simulation/); rebuild only when their sources or the build
# settings changed.
COMPILED := pyproject.toml setup.py templates/build.py $(shell find runtime generated \
	-name '*.pyx' -o -name '*.pxd' -o -name '*.c' -o -name '*.h' 2>/dev/null)

# What a run needs and nothing else (pyproject.toml's dependencies), as a
# user installs it (a plain, not editable, install): make demo.
# What keeps a fresh clone's install short:
# - what `pip install .` does one after the other, building the package's
#   wheel (mostly the C compiler) and installing its dependencies (mostly
#   unpacking), runs side by side, and then the wheel is installed;
# - the wheel is built from pyproject.toml's build requirements installed into
#   build/env (--target: none of it in the runtime venv) at the same time as the
#   dependencies install, with --no-build-isolation: pip's own build environment
#   costs one more pip process and a get_requires hook before the compiler starts;
# - compileall compiles the installed dependencies on every core, all but the
#   packages' own test suites, which nothing imports, while the wheel still
#   builds; pip compiles the package's own modules when it installs the wheel.
SITE = $(VENV)/lib/python3.*/site-packages
# (pip, too, goes on past a module it cannot compile)
COMPILE_SITE = $(VPY) -m compileall -qq -j 0 -x '/tests?/' $(SITE) || true
# a list of pyproject.toml, each entry quoted for the shell: $(call PYPROJECT,TABLE,KEY)
PYPROJECT = $(shell $(PY) -c "import tomllib; print(' '.join(repr(d) for d in \
	tomllib.load(open('pyproject.toml', 'rb'))['$(1)']['$(2)']))")
WHEELS := build/wheel
BUILD_ENV := build/env
$(VENV)/.installed-run: $(VENV)/bin/activate $(COMPILED)
	rm -rf $(WHEELS) $(BUILD_ENV)
	{ $(INSTALL) --target $(BUILD_ENV) $(call PYPROJECT,build-system,requires) && \
	  PYTHONPATH=$(CURDIR)/$(BUILD_ENV) $(PIP) wheel -q --no-build-isolation --no-deps -w $(WHEELS) . ; } & wheel=$$!; \
	$(INSTALL) $(call PYPROJECT,project,dependencies) && { $(COMPILE_SITE); }; deps=$$?; \
	wait $$wheel && test $$deps = 0
	$(PIP) install -q --force-reinstall --no-deps $(WHEELS)/kanechain-*.whl
	$(PIP) check -q >/dev/null
	touch $@

# Everything the suite uses on top (the test extra: SciPy, SymPy, Jinja2,
# pytest, hypothesis, Basilisk, Pinocchio); it covers the runtime install.
$(VENV)/.installed: $(VENV)/bin/activate $(COMPILED)
	$(INSTALL) -e ".[test]"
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
	$(INSTALL) -e ".[bench]"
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
