#!/usr/bin/env bash
# Installs what the project needs on a fresh Debian machine with a Rust
# toolchain and Python 3: Debian packages (only when missing), a Python
# virtual environment in .venv with the pinned versions of
# python/requirements.txt (fmpy, numpy, matplotlib, pytest, opensim), and
# the Rust crates (cargo fetch). Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
    echo "setup: installing python3-venv with apt-get"
    apt-get update -qq && apt-get install -y -qq python3-venv
fi
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet pip==26.3.1   # pinned, like python/requirements.txt
.venv/bin/python -m pip install --quiet -r python/requirements.txt
cargo fetch --quiet
