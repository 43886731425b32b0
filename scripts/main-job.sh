#!/usr/bin/env bash
# The main job: sets up, builds the FMUs, and runs the tentacle inverse
# simulations (elongation, elongation plus bending) through fmpy, writing
# CSV results and PNG pictures into output/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo run --release -p fmu-build
mkdir -p output
.venv/bin/python python/main_job.py --dist dist --out output
echo "main job: results in $(pwd)/output"
