//! Test helpers shared by the material and element tests: a small
//! deterministic random generator and central finite-difference checks.

use super::{vec_index, Mat3, Material, Tangent};
use nalgebra::{Rotation3, Vector3};

/// SplitMix64: deterministic, dependency-free pseudo-random numbers.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    pub fn vector(&mut self, amplitude: f64) -> Vector3<f64> {
        Vector3::new(
            self.range(-amplitude, amplitude),
            self.range(-amplitude, amplitude),
            self.range(-amplitude, amplitude),
        )
    }

    /// A rotation by a random angle up to `max_angle` (rad) about a random axis.
    pub fn rotation(&mut self, max_angle: f64) -> Mat3 {
        let axis = loop {
            let v = self.vector(1.0);
            if v.norm() > 0.1 {
                break v.normalize();
            }
        };
        Rotation3::from_scaled_axis(axis * self.range(-max_angle, max_angle)).into_inner()
    }

    /// `Q · U` with a large random rotation `Q` and a random symmetric
    /// stretch `U` with principal stretches in `[lo, hi]`.
    pub fn deformation(&mut self, lo: f64, hi: f64) -> Mat3 {
        let q = self.rotation(std::f64::consts::PI);
        let v = self.rotation(std::f64::consts::PI);
        let d = Vector3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi));
        q * v * Mat3::from_diagonal(&d) * v.transpose()
    }
}

/// Relative error `‖a − b‖ / max(‖b‖, floor)` (Frobenius norms).
pub fn rel_err<const R: usize, const C: usize>(
    a: &nalgebra::SMatrix<f64, R, C>,
    b: &nalgebra::SMatrix<f64, R, C>,
    floor: f64,
) -> f64 {
    (a - b).norm() / b.norm().max(floor)
}

/// `∂W/∂F` by central differences with step `h`.
pub fn fd_stress<M: Material + ?Sized>(m: &M, f: &Mat3, h: f64) -> Mat3 {
    let mut p = Mat3::zeros();
    for j in 0..3 {
        for i in 0..3 {
            let (mut fp, mut fm) = (*f, *f);
            fp[(i, j)] += h;
            fm[(i, j)] -= h;
            p[(i, j)] = (m.energy_density(&fp) - m.energy_density(&fm)) / (2.0 * h);
        }
    }
    p
}

/// `∂P/∂F` by central differences with step `h`.
pub fn fd_tangent<M: Material + ?Sized>(m: &M, f: &Mat3, h: f64) -> Tangent {
    let mut t = Tangent::zeros();
    for l in 0..3 {
        for k in 0..3 {
            let (mut fp, mut fm) = (*f, *f);
            fp[(k, l)] += h;
            fm[(k, l)] -= h;
            let dp = (m.first_piola(&fp) - m.first_piola(&fm)) / (2.0 * h);
            for j in 0..3 {
                for i in 0..3 {
                    t[(vec_index(i, j), vec_index(k, l))] = dp[(i, j)];
                }
            }
        }
    }
    t
}

/// Checks `P = ∂W/∂F`, `T = ∂P/∂F`, the symmetry of `T` and the agreement
/// of the combined evaluations, at `f`. `scale` is a modulus (Pa) used as
/// the error floor for nearly stress-free states.
pub fn check_consistency<M: Material + ?Sized>(m: &M, f: &Mat3, scale: f64) {
    let h = 1e-6 * f.norm().max(1.0);
    let p = m.first_piola(f);
    let t = m.tangent(f);
    let e_p = rel_err(&fd_stress(m, f, h), &p, scale);
    let e_t = rel_err(&fd_tangent(m, f, h), &t, scale);
    assert!(e_p <= 1e-6, "P vs dW/dF: rel err {e_p:.3e} at F = {f}");
    assert!(e_t <= 1e-6, "T vs dP/dF: rel err {e_t:.3e} at F = {f}");
    assert!(
        (t - t.transpose()).norm() <= 1e-12 * t.norm(),
        "tangent not symmetric at F = {f}"
    );
    let (p2, t2) = m.stress_and_tangent(f);
    let (w3, p3, t3) = m.energy_stress_tangent(f);
    let (w4, p4) = m.energy_and_stress(f);
    let w = m.energy_density(f);
    assert!(rel_err(&p2, &p, scale) <= 1e-14 && rel_err(&t2, &t, scale) <= 1e-14);
    assert!(rel_err(&p3, &p, scale) <= 1e-14 && rel_err(&t3, &t, scale) <= 1e-14);
    assert!(rel_err(&p4, &p, scale) <= 1e-14);
    assert!((w3 - w).abs() <= 1e-14 * w.abs().max(scale));
    assert!((w4 - w).abs() <= 1e-14 * w.abs().max(scale));
}
