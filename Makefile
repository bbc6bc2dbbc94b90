# `make run` and `make test` install what is missing (Debian packages, then a .venv with
# the locked dependencies and the test extras), then serve or test.  CI runs `make test`.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.shadeplay-installed

.PHONY: run test setup test-setup system-deps test-system-deps bench schema mutants clean

system-deps:
	@sh scripts/install-system-deps.sh

test-system-deps:
	@sh scripts/install-system-deps.sh --test

# The dependencies exactly as locked (requirements/test.txt: every package pinned, with its
# hashes; scripts/lock.sh refreshes it), then the checkout itself on the venv's path: the
# project runs from source, as in the image, and is not built or installed.
LOCK   := requirements/test.txt

$(STAMP): $(LOCK)
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --require-hashes --no-deps -r $(LOCK)
	$(BIN)/python -c "import pathlib, site; pathlib.Path(site.getsitepackages()[0], 'shadeplay-source.pth').write_text(str(pathlib.Path.cwd()) + chr(10))"
	@touch $(STAMP)

setup: system-deps $(STAMP)

test-setup: test-system-deps $(STAMP)

run: setup
	$(BIN)/python -m server $(ARGS)

# Two processes (pytest-xdist) in random order (pytest-randomly, which prints its seed:
# rerun one order with PYTEST_ARGS="--randomly-seed=N"): no test
# may lean on another's order or process.  Then the tests marked serial, alone: they
# assert the service's own latency while it is attacked (/livez under 1 s, p99 under
# 50 ms), which a second test process on the same cores would distort.  Each run fails
# on a failed test and on collecting none (pytest's 5), except that PYTEST_ARGS may
# select no serial test.  --dist loadgroup: tests marked with one xdist_group run on one
# process (tests/robustness/test_image.py's, so its image is built once); the rest are
# spread as before.
test: test-setup
	$(BIN)/python -m pytest -n 2 --dist loadgroup -m "not serial" $(PYTEST_ARGS)
	$(BIN)/python -m pytest -m serial $(PYTEST_ARGS) || { rc=$$?; [ $$rc -eq 5 ] && [ -n "$(PYTEST_ARGS)" ] || exit $$rc; }

# Break the code on purpose (scripts/mutations.toml) and show which test catches each
# break; slow, so not part of `make test` (docs/accuracy.md has its table).
mutants: test-setup
	$(BIN)/python scripts/mutants.py $(ARGS)

schema: setup
	@$(BIN)/python -m server schema

bench: setup
	$(BIN)/python -m pip install --quiet --require-hashes --no-deps -r requirements/bench.txt
	$(BIN)/python -m bench.run $(ARGS)

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
