"""The mandible as an OpenSim 4.6 model, built from ``models/jaw/jaw.json``.

One rigid body (mass, centre of mass, inertia of the file) on a PinJoint at
the temporomandibular hinge, gravity, and the jaw-opening drive of the file:

* a ``CoordinateActuator`` on the hinge angle q whose control is prescribed
  (``PrescribedController``) as the feed-forward
  ``u(t) = J q̈_ref + kp q_ref + kd q̇_ref − τ_w(q_ref)``, and
* a ``SpringGeneralizedForce`` on q (stiffness kp, viscosity kd, rest 0),
  the feedback part ``−kp q − kd q̇``.

Together they are the PD law ``τ = kp (q_ref − q) + kd (q̇_ref − q̇) +
J q̈_ref − τ_w(q_ref)`` in continuous time (J the hinge inertia, τ_w the
mandible's own weight torque about the hinge). Without any other load the
jaw follows q_ref up to the small difference τ_w(q) − τ_w(q_ref); the
tongue's reaction is not compensated and shows as a lag.

The tongue's reaction is an ``opensim.PrescribedForce`` on the mandible:
a force (ground axes) applied at the hinge point and a torque (ground axes),
i.e. the wrench about the hinge point. Its three force and three torque
functions are ``opensim.Constant`` values that :meth:`JawOpenSim.set_wrench`
changes between communication steps; each :meth:`JawOpenSim.step_to`
builds a fresh ``opensim.Manager`` from the current state, so the integrator
restarts at the (piecewise-constant) load's discontinuity. Measured on
opensim 4.6: changing the Constant values without ``initSystem`` changes
the motion as the torque predicts (``tests/python/test_opensim_coupling.py``).

Frames: the mandible's body frame coincides with ground (the tongue mesh's
frame, x backward, y lateral, z up, metres) at q = 0. The PinJoint turns
about its frames' z axis, so both joint frames sit at the hinge point with
their z along ``hinge.axis`` (0, −1, 0): q > 0 opens the jaw. The pose in
the tongue FMU's terms: ``jaw.position`` = the hinge point (constant, it is
on the axis), ``jaw.rotation`` = q · axis, their derivatives 0 and q̇ · axis.
"""

import json
import math
import pathlib

import numpy as np
import opensim as osim

ROOT = pathlib.Path(__file__).resolve().parent.parent
JAW_JSON = ROOT / "models" / "jaw" / "jaw.json"

osim.Logger.setLevelString("warn")


def load_jaw(path=JAW_JSON):
    return json.loads(pathlib.Path(path).read_text())


def rotation(axis, angle):
    """Rotation matrix exp(angle [axis]×) (Rodrigues)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def rotation_vector(r):
    """log map of a rotation matrix (angle · unit axis), angle < π."""
    c = max(-1.0, min(1.0, (np.trace(r) - 1) / 2))
    ang = math.acos(c)
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if ang < 1e-12:
        return w / 2
    return ang / (2 * math.sin(ang)) * w


def _vec3(v):
    return osim.Vec3(float(v[0]), float(v[1]), float(v[2]))


class Profile:
    """The drive's reference q_ref(t) = A s² (3 − 2 s), s = clamp((t − t0)/D)."""

    def __init__(self, drive):
        self.a = float(drive["amplitude"])
        self.t0 = float(drive["start"])
        self.d = float(drive["duration"])

    def __call__(self, t):
        s = min(max((t - self.t0) / self.d, 0.0), 1.0)
        inside = 0.0 < (t - self.t0) / self.d < 1.0
        q = self.a * s * s * (3 - 2 * s)
        qd = self.a * 6 * s * (1 - s) / self.d if inside else 0.0
        qdd = self.a * (6 - 12 * s) / self.d**2 if inside else 0.0
        return q, qd, qdd


class JawOpenSim:
    """The mandible on its hinge, integrated by OpenSim.

    ``drive``: True (the drive of jaw.json), False (no drive: a passive
    pendulum under gravity, used by the tests), or a dict replacing keys of
    the file's drive. ``gravity``: override the file's gravity (e.g. zeros).
    """

    def __init__(self, jaw=None, drive=True, gravity=None, accuracy=1e-9, knot=1e-3):
        self.jaw = load_jaw() if jaw is None else (load_jaw(jaw) if isinstance(jaw, (str, pathlib.Path)) else jaw)
        j = self.jaw
        self.mass = float(j["mass"])
        self.com = np.array(j["centre_of_mass"], float)
        ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in j["inertia"])
        self.inertia_com = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        self.hinge = np.array(j["hinge"]["point"], float)
        self.axis = np.array(j["hinge"]["axis"], float)
        self.axis /= np.linalg.norm(self.axis)
        self.gravity = np.array(j["gravity"] if gravity is None else gravity, float)
        self.accuracy = accuracy
        r0 = self.com - self.hinge
        # hinge inertia about the axis: a·I_com·a + m |a × r0|²
        self.j_hinge = float(self.axis @ self.inertia_com @ self.axis + self.mass * np.sum(np.cross(self.axis, r0) ** 2))

        spec = None
        if drive:
            spec = dict(j["drive"])
            if isinstance(drive, dict):
                spec.update(drive)
        self.drive = spec
        self.profile = Profile(spec) if spec else None

        m = osim.Model()
        m.setName("mandible_on_tmj")
        m.setGravity(_vec3(self.gravity))
        body = osim.Body("mandible", self.mass, _vec3(self.com),
                         osim.Inertia(ixx, iyy, izz, ixy, ixz, iyz))
        m.addBody(body)
        ori = self._joint_orientation()
        joint = osim.PinJoint("tmj", m.getGround(), _vec3(self.hinge), _vec3(ori), body, _vec3(self.hinge), _vec3(ori))
        joint.updCoordinate().setName("jaw_opening")
        m.addJoint(joint)

        pf = osim.PrescribedForce("tongue_reaction", body)
        pf.setPointIsInGlobalFrame(False)  # the hinge point, body coordinates (= ground's: it is on the axis)
        pf.setForceIsInGlobalFrame(True)  # force and torque in ground axes
        pf.setForceFunctions(osim.Constant(0.0), osim.Constant(0.0), osim.Constant(0.0))
        pf.setPointFunctions(*(osim.Constant(float(v)) for v in self.hinge))
        pf.setTorqueFunctions(osim.Constant(0.0), osim.Constant(0.0), osim.Constant(0.0))
        m.addForce(pf)

        if spec:
            kp, kd = float(spec["kp"]), float(spec["kd"])
            spring = osim.SpringGeneralizedForce("jaw_opening")
            spring.setName("drive_feedback")
            spring.setStiffness(kp)
            spring.setViscosity(kd)
            spring.setRestLength(0.0)
            m.addForce(spring)
            act = osim.CoordinateActuator("jaw_opening")
            act.setName("drive")
            act.setOptimalForce(1.0)
            act.setMinControl(-math.inf)
            act.setMaxControl(math.inf)
            m.addForce(act)
            t_end = float(spec.get("end_time", 1.0)) + 1.0
            times = np.arange(0.0, t_end + knot / 2, knot)
            fn = osim.PiecewiseLinearFunction()
            for t in times:
                fn.addPoint(float(t), self.feed_forward(float(t)))
            ctrl = osim.PrescribedController()
            ctrl.setName("drive_controller")
            ctrl.addActuator(act)
            ctrl.prescribeControlForActuator("drive", fn)
            m.addController(ctrl)

        self.model = m
        self.state = m.initSystem()
        self.body = m.getBodySet().get("mandible")
        self.coord = m.getCoordinateSet().get("jaw_opening")
        self._pf = osim.PrescribedForce.safeDownCast(m.getForceSet().get("tongue_reaction"))
        self.force = np.zeros(3)
        self.moment = np.zeros(3)
        self.t = 0.0

    def _joint_orientation(self):
        """Body-fixed XYZ angles of a frame whose z is the hinge axis."""
        z = self.axis
        x = np.cross([0.0, 0.0, 1.0], z) if abs(z[2]) < 0.9 else np.cross([0.0, 1.0, 0.0], z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        r = np.column_stack([x, y, z])  # joint frame axes in ground
        # R = Rx(a) Ry(b) Rz(c)
        b = math.asin(max(-1.0, min(1.0, r[0, 2])))
        a = math.atan2(-r[1, 2], r[2, 2])
        c = math.atan2(-r[0, 1], r[0, 0])
        return np.array([a, b, c])

    # --- drive -------------------------------------------------------------
    def weight_torque(self, q):
        """Torque of the mandible's own weight about the hinge axis at angle q."""
        r = rotation(self.axis, q) @ (self.com - self.hinge)
        return float(self.axis @ np.cross(r, self.mass * self.gravity))

    def feed_forward(self, t):
        q, qd, qdd = self.profile(t)
        return self.j_hinge * qdd + float(self.drive["kp"]) * q + float(self.drive["kd"]) * qd - self.weight_torque(q)

    # --- load --------------------------------------------------------------
    def set_wrench(self, force, moment, about=None):
        """The load on the mandible from now on (held until changed): force
        and moment in ground axes, the moment about the point ``about``
        (default: the hinge point). Stored as the wrench about the hinge."""
        force = np.asarray(force, float)
        moment = np.asarray(moment, float)
        if about is not None:
            moment = moment + np.cross(np.asarray(about, float) - self.hinge, force)
        self.force, self.moment = force, moment
        ff, tf = self._pf.updForceFunctions(), self._pf.updTorqueFunctions()
        for k in range(3):
            osim.Constant.safeDownCast(ff.get(k)).setValue(float(force[k]))
            osim.Constant.safeDownCast(tf.get(k)).setValue(float(moment[k]))

    def hinge_moment(self, moment=None, force=None, about=None):
        """Component along the hinge axis of a wrench's moment about the hinge
        (the only part that moves the jaw)."""
        moment = self.moment if moment is None else np.asarray(moment, float)
        if about is not None and force is not None:
            moment = moment + np.cross(np.asarray(about, float) - self.hinge, np.asarray(force, float))
        return float(self.axis @ moment)

    # --- integration -------------------------------------------------------
    def step_to(self, t):
        """Integrate from the current time to t with the current load."""
        if t <= self.t + 1e-15:
            return
        mgr = osim.Manager(self.model)
        mgr.setIntegratorAccuracy(self.accuracy)
        self.state.setTime(self.t)
        mgr.initialize(self.state)
        self.state = osim.State(mgr.integrate(t))  # copy: the manager owns its state
        self.t = t

    # --- pose ----------------------------------------------------------------
    @property
    def angle(self):
        return self.coord.getValue(self.state)

    @property
    def speed(self):
        return self.coord.getSpeedValue(self.state)

    def _pose_state(self):
        """The model's working state set to the current q, u and realized to
        Position. Measured on opensim 4.6: Frame poses queried on the state
        copied from Manager.integrate were now and then those of the previous
        step (a stale component cache; invalidating stages did not help),
        while setting q and u on another state is reliable. Integration does
        not depend on it: the tongue's load acts at the hinge point (on the
        axis) and its torque is in ground axes."""
        s = self.model.updWorkingState()
        s.setTime(self.state.getTime())
        s.setQ(self.state.getQ())
        s.setU(self.state.getU())
        self.model.realizePosition(s)
        return s

    def body_rotation(self):
        """The mandible's rotation matrix in ground, from OpenSim."""
        r = self.body.getTransformInGround(self._pose_state()).R()
        return np.array([[r.get(i, j) for j in range(3)] for i in range(3)])

    def body_point(self, local):
        """A point given in body coordinates (= its rest position), in ground."""
        p = self.body.findStationLocationInGround(self._pose_state(), _vec3(local))
        return np.array([p.get(0), p.get(1), p.get(2)])

    def fmu_pose(self):
        """(jaw.position, jaw.rotation) of the tongue FMU: the frame origin is
        the hinge point (fixed), the rotation vector q · axis."""
        return self.hinge.copy(), self.angle * self.axis

    def fmu_velocity(self):
        """Derivatives of (jaw.position, jaw.rotation): 0 and q̇ · axis."""
        return np.zeros(3), self.speed * self.axis

    def transform(self, points, q=None):
        """Rest positions (N×3, ground = body coordinates at q = 0) carried
        by the mandible at angle q (default: the current angle)."""
        q = self.angle if q is None else q
        r = rotation(self.axis, q)
        return (np.asarray(points, float) - self.hinge) @ r.T + self.hinge
