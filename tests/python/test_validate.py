"""fmpy's validation of every packaged FMU (modelDescription.xml against the
schema and the FMI rules)."""

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import FMU_NAMES, fmu_path


@pytest.mark.parametrize("name", FMU_NAMES)
def test_validate_fmu_finds_no_problems(name):
    problems = validate_fmu(str(fmu_path(name)))
    assert problems == [], "\n".join(problems)


@pytest.mark.parametrize("name", FMU_NAMES)
def test_capability_flags(name):
    md = read_model_description(str(fmu_path(name)))
    cs = md.coSimulation
    assert cs.modelIdentifier == name
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate
    assert cs.canSerializeFMUstate
    assert cs.canNotUseMemoryManagementFunctions
    assert cs.canInterpolateInputs
    assert cs.maxOutputDerivativeOrder == 0
    assert not cs.needsExecutionTool
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 1.0, 0.01)
    names = {v.name for v in md.modelVariables}
    n_points = {"tentacle": 16, "tentacle_fibres": 16}.get(name, 14)  # tongue FMUs track tip14
    for required in ["mode", "h", "w_motion", "w_l2", "w_damping", "chase_time", "hard_incompressibility",
                     "qp_backend", "tracking_error", "qp_status", "target[1].x", f"marker[{n_points}].z"]:
        assert required in names, required
    assert f"marker[{n_points + 1}].x" not in names
    cats = {c.name for c in md.logCategories}
    assert {"logEvents", "logStep", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"} <= cats
    assert {u.name for u in md.unitDefinitions} >= {"m", "s"}
