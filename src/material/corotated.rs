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
//! The polar factor is the rotation of the SVD `F = U Σ Vᵀ` with the signs
//! fixed so that `det U = det V = +1`; for an inverted `F` (`det F < 0`) the
//! smallest singular value is negated, so `S = V Σ Vᵀ` has one negative
//! eigenvalue and `R = U Vᵀ` stays a rotation. Equivalently, `R` is the
//! rotation maximising `tr(Rᵀ F)` (Procrustes), which [`nearest_rotation`]
//! computes without an SVD from the largest eigenvalue of Horn's 4×4
//! quaternion matrix (Newton on its characteristic quartic gives
//! `tr S`, and `R` is a combination of `F`, `cof F` and `F FᵀF` with the
//! invariants of `S`; 30–40 ns a rotation eight at once, against ~600 ns
//! for nalgebra's SVD). [`rotation`] uses it and falls back to the SVD
//! ([`polar_decomposition_svd`]) where `R` is ill-conditioned
//! ([`HORN_GAP_FLOOR`]). Energy, stress and the warped tangent need only
//! `R` (and `tr S = R : F`); the exact tangent also needs `σ` and `V`, from
//! the symmetric eigen-decomposition of `S` ([`polar_decomposition`]). A
//! rigid rotation gives `P = 0` exactly up to round-off, whatever the angle.
//!
//! The warped (definite) tangent is separable (see [`super`]):
//! `μ 𝕀 + λ R ⊗ R + μ 𝒮(R)`, i.e. `dP = μ dF + μ R dFᵀ R + λ (R : dF) R`.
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

pub use super::horn::{nearest_rotation, nearest_rotations, HORN_GAP_FLOOR};
use super::{vec_index, Mat3, Material, SeparableEvaluation, SeparableTangent, Tangent};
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

/// The rotation `R` of the polar decomposition (see [`polar_decomposition`]):
/// [`nearest_rotation`], or the SVD where that gives up. NaN for non-finite
/// input.
pub fn rotation(f: &Mat3) -> Mat3 {
    or_svd(f, nearest_rotation(f))
}

/// Horn's rotation `horn` of `f`, or the SVD's where it gave up.
fn or_svd(f: &Mat3, horn: Option<Mat3>) -> Mat3 {
    horn.unwrap_or_else(|| polar_decomposition_svd(f).r)
}

/// The polar decomposition of `f` with `R` a proper rotation (also for
/// inverted `f`): `R` from [`nearest_rotation`] (the SVD where that gives
/// up), `S = sym(Rᵀ F)` and its symmetric eigen-decomposition for `σ`, `V`.
/// Non-finite input gives NaN everywhere instead of hanging.
pub fn polar_decomposition(f: &Mat3) -> Polar {
    let Some(r) = nearest_rotation(f) else {
        return polar_decomposition_svd(f);
    };
    let rtf = r.transpose() * f;
    let s = 0.5 * (rtf + rtf.transpose());
    let eig = nalgebra::SymmetricEigen::new(s);
    let mut v = eig.eigenvectors;
    if v.determinant() < 0.0 {
        v.column_mut(2).neg_mut();
    }
    Polar {
        r,
        s,
        sigma: eig.eigenvalues,
        v,
    }
}

/// The polar decomposition by the SVD `F = U Σ Vᵀ` with the signs fixed so
/// that `det U = det V = +1` (for `det F < 0` the smallest singular value
/// negated). Non-finite input (or an SVD that fails to converge) gives NaN
/// everywhere instead of hanging.
pub fn polar_decomposition_svd(f: &Mat3) -> Polar {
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

    /// `W` from `F` and its rotation `R` (`tr S = R : F`).
    fn energy_from(&self, f: &Mat3, r: &Mat3) -> f64 {
        let e = r.dot(f) - 3.0;
        self.mu * (f - r).norm_squared() + 0.5 * self.lambda * e * e
    }

    /// `P` from `F` and its rotation `R`.
    fn stress_from(&self, f: &Mat3, r: &Mat3) -> Mat3 {
        let e = r.dot(f) - 3.0;
        2.0 * self.mu * (f - r) + self.lambda * e * r
    }

    /// The warped tangent of [`Material::energy_stress_definite_tangent`],
    /// `μ 𝕀 + λ R ⊗ R + μ 𝒮(R)` (`dP = μ dF + μ R dFᵀ R + λ (R : dF) R`).
    pub fn warped_separable_tangent(&self, r: &Mat3) -> SeparableTangent {
        SeparableTangent {
            identity: self.mu,
            rank: 1,
            basis: [*r, Mat3::zeros()],
            coefficients: [[self.lambda, 0.0], [0.0, 0.0]],
            swap: self.mu,
            swap_index: 0,
            // R is a proper rotation (Horn's or the SVD's)
            orthogonal_basis: true,
        }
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
        self.energy_from(f, &rotation(f))
    }

    fn first_piola(&self, f: &Mat3) -> Mat3 {
        self.stress_from(f, &rotation(f))
    }

    fn tangent(&self, f: &Mat3) -> Tangent {
        self.tangent_from(&polar_decomposition(f))
    }

    fn stress_and_tangent(&self, f: &Mat3) -> (Mat3, Tangent) {
        let pd = polar_decomposition(f);
        (self.stress_from(f, &pd.r), self.tangent_from(&pd))
    }

    fn energy_and_stress(&self, f: &Mat3) -> (f64, Mat3) {
        let r = rotation(f);
        (self.energy_from(f, &r), self.stress_from(f, &r))
    }

    fn energy_stress_tangent(&self, f: &Mat3) -> (f64, Mat3, Tangent) {
        let pd = polar_decomposition(f);
        (
            self.energy_from(f, &pd.r),
            self.stress_from(f, &pd.r),
            self.tangent_from(&pd),
        )
    }

    /// The warped-stiffness tangent `dP = R (2μ sym(Rᵀ dF) + λ tr(Rᵀ dF) I)`:
    /// the small-strain stiffness rotated into the element's frame (the
    /// dR/dF terms dropped). Positive semidefinite for every F, exact at F = I.
    fn energy_stress_definite_tangent(&self, f: &Mat3) -> (f64, Mat3, Tangent) {
        let r = rotation(f);
        (
            self.energy_from(f, &r),
            self.stress_from(f, &r),
            self.warped_tangent(&r),
        )
    }

    /// The warped tangent in separable form,
    /// [`CorotatedLinear::warped_separable_tangent`].
    fn energy_stress_definite_separable_tangent(
        &self,
        f: &Mat3,
    ) -> Option<(f64, Mat3, SeparableTangent)> {
        Some(self.warped_from(f, &rotation(f)))
    }

    /// As one by one, with the rotations from `for_each_rotation`.
    fn energy_stress_definite_separable_tangents(
        &self,
        fs: &[Mat3],
        out: &mut [SeparableEvaluation],
    ) {
        for_each_rotation(fs, |i, f, r| out[i] = Some(self.warped_from(f, r)));
    }

    /// As one by one, with the rotations from [`for_each_rotation`].
    fn energies_and_stresses(&self, fs: &[Mat3], out: &mut [(f64, Mat3)]) {
        for_each_rotation(fs, |i, f, r| {
            out[i] = (self.energy_from(f, r), self.stress_from(f, r))
        });
    }
}

/// Visits `(i, F_i, R_i)` for each of `fs` in order, `R_i` = [`rotation`]
/// of `F_i` (the same bits), the rotations of up to [`ROTATION_LANES`]
/// points at a time from [`nearest_rotations`].
fn for_each_rotation(fs: &[Mat3], mut visit: impl FnMut(usize, &Mat3, &Mat3)) {
    for (c, fc) in fs.chunks(ROTATION_LANES).enumerate() {
        let horn: [Option<Mat3>; ROTATION_LANES] = match <&[Mat3; ROTATION_LANES]>::try_from(fc) {
            Ok(full) => nearest_rotations(full.each_ref()),
            Err(_) => std::array::from_fn(|l| fc.get(l).and_then(nearest_rotation)),
        };
        for (l, (f, r)) in fc.iter().zip(horn).enumerate() {
            visit(c * ROTATION_LANES + l, f, &or_svd(f, r));
        }
    }
}

/// Points whose rotations [`CorotatedLinear`] computes together: 8, a hex
/// element's Gauss points (one batch of `element::internal_force`).
const ROTATION_LANES: usize = 8;

impl CorotatedLinear {
    /// `(W, P, warped separable tangent)` at `f` with its rotation `r`.
    fn warped_from(&self, f: &Mat3, r: &Mat3) -> (f64, Mat3, SeparableTangent) {
        (
            self.energy_from(f, r),
            self.stress_from(f, r),
            self.warped_separable_tangent(r),
        )
    }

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
    fn horn_rotation_matches_the_svd() {
        let mut rng = Rng::new(5);
        let mut checked = 0;
        for n in 0..2000 {
            let mut f = match n % 4 {
                0 => rng.deformation(0.05, 2.5),
                1 => {
                    rng.rotation(std::f64::consts::PI)
                        * (Mat3::identity() + 0.02 * rng.deformation(0.5, 1.5))
                }
                2 => rng.rotation(std::f64::consts::PI),
                _ => rng.deformation(0.5, 1.5) * 1e-3,
            };
            if n % 3 == 1 {
                f.column_mut(n % 3).neg_mut(); // inverted
            }
            let svd = polar_decomposition_svd(&f);
            let sig = svd.sigma;
            // R is ill-conditioned as 1 / min(σ_i + σ_j)
            let gap = (sig.x + sig.y).min(sig.x + sig.z).min(sig.y + sig.z) / f.norm();
            let Some(r) = nearest_rotation(&f) else {
                assert!(gap < 0.1, "gave up at gap {gap:e}");
                continue;
            };
            assert!((r.transpose() * r - Mat3::identity()).norm() < 1e-14);
            assert!((r.determinant() - 1.0).abs() < 1e-14);
            assert!(
                (r - svd.r).norm() <= 1e-15 / (gap * gap) + 1e-14 / gap,
                "F = {f}: Horn {r} vs SVD {} (gap {gap:e})",
                svd.r
            );
            let rtf = r.transpose() * f;
            assert!((rtf - rtf.transpose()).norm() <= 1e-14 * f.norm() / gap);
            checked += 1;
        }
        assert!(checked > 1500, "{checked}");
    }

    #[test]
    fn horn_rotation_gives_up_where_r_is_not_defined() {
        // σ₂ + σ₃ = 0: a mirror, a rank-one F, and nearly so
        for f in [
            Mat3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)),
            Mat3::from_diagonal(&Vector3::new(2.0, 0.0, 0.0)),
            Mat3::from_diagonal(&Vector3::new(1.0, 0.5, -0.499)),
            Mat3::zeros(),
        ] {
            assert!(nearest_rotation(&f).is_none(), "{f}");
            // rotation() falls back to the SVD: still a proper rotation
            let r = rotation(&f);
            assert!((r.transpose() * r - Mat3::identity()).norm() < 1e-12, "{f}");
            assert!((r.determinant() - 1.0).abs() < 1e-12);
        }
        let mut nan = Mat3::identity();
        nan[(1, 2)] = f64::NAN;
        assert!(nearest_rotation(&nan).is_none());
        assert!(rotation(&nan).iter().all(|v| v.is_nan()));
        assert!(polar_decomposition(&nan).sigma.iter().all(|v| v.is_nan()));
        let inf = Mat3::identity() * f64::INFINITY;
        assert!(rotation(&inf).iter().all(|v| v.is_nan()));
    }

    #[test]
    fn warped_separable_tangent_is_the_warped_tangent() {
        let m = material();
        let mut rng = Rng::new(6);
        for _ in 0..50 {
            let f = rng.deformation(0.3, 1.8);
            let (w, p, t) = m.energy_stress_definite_tangent(&f);
            let (ws, ps, ts) = m.energy_stress_definite_separable_tangent(&f).unwrap();
            assert_eq!((w, p), (ws, ps));
            let ts = ts.to_tangent();
            assert!((ts - t).norm() <= 1e-12 * t.norm(), "{}", (ts - t).norm());
        }
        // the exact tangent has no separable form: the 9×9 path is used
        assert!(m
            .energy_stress_separable_tangent(&Mat3::identity())
            .is_none());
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

    #[test]
    fn polar_eigenvectors_are_a_proper_rotation() {
        // documented: Polar::v, the eigenvectors of S, is a proper rotation,
        // by Horn's route and by the SVD's, for det F of either sign
        let mut rng = Rng::new(7);
        for n in 0..100 {
            let mut f = rng.deformation(0.05, 2.5);
            if n % 2 == 1 {
                f.column_mut(1).neg_mut();
            }
            for pd in [polar_decomposition(&f), polar_decomposition_svd(&f)] {
                assert!((pd.v.determinant() - 1.0).abs() < 1e-12, "{n}: {}", pd.v);
                assert!((pd.v.transpose() * pd.v - Mat3::identity()).norm() < 1e-12);
            }
        }
    }
}
