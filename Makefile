# Convenience targets; the scripts do the work (and install what is missing).
.PHONY: run test test-quick build bench clean test-sanitize fuzz

run:
	bash scripts/run.sh

test:
	bash scripts/test.sh

# the release suite only (no sanitizer suite, no fuzzing), on every core like `make test`
test-quick:
	bash scripts/test.sh --quick

build:
	bash scripts/setup.sh
	.venv/bin/python build.py

# measurements, not tests: tools/bench.py (valgrind for instruction counts, dask for the sweep)
bench:
	bash scripts/setup.sh
	.venv/bin/python build.py bench

clean:
	rm -rf build dist out

test-sanitize:
	bash scripts/test-sanitize.sh

fuzz:
	bash scripts/setup.sh
	.venv/bin/python build.py fuzz --seconds 60
