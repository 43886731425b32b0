"""A custom FMU (own target points and exciters) built by `fmu-build custom`
from `fmu-build/custom-example.json`, validated and driven through fmpy."""

import json
import pathlib
import shutil
import subprocess

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import ROOT
from fmu_helpers import signals

CONFIG = ROOT / "fmu-build" / "custom-example.json"
STEP = 0.01  # s
STOP = 0.2  # s


def fmu_build_custom(config, out):
    """`cargo run --release -p fmu-build -- custom CONFIG --out OUT` from the repository root."""
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.fail("cargo is not on PATH")
    return subprocess.run([cargo, "run", "--release", "-q", "-p", "fmu-build", "--", "custom", str(config),
                           "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=1800)


@pytest.fixture(scope="module")
def config():
    return json.loads(CONFIG.read_text())


@pytest.fixture(scope="module")
def custom_fmu(tmp_path_factory, config):
    out = tmp_path_factory.mktemp("custom fmu")
    r = fmu_build_custom(CONFIG, out)
    assert r.returncode == 0, r.stdout + r.stderr
    path = out / f"{config['name']}.fmu"
    assert path.is_file(), r.stdout + r.stderr
    return path


def rest_targets(md):
    """The start values (rest positions) of the target inputs, per point."""
    v = {x.name: x for x in md.modelVariables}
    n = sum(1 for name in v if name.startswith("target[")) // 3
    return np.array([[float(v[f"target[{i}].{c}"].start) for c in "xyz"] for i in range(1, n + 1)])


def run(path, positions_of):
    md = read_model_description(str(path))
    times = np.arange(0.0, STOP + STEP / 2, STEP)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    return simulate_fmu(str(path), stop_time=STOP, step_size=STEP, output_interval=STEP,
                        input=signals(times, positions_of(times, rest_targets(md))), output=outputs)


def test_custom_fmu_validates(custom_fmu, config):
    problems = validate_fmu(str(custom_fmu))
    assert problems == [], "\n".join(problems)
    md = read_model_description(str(custom_fmu))
    assert md.coSimulation.modelIdentifier == config["name"]
    names = {v.name for v in md.modelVariables}
    n = len(config["targets"])
    assert f"target[{n}].z" in names and f"marker[{n}].z" in names
    assert f"target[{n + 1}].x" not in names
    acts = [v.name.split(".", 1)[1] for v in md.modelVariables if v.name.startswith("activation.")]
    assert acts == [e["name"] for e in config["exciters"]]


def test_embedded_targets_start_at_their_configured_positions(custom_fmu, config):
    rest = rest_targets(read_model_description(str(custom_fmu)))
    for i, t in enumerate(config["targets"]):
        if "position" in t:
            np.testing.assert_allclose(rest[i], t["position"], rtol=0, atol=1e-12)
    node = json.loads((ROOT / "models/tongue/tongue.json").read_text())["nodes"][config["targets"][0]["node"]]
    np.testing.assert_allclose(rest[0], node, rtol=0, atol=1e-12)


def test_targets_held_at_rest(custom_fmu):
    r = run(custom_fmu, lambda times, rest: np.broadcast_to(rest, (len(times),) + rest.shape))
    for name in r.dtype.names:
        assert np.all(np.isfinite(r[name])), name
    assert np.all(r["qp_status"][1:] == 0)  # row 0 is before the first step
    err = float(np.max(r["tracking_error"]))
    acts = max(float(np.max(r[n])) for n in r.dtype.names if n.startswith("activation."))
    print(f"held at rest: max tracking error {err * 1e3:.2e} mm, max activation {acts:.2e}")
    assert err <= 1e-5  # m
    assert acts <= 1e-3


def test_a_small_lift_is_tracked(custom_fmu):
    """All sensors 1 mm up along a cubic over the run: the custom exciters follow it."""
    lift = 1e-3  # m

    def positions(times, rest):
        s = times / STOP
        z = lift * (3 * s**2 - 2 * s**3)
        p = np.broadcast_to(rest, (len(times),) + rest.shape).copy()
        p[:, :, 2] += z[:, None]
        return p

    r = run(custom_fmu, positions)
    assert np.all(r["qp_status"][1:] == 0)
    rms = float(np.sqrt(np.mean(r["tracking_error"] ** 2)))
    acts = {n.split(".", 1)[1]: float(np.mean(r[n])) for n in r.dtype.names if n.startswith("activation.")}
    print(f"1 mm lift: RMS tracking error {rms * 1e3:.3f} mm, mean activations "
          + ", ".join(f"{k} {v:.3f}" for k, v in acts.items()))
    assert rms <= 0.25 * lift
    assert max(acts.values()) > 1e-3


def test_a_point_outside_the_mesh_is_refused(tmp_path):
    config = json.loads(CONFIG.read_text())
    config["name"] = "tongue_outside"
    config["model"] = str((ROOT / "models/tongue/tongue.json").resolve())
    config["targets"].append({"position": [0.3, 0.0, 0.1]})
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(config))
    r = fmu_build_custom(bad, tmp_path / "out")
    assert r.returncode != 0
    k = len(config["targets"]) - 1
    assert f"targets[{k}]" in r.stderr and "outside the mesh" in r.stderr and "nearest node" in r.stderr, r.stderr
    assert not (tmp_path / "out" / "tongue_outside.fmu").exists()
