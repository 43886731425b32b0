"""The FMI-only co-simulation of issue #7: dist/jaw.fmu (a rigid mandible on
the models/jaw/jaw.json hinge) and dist/jaw_tongue.ssp (jaw.fmu + tongue.fmu
in an SSP system) run by fmpy's ``simulate_ssp`` (fixed-step Jacobi),
checked against the OpenSim co-simulation of python/cosim_opensim.py on the
passive jaw opening (the tongue in forward mode with zero excitations).

Tolerances on the jaw angle q (rad), each with what it covers:
- jaw alone (``drive_on``, no load) against OpenSim's jaw alone: 1e-4
  (OpenSim's integrator follows q_ref to ~3e-5, RK4 with h = 1 ms exactly);
- jaw.fmu + tongue.fmu in a Gauss-Seidel loop sending the jaw's poses, the
  scheme of cosim_opensim.py, against the OpenSim coupling at H = 10 ms
  over the whole opening (1 s): 5e-4, measured 1.8e-5 (the same coupling
  with the jaw replaced: only the jaw models differ);
- the SSP (Jacobi, no input derivatives: the jaw sees the tongue's moment one
  step later) against the OpenSim coupling: at H = 5 ms over the whole
  opening (1 s) 1.75e-3 (0.1°); at H = 10 ms to 0.6 s 1.05e-2 (0.6°): at
  10 ms the explicit Jacobi coupling of the stiff tongue and the light jaw is
  unstable, an oscillation grows from ~0.45 s and the tongue's step fails at
  ~0.68 s, so 10 ms is checked only up to 0.6 s;
- the tongue matters: q without the tongue differs from the SSP run by more
  than 0.1 rad and than 10x the tolerance.
"""

import pathlib
import shutil
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, extract, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd
from fmpy.validation import validate_fmu

from conftest import DIST, ROOT, fmu_path

sys.path.insert(0, str(ROOT / "python"))

SSP = DIST / "jaw_tongue.ssp"


def ssp_path():
    if not SSP.is_file():
        pytest.fail(f"{SSP} is missing: build it with `cargo run --release -p fmu-build`")
    return SSP


def test_jaw_fmu_validates_and_declares_its_capabilities():
    path = fmu_path("jaw")
    problems = validate_fmu(str(path))
    assert problems == [], "\n".join(problems)
    md = read_model_description(str(path))
    cs = md.coSimulation
    assert cs.modelIdentifier == "jaw"
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canNotUseMemoryManagementFunctions
    assert not cs.canInterpolateInputs
    v = {x.name: x for x in md.modelVariables}
    for c in "xyz":
        assert v[f"jaw.force.{c}"].causality == "input" and v[f"jaw.moment.{c}"].causality == "input"
        assert v[f"jaw.position.{c}"].causality == "output" and v[f"jaw.rotation.{c}"].causality == "output"
    # the drive defaults are those of jaw.json
    import json
    drive = json.loads((ROOT / "models/jaw/jaw.json").read_text())["drive"]
    for k in ("amplitude", "start", "duration", "kp", "kd"):
        assert float(v[f"drive.{k}"].start) == drive[k]


def test_ssp_structure():
    path = ssp_path()
    with zipfile.ZipFile(path) as z:
        assert {"SystemStructure.ssd", "resources/jaw.fmu", "resources/tongue.fmu"} <= set(z.namelist())
    ssd = read_ssd(str(path))  # validates against the SSP 1.0 schema
    comps = {c.name: c for c in ssd.system.elements}
    assert set(comps) == {"jaw", "tongue"}
    conns = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    expected = {("jaw", f"jaw.rotation.{c}", "tongue", f"jaw.rotation.{c}") for c in "xyz"}
    expected |= {("tongue", f"jaw.{q}.{c}", "jaw", f"jaw.{q}.{c}") for q in ("force", "moment") for c in "xyz"}
    assert conns == expected
    params = {p.name: p.value for p in ssd.system.parameterBindings[0].parameterValues[0].parameters}
    tongue_md = read_model_description(str(fmu_path("tongue")))
    mode = next(x for x in tongue_md.modelVariables if x.name == "mode")
    assert "1 = forward" in mode.description
    assert params == {"tongue.mode": "1"}
    # the unconnected jaw.position of the tongue starts at the jaw's (constant) hinge point
    jaw_md = read_model_description(str(fmu_path("jaw")))
    jaw_pos = {x.name: x for x in jaw_md.modelVariables if x.name.startswith("jaw.position.")}
    import json
    hinge = json.loads((ROOT / "models/jaw/jaw.json").read_text())["hinge"]["point"]
    for c, h in zip("xyz", hinge):
        t = next(x for x in tongue_md.modelVariables if x.name == f"jaw.position.{c}")
        assert abs(float(t.start) - h) < 1e-12
        assert f"the hinge point" in jaw_pos[f"jaw.position.{c}"].description


def run_ssp(step, stop):
    """q (rad) at t = 0, step, 2 step, … from the SSP (row k of simulate_ssp
    holds the connector values after the step from its time)."""
    ssd = read_ssd(str(ssp_path()))
    params = ssd.system.parameterBindings[0].parameterValues[0]
    r = simulate_ssp(str(ssp_path()), stop_time=stop, step_size=step, parameter_set=params)
    t = np.concatenate([[0.0], r["time"] + step])
    q = np.concatenate([[0.0], -r["jaw.jaw.rotation.y"]])  # rotation = q * (0, -1, 0)
    return t, q, r


@pytest.fixture(scope="module")
def cosim():
    pytest.importorskip("opensim", reason="opensim 4.6 is not installed (pip install opensim==4.6)")
    import cosim_opensim

    if not cosim_opensim.has_ports(fmu_path("tongue")):
        pytest.fail("dist/tongue.fmu has no jaw coupling ports")
    return cosim_opensim


def test_jaw_fmu_alone_matches_the_opensim_jaw(cosim):
    ref = cosim.run("alone", 0.01)
    r = simulate_fmu(str(fmu_path("jaw")), stop_time=1.0, output_interval=0.01, output=["jaw.angle", "jaw.angle_ref"])
    q = np.interp(ref["time"], r["time"], r["jaw.angle"])
    err = np.max(np.abs(q - ref["q"]))
    print(f"\njaw alone: max |q_fmu - q_opensim| = {err:.3g} rad, max |q_fmu - q_ref| = "
          f"{np.max(np.abs(r['jaw.angle'] - r['jaw.angle_ref'])):.3g} rad")
    assert err < 1e-4
    assert abs(r["jaw.angle"][-1] - 0.20944) < 1e-4


class JawSlave:
    def __init__(self):
        path = str(fmu_path("jaw"))
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = extract(path)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier="jaw", instanceName="jaw")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def test_jaw_fmu_in_the_opensim_master_loop_matches_opensim(cosim):
    """jaw.fmu in place of the OpenSim jaw, the same Gauss-Seidel scheme as
    cosim_opensim.run (poses only): only the jaw models differ."""
    H, T = 0.01, 1.0
    ref = cosim.run("passive", H, t_end=T)
    jaw, tongue = JawSlave(), cosim.TongueFMU()
    q = [0.0]
    try:
        for k in range(int(round(T / H))):
            p = jaw.get([f"jaw.position.{c}" for c in "xyz"])
            rv = jaw.get([f"jaw.rotation.{c}" for c in "xyz"])
            tongue.set_jaw(p, rv)
            tongue.step(k * H, H)
            f, m = tongue.reaction()
            jaw.fmu.setReal([jaw.vr[f"jaw.{n}.{c}"] for n in ("force", "moment") for c in "xyz"], [*f, *m])
            jaw.fmu.doStep(k * H, H)
            q.append(jaw.get(["jaw.angle"])[0])
    finally:
        tongue.close()
        jaw.close()
    err = np.max(np.abs(np.array(q) - ref["q"]))
    print(f"\nGauss-Seidel loop, H = 10 ms: max |q(jaw.fmu) - q(OpenSim)| = {err:.3g} rad")
    assert err < 5e-4


@pytest.mark.parametrize("step,stop,tol", [(0.005, 1.0, 1.75e-3), (0.01, 0.6, 1.05e-2)])
def test_ssp_passive_opening_matches_the_opensim_coupling(cosim, step, stop, tol):
    ref = cosim.run("passive", step, t_end=stop)
    alone = cosim.run("alone", step, t_end=stop)
    t, q, r = run_ssp(step, stop)
    n = min(len(q), len(ref["q"]))
    assert n == len(ref["q"]) and np.allclose(t[:n], ref["time"][:n])
    err = np.max(np.abs(q[:n] - ref["q"][:n]))
    effect = np.max(np.abs(q[:n] - alone["q"][:n]))
    print(f"\nSSP H = {step * 1e3:g} ms to {stop} s: max |q_ssp - q_opensim| = {err:.3g} rad "
          f"({np.degrees(err):.3g} deg); max |q_ssp - q_alone| = {effect:.3g} rad ({np.degrees(effect):.3g} deg); "
          f"q(end) ssp {q[n - 1]:.5f}, opensim {ref['q'][n - 1]:.5f}, alone {alone['q'][n - 1]:.5f} rad")
    assert np.all(np.isfinite(q))
    assert err < tol
    assert effect > 0.1 and effect > 10 * tol
    # the tongue's moment about the hinge axis closes the jaw (a = (0, -1, 0))
    assert np.min(-r["jaw.jaw.moment.y"]) < -0.1
