# Convenience targets; the scripts do the work (and install what is missing).
.PHONY: run test build clean

run:
	bash scripts/run.sh

test:
	bash scripts/test.sh

build:
	bash scripts/setup.sh
	.venv/bin/python build.py

clean:
	rm -rf build dist out
