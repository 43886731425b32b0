//! A rigid body on a hinge (the mandible on the temporomandibular axis):
//! the physics of `jaw.fmu`, without FMI.
//!
//! The body (mass m, centre of mass c, inertia I_c about c, world axes at
//! q = 0) turns about the fixed line through the hinge point o with unit
//! axis a. Its only coordinate is the hinge angle q (rad, right-handed
//! about a); R(q) is the rotation by q about a (Rodrigues). With the
//! tongue frame's conventions (`models/jaw/README.md`) q > 0 opens the jaw.
//!
//! ```text
//! J q̈ = τ_drive(t, q, q̇) + τ_w(q) + τ_ext
//! J       = aᵀ I_c a + m (|d|² − (a·d)²),   d = c − o            (kg m², parallel axis)
//! τ_w(q)  = a · ((R(q) d) × m g)                                  (N m, the body's weight)
//! τ_ext   = a · (M_o),   M_o = M_p + (p − o) × F                  (N m, the tongue's action)
//! τ_drive = kp (q_r − q) + kd (q̇_r − q̇) + J q̈_r − τ_w(q_r)        (N m, the jaw.json PD drive)
//! q_r(t)  = A s² (3 − 2 s),  s = clamp((t − t₀)/T, 0, 1)          (rad)
//! ```
//!
//! F (N) and M_p (N m) are the force the tissue exerts on the bone and its
//! moment about the point p (m); the FMU takes p = o (the tongue's jaw
//! frame origin is the hinge point). The drive is the one `jaw.json`
//! describes for OpenSim (a CoordinateActuator with the feed-forward plus a
//! spring-damper on q): alone the jaw follows q_r exactly (the weight is
//! compensated along q_r), the tongue's reaction is not compensated.
//!
//! Integration: classical fourth-order Runge–Kutta on (q, q̇) with a fixed
//! step of at most `h` (s), τ_ext held constant over the call (a
//! co-simulation input is the mean over the communication step). The
//! error per unit time is O((ω h)⁴) with ω ≈ 30 rad/s the drive's
//! bandwidth: at h = 1 ms about 1e-6 relative.

#![forbid(unsafe_code)]

use crate::frame::{Pose, Wrench};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

/// The jaw-opening drive of `jaw.json` (`drive`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    /// A (rad): the final opening of q_r
    pub amplitude: f64,
    /// t₀ (s): when q_r starts to move
    pub start: f64,
    /// T (s): how long q_r takes (> 0)
    pub duration: f64,
    /// kp (N m/rad)
    pub kp: f64,
    /// kd (N m s/rad)
    pub kd: f64,
}

impl Drive {
    /// q_r, q̇_r, q̈_r at time t (rad, rad/s, rad/s²).
    pub fn reference(&self, t: f64) -> (f64, f64, f64) {
        let s = (t - self.start) / self.duration;
        if s <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        if s >= 1.0 {
            return (self.amplitude, 0.0, 0.0);
        }
        let a = self.amplitude;
        let t2 = self.duration * self.duration;
        (
            a * s * s * (3.0 - 2.0 * s),
            a * 6.0 * s * (1.0 - s) / self.duration,
            a * 6.0 * (1.0 - 2.0 * s) / t2,
        )
    }

    pub fn check(&self) -> Result<(), String> {
        let ok = |x: f64| x.is_finite();
        if !(ok(self.amplitude) && ok(self.start)) {
            return Err("drive amplitude and start must be finite".into());
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(format!(
                "drive duration {} s must be positive",
                self.duration
            ));
        }
        if !(self.kp.is_finite() && self.kp >= 0.0 && self.kd.is_finite() && self.kd >= 0.0) {
            return Err(format!(
                "drive gains kp = {}, kd = {} must be non-negative",
                self.kp, self.kd
            ));
        }
        Ok(())
    }
}

/// The rigid body and its hinge (from `jaw.json`).
#[derive(Clone, Debug, PartialEq)]
pub struct Hinge {
    pub name: String,
    /// kg
    pub mass: f64,
    /// m, world (tongue mesh) frame at q = 0
    pub com: Vector3<f64>,
    /// kg m², about the COM, world axes at q = 0
    pub inertia: Matrix3<f64>,
    /// m: the hinge point o (a point of the axis)
    pub point: Vector3<f64>,
    /// unit vector a
    pub axis: Vector3<f64>,
    /// m/s²
    pub gravity: Vector3<f64>,
    /// the default drive (jaw.json's `drive`)
    pub drive: Drive,
    /// FNV-1a of the source text (ties FMU states and the GUID to it)
    pub hash: u64,
}

#[derive(Deserialize)]
struct HingeFile {
    name: String,
    mass: f64,
    centre_of_mass: [f64; 3],
    /// [Ixx, Iyy, Izz, Ixy, Ixz, Iyz], kg m², about the COM
    inertia: [f64; 6],
    hinge: HingeAxis,
    gravity: [f64; 3],
    drive: DriveFile,
}

#[derive(Deserialize)]
struct HingeAxis {
    point: [f64; 3],
    axis: [f64; 3],
}

#[derive(Deserialize)]
struct DriveFile {
    amplitude: f64,
    start: f64,
    duration: f64,
    kp: f64,
    kd: f64,
}

impl Hinge {
    /// Reads `jaw.json` (other keys are documentation and ignored).
    pub fn from_json(text: &str) -> Result<Hinge, String> {
        let f: HingeFile =
            serde_json::from_str(text).map_err(|e| format!("not a hinge (jaw) file: {e}"))?;
        let v = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let [xx, yy, zz, xy, xz, yz] = f.inertia;
        let inertia = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
        let axis = v(f.hinge.axis);
        let h = Hinge {
            name: f.name,
            mass: f.mass,
            com: v(f.centre_of_mass),
            inertia,
            point: v(f.hinge.point),
            axis,
            gravity: v(f.gravity),
            drive: Drive {
                amplitude: f.drive.amplitude,
                start: f.drive.start,
                duration: f.drive.duration,
                kp: f.drive.kp,
                kd: f.drive.kd,
            },
            hash: crate::model::fnv1a(text.as_bytes()),
        };
        h.check()?;
        Ok(h)
    }

    fn check(&self) -> Result<(), String> {
        let finite = |x: &[f64]| x.iter().all(|v| v.is_finite());
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(format!("mass {} kg must be positive", self.mass));
        }
        if !finite(self.com.as_slice())
            || !finite(self.point.as_slice())
            || !finite(self.gravity.as_slice())
            || !finite(self.inertia.as_slice())
        {
            return Err("centre_of_mass, inertia, hinge.point and gravity must be finite".into());
        }
        if (self.axis.norm() - 1.0).abs() > 1e-9 {
            return Err(format!(
                "hinge.axis {:?} is not a unit vector",
                self.axis.as_slice()
            ));
        }
        let eig = self.inertia.symmetric_eigen().eigenvalues;
        if eig.iter().any(|&e| e <= 0.0) {
            return Err(format!(
                "the inertia matrix is not positive definite (eigenvalues {:?})",
                eig.as_slice()
            ));
        }
        self.drive.check()
    }

    /// d = c − o (m).
    pub fn arm(&self) -> Vector3<f64> {
        self.com - self.point
    }

    /// J = aᵀ I_c a + m (|d|² − (a·d)²), kg m².
    pub fn inertia_about_axis(&self) -> f64 {
        let a = self.axis;
        let d = self.arm();
        (a.transpose() * self.inertia * a)[0] + self.mass * (d.norm_squared() - a.dot(&d).powi(2))
    }

    /// R(q) x: x turned by q about the axis (the rotation vector q a).
    pub fn rotate(&self, q: f64, x: Vector3<f64>) -> Vector3<f64> {
        let pose = Pose {
            position: Vector3::zeros(),
            rotation: self.axis * q,
        };
        pose.matrix() * x
    }

    /// τ_w(q) = a · ((R(q) d) × m g), N m.
    pub fn gravity_torque(&self, q: f64) -> f64 {
        self.axis.dot(
            &self
                .rotate(q, self.arm())
                .cross(&(self.gravity * self.mass)),
        )
    }

    /// The moment about the axis of a wrench (force F, moment M_p about p):
    /// a · (M_p + (p − o) × F), N m.
    pub fn axis_moment(
        &self,
        force: Vector3<f64>,
        moment: Vector3<f64>,
        about: Vector3<f64>,
    ) -> f64 {
        let wrench = Wrench { force, moment };
        self.axis.dot(&wrench.moment_about(&about, &self.point))
    }

    /// The drive's torque (N m) at time t and state (q, q̇); `None`: no drive.
    pub fn drive_torque(&self, drive: Option<&Drive>, t: f64, q: f64, qd: f64) -> f64 {
        match drive {
            None => 0.0,
            Some(d) => {
                let (qr, qdr, qddr) = d.reference(t);
                d.kp * (qr - q) + d.kd * (qdr - qd) + self.inertia_about_axis() * qddr
                    - self.gravity_torque(qr)
            }
        }
    }

    /// The kinetic plus gravitational potential energy (J) at (q, q̇):
    /// ½ J q̇² − m g · (c(q) − o).
    pub fn energy(&self, q: f64, qd: f64) -> f64 {
        0.5 * self.inertia_about_axis() * qd * qd
            - self.mass * self.gravity.dot(&self.rotate(q, self.arm()))
    }
}

/// The state of the hinge: time, angle, angular velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HingeState {
    /// s
    pub t: f64,
    /// rad
    pub q: f64,
    /// rad/s
    pub qd: f64,
}

/// Integrates the hinge (RK4, fixed step ≤ h).
#[derive(Clone, Debug)]
pub struct HingeSim {
    pub hinge: Hinge,
    /// J, kg m² (cached)
    pub j: f64,
    pub state: HingeState,
    /// the drive in use (`None`: free swing)
    pub drive: Option<Drive>,
    /// internal step (s), > 0
    pub h: f64,
    /// internal steps taken
    pub steps: u64,
}

/// Most RK4 steps one [`HingeSim::advance`] may take: 10⁶, about 0.4 s of
/// computing (measured: 10⁸ steps took 37 s). The step h may be as short
/// as any positive number, so without a bound a call could run for ever
/// (FMI review, session 20: h = 5e-324 s, a 10 ms step never returned).
pub const MAX_SUBSTEPS: f64 = 1e6;

/// The default and largest internal step (s): 1 ms keeps the RK4 error
/// near 1e-6 relative for the 30 rad/s drive loop, at 10 steps per 10 ms
/// communication step.
pub const MAX_STEP: f64 = 1e-3;

impl HingeSim {
    pub fn new(hinge: Hinge) -> HingeSim {
        let j = hinge.inertia_about_axis();
        let drive = Some(hinge.drive);
        HingeSim {
            hinge,
            j,
            state: HingeState {
                t: 0.0,
                q: 0.0,
                qd: 0.0,
            },
            drive,
            h: MAX_STEP,
            steps: 0,
        }
    }

    /// q̈ (rad/s²) at (t, q, q̇) with the external torque τ_ext (N m).
    pub fn acceleration(&self, t: f64, q: f64, qd: f64, tau_ext: f64) -> f64 {
        (self.hinge.drive_torque(self.drive.as_ref(), t, q, qd)
            + self.hinge.gravity_torque(q)
            + tau_ext)
            / self.j
    }

    /// Advances by `dt` (s) with τ_ext held: in ⌈·/h⌉ equal RK4 steps per
    /// piece, the pieces split at the drive's kinks (t₀ and t₀ + T, where
    /// q̈_r jumps and RK4 would drop to first order). A call that would take
    /// more than [`MAX_SUBSTEPS`] steps is refused before anything changes;
    /// after an error in a later piece the state is partly advanced (the
    /// caller restores it).
    pub fn advance(&mut self, dt: f64, tau_ext: f64) -> Result<(), String> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!("step {dt} s must be positive"));
        }
        let (t0, t1) = (self.state.t, self.state.t + dt);
        let mut cuts: Vec<f64> = match &self.drive {
            Some(d) => [d.start, d.start + d.duration]
                .into_iter()
                .filter(|&c| c > t0 + 1e-12 && c < t1 - 1e-12)
                .collect(),
            None => Vec::new(),
        };
        cuts.push(t1);
        let mut start = t0;
        let steps: f64 = cuts
            .iter()
            .map(|&c| self.substeps(c - std::mem::replace(&mut start, c)))
            .sum();
        if steps.is_nan() || steps > MAX_SUBSTEPS {
            return Err(format!(
                "{dt:e} s would take {steps:.3e} internal steps of {:e} s (at most {MAX_SUBSTEPS:e}): nothing was computed",
                self.h
            ));
        }
        for c in cuts {
            let piece = c - self.state.t;
            self.advance_piece(piece, tau_ext)?;
        }
        self.state.t = t1;
        Ok(())
    }

    /// ⌈dt/h⌉ (at least 1), the RK4 steps of a piece of `dt` s.
    fn substeps(&self, dt: f64) -> f64 {
        ((dt / self.h) * (1.0 - 1e-12)).ceil().max(1.0)
    }

    fn advance_piece(&mut self, dt: f64, tau_ext: f64) -> Result<(), String> {
        let n = self.substeps(dt) as u64;
        let k = dt / n as f64;
        let t0 = self.state.t;
        let (mut q, mut v) = (self.state.q, self.state.qd);
        for i in 0..n {
            let t = t0 + i as f64 * k;
            // evaluate inside the piece: at a kink of q_r (a piece's end) the
            // one-sided value of this piece is the right one
            let (lo, hi) = (t0 + 1e-9 * k, t0 + dt - 1e-9 * k);
            let f = |t: f64, q: f64, v: f64| self.acceleration(t.clamp(lo, hi), q, v, tau_ext);
            let (q1, v1) = (q, v);
            let a1 = f(t, q1, v1);
            let (q2, v2) = (q + 0.5 * k * v1, v + 0.5 * k * a1);
            let a2 = f(t + 0.5 * k, q2, v2);
            let (q3, v3) = (q + 0.5 * k * v2, v + 0.5 * k * a2);
            let a3 = f(t + 0.5 * k, q3, v3);
            let (q4, v4) = (q + k * v3, v + k * a3);
            let a4 = f(t + k, q4, v4);
            q += k / 6.0 * (v1 + 2.0 * v2 + 2.0 * v3 + v4);
            v += k / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
            if !(q.is_finite() && v.is_finite()) {
                return Err(format!(
                    "the hinge state became non-finite at t = {} s",
                    t + k
                ));
            }
            self.steps += 1;
        }
        self.state = HingeState {
            t: t0 + dt,
            q,
            qd: v,
        };
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jaw() -> Hinge {
        let text = include_str!("../../models/jaw/jaw.json");
        Hinge::from_json(text).unwrap()
    }

    #[test]
    fn hinge_inertia_and_weight_torque_match_the_jaw_file() {
        let h = jaw();
        // README: J = Iyy + m |COM − hinge|² = 8.45e-4 kg m² (a ⟂ d here)
        let d = h.arm();
        assert!((h.inertia_about_axis() - (1.822e-4 + 0.2 * d.norm_squared())).abs() < 1e-12);
        assert!((h.inertia_about_axis() - 8.45e-4).abs() < 1e-6);
        // README: the weight opens the jaw, m g (x_hinge − x_com) ≈ +0.071 N m at q = 0
        let tw = h.gravity_torque(0.0);
        assert!(
            (tw - 0.2 * 9.81 * (0.132658 - 0.096666)).abs() < 1e-12,
            "{tw}"
        );
        // the rotation vector convention: q > 0 moves the chin (incisor) down
        let inc = Vector3::new(0.053457, 0.0, 0.092243);
        let moved = h.point + h.rotate(0.1, inc - h.point);
        assert!(moved.z < inc.z);
    }

    #[test]
    fn free_swing_period_matches_the_pendulum() {
        // small oscillations about the hanging equilibrium: the period is
        // 2π sqrt(J / (m g ℓ)), ℓ = |d| (d ⟂ a)
        let h = jaw();
        let d = h.arm();
        let l = d.norm();
        // the angle at which R(q) d points down (d ⟂ a, both in the x–z plane)
        let q_eq = (d.x / d.z).atan();
        assert!(h.gravity_torque(q_eq).abs() < 1e-15);
        assert!(h.gravity_torque(q_eq + 1e-3) < 0.0, "a stable equilibrium");
        let g = h.gravity.norm();
        let period =
            2.0 * std::f64::consts::PI * (h.inertia_about_axis() / (h.mass * g * l)).sqrt();
        let mut sim = HingeSim::new(h);
        sim.drive = None;
        let amp = 1e-3;
        sim.state.q = q_eq + amp;
        // find the downward zero crossings of q − q_eq
        let dt = 1e-4;
        let mut crossings = Vec::new();
        let mut prev = sim.state.q - q_eq;
        while crossings.len() < 3 {
            sim.advance(dt, 0.0).unwrap();
            let x = sim.state.q - q_eq;
            if prev > 0.0 && x <= 0.0 {
                crossings.push(sim.state.t - dt * x / (x - prev));
            }
            prev = x;
            assert!(sim.state.t < 10.0);
        }
        let measured = (crossings[2] - crossings[0]) / 2.0;
        assert!(
            (measured - period).abs() < 1e-5 * period,
            "period {measured} s, analytic {period} s"
        );
    }

    #[test]
    fn free_swing_keeps_its_energy() {
        let mut sim = HingeSim::new(jaw());
        sim.drive = None;
        let e0 = sim.hinge.energy(0.0, 0.0);
        let mut widest: f64 = 0.0;
        for _ in 0..100 {
            sim.advance(0.01, 0.0).unwrap();
            widest = widest.max(sim.state.q.abs());
        }
        let e1 = sim.hinge.energy(sim.state.q, sim.state.qd);
        // a large swing: the jaw falls open by about 1.35 rad and back
        assert!(widest > 1.3, "the widest swing is {widest} rad");
        let scale = sim.hinge.mass * 9.81 * sim.hinge.arm().norm();
        assert!((e1 - e0).abs() < 1e-7 * scale, "energy drift {} J", e1 - e0);
    }

    #[test]
    fn the_drive_tracks_its_reference_alone_and_lags_under_a_load() {
        let h = jaw();
        let drive = h.drive;
        let mut sim = HingeSim::new(h.clone());
        let mut worst: f64 = 0.0;
        while sim.state.t < 1.0 - 1e-9 {
            sim.advance(0.01, 0.0).unwrap();
            worst = worst.max((sim.state.q - drive.reference(sim.state.t).0).abs());
        }
        // started on the reference with the weight compensated: exact up to RK4
        assert!(worst < 1e-7, "tracking error {worst} rad");
        assert!((sim.state.q - drive.amplitude).abs() < 1e-7);
        // a constant closing torque τ: static lag τ / kp at the end
        let tau = -0.01;
        let mut sim = HingeSim::new(h);
        while sim.state.t < 1.5 - 1e-9 {
            sim.advance(0.01, tau).unwrap();
        }
        // static balance kp (q_r − q) + τ_w(q) − τ_w(q_r) + τ = 0, to first order
        // q − q_r = τ / (kp − τ_w'(q_r))
        let eps = 1e-6;
        let dtw = (sim.hinge.gravity_torque(drive.amplitude + eps)
            - sim.hinge.gravity_torque(drive.amplitude - eps))
            / (2.0 * eps);
        let lag = sim.state.q - drive.amplitude;
        let expected = tau / (drive.kp - dtw);
        assert!(
            (lag - expected).abs() < 1e-3 * expected.abs(),
            "lag {lag} rad, expected {expected}"
        );
    }

    #[test]
    fn reference_profile_is_smooth() {
        let d = jaw().drive;
        assert_eq!(d.reference(0.0), (0.0, 0.0, 0.0));
        let (q, v, _) = d.reference(d.start + d.duration / 2.0);
        assert!((q - d.amplitude / 2.0).abs() < 1e-15);
        assert!((v - 1.5 * d.amplitude / d.duration).abs() < 1e-12);
        assert_eq!(d.reference(d.start + d.duration + 1.0).0, d.amplitude);
        // q̇_r is the derivative of q_r
        let t = d.start + 0.3 * d.duration;
        let eps = 1e-6;
        let num = (d.reference(t + eps).0 - d.reference(t - eps).0) / (2.0 * eps);
        assert!((num - d.reference(t).1).abs() < 1e-8);
        let num = (d.reference(t + eps).1 - d.reference(t - eps).1) / (2.0 * eps);
        assert!((num - d.reference(t).2).abs() < 1e-6);
    }

    #[test]
    fn axis_moment_moves_the_reference_point() {
        let h = jaw();
        let f = Vector3::new(0.0, 0.0, -1.0);
        // a force through the COM: its moment about the hinge
        let m_com = Vector3::zeros();
        let about_hinge = h.axis_moment(f, m_com, h.com);
        let expected = h.axis.dot(&h.arm().cross(&f));
        assert!((about_hinge - expected).abs() < 1e-15);
        assert!((h.axis_moment(f, Vector3::new(0.0, 0.3, 0.0), h.point) + 0.3).abs() < 1e-15);
    }

    /// The jaw file with `edit` applied to its JSON value, parsed.
    fn edited_jaw(edit: impl FnOnce(&mut serde_json::Value)) -> Result<Hinge, String> {
        let mut v: serde_json::Value =
            serde_json::from_str(include_str!("../../models/jaw/jaw.json")).unwrap();
        edit(&mut v);
        Hinge::from_json(&v.to_string())
    }

    #[test]
    fn a_hinge_file_with_impossible_values_is_refused_by_name() {
        assert!(edited_jaw(|_| {}).is_ok());
        let refused = |edit: fn(&mut serde_json::Value), why: &str| {
            let e = edited_jaw(edit).expect_err(why);
            assert!(e.contains(why), "{why}: {e}");
        };
        refused(|v| v["mass"] = 0.0.into(), "mass 0 kg must be positive");
        refused(
            |v| v["hinge"]["axis"][1] = (-1.0 - 1e-6).into(),
            "not a unit vector",
        );
        // a zero principal moment is not positive definite (Iyy = 0 and
        // Ixz = 0: a diagonal inertia, its eigenvalue exactly 0)
        refused(
            |v| {
                v["inertia"][1] = 0.0.into();
                v["inertia"][4] = 0.0.into();
            },
            "not positive definite",
        );
        refused(
            |v| v["drive"]["duration"] = 0.0.into(),
            "drive duration 0 s",
        );
        refused(|v| v["drive"]["kp"] = (-0.1).into(), "drive gains");
        refused(|v| v["drive"]["kd"] = (-0.1).into(), "drive gains");
        // zero gains are a drive that only feeds forward
        assert!(edited_jaw(|v| {
            v["drive"]["kp"] = 0.0.into();
            v["drive"]["kd"] = 0.0.into();
        })
        .is_ok());
        // an axis off unit length by round-off only is accepted
        assert!(edited_jaw(|v| v["hinge"]["axis"][1] = (-1.0 - 1e-12).into()).is_ok());
    }

    /// A communication step that would take more than [`MAX_SUBSTEPS`]
    /// internal steps is refused before anything is computed.
    #[test]
    fn a_step_of_too_many_internal_steps_is_refused_unchanged() {
        let mut sim = HingeSim::new(jaw());
        let before = sim.state;
        let e = sim.advance(2.0 * MAX_SUBSTEPS * MAX_STEP, 0.0).unwrap_err();
        assert!(
            e.contains("internal steps") && e.contains("nothing was computed"),
            "{e}"
        );
        assert_eq!((sim.state, sim.steps), (before, 0));
        for dt in [0.0, -0.01, f64::NAN] {
            assert!(sim.advance(dt, 0.0).is_err(), "a step of {dt} s");
        }
        // a step of k internal steps takes k, also where dt / h rounds
        // above k (0.1 + 0.2 is 0.30000000000000004 s, 300.00000000000006 h)
        sim.drive = None;
        sim.advance(0.1 + 0.2, 0.0).unwrap();
        assert_eq!(sim.steps, 300);
    }
}
