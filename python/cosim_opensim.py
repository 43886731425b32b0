"""Co-simulation of the tongue FMU with an OpenSim jaw (issue #7).

The master alternates, per communication step [t_n, t_n + H], in
Gauss–Seidel order, tongue first:

1. the mandible's pose at t_n (``jaw.position`` = the hinge point,
   ``jaw.rotation`` = q · axis) goes to the tongue FMU, without input
   derivatives: the FMU extrapolates the pose over the step from the last
   two poses set (``jaw_derivatives=True`` sends the velocity (0, q̇ · axis)
   as the input derivative instead, see Stability); with the inverse
   scenario, the /r/ tip targets at t_n and their velocities (as input
   derivatives) too;
2. the tongue steps over [t_n, t_n + H] (``fmi2DoStep``);
3. its outputs ``jaw.force`` and ``jaw.moment`` (the force the tongue exerts
   on the bone and its moment about the frame origin, world axes, averaged
   over the step) are applied to the mandible, held constant over the step,
   as an ``opensim.PrescribedForce`` (force at the hinge point + torque);
4. OpenSim integrates the mandible from t_n to t_n + H.

The tongue thus sees the jaw motion extrapolated over the step from the
last two poses (q_{n-1}, q_n) and the jaw sees the tongue's step-averaged
reaction: a first-order explicit coupling. Its error is measured by
halving H (convergence table).

Stability (measured, the whole 12° opening): the passive tongue resists
the opening with an effective stiffness of ~2 N·m/rad about the hinge and
a large viscous part (Rayleigh damping, β = 0.03 s), against a mandible
of only J = 8.4e-4 kg m². With the poses alone the coupling runs at H =
10, 5 and 2.5 ms alike (passive: the jaw ends at 3.9112°, 3.9110°,
3.9110°; r_jaw: 3.9506°, 3.9509°, 3.9513°). With the jaw velocity at t_n
as the input derivative (``jaw_derivatives=True``, before session 17 the
only scheme) the tongue's viscous reaction follows the velocity of the
start of the step: at H = 10 ms the reaction alternates from step to
step and grows until the tongue's step fails (fmi2Discard at 0.66 s
passive, 0.52 s r_jaw); at 5 ms and 2.5 ms the two schemes' final and
peak angles agree to 0.001° (over the tests' short drive the angles differ
by at most 0.007° at 5 ms). The default H is 5 ms. The r_jaw rows of the
convergence table (0.12° for 10 → 5 ms, 0.18° for 5 → 2.5 ms) are mostly
not the coupling's error: below 10 ms the FMU steps with h = H, so the
inverse controller itself changes with H (passive: 0.017° and 0.0085°).

Scenarios:
  ``alone``    the jaw without the tongue;
  ``passive``  the tongue in forward mode with zero excitations while the
               jaw opens (models/jaw/jaw.json drive: 12° over 0.5 s);
  ``r_jaw``    the tongue in inverse mode tracking the /r/ tip targets
               (python/tongue_scenarios.py) given relative to the jaw
               (``target_frame`` = 1) while the jaw opens.

``main(out_dir, short=False)`` writes into out_dir: ``jaw_cosim_<scenario>
_H<ms>.csv`` per run, ``jaw_cosim.png`` (jaw angle with and without the
tongue, the reaction, the deformed tongue on the opened jaw),
``jaw_cosim_convergence.csv`` / ``.md`` (H against H/2) and returns a dict
of the figures of merit.
"""

import argparse
import contextlib
import json
import math
import os
import pathlib
import re
import shutil
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from jaw_opensim import ROOT, JawOpenSim, load_jaw, rotation  # noqa: E402
from tongue_scenarios import sample as r_targets  # noqa: E402

DIST = pathlib.Path(os.environ.get("HYDROSTAT_DIST", ROOT / "dist"))  # as tests/python/conftest.py
TONGUE_FMU = DIST / "tongue.fmu"
TONGUE_JSON = ROOT / "models" / "tongue" / "tongue.json"
SHORT_DRIVE = {"start": 0.02, "duration": 0.2, "end_time": 0.25}


def has_ports(path=TONGUE_FMU):
    """True when the FMU exists and declares the jaw coupling ports."""
    path = pathlib.Path(path)
    if not path.exists():
        return False
    from fmpy import read_model_description

    names = {v.name for v in read_model_description(str(path)).modelVariables}
    return {"jaw.position.x", "jaw.rotation.y", "jaw.force.z", "jaw.moment.y"} <= names


class TongueFMU:
    """A tongue FMU instance driven step by step through fmpy's FMU2Slave."""

    def __init__(self, path=TONGUE_FMU, inverse=False, target_frame=0, parameters=None, name="tongue"):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(path))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.var.items()}
        self.dir = extract(str(path))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        ints = {"mode": self.mode_value(inverse)}
        if target_frame:
            if "target_frame" not in self.var:
                raise RuntimeError(f"{path} has no target_frame parameter")
            ints["target_frame"] = int(target_frame)
        for n, v in (parameters or {}).items():
            if self.var[n].type == "Real":
                self.fmu.setReal([self.vr[n]], [float(v)])
            elif self.var[n].type == "Boolean":
                self.fmu.setBoolean([self.vr[n]], [bool(v)])
            else:
                ints[n] = int(v)
        self.fmu.setInteger([self.vr[n] for n in ints], list(ints.values()))
        self.fmu.exitInitializationMode()
        self.n_targets = sum(1 for n in self.var if re.fullmatch(r"target\[\d+\]\.x", n))
        self.exc = [n for n in self.var if n.startswith("excitation.")]
        if not inverse and self.exc:
            self.fmu.setReal([self.vr[n] for n in self.exc], [0.0] * len(self.exc))
        self.act = [n for n in self.var if n.startswith("activation.")]
        self._frame = ["jaw.position.x", "jaw.position.y", "jaw.position.z",
                       "jaw.rotation.x", "jaw.rotation.y", "jaw.rotation.z"]
        self._wrench = ["jaw.force.x", "jaw.force.y", "jaw.force.z", "jaw.moment.x", "jaw.moment.y", "jaw.moment.z"]
        self._targets = [f"target[{i}].{c}" for i in range(1, self.n_targets + 1) for c in "xyz"]
        self._markers = [f"marker[{i}].{c}" for i in range(1, self.n_targets + 1) for c in "xyz"]

    def mode_value(self, inverse):
        """The value of ``mode`` that selects inverse or forward, read from
        its description (the checked-in FMUs: 0 = inverse, 1 = forward)."""
        desc = self.var["mode"].description or ""
        m = re.search(r"(\d)\s*=\s*inverse", desc)
        inv = int(m.group(1)) if m else 0
        return inv if inverse else 1 - inv

    def set_jaw(self, position, rotation_vector, velocity=None, angular_rate=None):
        """The jaw frame's pose; with ``velocity`` and ``angular_rate`` also
        their rates as input derivatives (else the FMU extrapolates the pose
        from the last two set)."""
        vrs = [self.vr[n] for n in self._frame]
        self.fmu.setReal(vrs, [float(v) for v in (*position, *rotation_vector)])
        if velocity is not None:
            self.fmu.setRealInputDerivatives(vrs, [1] * 6, [float(v) for v in (*velocity, *angular_rate)])

    def set_targets(self, pos, vel):
        vrs = [self.vr[n] for n in self._targets]
        self.fmu.setReal(vrs, [float(v) for v in np.ravel(pos)])
        self.fmu.setRealInputDerivatives(vrs, [1] * len(vrs), [float(v) for v in np.ravel(vel)])

    def rest_targets(self):
        return np.array([float(self.var[n].start) for n in self._targets]).reshape(-1, 3)

    def step(self, t, h):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def get(self, names):
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def reaction(self):
        w = self.get(self._wrench)
        return w[:3], w[3:]

    def markers(self):
        return self.get(self._markers).reshape(-1, 3)

    def tracking_error(self):
        return float(self.get(["tracking_error"])[0])

    def activations(self):
        return dict(zip(self.act, self.get(self.act))) if self.act else {}

    def close(self):
        with contextlib.suppress(Exception):
            self.fmu.terminate()
        with contextlib.suppress(Exception):
            self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def run(scenario, H, t_end=None, fmu=TONGUE_FMU, drive=None, jaw=None, tongue_factory=None, jaw_derivatives=False):
    """One co-simulation; returns a dict of arrays (time-major). Row k is the
    state at time t_k = k H; the reaction of row k is the one applied over
    [t_{k-1}, t_k] (row 0: zero). ``tongue_factory(inverse, target_frame)``
    replaces the FMU by any object with TongueFMU's methods (tests).
    ``jaw_derivatives``: also send the jaw's velocity as input derivatives
    (unstable at H = 10 ms, see the module doc)."""
    osj = JawOpenSim(jaw=jaw, drive=drive if drive else True)
    t_end = float(osj.drive["end_time"]) if t_end is None else t_end
    n_steps = int(round(t_end / H))
    tongue = None
    if scenario != "alone":
        make = tongue_factory or (lambda inverse, target_frame: TongueFMU(fmu, inverse=inverse, target_frame=target_frame))
        tongue = make(scenario == "r_jaw", 1 if scenario == "r_jaw" else 0)
    rec = {k: [] for k in ("time", "q", "qdot", "q_ref", "fx", "fy", "fz", "mx", "my", "mz", "hinge_moment",
                           "tracking_error")}
    markers = []
    acts = []

    def record(t, f, mo, err):
        rec["time"].append(t)
        rec["q"].append(osj.angle)
        rec["qdot"].append(osj.speed)
        rec["q_ref"].append(osj.profile(t)[0])
        for k, v in zip(("fx", "fy", "fz", "mx", "my", "mz"), (*f, *mo)):
            rec[k].append(float(v))
        rec["hinge_moment"].append(osj.hinge_moment(mo))
        rec["tracking_error"].append(err)

    try:
        zero = np.zeros(3)
        record(0.0, zero, zero, float("nan"))
        if tongue:
            markers.append(tongue.markers())
            acts.append(tongue.activations())
        for n in range(n_steps):
            t0, t1 = n * H, (n + 1) * H
            f, mo, err = zero, zero, float("nan")
            if tongue:
                p, rv = osj.fmu_pose()
                if jaw_derivatives:
                    tongue.set_jaw(p, rv, *osj.fmu_velocity())
                else:
                    tongue.set_jaw(p, rv)
                if scenario == "r_jaw":
                    pos, vel = r_targets([t0])
                    tongue.set_targets(pos[0], vel[0])
                tongue.step(t0, H)
                f, mo = tongue.reaction()
                if not (np.all(np.isfinite(f)) and np.all(np.isfinite(mo))):
                    raise FloatingPointError(f"non-finite reaction at t = {t1}: {f}, {mo}")
                osj.set_wrench(f, mo, about=p)
                err = tongue.tracking_error()
            osj.step_to(t1)
            record(t1, f, mo, err)
            if tongue:
                markers.append(tongue.markers())
                acts.append(tongue.activations())
    finally:
        if tongue:
            tongue.close()
    out = {k: np.array(v) for k, v in rec.items()}
    out["scenario"] = scenario
    out["H"] = H
    out["markers"] = np.array(markers) if markers else None
    out["activations"] = acts
    out["jaw"] = osj
    return out


def write_csv(path, r):
    cols = ["time", "q", "qdot", "q_ref", "fx", "fy", "fz", "mx", "my", "mz", "hinge_moment", "tracking_error"]
    data = [r[c] for c in cols]
    header = list(cols)
    if r["markers"] is not None:
        m = r["markers"].reshape(len(r["time"]), -1)
        for i in range(m.shape[1]):
            header.append(f"marker[{i // 3 + 1}].{'xyz'[i % 3]}")
            data.append(m[:, i])
    # the jaw pose sent to the tongue, as the FMU's input names (for
    # examples/replay.rs, which moves the jaw frame through them)
    jaw = r["jaw"]
    for i, c in enumerate("xyz"):
        header.append(f"jaw.position.{c}")
        data.append(np.full(len(r["time"]), jaw.hinge[i]))
    for i, c in enumerate("xyz"):
        header.append(f"jaw.rotation.{c}")
        data.append(np.asarray(r["q"]) * jaw.axis[i])
    if r["activations"] and r["activations"][0]:
        for name in r["activations"][0]:
            header.append(name)
            data.append(np.array([a[name] for a in r["activations"]]))
    np.savetxt(path, np.column_stack(data), delimiter=",", header=",".join(header), comments="", fmt="%.10g")


def compare(coarse, fine):
    """Max differences between a run at H and one at H/2 at the coarse
    communication points; the fine run's reaction is averaged over each
    coarse step (both are then averages over the same interval)."""
    ratio = int(round(coarse["H"] / fine["H"]))
    idx = np.arange(len(coarse["time"])) * ratio
    idx = idx[idx < len(fine["time"])]
    nc = len(idx)
    dq = np.max(np.abs(coarse["q"][:nc] - fine["q"][idx]))
    out = {"scenario": coarse["scenario"], "H": coarse["H"], "H_fine": fine["H"], "max_dq_deg": math.degrees(dq)}
    for key in ("hinge_moment", "fz"):
        fa = fine[key][1:].reshape(-1, ratio).mean(axis=1)[: nc - 1]
        ca = coarse[key][1:nc]
        out[f"max_d_{key}"] = float(np.max(np.abs(ca - fa)))
        out[f"max_{key}"] = float(np.max(np.abs(ca)))
    f_c = np.stack([coarse[k][1:nc] for k in ("fx", "fy", "fz")], 1)
    f_f = np.stack([fine[k][1:].reshape(-1, ratio).mean(axis=1)[: nc - 1] for k in ("fx", "fy", "fz")], 1)
    out["max_d_force"] = float(np.max(np.linalg.norm(f_c - f_f, axis=1)))
    out["max_force"] = float(np.max(np.linalg.norm(f_c, axis=1)))
    return out


def _rest_geometry():
    model = json.loads(TONGUE_JSON.read_text())
    nodes = np.array(model["nodes"], float)
    frames = {f["name"]: np.array(f["nodes"], int) for f in model["frames"]}
    return nodes, frames


def plot(path, runs, convergence=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    osj = next(iter(runs.values()))["jaw"]
    fig = plt.figure(figsize=(15, 10))
    ax1 = fig.add_subplot(2, 2, 1)
    colours = {"alone": "k", "passive": "tab:blue", "r_jaw": "tab:red"}
    labels = {"alone": "jaw alone (no tongue)", "passive": "with passive tongue", "r_jaw": "with tongue tracking /r/ (targets on the jaw)"}
    any_run = next(iter(runs.values()))
    ax1.plot(any_run["time"], np.degrees(any_run["q_ref"]), ":", color="grey", label="q_ref (drive profile)")
    for name, r in runs.items():
        ax1.plot(r["time"], np.degrees(r["q"]), color=colours[name], label=labels[name])
    ax1.set_xlabel("t (s)")
    ax1.set_ylabel("jaw opening q (deg)")
    ax1.set_title(f"jaw angle, H = {any_run['H'] * 1e3:g} ms")
    ax1.legend(fontsize=8)
    if "alone" in runs:
        ax1b = ax1.twinx()
        for name, r in runs.items():
            if name != "alone":
                n = min(len(r["q"]), len(runs["alone"]["q"]))
                ax1b.plot(r["time"][:n], np.degrees(r["q"][:n] - runs["alone"]["q"][:n]), "--", color=colours[name], lw=1)
        ax1b.set_ylabel("q(with tongue) − q(alone) (deg), dashed")

    ax2 = fig.add_subplot(2, 2, 2)
    for name, r in runs.items():
        if name == "alone":
            continue
        c = colours[name]
        ax2.step(r["time"], r["fx"], where="pre", color=c, lw=1, ls="-", label=f"{name}: Fx")
        ax2.step(r["time"], r["fz"], where="pre", color=c, lw=1, ls="--", label=f"{name}: Fz")
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("tongue force on the jaw (N), world axes")
    ax2b = ax2.twinx()
    for name, r in runs.items():
        if name != "alone":
            ax2b.step(r["time"], 1e3 * r["hinge_moment"], where="pre", color=colours[name], lw=2, alpha=0.5,
                      label=f"{name}: moment about the hinge axis")
    ax2b.set_ylabel("moment about the opening axis (mN·m), thick")
    if len(runs) > 1:
        ax2.legend(fontsize=7, loc="lower left")
        ax2b.legend(fontsize=7, loc="lower right")
    ax2.set_title("reaction of the tongue on the mandible (step averages)")

    ax3 = fig.add_subplot(2, 2, 3)
    ax4 = fig.add_subplot(2, 2, 4, projection="3d")
    nodes, frames = _rest_geometry()
    lm = osj.jaw.get("landmarks", {})
    inc = np.array(lm.get("lower_incisor", osj.com), float)
    jaw_pts = np.vstack([inc, osj.com, osj.hinge])
    show = "r_jaw" if "r_jaw" in runs else ("passive" if "passive" in runs else None)
    if show:
        r = runs[show]
        k = int(np.argmax(r["q"]))
        q = r["q"][k]
        att = nodes[frames["jaw"]]
        att_q = osj.transform(att, q)
        for ax, (i, j) in ((ax3, (0, 2)),):
            ax.scatter(nodes[:, i] * 1e3, nodes[:, j] * 1e3, s=2, c="lightgrey", label="tongue mesh at rest (t = 0)")
            ax.scatter(att[:, i] * 1e3, att[:, j] * 1e3, s=8, c="salmon", label="jaw attachments at rest")
            ax.scatter(att_q[:, i] * 1e3, att_q[:, j] * 1e3, s=8, c="darkred", label=f"jaw attachments, q = {math.degrees(q):.1f}°")
            for nm, rr in runs.items():
                if rr["markers"] is not None:
                    kk = min(k, len(rr["markers"]) - 1)
                    mk = rr["markers"][kk]
                    ax.scatter(mk[:, i] * 1e3, mk[:, j] * 1e3, s=14, c=colours[nm], marker="^",
                               label=f"tip markers ({nm}), t = {rr['time'][kk]:.2f} s")
            if "r_jaw" in runs:
                pos, _ = r_targets([r["time"][k]])
                tw = osj.transform(pos[0], q)
                ax.scatter(tw[:, i] * 1e3, tw[:, j] * 1e3, s=20, facecolors="none", edgecolors="k",
                           label="/r/ targets carried by the jaw")
            jq = osj.transform(jaw_pts, q)
            ax.plot(jaw_pts[:, i] * 1e3, jaw_pts[:, j] * 1e3, "o-", color="tan", label="mandible: incisor–COM–hinge, rest")
            ax.plot(jq[:, i] * 1e3, jq[:, j] * 1e3, "o-", color="saddlebrown", label="mandible, opened")
        ax3.set_xlabel("x (mm, backward)")
        ax3.set_ylabel("z (mm, up)")
        ax3.set_aspect("equal")
        ax3.invert_xaxis()
        ax3.legend(fontsize=6, loc="lower left")
        ax3.set_title(f"mid-sagittal view at the widest opening (t = {r['time'][k]:.2f} s)")
        ax4.scatter(nodes[:, 0] * 1e3, nodes[:, 1] * 1e3, nodes[:, 2] * 1e3, s=1, c="lightgrey")
        ax4.scatter(att_q[:, 0] * 1e3, att_q[:, 1] * 1e3, att_q[:, 2] * 1e3, s=6, c="darkred")
        for nm, rr in runs.items():
            if rr["markers"] is not None:
                mk = rr["markers"][min(k, len(rr["markers"]) - 1)]
                ax4.scatter(mk[:, 0] * 1e3, mk[:, 1] * 1e3, mk[:, 2] * 1e3, s=12, c=colours[nm], marker="^")
        cond = np.array([osj.jaw["condyles"]["left"], osj.jaw["condyles"]["right"]], float)
        cq = np.vstack([cond[0], jq[0], cond[1]])  # the condyles stay on the axis
        ax4.plot(cq[:, 0] * 1e3, cq[:, 1] * 1e3, cq[:, 2] * 1e3, "-", color="saddlebrown")
        ax4.set_xlabel("x (mm)")
        ax4.set_ylabel("y (mm)")
        ax4.set_zlabel("z (mm)")
        ax4.set_title("3D: rest mesh (grey), attachments on the opened jaw, tip markers, condyles–incisor")
    if convergence:
        txt = "\n".join(f"{c['scenario']}: H {c['H'] * 1e3:g}→{c['H_fine'] * 1e3:g} ms: max Δq {c['max_dq_deg']:.3g}°, "
                        f"max Δ(hinge moment) {1e3 * c['max_d_hinge_moment']:.3g} mN·m, max |ΔF| {c['max_d_force']:.3g} N"
                        for c in convergence)
        fig.text(0.01, 0.005, txt, fontsize=8, family="monospace")
    # room below the axes for the convergence lines (8 pt: ~0.014 of the height each)
    fig.tight_layout(rect=(0, 0.014 * len(convergence or []) + 0.01, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


# the files main() writes, as globs: the ones an earlier run left are
# removed first, so that none of them looks current
OUTPUTS = ("jaw_cosim_*_H*ms.csv", "jaw_cosim_convergence.csv", "jaw_cosim_convergence.md", "jaw_cosim.png")


def check_step(H, t_end):
    """The communication step H (s) must be positive and 2H must divide the
    run's t_end (s): the runs at 2H, H and H/2 are compared at 2H's
    points."""
    if not (math.isfinite(H) and H > 0):
        raise ValueError(f"H = {H} s: the communication step must be a positive number of seconds")
    n = t_end / (2 * H)
    if abs(n - round(n)) > 1e-9 * max(1.0, n) or round(n) < 1:
        raise ValueError(f"H = {H} s: 2H must divide the run's {t_end} s (H is in seconds; the default is 0.005)")


def run_end_time(short=False):
    """t_end (s) of the co-simulation runs: the short drive's or the jaw file's."""
    return float((SHORT_DRIVE if short else load_jaw()["drive"])["end_time"])


def remove_outputs(out, patterns):
    """Removes the files in ``out`` that match ``patterns`` (globs)."""
    for pattern in patterns:
        for old in out.glob(pattern):
            if old.is_file() or old.is_symlink():
                old.unlink()


def main(out_dir, short=False, fmu=TONGUE_FMU, H=0.005):
    """All scenarios at H, again at H/2 and at 2H (the latter only for the
    table: a run that fails there leaves its row empty), CSV + figure +
    convergence table into out_dir, whose files of an earlier run
    (``OUTPUTS``) are removed first; other files are left alone. Returns a
    summary dict. Raises when H does not fit the run (``check_step``), the
    FMU has no jaw coupling ports, or a run at H or H/2 fails."""
    check_step(H, run_end_time(short))
    drive = SHORT_DRIVE if short else None
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if not has_ports(fmu):
        raise RuntimeError(f"{fmu} is missing or has no jaw coupling ports (jaw.position.x …)")
    remove_outputs(out, OUTPUTS)
    scen = ["alone", "passive", "r_jaw"]
    by_h = {}
    for h in (2 * H, H, H / 2):
        by_h[h] = {}
        for sc in scen:
            try:
                by_h[h][sc] = run(sc, h, fmu=fmu, drive=drive)
            except Exception as e:
                if h != 2 * H:
                    raise
                print(f"cosim_opensim: {sc} at 2H = {h * 1e3:g} ms failed, its row of the table is empty: {e}")
                by_h[h][sc] = None
    runs = by_h[H]
    for rr in by_h.values():
        for name, r in rr.items():
            if r is not None:
                write_csv(out / f"jaw_cosim_{name}_H{r['H'] * 1e3:g}ms.csv", r)
    conv = []
    for hc in (2 * H, H):
        for k in scen:
            a, b = by_h[hc].get(k), by_h[hc / 2].get(k)
            if a is not None and b is not None:
                conv.append(compare(a, b))
            else:
                conv.append({"scenario": k, "H": hc, "H_fine": hc / 2, **{x: float("nan") for x in (
                    "max_dq_deg", "max_d_hinge_moment", "max_hinge_moment", "max_d_force", "max_force")}})
    keys = ["scenario", "H", "H_fine", "max_dq_deg", "max_d_hinge_moment", "max_hinge_moment", "max_d_force", "max_force"]
    with open(out / "jaw_cosim_convergence.csv", "w") as f:
        f.write(",".join(keys) + "\n")
        for c in conv:
            f.write(",".join(f"{c[k]}" if isinstance(c[k], str) else f"{c[k]:.6g}" for k in keys) + "\n")
    lines = ["| scenario | H → H/2 (ms) | max Δq (deg) | max Δ hinge moment (mN·m) | max hinge moment (mN·m) | max Δ|F| (N) | max |F| (N) |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for c in conv:
        lines.append(f"| {c['scenario']} | {c['H'] * 1e3:g} → {c['H_fine'] * 1e3:g} | {c['max_dq_deg']:.3g} | "
                     f"{1e3 * c['max_d_hinge_moment']:.3g} | {1e3 * c['max_hinge_moment']:.3g} | {c['max_d_force']:.3g} | {c['max_force']:.3g} |")
    table = "\n".join(lines)
    (out / "jaw_cosim_convergence.md").write_text(table + "\n")
    print(table)
    plot(out / "jaw_cosim.png", runs, conv)
    summary = {"convergence": conv}
    for name, r in runs.items():
        summary[name] = {"q_end_deg": math.degrees(r["q"][-1]), "q_max_deg": math.degrees(np.max(r["q"]))}
        if name != "alone":
            n = min(len(r["q"]), len(runs["alone"]["q"]))
            summary[name]["max_dq_vs_alone_deg"] = math.degrees(np.max(np.abs(r["q"][:n] - runs["alone"]["q"][:n])))
            summary[name]["max_abs_hinge_moment"] = float(np.max(np.abs(r["hinge_moment"])))
            summary[name]["max_tracking_error"] = float(np.nanmax(r["tracking_error"])) if name == "r_jaw" else None
        print(name, summary[name])
    return summary


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out_dir", nargs="?", default=str(ROOT / "output"),
                    help="folder for the CSVs, jaw_cosim.png and the convergence table (default: output/)")
    ap.add_argument("--short", action="store_true", help="a 0.25 s opening instead of the jaw file's 1 s drive")
    ap.add_argument("--fmu", default=str(TONGUE_FMU), help="the tongue FMU (default: dist/tongue.fmu)")
    ap.add_argument("--H", type=float, default=0.005,
                    help="communication step in seconds (default 0.005); also run at H/2 and 2H, so 2H must divide the run")
    a = ap.parse_args()
    try:
        check_step(a.H, run_end_time(a.short))
    except ValueError as e:
        ap.error(str(e))
    main(a.out_dir, short=a.short, fmu=pathlib.Path(a.fmu), H=a.H)
