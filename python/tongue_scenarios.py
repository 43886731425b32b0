"""The /r/ tongue-tip trajectory, the Python twin of `src/model/tongue/trajectory.rs`.

``upbend_final.txt`` gives the 14 tip targets at knots t = 0, 0.5, 1 s; the
positions between knots follow a cubic Hermite curve with Catmull-Rom
tangents (one-sided differences at the end knots, as the published
toolkit's ``Cubic`` probes): the tip starts moving at once, peaks at 0.5 s
and comes back. Up to the first knot and from the last the targets hold:
at t = 0 itself the sampled velocity is the hold's zero (not the curve's
start tangent), so a controller step from t = 0 chases p_0 and the
motion's speed enters from the next step on (as in `trajectory.rs`).
"""

import pathlib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
SOURCE = ROOT / "models" / "tongue" / "source" / "upbend_final.txt"


def knots(path=SOURCE):
    """(times (K,), positions (K, P, 3)) of the probe file."""
    lines = [l.split() for l in pathlib.Path(path).read_text(encoding="latin-1").splitlines() if l.strip()]
    start, _, scale = (float(v) for v in lines[0])
    rows = np.array([[float(v) for v in l] for l in lines[2:]])
    return start + rows[:, 0], scale * rows[:, 1:].reshape(len(rows), -1, 3)


def _tangents(t, p):
    m = np.empty_like(p)
    m[1:-1] = (p[2:] - p[:-2]) / (t[2:] - t[:-2])[:, None, None]
    m[0] = (p[1] - p[0]) / (t[1] - t[0])
    m[-1] = (p[-1] - p[-2]) / (t[-1] - t[-2])
    return m


def sample(times, path=SOURCE):
    """Positions and velocities (len(times) × P × 3) of the tip targets."""
    t, p = knots(path)
    m = _tangents(t, p)
    times = np.asarray(times, dtype=float)
    pos = np.empty((len(times),) + p.shape[1:])
    vel = np.zeros_like(pos)
    for n, tt in enumerate(times):
        if tt <= t[0] or tt >= t[-1]:
            pos[n] = p[0] if tt <= t[0] else p[-1]
            continue
        k = np.searchsorted(t, tt, side="right") - 1
        h = t[k + 1] - t[k]
        s = (tt - t[k]) / h
        pos[n] = (2 * s**3 - 3 * s**2 + 1) * p[k] + (s**3 - 2 * s**2 + s) * h * m[k] + (-2 * s**3 + 3 * s**2) * p[k + 1] + (s**3 - s**2) * h * m[k + 1]
        vel[n] = (6 * s**2 - 6 * s) * (p[k] - p[k + 1]) / h + (3 * s**2 - 4 * s + 1) * m[k] + (3 * s**2 - 2 * s) * m[k + 1]
    return pos, vel
