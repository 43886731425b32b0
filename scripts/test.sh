#!/usr/bin/env bash
# Sets up and runs every test: the Rust unit and integration tests (which
# load the built cdylib as an FMI master would), then builds the FMUs and
# runs the fmpy test suite against the packaged .fmu files.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# benches and examples must build too; built with the test profile, like
# the tests, so the dependencies compile once for both (a dev-profile
# build first took 1 min 43 s of a fresh CI run, and none of it was reused)
cargo test --workspace --all-targets --no-run
cargo test --workspace                 # unit, integration and doc tests (the benchmark is not a test)
# every case of the benchmark must step: 3 steps each, not timed
cargo test --workspace --bench step -- --steps=3   # (--workspace: the same features as the build above, no rebuild)
cargo run --release -p fmu-build
# the OpenSim tests skip where opensim cannot be imported; here it must be
.venv/bin/python -c 'import opensim, fmpy'
# pytest exits 5 when it collected no test: that is a failure here too
.venv/bin/python -m pytest -q tests/python
