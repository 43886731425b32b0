"""Shared setup of the fmpy test suite.

The suite tests the packaged FMUs in ``dist/`` (or ``$HYDROSTAT_DIST``);
build them first with ``cargo run --release -p fmu-build``. The list of
FMUs comes from ``fmu-build/fmus.json``, so a missing FMU fails the suite.
"""

import json
import os
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DIST = pathlib.Path(os.environ.get("HYDROSTAT_DIST", ROOT / "dist"))
sys.path.insert(0, str(ROOT / "python"))  # tentacle_scenarios
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))  # fmu_helpers

FMU_NAMES = [e["name"] for e in json.loads((ROOT / "fmu-build" / "fmus.json").read_text())["fmus"]]


def fmu_path(name):
    p = DIST / f"{name}.fmu"
    if not p.is_file():
        pytest.fail(f"{p} is missing: build the FMUs with `cargo run --release -p fmu-build`")
    return p


@pytest.fixture(scope="session")
def tentacle_fmu():
    return fmu_path("tentacle")


@pytest.fixture(scope="session")
def tentacle_fibres_fmu():
    return fmu_path("tentacle_fibres")
