# kanechain developer entry points.  `make test` is the README's test command
# and what .ci/run runs; `make demo` is the README's main job.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
VPIP    := $(VENV)/bin/pip

.PHONY: install test demo check-derivation derive bench scenarios clean

$(VENV)/bin/activate:
	$(PY) -m venv $(VENV)
	$(VPIP) install -q --upgrade pip

install: $(VENV)/bin/activate
	$(VPIP) install -q ".[test]"

test: install
	$(VPY) -m pytest -q tests

demo: install
	$(VPY) -m kanechain.derivation.check

check-derivation: install
	$(VPY) -m kanechain.derivation.check

derive: $(VENV)/bin/activate
	$(VPIP) install -q jinja2 numpy sympy
	$(VPY) -m templates.render generated

clean:
	rm -rf build *.egg-info
