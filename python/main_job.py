"""The main job: tentacle inverse simulations through fmpy, with pictures.

For each scenario (elongation, then elongation plus bending) it drives
``dist/tentacle.fmu`` with the tip target trajectory (inputs
``target[i].x|y|z`` with their derivatives), records every output, and
writes into the output folder:

- ``<scenario>.csv``: time, activations, targets, markers, tracking error, QP status;
- ``<scenario>_activations.png``: activation of every exciter over time;
- ``<scenario>_tip.png``: tip centroid path against its target;
- ``<scenario>_deformed.png``: the deformed tentacle at t = 0.5 s and 1 s
  with fibres coloured by activation (white 0% → red 100%), from an exact
  forward replay of the recorded activations (``examples/replay.rs``).
"""

import argparse
import json
import pathlib
import subprocess

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from matplotlib.colors import LinearSegmentedColormap  # noqa: E402

from tentacle_scenarios import trajectory  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
STEP = 0.01  # s, communication step = the model's internal step
WHITE_RED = LinearSegmentedColormap.from_list("white_red", ["#ffffff", "#ff0000"])


def tip_rest_positions(md):
    """Start values of the target inputs: the rest positions of the tip points."""
    start = {v.name: float(v.start) for v in md.modelVariables if v.name.startswith("target[")}
    n = len(start) // 3
    return np.array([[start[f"target[{i}].{c}"] for c in "xyz"] for i in range(1, n + 1)])


def run_scenario(fmu, md, name):
    rest = tip_rest_positions(md)
    times = np.arange(0.0, 1.0 + STEP / 2, STEP)
    pos, _ = trajectory(name, rest, times)
    names = ["time"] + [f"target[{i}].{c}" for i in range(1, len(rest) + 1) for c in "xyz"]
    signals = np.zeros(len(times), dtype=[(n, np.float64) for n in names])
    signals["time"] = times
    for i in range(len(rest)):
        for k, c in enumerate("xyz"):
            signals[f"target[{i + 1}].{c}"] = pos[:, i, k]
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    result = simulate_fmu(
        fmu,
        stop_time=1.0,
        step_size=STEP,
        output_interval=STEP,
        input=signals,
        set_input_derivatives=True,
        output=outputs,
    )
    return result, signals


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


def plot_deformed(path, geometry, title):
    frames = geometry["frames"]
    fig = plt.figure(figsize=(6 * len(frames), 5.5))
    fibres = np.array(geometry["fibres"])
    edges = {(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)}
    for k, fr in enumerate(frames):
        ax = fig.add_subplot(1, len(frames), k + 1, projection="3d")
        x = np.array(fr["nodes"]) * 1e3
        for el in geometry["elements"]:
            for a, b in edges:
                p, q = x[el[a]], x[el[b]]
                ax.plot([p[0], q[0]], [p[1], q[1]], [p[2], q[2]], color="0.75", lw=0.4)
        act = np.clip(np.array(fr["fibre_activation"]), 0, 1)
        order = np.argsort(act)
        for f in order:
            p, q = x[fibres[f, 0]], x[fibres[f, 1]]
            ax.plot([p[0], q[0]], [p[1], q[1]], [p[2], q[2]], color=WHITE_RED(act[f]), lw=1.0 + 3.0 * act[f])
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        ax.set_box_aspect((1, 0.6, 0.6))
        ax.set_xlim(-80, 55)
        ax.set_ylim(-40, 40)
        ax.set_zlim(-40, 40)
        ax.view_init(elev=18, azim=-60)
        ax.set_facecolor("0.35")
        ax.set_title(f"t = {fr['time']:.2f} s")
    sm = plt.cm.ScalarMappable(cmap=WHITE_RED, norm=plt.Normalize(0, 1))
    fig.colorbar(sm, ax=fig.axes, shrink=0.6, label="fibre activation")
    fig.suptitle(f"{title}: deformed tentacle, fibres coloured by activation")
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
        geometry_file = out / f"{name}_geometry.json"
        subprocess.run(
            ["cargo", "run", "--quiet", "--release", "--example", "replay", "--", str(csv), str(geometry_file), "0.5", "1"],
            cwd=ROOT,
            check=True,
        )
        plot_deformed(out / f"{name}_deformed.png", json.loads(geometry_file.read_text()), title)
        means = {n.split(".", 1)[1]: float(np.mean(result[n])) for n in result.dtype.names if n.startswith("activation.")}
        rms = float(np.sqrt(np.mean(result["tracking_error"] ** 2)))
        print(f"{name}: RMS tracking error {rms * 1e3:.3f} mm; mean activations " + ", ".join(f"{k} {v:.3f}" for k, v in means.items()))


if __name__ == "__main__":
    main()
