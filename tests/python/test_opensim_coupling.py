"""The OpenSim jaw (python/jaw_opensim.py) and its co-simulation with the
tongue FMU (python/cosim_opensim.py), issue #7.

The OpenSim side is tested alone against analytic results (pendulum,
piecewise-constant torque, the drive, the pose conversion) and with a
linear spring-damper standing in for the tongue (the master loop). The
coupled tests run the tongue FMU of ``$HYDROSTAT_DIST`` (default dist/) and
fail if it lacks the jaw coupling ports (``jaw.position.x`` …).
"""

import math
import pathlib
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))

osim = pytest.importorskip("opensim", reason="opensim 4.6 is not installed (pip install opensim==4.6)")

import cosim_opensim as cs  # noqa: E402
import jaw_opensim as jo  # noqa: E402

SHORT = {"start": 0.02, "duration": 0.2, "end_time": 0.25}


def test_jaw_file_is_consistent_with_the_tongue_frame():
    j = jo.load_jaw()
    left, right = (np.array(j["condyles"][s]) for s in ("left", "right"))
    hinge = np.array(j["hinge"]["point"])
    axis = np.array(j["hinge"]["axis"])
    assert np.allclose(hinge, (left + right) / 2, atol=1e-9)
    assert abs(np.linalg.norm(axis) - 1) < 1e-12
    # the axis is the line through the condyles
    d = right - left
    assert np.linalg.norm(np.cross(d / np.linalg.norm(d), axis)) < 1e-9
    assert 0.04 < abs(left[1]) < 0.06
    # posterior-superior of the genial attachments (centroid (0.0844, 0, 0.0687))
    assert hinge[0] > 0.0844 + 0.03 and hinge[2] > 0.0687 + 0.04
    # the incisor is just in front of the tongue tip (mesh x >= 0.057)
    assert 0.045 < j["landmarks"]["lower_incisor"][0] < 0.057
    assert 0.1 <= j["mass"] <= 0.25


def _rk4(f, y0, t_end, n=4000):
    y = np.array(y0, float)
    h = t_end / n
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + h / 2 * k1)
        k3 = f(y + h / 2 * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def test_pendulum_under_gravity_matches_the_ode():
    """No drive: the mandible swings open under its weight, J q̈ = τ_w(q)."""
    jaw = jo.JawOpenSim(drive=False)
    assert jaw.weight_torque(0.0) > 0  # gravity opens the jaw
    for t in (0.05, 0.1, 0.2):
        jaw.step_to(t)
        q, qd = _rk4(lambda y: np.array([y[1], jaw.weight_torque(y[0]) / jaw.j_hinge]), [0.0, 0.0], t)
        assert abs(jaw.angle - q) < 1e-6, (t, jaw.angle, q)
        assert abs(jaw.speed - qd) < 1e-5, (t, jaw.speed, qd)


def test_external_wrench_moves_the_jaw_as_a_piecewise_constant_torque():
    """Gravity off, no drive. The PrescribedForce's Constant values changed
    between steps (no re-initialisation) act as the analytic torque; a force
    through the hinge and a moment along the hinge's normal do nothing."""
    jaw = jo.JawOpenSim(drive=False, gravity=[0, 0, 0])
    J = jaw.j_hinge
    # a force through the hinge point and a moment about x: no motion
    jaw.set_wrench([0.3, -0.2, 1.0], [0.05, 0.0, 0.0])
    jaw.step_to(0.05)
    assert abs(jaw.angle) < 1e-10 and abs(jaw.speed) < 1e-9
    # a force at the lower incisor pointing down: opening torque a·(r × F)
    inc = np.array(jaw.jaw["landmarks"]["lower_incisor"])
    F = np.array([0.0, 0.0, -0.5])
    jaw.set_wrench(F, [0, 0, 0], about=None)  # at the hinge: nothing
    jaw.set_wrench(F, np.cross(inc - jaw.hinge, F))  # the same force applied at the incisor
    tau1 = jaw.hinge_moment()
    assert tau1 > 0  # pushing the chin down opens
    jaw.step_to(0.15)
    q1 = tau1 / (2 * J) * 0.1**2
    w1 = tau1 / J * 0.1
    assert abs(jaw.angle - q1) < 1e-8 and abs(jaw.speed - w1) < 1e-7
    # change the load: a closing moment about the axis
    jaw.set_wrench([0, 0, 0], -0.02 * jaw.axis)
    jaw.step_to(0.25)
    q2 = q1 + w1 * 0.1 - 0.02 / (2 * J) * 0.1**2
    assert abs(jaw.angle - q2) < 1e-8


def test_drive_alone_follows_the_profile_and_the_pose_conversion():
    jaw = jo.JawOpenSim(drive=SHORT)
    worst = 0.0
    inc = np.array(jaw.jaw["landmarks"]["lower_incisor"])
    for k in range(1, 26):
        jaw.step_to(k * 0.01)
        worst = max(worst, abs(jaw.angle - jaw.profile(jaw.t)[0]))
        p, rv = jaw.fmu_pose()
        assert np.allclose(p, jaw.hinge)
        assert np.allclose(jo.rotation_vector(jaw.body_rotation()), rv, atol=1e-12)
        assert np.allclose(jaw.body_point(inc), jaw.transform([inc])[0], atol=1e-12)
    assert math.degrees(worst) < 0.02  # 12° in 0.2 s: the lag is the weight feed-forward at q_ref instead of q
    assert abs(math.degrees(jaw.angle) - SHORT.get("amplitude_deg", 12.0)) < 0.05
    # opening moves the chin down and back
    inc_open = jaw.transform([inc])[0]
    assert inc_open[2] < inc[2] - 0.005 and inc_open[0] > inc[0]


class SpringTongue:
    """A stand-in for the tongue FMU: a linear rotational spring-damper on the
    jaw frame (moment −k θ − c ω about the frame origin, θ averaged over the
    step from the extrapolated pose), same methods as cosim_opensim.TongueFMU;
    like the FMU, without rates it extrapolates from the last two poses."""

    def __init__(self, k, c):
        self.k, self.c = k, c
        self.previous = np.zeros(3)
        self.theta = np.zeros(3)
        self.omega = None
        self.moment = np.zeros(3)

    def set_jaw(self, position, rotation_vector, velocity=None, angular_rate=None):
        self.previous, self.theta = self.theta, np.array(rotation_vector)
        self.omega = None if angular_rate is None else np.array(angular_rate)

    def set_targets(self, pos, vel):
        pass

    def step(self, t, h):
        omega = (self.theta - self.previous) / h if self.omega is None else self.omega
        self.moment = -self.k * (self.theta + omega * h / 2) - self.c * omega

    def reaction(self):
        return np.zeros(3), self.moment

    def markers(self):
        return np.zeros((1, 3))

    def tracking_error(self):
        return 0.0

    def activations(self):
        return {}

    def close(self):
        pass


def test_master_loop_with_a_spring_stand_in():
    """The explicit coupling with a known load: stable, the jaw lags, the
    settled angle is the analytic equilibrium, H/2 agrees with H."""
    k, c = 0.4, 0.005
    drive = {"start": 0.02, "duration": 0.2, "end_time": 0.5}
    runs = {H: cs.run("passive", H, drive=drive, tongue_factory=lambda inverse, tf: SpringTongue(k, c)) for H in (0.01, 0.005)}
    alone = cs.run("alone", 0.01, drive=drive)
    r = runs[0.01]
    assert np.all(np.isfinite(r["q"]))
    assert np.all(r["q"][5:] < alone["q"][5:])  # the spring holds the jaw back
    jaw = r["jaw"]
    kp, A = jaw.drive["kp"], jaw.drive["amplitude"]
    # equilibrium: kp (A − q) − τ_w(A) + τ_w(q) − k q = 0
    g = lambda q: kp * (A - q) - jaw.weight_torque(A) + jaw.weight_torque(q) - k * q
    lo, hi = 0.0, A
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if g(mid) > 0 else (lo, mid)
    assert abs(r["q"][-1] - lo) < 1e-4, (r["q"][-1], lo)
    conv = cs.compare(runs[0.01], runs[0.005])
    lag = np.max(np.abs(r["q"] - alone["q"]))
    assert math.radians(conv["max_dq_deg"]) < 0.1 * lag, conv


# --- with the tongue FMU --------------------------------------------------

@pytest.fixture(scope="module")
def tongue_with_ports():
    if not cs.has_ports(cs.TONGUE_FMU):
        pytest.fail(f"{cs.TONGUE_FMU} is missing or has no jaw coupling ports (jaw.position.x …): "
                    "build it with `cargo run --release -p fmu-build`")


ports = pytest.mark.usefixtures("tongue_with_ports")


@pytest.fixture(scope="module")
def passive():
    return {H: cs.run("passive", H, drive=SHORT) for H in (0.005, 0.0025)}


@pytest.fixture(scope="module")
def alone():
    return cs.run("alone", 0.005, drive=SHORT)


@ports
def test_passive_coupled_run_is_stable_and_the_tongue_follows(passive, alone):
    r = passive[0.005]
    for key in ("q", "fx", "fy", "fz", "mx", "my", "mz"):
        assert np.all(np.isfinite(r[key])), key
    m = r["markers"]
    assert m is not None and np.all(np.isfinite(m))
    # the tip markers move the way the jaw carries them (down and back at the front)
    jaw = r["jaw"]
    d_marker = m[-1].mean(axis=0) - m[0].mean(axis=0)
    d_rigid = jaw.transform(m[0], r["q"][-1]).mean(axis=0) - m[0].mean(axis=0)
    assert np.dot(d_marker, d_rigid) > 0.3 * np.dot(d_rigid, d_rigid), (d_marker, d_rigid)
    # the run is smooth: no step-to-step oscillation of the reaction
    hm = r["hinge_moment"][1:]
    assert np.max(np.abs(np.diff(hm, 2))) < 0.5 * np.max(np.abs(hm)) + 1e-6


@ports
def test_the_tongue_reaction_acts_on_the_jaw(passive, alone):
    """Passive tongue, no gravity in the tongue (its default), starting at
    rest: it can only store or dissipate energy, so the work it does on the
    jaw is negative and it holds the opening jaw back."""
    r = passive[0.005]
    n = min(len(r["q"]), len(alone["q"]))
    diff = r["q"][:n] - alone["q"][:n]
    assert np.max(np.abs(diff)) > math.radians(0.01), np.degrees(np.max(np.abs(diff)))
    work = np.sum(r["hinge_moment"][1:] * np.diff(r["q"]))
    assert work < 0, work
    assert diff[-1] < 0  # the jaw opens less with the tongue


@ports
def test_halving_the_communication_step(passive):
    """H = 5 ms against 2.5 ms (the FMU then takes internal steps of H): the
    jaw angles agree to 10 % of the tongue's effect on them plus 0.01°, the
    moments about the hinge to 20 % of their peak. (10 ms: the next
    test.)"""
    c = cs.compare(passive[0.005], passive[0.0025])
    eff = max(abs(c["max_dq_deg"]), 1e-12)
    r = passive[0.005]
    assert c["max_dq_deg"] < 0.1 * math.degrees(np.max(np.abs(r["q"] - r["q_ref"]))) + 0.01, c
    assert c["max_d_hinge_moment"] < 0.2 * c["max_hinge_moment"] + 1e-4, (c, eff)


@ports
def test_poses_alone_couple_stably_at_ten_ms():
    """The whole 12° opening at H = 10 ms, the jaw pose sent without input
    derivatives (the default): it runs, without a step-to-step oscillation
    of the reaction (measured 0.06 of its peak), and agrees with H = 5 ms
    (measured 0.017°, 2.3 of 129 mN·m). With the jaw velocity as the input
    derivative the tongue's step fails at 0.66 s (cosim_opensim's doc)."""
    runs = {H: cs.run("passive", H) for H in (0.01, 0.005)}
    r = runs[0.01]
    assert len(r["q"]) == 101 and np.all(np.isfinite(r["q"]))
    hm = r["hinge_moment"][1:]
    assert np.max(np.abs(np.diff(hm, 2))) < 0.2 * np.max(np.abs(hm))
    c = cs.compare(runs[0.01], runs[0.005])
    assert c["max_dq_deg"] < 0.05, c
    assert c["max_d_hinge_moment"] < 0.1 * c["max_hinge_moment"], c


@ports
def test_jaw_derivatives_are_sent_and_agree_at_five_ms():
    """``jaw_derivatives=True`` changes the run (the rates reach the FMU)
    by little at H = 5 ms (measured 0.007° on the short drive)."""
    a = cs.run("passive", 0.005, drive=SHORT)
    b = cs.run("passive", 0.005, drive=SHORT, jaw_derivatives=True)
    dq = math.degrees(np.max(np.abs(a["q"] - b["q"])))
    assert 1e-5 < dq < 0.05, dq


@ports
def test_inverse_targets_relative_to_the_jaw():
    """The /r/ targets are given in the jaw's rest coordinates
    (``target_frame`` = 1): the markers follow them as the jaw carries them
    (measured within 0.62 mm; with ``target_frame`` = 0, where they are
    world points, the markers were 3.7 mm from the carried targets)."""
    r = cs.run("r_jaw", 0.005, drive=SHORT)
    assert np.all(np.isfinite(r["q"])) and np.all(np.isfinite(r["markers"]))
    err = r["tracking_error"][1:]
    assert np.all(np.isfinite(err)) and np.max(err) < 2e-3, np.max(err)
    pos, _ = cs.r_targets(r["time"])
    carried = np.array([r["jaw"].transform(p, q) for p, q in zip(pos, r["q"])])
    gap = np.max(np.linalg.norm(r["markers"][1:] - carried[1:], axis=2))
    assert gap < 1.5e-3, gap


@pytest.mark.parametrize("H, t_end", [(0.0, 1.0), (-0.005, 1.0), (math.nan, 1.0), (5.0, 1.0), (0.02, 0.25)])
def test_a_step_that_does_not_fit_the_run_is_refused(H, t_end):
    """H in s, 2H dividing the run: --H 5 (meant as ms) and --short --H 0.02
    had run, then failed in the comparison after the outputs were gone."""
    with pytest.raises(ValueError, match="H = "):
        cs.check_step(H, t_end)


@pytest.mark.parametrize("H, t_end", [(0.005, 1.0), (0.005, 0.25), (0.0025, 1.0), (0.01, 1.0)])
def test_steps_that_fit_the_run_are_taken(H, t_end):
    cs.check_step(H, t_end)


def test_main_refuses_a_bad_step_before_touching_the_output_folder(tmp_path):
    kept = [tmp_path / "jaw_cosim_passive_H5ms.csv", tmp_path / "jaw_cosim_passive_deformed.png"]
    for f in kept:
        f.write_text("earlier run")
    with pytest.raises(ValueError, match="2H must divide"):
        cs.main(tmp_path, H=5.0)
    assert all(f.read_text() == "earlier run" for f in kept)


def test_only_the_cosimulations_own_earlier_files_are_removed(tmp_path):
    """The main job's deformed pictures and geometry of the co-simulation
    runs are not the co-simulation's: a lone `cosim_opensim.py output` had
    deleted them and never rewrote them."""
    own = ["jaw_cosim_alone_H5ms.csv", "jaw_cosim_r_jaw_H2.5ms.csv", "jaw_cosim_convergence.csv",
           "jaw_cosim_convergence.md", "jaw_cosim.png"]
    others = ["jaw_cosim_passive_deformed.png", "jaw_cosim_r_jaw_geometry.json", "tongue_r.csv"]
    for name in own + others:
        (tmp_path / name).write_text("x")
    cs.remove_outputs(tmp_path, cs.OUTPUTS)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(others)
