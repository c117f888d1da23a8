# bbi: two commands on a fresh machine, `make sweep` and `make test` (see README.md).
CARGO ?= cargo
SPEC ?= sweeps/default.toml
BBI_RELEASE = $(or $(CARGO_TARGET_DIR),target)/release/bbi

.PHONY: sweep test bench lint fmt clean build doc

SWEEP_NAME = $(shell sed -n 's/^name *= *"\(.*\)".*/\1/p' $(SPEC) | head -n 1)

## Build in release, run the main design study, then write its report (also when some
## points failed: exit code 3, they are listed in the report).
sweep: build
	$(BBI_RELEASE) sweep $(SPEC) --resume || [ $$? -eq 3 ]
	@echo "report:"
	@$(BBI_RELEASE) report results/$(SWEEP_NAME)

build:
	$(CARGO) build --release --bin bbi

## Every test of the workspace (unit, end to end, Python readers, Chromium, Slurm when
## present), in the release profile: the dependencies `make sweep` built are reused.
test:
	$(CARGO) test --release --workspace --no-fail-fast

## API documentation of every crate, warnings as errors.
doc:
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --release --workspace --no-deps

## Criterion benchmarks (physics kernels, Monte-Carlo stages, analytic sweep throughput).
bench:
	$(CARGO) bench --workspace

## Formatting check and clippy with warnings as errors.
lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --release --workspace --all-targets -- -D warnings

fmt:
	$(CARGO) fmt --all

clean:
	$(CARGO) clean
	rm -rf results reports/*/
