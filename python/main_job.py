"""The main job: tentacle inverse simulations through fmpy, with pictures.

For each tentacle scenario (elongation, then elongation plus bending) it
drives ``dist/tentacle.fmu`` with the tip target trajectory (inputs
``target[i].x|y|z`` sampled every 10 ms, with input derivatives: fmpy
passes each input's backward difference, zero at t = 0), records every
output, and
writes into the output folder (then the same for the tongue's /r/
tongue-tip elevation through ``dist/tongue.fmu``, files ``tongue_r*``):

- ``<scenario>.csv``: time, activations, targets, markers, tracking error, QP status;
- ``<scenario>_activations.png``: activation of every exciter over time;
- ``<scenario>_tip.png``: tip centroid path against its target;
- ``<scenario>_deformed.png``: the deformed tentacle at t = 0.5 s and 1 s
  (from the side, and obliquely at 1 s) with fibres coloured by activation
  (grey 0 → violet → red → yellow 1, on a square-root scale), from an exact
  forward replay of the recorded activations (``examples/replay.rs``).

Then the tongue on an OpenSim mandible (``python/cosim_opensim.py``, a
Gauss–Seidel co-simulation at H = 5 ms, and at 2.5 and 10 ms for the
convergence table): ``jaw_cosim.png`` (jaw angle with and without the
tongue, the tongue's reaction, the tongue on the opened jaw),
``jaw_cosim_<run>_H<ms>.csv``, ``jaw_cosim_convergence.md`` and
``jaw_cosim_{passive,r_jaw}_deformed.png`` (the deformed tongue at the end
of the opening, replayed with the recorded jaw poses and activations).
"""

import argparse
import functools
import json
import pathlib
import subprocess

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from matplotlib.colors import LinearSegmentedColormap, PowerNorm  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection  # noqa: E402

import cosim_opensim  # noqa: E402
from fmpy_compat import input_derivatives_fix  # noqa: E402
from tentacle_scenarios import trajectory  # noqa: E402
from tongue_scenarios import sample as tongue_sample  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
STEP = 0.01  # s, communication step = the model's internal step
# Fibre colours: dim grey (idle) → violet → red → orange → yellow (full),
# on a square-root scale (violet at 0.06, red at 0.25, orange at 0.56).
# The activations of these runs stay mostly below 0.3 (the tongue's SL
# peaks at 0.26, its MH and TRANS at 0.15, the tentacle's superior
# longitudinal fibres at 0.17), which a linear white → red scale drew as
# one pale pink, with the idle fibres (white) the brightest lines on the
# dark panes; the colour bar carries the same scale, so its ticks read
# true activations.
ACTIVATION_CMAP = LinearSegmentedColormap.from_list(
    "idle_to_full", ["#5a5a5a", "#9b30ff", "#ff2000", "#ff9a00", "#ffff70"]
)
ACTIVATION_NORM = PowerNorm(gamma=0.5, vmin=0.0, vmax=1.0)


def tip_rest_positions(md):
    """Start values of the target inputs: the rest positions of the tip points."""
    start = {v.name: float(v.start) for v in md.modelVariables if v.name.startswith("target[")}
    n = len(start) // 3
    return np.array([[start[f"target[{i}].{c}"] for c in "xyz"] for i in range(1, n + 1)])


def target_signals(md, times, pos):
    """fmpy's input table: the targets along `pos` (time × point × xyz), and
    every other input (excitations, frame poses) held at its start value, so
    that fmpy has a column for each input and does not warn about it."""
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    signals = np.zeros(len(times), dtype=[("time", np.float64)] + [(v.name, np.float64) for v in inputs])
    signals["time"] = times
    for v in inputs:
        signals[v.name] = float(v.start)
    for i in range(pos.shape[1]):
        for k, c in enumerate("xyz"):
            signals[f"target[{i + 1}].{c}"] = pos[:, i, k]
    return signals


def simulate(fmu, md, signals):
    """fmpy's simulation of `fmu` along `signals` over 1 s, every output."""
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    with input_derivatives_fix():
        return simulate_fmu(
            fmu,
            stop_time=1.0,
            step_size=STEP,
            output_interval=STEP,
            input=signals,
            set_input_derivatives=True,
            output=outputs,
        )


def run_scenario(fmu, md, name):
    times = np.arange(0.0, 1.0 + STEP / 2, STEP)
    pos, _ = trajectory(name, tip_rest_positions(md), times)
    signals = target_signals(md, times, pos)
    return simulate(fmu, md, signals), signals


def write_csv(path, result, signals):
    cols = list(result.dtype.names) + [n for n in signals.dtype.names if n != "time"]
    data = np.column_stack([result[n] for n in result.dtype.names] + [np.interp(result["time"], signals["time"], signals[n]) for n in cols[len(result.dtype.names):]])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="")


def plot_activations(path, result, title):
    act = [n for n in result.dtype.names if n.startswith("activation.")]
    fig, ax = plt.subplots(figsize=(9, 5))
    styles = {"long": "-", "vert": "--", "horz": ":"}
    for n in act:
        short = n.split(".", 1)[1]
        ax.plot(result["time"], result[n], styles.get(short[:4], "-"), label=short)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("activation")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{title}: activation per exciter")
    ax.legend(ncol=4, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_tip(path, result, signals, title):
    n = sum(1 for c in result.dtype.names if c.startswith("marker[") and c.endswith(".x"))
    mk = np.stack([np.mean([result[f"marker[{i}].{c}"] for i in range(1, n + 1)], axis=0) for c in "xyz"], axis=1)
    tg = np.stack([np.mean([signals[f"target[{i}].{c}"] for i in range(1, n + 1)], axis=0) for c in "xyz"], axis=1)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for ax, (a, b) in zip(axes, [(0, 2), (0, 1)]):
        ax.plot(tg[:, a] * 1e3, tg[:, b] * 1e3, "k--", label="target")
        ax.plot(mk[:, a] * 1e3, mk[:, b] * 1e3, "r-", label="tip (FMU)")
        ax.set_xlabel("xyz"[a] + " (mm)")
        ax.set_ylabel("xyz"[b] + " (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend()
    rms = np.sqrt(np.mean(result["tracking_error"] ** 2)) * 1e3
    fig.suptitle(f"{title}: tip centroid path, RMS tracking error {rms:.3f} mm")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]


def draw_geometry(ax, geometry, frame, scale=1e3):
    """Mesh edges in grey and fibres coloured by activation (ACTIVATION_CMAP)."""
    x = np.array(frame["nodes"]) * scale
    edges = {tuple(sorted((el[a], el[b]))) for el in geometry["elements"] for a, b in HEX_EDGES}
    ax.add_collection3d(Line3DCollection([(x[a], x[b]) for a, b in edges], colors="0.45", linewidths=0.4))
    fibres = np.array(geometry["fibres"])
    act = np.clip(np.array(frame["fibre_activation"]), 0, 1)
    order = np.argsort(act)  # the most active drawn last, on top
    segs = [(x[fibres[f, 0]], x[fibres[f, 1]]) for f in order]
    shade = ACTIVATION_NORM(act[order])
    ax.add_collection3d(Line3DCollection(segs, colors=ACTIVATION_CMAP(shade), linewidths=0.6 + 3.0 * shade))
    lo, hi = x.min(axis=0), x.max(axis=0)
    c, r = (lo + hi) / 2, (hi - lo).max() / 2 * 1.05
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_pane_color((0.12, 0.12, 0.14, 1.0))
    ax.set_facecolor("0.12")


# (frame, elevation, azimuth, label): from the side (the x–z plane, in
# which the bend goes) at 0.5 s and 1 s, and obliquely at 1 s (the
# obliquely seen bend of 24 mm had been hard to make out)
TENTACLE_VIEWS = [(0, 0, -90, "side (x–z)"), (1, 0, -90, "side (x–z)"), (1, 18, -60, "oblique")]


def plot_deformed(path, geometry, title, views):
    """One panel per (frame index, elevation, azimuth, label) in `views`."""
    fig = plt.figure(figsize=(6 * len(views), 5.8))
    for k, (f, elev, azim, label) in enumerate(views):
        ax = fig.add_subplot(1, len(views), k + 1, projection="3d")
        frame = geometry["frames"][f]
        draw_geometry(ax, geometry, frame)
        ax.view_init(elev=elev, azim=azim)
        ax.set_title(f"t = {frame['time']:.2f} s, {label}")
    sm = plt.cm.ScalarMappable(cmap=ACTIVATION_CMAP, norm=ACTIVATION_NORM)
    fig.colorbar(sm, ax=fig.axes, shrink=0.6, label="fibre activation", ticks=[0, 0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 1])
    fig.suptitle(f"{title}: deformed mesh, fibres coloured by activation")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


@functools.cache
def replay_executable():
    """Builds ``examples/replay.rs`` (once per run) and returns its path.

    fmu-build is selected in the same build, so cargo resolves the
    dependencies' features as for the FMUs' build (``cargo run -p
    fmu-build``): a plain ``cargo run --example replay`` resolves fewer
    (``syn`` without the ``extra-traits`` and ``visit`` that fmu-build's
    ``zip`` asks for), and since the cdylib's file name carries no hash, it
    rebuilt the library the FMUs had just been built with (about 1 min of
    a fresh main job) and the FMUs' next build rebuilt it again.
    """
    out = subprocess.run(
        ["cargo", "build", "--quiet", "--release", "-p", "hydrostat-fmu", "-p", "fmu-build",
         "--example", "replay", "--message-format=json-render-diagnostics"],
        cwd=ROOT, check=True, stdout=subprocess.PIPE, text=True,
    ).stdout
    for line in out.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg["target"]["name"] == "replay" and msg.get("executable"):
            return msg["executable"]
    raise RuntimeError("cargo built no replay executable")


def replay(csv, geometry_file, times, model=None):
    """Exact forward replay of the recorded activations → node positions."""
    # absolute paths: the replay runs in the repository's root, not in the
    # caller's folder (a relative --out failed there)
    csv, geometry_file = pathlib.Path(csv).resolve(), pathlib.Path(geometry_file).resolve()
    cmd = [replay_executable(), str(csv), str(geometry_file)]
    if model:
        cmd += ["--model", str(pathlib.Path(model).resolve())]
    subprocess.run(cmd + [str(t) for t in times], cwd=ROOT, check=True)
    return json.loads(pathlib.Path(geometry_file).read_text())


def run_tongue(fmu, md):
    """The /r/ scenario: the 14 tip targets follow upbend_final.txt."""
    times = np.arange(0.0, 1.0 + STEP / 2, STEP)
    pos, _ = tongue_sample(times)
    signals = target_signals(md, times, pos)
    return simulate(fmu, md, signals), signals


def plot_tongue_tip(path, result, signals):
    n = sum(1 for c in result.dtype.names if c.startswith("marker[") and c.endswith(".x"))
    fig, ax = plt.subplots(figsize=(6, 5.5))
    for i in range(1, n + 1):
        ax.plot(signals[f"target[{i}].x"] * 1e3, signals[f"target[{i}].z"] * 1e3, "k--", lw=0.8)
        ax.plot(result[f"marker[{i}].x"] * 1e3, result[f"marker[{i}].z"] * 1e3, "r-", lw=0.8)
    ax.plot([], [], "k--", label="target")
    ax.plot([], [], "r-", label="tip node (FMU)")
    ax.set_xlabel("x (mm, backward)")
    ax.set_ylabel("z (mm, up)")
    ax.set_aspect("equal", adjustable="datalim")
    rms = np.sqrt(np.mean(result["tracking_error"] ** 2)) * 1e3
    ax.set_title(f"/r/: 14 tip nodes, sagittal plane; RMS tracking error {rms:.3f} mm")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_tongue_activations(path, result):
    act = {n.split(".", 1)[1]: result[n] for n in result.dtype.names if n.startswith("activation.")}
    fig, ax = plt.subplots(figsize=(9, 5))
    for name, a in sorted(act.items(), key=lambda kv: -kv[1].mean()):
        ax.plot(result["time"], a, "--" if name.endswith("_L") else "-", label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("activation")
    ax.set_title("/r/ tongue-tip elevation: activation per muscle")
    ax.legend(ncol=4, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dist", default=str(ROOT / "dist"))
    ap.add_argument("--out", default=str(ROOT / "output"))
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fmu = str(pathlib.Path(args.dist) / "tentacle.fmu")
    md = read_model_description(fmu)
    for name, title in [("elongation", "Elongation"), ("elongation_bend", "Elongation + bending (+z)")]:
        result, signals = run_scenario(fmu, md, name)
        csv = out / f"{name}.csv"
        write_csv(csv, result, signals)
        plot_activations(out / f"{name}_activations.png", result, title)
        plot_tip(out / f"{name}_tip.png", result, signals, title)
        geometry = replay(csv, out / f"{name}_geometry.json", [0.5, 1.0])
        plot_deformed(out / f"{name}_deformed.png", geometry, title, TENTACLE_VIEWS)
        report(name, result)

    tongue_fmu = str(pathlib.Path(args.dist) / "tongue.fmu")
    result, signals = run_tongue(tongue_fmu, read_model_description(tongue_fmu))
    csv = out / "tongue_r.csv"
    write_csv(csv, result, signals)
    plot_tongue_activations(out / "tongue_r_activations.png", result)
    plot_tongue_tip(out / "tongue_r_tip.png", result, signals)
    geometry = replay(csv, out / "tongue_r_geometry.json", [0.5], model=ROOT / "models" / "tongue" / "tongue.json")
    plot_deformed(out / "tongue_r_deformed.png", geometry, "/r/ at the peak of the arc",
                  [(0, 0, -90, "sagittal (from the left)"), (0, 25, -125, "oblique")])
    report("tongue /r/", result)

    # the tongue on an OpenSim jaw (coupling ports jaw.position/rotation in,
    # jaw.force/moment out)
    H = 0.005
    # the deformed pictures of an earlier run must not look current if a
    # co-simulation fails (cosim_opensim.main removes its own files)
    cosim_opensim.remove_outputs(out, ("jaw_cosim_*_deformed.png", "jaw_cosim_*_geometry.json"))
    summary = cosim_opensim.main(out, fmu=pathlib.Path(tongue_fmu), H=H)
    for name, title in [("passive", "Passive tongue on the opening jaw"),
                        ("r_jaw", "/r/ targets riding on the opening jaw")]:
        csv = out / f"jaw_cosim_{name}_H{H * 1e3:g}ms.csv"
        geometry = replay(csv, out / f"jaw_cosim_{name}_geometry.json", [1.0],
                          model=ROOT / "models" / "tongue" / "tongue.json")
        plot_deformed(out / f"jaw_cosim_{name}_deformed.png", geometry,
                      f"{title} (jaw at {summary[name]['q_end_deg']:.1f}°)",
                      [(0, 0, -90, "sagittal (from the left)"), (0, 25, -125, "oblique")])


def report(name, result):
    means = {n.split(".", 1)[1]: float(np.mean(result[n])) for n in result.dtype.names if n.startswith("activation.")}
    rms = float(np.sqrt(np.mean(result["tracking_error"] ** 2)))
    top = sorted(means.items(), key=lambda kv: -kv[1])
    print(f"{name}: RMS tracking error {rms * 1e3:.3f} mm; mean activations " + ", ".join(f"{k} {v:.3f}" for k, v in top))


if __name__ == "__main__":
    main()
