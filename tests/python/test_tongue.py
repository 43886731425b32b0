"""The /r/ tongue-tip elevation through the packaged tongue FMUs (fmpy)."""

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from conftest import fmu_path
from fmpy_compat import input_derivatives_fix
from tongue_scenarios import sample

STEP = 0.01


def run_r(name, start_values=None):
    path = str(fmu_path(name))
    md = read_model_description(path)
    times = np.arange(0.0, 1.0 + STEP / 2, STEP)
    pos, _ = sample(times)
    cols = ["time"] + [f"target[{i}].{c}" for i in range(1, pos.shape[1] + 1) for c in "xyz"]
    sig = np.zeros(len(times), dtype=[(c, np.float64) for c in cols])
    sig["time"] = times
    for i in range(pos.shape[1]):
        for k, c in enumerate("xyz"):
            sig[f"target[{i + 1}].{c}"] = pos[:, i, k]
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    with input_derivatives_fix():
        return simulate_fmu(path, stop_time=1.0, step_size=STEP, output_interval=STEP, input=sig,
                            set_input_derivatives=True, output=outputs,
                            start_values=start_values or {})


@pytest.mark.parametrize("name", ["tongue", "tongue_bilateral"])
def test_r_recruits_the_superior_longitudinal(name):
    r = run_r(name)
    mean = {n.split(".", 1)[1]: float(np.mean(r[n])) for n in r.dtype.names if n.startswith("activation.")}
    group = lambda p: np.mean([v for k, v in mean.items() if k.startswith(p)])  # noqa: E731
    rms = float(np.sqrt(np.mean(r["tracking_error"] ** 2)))
    print(f"{name} /r/: RMS {rms * 1e3:.3f} mm, SL {group('SL'):.4f}, MH {group('MH'):.4f}, "
          f"TRANS {group('TRANS'):.4f}, GH {group('GH'):.5f}")
    assert max(mean, key=mean.get) == "SL"
    assert group("TRANS") >= 0.1 * group("SL") and group("MH") >= 0.1 * group("SL")
    assert rms <= 1e-3
    assert np.all(r["qp_status"][1:] == 0)  # row 0 is before the first step


def test_r_with_a_reused_step_matrix_tracks_like_the_default():
    """matrix_reuse = 4 (each step matrix serves four steps) through the
    FMU parameter: the same recruitment and tracking within 2% of the
    default's (a fresh matrix every step)."""
    fresh, reused = run_r("tongue"), run_r("tongue", {"matrix_reuse": 4})
    rms = lambda r: float(np.sqrt(np.mean(r["tracking_error"] ** 2)))  # noqa: E731
    acts = [n for n in fresh.dtype.names if n.startswith("activation.")]
    da = max(float(np.max(np.abs(fresh[n] - reused[n]))) for n in acts)
    print(f"/r/ matrix_reuse 4: RMS {rms(reused) * 1e3:.4f} mm against {rms(fresh) * 1e3:.4f} mm, "
          f"max activation difference {da:.4f}")
    assert rms(reused) <= 1.02 * rms(fresh)
    assert da <= 0.05
    assert da > 0, "matrix_reuse = 4 gave the default's very activations: the parameter did not take effect"
    mean = {n: float(np.mean(reused[n])) for n in acts}
    assert max(mean, key=mean.get).startswith("activation.SL")


def test_a_sudden_excitation_runs_in_forward_mode():
    """SL jumping from rest to 0.4 at h = 10 ms crushed a quadrature point
    in the first step and failed the second (fmi2Discard); the FMU now
    takes such a step again as shorter ones (src/compression.rs) and the
    run completes, with the tip raised."""
    path = str(fmu_path("tongue"))
    md = read_model_description(path)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    times = np.arange(0.0, 0.1 + STEP / 2, STEP)
    sig = np.zeros(len(times), dtype=[("time", np.float64), ("excitation.SL", np.float64)])
    sig["time"] = times
    sig["excitation.SL"] = 0.4
    r = simulate_fmu(path, stop_time=0.1, step_size=STEP, output_interval=STEP, input=sig,
                     start_values={"mode": 1}, output=outputs)
    assert r["time"][-1] == pytest.approx(0.1)
    rise = [float(r[n][-1] - r[n][0]) for n in outputs if n.startswith("marker[") and n.endswith(".z")]
    print(f"SL 0.4 from rest: the tip markers rose {min(rise) * 1e3:.1f} to {max(rise) * 1e3:.1f} mm in 0.1 s")
    assert min(rise) > 0.005
