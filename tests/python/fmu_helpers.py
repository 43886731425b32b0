"""Helpers of the fmpy suite: input signals from the target trajectories,
cached inverse runs, and the figures the tests assert on."""

import contextlib
import functools

import numpy as np
from fmpy import read_model_description, simulate_fmu

from fmpy_compat import input_derivatives_fix
from tentacle_scenarios import trajectory

STEP = 0.01  # s: communication step, passed explicitly as output_interval
STOP = 1.0  # s


@functools.lru_cache(maxsize=None)
def model_description(path):
    return read_model_description(str(path))


def variables(path):
    return {v.name: v for v in model_description(path).modelVariables}


def tip_rest(path):
    """Rest positions of the target points (the start values of target[i].*)."""
    v = variables(path)
    n = sum(1 for name in v if name.startswith("target[")) // 3
    return np.array([[float(v[f"target[{i}].{c}"].start) for c in "xyz"] for i in range(1, n + 1)])


def target_names(n):
    return [f"target[{i}].{c}" for i in range(1, n + 1) for c in "xyz"]


def marker_names(n):
    return [f"marker[{i}].{c}" for i in range(1, n + 1) for c in "xyz"]


def target_signals(path, scenario, times=None):
    """A structured array (time + every target input) for fmpy's `input`."""
    rest = tip_rest(path)
    if times is None:
        times = np.arange(0.0, STOP + STEP / 2, STEP)
    pos, _ = trajectory(scenario, rest, times)
    return signals(times, pos)


def signals(times, positions):
    """fmpy input array: `positions[t, i, :]` on `target[i + 1].x|y|z`."""
    names = target_names(positions.shape[1])
    sig = np.zeros(len(times), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    sig["time"] = times
    flat = positions.reshape(len(times), -1)
    for k, n in enumerate(names):
        sig[n] = flat[:, k]
    return sig


def outputs(path):
    return [v.name for v in model_description(path).modelVariables if v.causality == "output"]


@functools.lru_cache(maxsize=None)
def inverse_run(path, scenario, derivatives=True):
    """The inverse simulation of a scenario over 1 s (cached per session),
    with input derivatives (fmpy passes each target input's backward
    difference over the last 10 ms, zero at t = 0), or with held inputs."""
    with input_derivatives_fix() if derivatives else contextlib.nullcontext():
        return simulate_fmu(
            str(path),
            stop_time=STOP,
            step_size=STEP,
            output_interval=STEP,
            input=target_signals(path, scenario),
            set_input_derivatives=derivatives,
            output=outputs(path),
        )


def tracking_rms(path, result, scenario):
    """RMS over time and target points of |marker − target| (m), against
    the true trajectory at the recorded times."""
    rest = tip_rest(path)
    pos, _ = trajectory(scenario, rest, result["time"])
    markers = np.stack([result[n] for n in marker_names(len(rest))], axis=1).reshape(pos.shape)
    return float(np.sqrt(np.mean(np.sum((markers - pos) ** 2, axis=2))))


def activations(result):
    """{exciter name: activation series} (names without the prefix)."""
    return {n.split(".", 1)[1]: result[n] for n in result.dtype.names if n.startswith("activation.")}


def group_mean(acts, *prefixes):
    """Time-averaged mean activation of the exciters whose names start with a prefix."""
    sel = [a for name, a in acts.items() if name.startswith(prefixes)]
    assert sel, f"no exciter starts with {prefixes}"
    return float(np.mean([np.mean(a) for a in sel]))
