"""Tentacle target trajectories, the Python twin of `src/scenario.rs`.

Each of the 16 tip nodes moves straight from its rest position to its end
pose along the cubic s(τ) = 3τ² − 2τ³ over 1 s. End poses:

- ``elongation``: the tip face moves −x by 20% of the 0.1 m length;
- ``elongation_bend``: centre line stretched by 20% and bent toward +z into a
  constant-curvature arc of 0.4 rad (the tip face turns with the arc);
- ``lateral_bend``: the unstretched centre line bent toward +y by 0.4 rad.
"""

import numpy as np

LENGTH = 0.1  # m, base at x = +0.05, tip at x = -0.05
BEND = 0.4  # rad
SCENARIOS = {"elongation": (1.2, None), "elongation_bend": (1.2, "z"), "lateral_bend": (1.0, "y")}


def end_pose(name, rest_tip):
    """End positions (n × 3, m) of the tip nodes for a named scenario."""
    stretch, axis = SCENARIOS[name]
    rest_tip = np.asarray(rest_tip, dtype=float)
    length = LENGTH * stretch
    base_x = LENGTH / 2
    c = rest_tip.mean(axis=0)
    out = rest_tip.copy()
    if axis is None:
        out[:, 0] = base_x - length
        return out
    r = length / BEND
    s, co = np.sin(BEND), np.cos(BEND)
    along, lift = base_x - r * s, r * (1 - co)
    dy, dz = rest_tip[:, 1] - c[1], rest_tip[:, 2] - c[2]
    if axis == "z":
        out[:, 0] = along + dz * s
        out[:, 2] = c[2] + lift + dz * co
    else:
        out[:, 0] = along + dy * s
        out[:, 1] = c[1] + lift + dy * co
    return out


def trajectory(name, rest_tip, times, duration=1.0):
    """Positions and velocities (len(times) × n × 3) of the tip targets."""
    rest_tip = np.asarray(rest_tip, dtype=float)
    d = end_pose(name, rest_tip) - rest_tip
    tau = np.clip(np.asarray(times, dtype=float) / duration, 0.0, 1.0)
    s = tau * tau * (3 - 2 * tau)
    ds = np.where((times >= 0) & (times <= duration), 6 * tau * (1 - tau) / duration, 0.0)
    pos = rest_tip[None, :, :] + s[:, None, None] * d[None, :, :]
    vel = ds[:, None, None] * d[None, :, :]
    return pos, vel
