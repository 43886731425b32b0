#!/usr/bin/env bash
# The main job: sets up, builds the FMUs, and runs through fmpy the
# tentacle inverse simulations (elongation, elongation plus bending), the
# tongue's /r/ and the tongue on an OpenSim jaw (python/main_job.py),
# writing CSV results, geometry and PNG pictures into output/ (the README's
# "Main job" lists the files).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo run --release -p fmu-build
mkdir -p output
.venv/bin/python python/main_job.py --dist dist --out output
echo "main job: results in $(pwd)/output"
