"""The tentacle scenarios through fmpy's simulate_fmu, with input signals
built from the target trajectory (python/tentacle_scenarios.py) and the
communication step given explicitly (fmpy's default would double it until
there are at most 1000 steps).

Recruitment patterns (issue: inverse controller): in elongation the
transverse exciters (vert_*, horz_*) are recruited, their time-averaged
mean at least 5× the longitudinal mean; in elongation plus bending toward
+z the superior longitudinals (long_s*) at least 3× the inferior ones
(long_i*). Tracking: RMS over time and tip points of |marker − target| at
most 5% of the 20 mm motion (1 mm).
"""

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_helpers import (STEP, STOP, activations, group_mean, inverse_run, marker_names, outputs, target_signals,
                         tip_rest, tracking_rms)

MOTION = 0.02  # m, 20% of the 0.1 m length
RMS_LIMIT = 0.05 * MOTION


def report(path, result, scenario, label=""):
    acts = activations(result)
    rms = tracking_rms(path, result, scenario)
    means = {n: float(np.mean(a)) for n, a in acts.items()}
    print(f"\n{scenario}{label}: tracking RMS {rms * 1e3:.3f} mm ({rms / MOTION * 100:.2f}% of 20 mm); "
          f"max tracking_error output {np.max(result['tracking_error']) * 1e3:.3f} mm; "
          f"QP status counts {dict(zip(*np.unique(result['qp_status'], return_counts=True)))}")
    print("  time-mean activations: " + ", ".join(f"{n} {m:.4f}" for n, m in sorted(means.items())[:40]))
    return acts, rms


@pytest.mark.parametrize("derivatives", [True, False], ids=["with_input_derivatives", "held_inputs"])
def test_elongation_recruits_transverse_muscles(tentacle_fmu, derivatives):
    result = inverse_run(tentacle_fmu, "elongation", derivatives)
    assert len(result) == round(STOP / STEP) + 1, "one row per communication step of 0.01 s"
    acts, rms = report(tentacle_fmu, result, "elongation", "" if derivatives else " (held inputs)")
    transverse = group_mean(acts, "vert_", "horz_")
    longitudinal = group_mean(acts, "long_")
    print(f"  transverse mean {transverse:.4f}, longitudinal mean {longitudinal:.4f}, "
          f"ratio {transverse / max(longitudinal, 1e-300):.1f}")
    assert all(np.all((a >= 0) & (a <= 1)) for a in acts.values())
    assert transverse >= 5 * longitudinal
    assert rms <= RMS_LIMIT


def test_elongation_and_bending_recruits_the_superior_side(tentacle_fmu):
    result = inverse_run(tentacle_fmu, "elongation_bend", True)
    acts, rms = report(tentacle_fmu, result, "elongation_bend")
    sup = group_mean(acts, "long_s")
    inf = group_mean(acts, "long_i")
    transverse = group_mean(acts, "vert_", "horz_")
    print(f"  long_s* mean {sup:.4f}, long_i* mean {inf:.4f}, ratio {sup / max(inf, 1e-300):.2f}; "
          f"transverse mean {transverse:.4f}")
    assert transverse > 1e-3, "transverse exciters not active"
    assert sup >= 3 * inf
    assert rms <= RMS_LIMIT


def test_elongation_per_fibre_shows_the_same_pattern(tentacle_fibres_fmu):
    result = inverse_run(tentacle_fibres_fmu, "elongation", True)
    acts, rms = report(tentacle_fibres_fmu, result, "elongation", " (per fibre)")
    assert len(acts) == 276
    transverse = group_mean(acts, "vert_", "horz_")
    longitudinal = group_mean(acts, "long_")
    print(f"  per-fibre transverse mean {transverse:.4f}, longitudinal mean {longitudinal:.4f}")
    assert transverse >= 5 * longitudinal
    assert rms <= RMS_LIMIT


@pytest.mark.parametrize("scenario", ["elongation", "elongation_bend"])
def test_forward_mode_with_recorded_activations_reproduces_the_motion(tentacle_fmu, scenario):
    inverse = inverse_run(tentacle_fmu, scenario, True)
    acts = activations(inverse)
    # the activation recorded at t_{k+1} was applied over [t_k, t_{k+1}]:
    # in forward mode the excitation set at t_k drives that step
    # (the targets are given too, though forward mode does not use them)
    times = inverse["time"][:-1]
    targets = target_signals(tentacle_fmu, scenario, times)
    sig = np.zeros(len(times), dtype=targets.dtype.descr + [(f"excitation.{n}", np.float64) for n in acts])
    for n in targets.dtype.names:
        sig[n] = targets[n]
    for n, a in acts.items():
        sig[f"excitation.{n}"] = a[1:]
    forward = simulate_fmu(
        str(tentacle_fmu),
        stop_time=STOP,
        step_size=STEP,
        output_interval=STEP,
        start_values={"mode": 1},
        input=sig,
        output=outputs(tentacle_fmu),
    )
    n = len(tip_rest(tentacle_fmu))
    diff = max(float(np.max(np.abs(forward[m] - inverse[m]))) for m in marker_names(n))
    print(f"\n{scenario}: forward replay of the recorded activations: max marker difference {diff:.3e} m")
    assert np.all(forward["qp_status"] == -1)
    assert diff <= 1e-6
