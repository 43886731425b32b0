//! Corotated linear elasticity.
//!
//! With the polar decomposition `F = R S` (`R` a proper rotation,
//! `det R = +1`, `S` symmetric), the energy density (J/m^3) is
//!
//! ```text
//! W = μ ‖F − R‖²_F + (λ/2) (tr S − 3)²,    ‖F − R‖²_F = Σ (σ_i − 1)²
//! P = 2μ (F − R) + λ (tr S − 3) R                                  (Pa)
//! ```
//!
//! with the Lamé parameters (Pa) from Young's modulus `E` (Pa) and Poisson's
//! ratio `ν`: `μ = E / (2(1 + ν))`, `λ = E ν / ((1 + ν)(1 − 2ν))`.
//! (The variation of `R` drops out of `P` because `Rᵀ dR` is skew and `S`
//! symmetric.)
//!
//! The polar factor comes from the SVD `F = U Σ Vᵀ` with the signs fixed so
//! that `det U = det V = +1`; for an inverted `F` (`det F < 0`) the smallest
//! singular value is negated, so `S = V Σ Vᵀ` has one negative eigenvalue and
//! `R = U Vᵀ` stays a rotation. A rigid rotation gives `P = 0` exactly up to
//! round-off, whatever the angle.
//!
//! Exact tangent: `dP = 2μ dF + (λ (tr S − 3) − 2μ) dR + λ (R : dF) R`, with
//! `dR = R [ω]×` and, from the skew part of `Rᵀ dF = [ω]× S + dS`
//! (`[ω]× S + S [ω]× = [(tr S · I − S) ω]×`),
//!
//! ```text
//! ω = (tr S · I − S)⁻¹ · 2 axial(skew(Rᵀ dF)),
//! (tr S · I − S)⁻¹ = V diag(1/(σ₂+σ₃), 1/(σ₁+σ₃), 1/(σ₁+σ₂)) Vᵀ.
//! ```
//!
//! `R` is not differentiable where two signed singular values sum to zero
//! (only possible for inverted or collapsed `F`); there each `σ_i + σ_j` is
//! kept away from zero by [`SINGULAR_SUM_FLOOR`] (relative) so the tangent
//! stays finite.

use super::{vec_index, Mat3, Material, Tangent};
use nalgebra::{Vector3, SVD};

/// Relative floor (dimensionless, × `Σ|σ_i|`) for `|σ_i + σ_j|` in the
/// rotation derivative.
pub const SINGULAR_SUM_FLOOR: f64 = 1e-12;

/// Corotated linear material with Lamé parameters `mu` (μ, Pa) and `lambda`
/// (λ, Pa).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CorotatedLinear {
    /// Shear modulus μ, Pa.
    pub mu: f64,
    /// First Lamé parameter λ, Pa.
    pub lambda: f64,
}

/// Polar decomposition `F = R S` with signed singular values.
#[derive(Clone, Copy, Debug)]
pub struct Polar {
    /// Proper rotation, `det R = +1`.
    pub r: Mat3,
    /// Symmetric stretch `Rᵀ F` (symmetrised).
    pub s: Mat3,
    /// Signed singular values (eigenvalues of `S`), at most one negative.
    pub sigma: Vector3<f64>,
    /// Eigenvectors of `S` (columns), a proper rotation.
    pub v: Mat3,
}

/// The polar decomposition of `f` with `R` a proper rotation (also for
/// inverted `f`). Non-finite input (or an SVD that fails to converge) gives
/// NaN everywhere instead of hanging.
pub fn polar_decomposition(f: &Mat3) -> Polar {
    let nan = Polar {
        r: Mat3::repeat(f64::NAN),
        s: Mat3::repeat(f64::NAN),
        sigma: Vector3::repeat(f64::NAN),
        v: Mat3::repeat(f64::NAN),
    };
    if !f.iter().all(|x| x.is_finite()) {
        return nan;
    }
    let Some(svd) = SVD::try_new(*f, true, true, 5.0 * f64::EPSILON, 10_000) else {
        return nan;
    };
    let (Some(mut u), Some(v_t)) = (svd.u, svd.v_t) else {
        return nan;
    };
    let mut v = v_t.transpose();
    // Make V proper (flipping the same column of U keeps F = U Σ Vᵀ).
    if v.determinant() < 0.0 {
        v.column_mut(2).neg_mut();
        u.column_mut(2).neg_mut();
    }
    // Signed singular values straight from F, then make them non-negative.
    let d = u.transpose() * f * v;
    let mut sigma = Vector3::new(d[(0, 0)], d[(1, 1)], d[(2, 2)]);
    for i in 0..3 {
        if sigma[i] < 0.0 {
            sigma[i] = -sigma[i];
            u.column_mut(i).neg_mut();
        }
    }
    // Make U proper by negating the smallest singular value.
    if u.determinant() < 0.0 {
        let k = sigma.imin();
        sigma[k] = -sigma[k];
        u.column_mut(k).neg_mut();
    }
    let r = u * v.transpose();
    let rtf = r.transpose() * f;
    let s = 0.5 * (rtf + rtf.transpose());
    Polar { r, s, sigma, v }
}

/// `[w]×`, the skew matrix with `[w]× x = w × x`.
#[inline]
fn cross_matrix(w: &Vector3<f64>) -> Mat3 {
    Mat3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

impl CorotatedLinear {
    /// From Young's modulus `young` (Pa) and Poisson's ratio `poisson`.
    pub fn from_young_poisson(young: f64, poisson: f64) -> Self {
        CorotatedLinear {
            mu: young / (2.0 * (1.0 + poisson)),
            lambda: young * poisson / ((1.0 + poisson) * (1.0 - 2.0 * poisson)),
        }
    }

    fn energy_from(&self, f: &Mat3, pd: &Polar) -> f64 {
        let e = pd.s.trace() - 3.0;
        self.mu * (f - pd.r).norm_squared() + 0.5 * self.lambda * e * e
    }

    fn stress_from(&self, f: &Mat3, pd: &Polar) -> Mat3 {
        let e = pd.s.trace() - 3.0;
        2.0 * self.mu * (f - pd.r) + self.lambda * e * pd.r
    }

    fn tangent_from(&self, pd: &Polar) -> Tangent {
        let (r, v, s) = (&pd.r, &pd.v, &pd.sigma);
        let scale = SINGULAR_SUM_FLOOR * (s.x.abs() + s.y.abs() + s.z.abs()).max(f64::MIN_POSITIVE);
        let inv = |a: f64| {
            let a = if a.abs() < scale {
                scale.copysign(a)
            } else {
                a
            };
            1.0 / a
        };
        let d = Vector3::new(inv(s.y + s.z), inv(s.x + s.z), inv(s.x + s.y));
        // (tr S · I − S)⁻¹
        let m = v * Mat3::from_diagonal(&d) * v.transpose();
        let c = self.lambda * (pd.s.trace() - 3.0) - 2.0 * self.mu;
        let mut t = Tangent::zeros();
        for b in 0..3 {
            for a in 0..3 {
                // Rᵀ E_ab has column b equal to row a of R; its doubled axial
                // vector of the skew part is e_b × (Rᵀ e_a).
                let ra = Vector3::new(r[(a, 0)], r[(a, 1)], r[(a, 2)]);
                let omega = m * Vector3::ith(b, 1.0).cross(&ra);
                let dr = r * cross_matrix(&omega);
                let mut dp = c * dr + (self.lambda * r[(a, b)]) * r;
                dp[(a, b)] += 2.0 * self.mu;
                let col = vec_index(a, b);
                for j in 0..3 {
                    for i in 0..3 {
                        t[(vec_index(i, j), col)] = dp[(i, j)];
                    }
                }
            }
        }
        0.5 * (t + t.transpose())
    }
}

impl Material for CorotatedLinear {
    fn energy_density(&self, f: &Mat3) -> f64 {
        self.energy_from(f, &polar_decomposition(f))
    }

    fn first_piola(&self, f: &Mat3) -> Mat3 {
        self.stress_from(f, &polar_decomposition(f))
    }

    fn tangent(&self, f: &Mat3) -> Tangent {
        self.tangent_from(&polar_decomposition(f))
    }

    fn stress_and_tangent(&self, f: &Mat3) -> (Mat3, Tangent) {
        let pd = polar_decomposition(f);
        (self.stress_from(f, &pd), self.tangent_from(&pd))
    }

    fn energy_and_stress(&self, f: &Mat3) -> (f64, Mat3) {
        let pd = polar_decomposition(f);
        (self.energy_from(f, &pd), self.stress_from(f, &pd))
    }

    fn energy_stress_tangent(&self, f: &Mat3) -> (f64, Mat3, Tangent) {
        let pd = polar_decomposition(f);
        (
            self.energy_from(f, &pd),
            self.stress_from(f, &pd),
            self.tangent_from(&pd),
        )
    }

    /// The warped-stiffness tangent `dP = R (2μ sym(Rᵀ dF) + λ tr(Rᵀ dF) I)`:
    /// the small-strain stiffness rotated into the element's frame (the
    /// dR/dF terms dropped). Positive semidefinite for every F, exact at F = I.
    fn energy_stress_definite_tangent(&self, f: &Mat3) -> (f64, Mat3, Tangent) {
        let pd = polar_decomposition(f);
        (
            self.energy_from(f, &pd),
            self.stress_from(f, &pd),
            self.warped_tangent(&pd.r),
        )
    }
}

impl CorotatedLinear {
    fn warped_tangent(&self, r: &Mat3) -> Tangent {
        let mut t = Tangent::zeros();
        for b in 0..3 {
            for a in 0..3 {
                // G = Rᵀ E_ab: column b is row a of R
                let mut g = Mat3::zeros();
                for i in 0..3 {
                    g[(i, b)] = r[(a, i)];
                }
                let dp = r
                    * (self.mu * (g + g.transpose())
                        + Mat3::identity() * (self.lambda * g.trace()));
                let col = vec_index(a, b);
                for j in 0..3 {
                    for i in 0..3 {
                        t[(vec_index(i, j), col)] = dp[(i, j)];
                    }
                }
            }
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::testing::{check_consistency, Rng};

    fn material() -> CorotatedLinear {
        CorotatedLinear::from_young_poisson(3.0e4, 0.42)
    }

    #[test]
    fn definite_tangent_is_exact_at_rest_and_semidefinite_everywhere() {
        let m = material();
        let exact = m.tangent(&Mat3::identity());
        let (_, _, warped) = m.energy_stress_definite_tangent(&Mat3::identity());
        assert!((exact - warped).norm() <= 1e-12 * exact.norm());
        let mut rng = Rng::new(9);
        for _ in 0..100 {
            let f = rng.rotation(3.0) * rng.deformation(0.3, 1.5);
            let (_, _, t) = m.energy_stress_definite_tangent(&f);
            assert!((t - t.transpose()).norm() <= 1e-12 * t.norm());
            let eig = t.symmetric_eigenvalues();
            assert!(eig.min() >= -1e-9 * t.norm(), "eigenvalue {}", eig.min());
        }
    }

    #[test]
    fn lame_parameters_from_young_poisson() {
        let m = CorotatedLinear::from_young_poisson(2.6, 0.3);
        assert!((m.mu - 1.0).abs() < 1e-15);
        assert!((m.lambda - 1.5).abs() < 1e-15);
    }

    #[test]
    fn polar_decomposition_is_proper_and_reconstructs() {
        let mut rng = Rng::new(1);
        for n in 0..200 {
            let mut f = rng.deformation(0.05, 2.5);
            if n % 2 == 1 {
                // mirror: det F < 0
                f.column_mut(0).neg_mut();
            }
            let pd = polar_decomposition(&f);
            assert!((pd.r.determinant() - 1.0).abs() < 1e-12);
            assert!((pd.r.transpose() * pd.r - Mat3::identity()).norm() < 1e-12);
            assert!((pd.r * pd.s - f).norm() < 1e-12 * f.norm());
            let s_eig = pd.v * Mat3::from_diagonal(&pd.sigma) * pd.v.transpose();
            assert!((s_eig - pd.s).norm() < 1e-12 * f.norm());
            assert_eq!(pd.sigma.iter().filter(|&&x| x < 0.0).count(), n % 2);
        }
    }

    #[test]
    fn rigid_rotation_gives_zero_stress_and_energy() {
        let m = material();
        let mut rng = Rng::new(2);
        for _ in 0..100 {
            let q = rng.rotation(std::f64::consts::PI);
            assert!(m.first_piola(&q).norm() <= 1e-10 * m.mu);
            assert!(m.energy_density(&q).abs() <= 1e-20 * m.mu);
        }
        // Exactly half a turn, where a naive sign fix would go wrong.
        let q = Mat3::from_diagonal(&Vector3::new(-1.0, -1.0, 1.0));
        assert!(m.first_piola(&q).norm() <= 1e-12 * m.mu);
    }

    #[test]
    fn small_strain_matches_linear_elasticity() {
        let m = material();
        let eps = 1e-7;
        let g = Mat3::new(0.3, -0.2, 0.5, 0.1, -0.4, 0.2, 0.7, 0.0, 0.1) * eps;
        let strain = 0.5 * (g + g.transpose());
        let linear = 2.0 * m.mu * strain + m.lambda * strain.trace() * Mat3::identity();
        let p = m.first_piola(&(Mat3::identity() + g));
        assert!((p - linear).norm() <= 1e-5 * linear.norm());
    }

    #[test]
    fn fd_consistency_large_deformations_and_rotations() {
        let m = material();
        let mut rng = Rng::new(3);
        for _ in 0..60 {
            let f = rng.deformation(0.3, 2.0);
            check_consistency(&m, &f, m.mu);
        }
        for _ in 0..10 {
            check_consistency(&m, &rng.rotation(std::f64::consts::PI), m.mu);
        }
    }

    #[test]
    fn fd_consistency_near_and_past_inversion() {
        let m = material();
        let mut rng = Rng::new(4);
        for n in 0..60 {
            let q = rng.rotation(std::f64::consts::PI);
            let v = rng.rotation(std::f64::consts::PI);
            // smallest stretch near zero, on either side of inversion
            let s3 = [0.08, 0.02, -0.03, -0.1][n % 4];
            let d = Vector3::new(rng.range(0.6, 1.6), rng.range(0.6, 1.6), s3);
            let f = q * v * Mat3::from_diagonal(&d) * v.transpose();
            check_consistency(&m, &f, m.mu);
        }
    }
}
