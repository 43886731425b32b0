//! Mooney-Rivlin material in the form used by the ICP tongue model.
//!
//! ```text
//! W  = C10 (Ī1 − 3) + C20 (Ī1 − 3)² + (κ/2) (J − 1)²          (J/m^3)
//! J  = det F,   I1 = tr(FᵀF) = F : F,   Ī1 = J^(−2/3) I1,   G = F^(−T)
//! ```
//!
//! `C10`, `C20` and the bulk modulus `κ` are in Pa. With
//! `W' = C10 + 2 C20 (Ī1 − 3)`, `W'' = 2 C20`, `a = J^(−2/3)` and
//! `D = ∂Ī1/∂F = a (2F − (2/3) I1 G)`:
//!
//! ```text
//! P  = W' D + κ (J − 1) J G                                       (Pa)
//! dD = −(2/3)(G : dF) D + a (2 dF − (4/3)(F : dF) G + (2/3) I1 G dFᵀ G)
//! dP = W'' (D : dF) D + W' dD
//!      + κ (2J − 1) J (G : dF) G − κ (J − 1) J G dFᵀ G
//! ```
//!
//! using `dJ = J G : dF` and `dG = −G dFᵀ G`. In index form
//! `∂(G dFᵀ G)_ij / ∂F_kl = G_il G_kj`.
//!
//! Since `F = (D + (2/3) a I1 G) / (2a)`, the tangent is separable (see the
//! [`super`] docs) in the basis `(D, G)`:
//!
//! ```text
//! T = 2 W' a 𝕀 + W'' D ⊗ D − (2/3) W' (D ⊗ G + G ⊗ D)
//!     + (κ (2J − 1) J − (4/9) W' a I1) G ⊗ G
//!     + ((2/3) W' a I1 − κ (J − 1) J) 𝒮(G)                      (𝒮(G) : dF = G dFᵀ G)
//! ```
//!
//! [`MooneyRivlin::separable_tangent`] returns it; the 9×9 tangent is built
//! from the expressions above independently (the tests compare them).
//!
//! `J^(−2/3)` is taken as `1/cbrt(J)²`, so the formulas stay real (and the
//! derivatives consistent) for inverted `F`; at `J = 0` they are infinite.
//! Near `J = 1` (|J − 1| ≤ 0.2: all but 0.2–1.8 % of the tongue's points
//! on its /r/) it is computed without `cbrt` ([`j_pow_minus_two_thirds`]),
//! for the points of a batch together ([`lane_powers`]).

use super::{cofactor, vec_index, Mat3, Material, SeparableEvaluation, SeparableTangent, Tangent};

/// Mooney-Rivlin material: `c10`, `c20` (Pa) and bulk modulus `bulk` (κ, Pa).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MooneyRivlin {
    /// First deviatoric coefficient C10, Pa.
    pub c10: f64,
    /// Second deviatoric coefficient C20 (of `(Ī1 − 3)²`), Pa.
    pub c20: f64,
    /// Bulk modulus κ of the volumetric penalty, Pa.
    pub bulk: f64,
}

/// Invariants and derived quantities shared by energy, stress and tangent.
struct Kinematics {
    j: f64,
    i1: f64,
    /// J^(−2/3)
    a: f64,
    /// F^(−T)
    g: Mat3,
    /// ∂Ī1/∂F
    d: Mat3,
}

/// `J^(−2/3)` (as `1/cbrt(J)²`). For |J − 1| ≤ 0.2 from y = J^(−1/3):
/// the Taylor start `1 − x/3 + 2x²/9` (x = J − 1, relative error ≤ 1.4e-6
/// for |x| ≤ 0.02, ≤ 1.6e-3 for |x| ≤ 0.2) and Newton steps
/// `y ← y + y (1 − J y³)/3`, each taking a relative error e to about 2e²:
/// two steps for |x| ≤ 0.02 (≤ 6e-12, then round-off), three beyond
/// (≤ 5e-6, 5e-11, then round-off); `cbrt` only for |x| > 0.2. Both tiers
/// end within 3 ulp of J^(−2/3), the `cbrt` form (glibc's) within 8 (the same
/// operations in IEEE doubles against 50-digit decimal arithmetic, 10⁵
/// random J in each tier). Near one it is about half the time of `cbrt`
/// (measured 0.19 ms per tongue step, 2.3 % of it); the tongue's /r/ has
/// a third (21 muscles) to a half (1574 fibres) of its points at
/// 0.02 < |x| ≤ 0.2 and 0.2–1.8 % beyond, where `cbrt` stays.
#[inline(always)]
fn j_pow_minus_two_thirds(j: f64) -> f64 {
    let x = j - 1.0;
    let steps = if x.abs() <= TWO_STEPS {
        2
    } else if x.abs() <= THREE_STEPS {
        3
    } else {
        let c = j.cbrt();
        return 1.0 / (c * c);
    };
    let mut y = taylor_start(x);
    for _ in 0..steps {
        y = newton_step(j, y);
    }
    y * y
}

/// |J − 1| up to which two Newton steps from [`taylor_start`] reach
/// round-off, and up to which three do (beyond, `cbrt`): the tiers of
/// [`j_pow_minus_two_thirds`] and [`lane_powers`], which must agree bit
/// for bit.
const TWO_STEPS: f64 = 0.02;
const THREE_STEPS: f64 = 0.2;

/// `(1 + x)^(−1/3)` to second order: [`j_pow_minus_two_thirds`]'s start.
#[inline(always)]
fn taylor_start(x: f64) -> f64 {
    1.0 + x * (-1.0 / 3.0 + x * (2.0 / 9.0))
}

/// One Newton step towards `y = J^(−1/3)`.
#[inline(always)]
fn newton_step(j: f64, y: f64) -> f64 {
    y + y * (1.0 - j * y * y * y) * (1.0 / 3.0)
}

/// Points whose `J^(−2/3)` the batch evaluations compute together: 8, a
/// hex element's Gauss points.
const LANES: usize = 8;

/// `J = det F` and [`j_pow_minus_two_thirds`] of each of the (up to
/// [`LANES`]) points `fc`, the same bits, the Newton steps of all points
/// at once (a third step kept where a point needs it):
/// one point's steps are a chain of dependent products that the
/// processor cannot overlap with the next point's law evaluation
/// (measured, the tongue's assembly repeated alone, five interleaved
/// runs: 1.90–2.04 → 1.80–1.95 ms with stiffness, 0.66–0.77 → 0.60–0.65
/// ms without). Lanes past the points are J = 1.
#[inline(always)]
fn lane_powers(fc: &[Mat3]) -> ([f64; LANES], [f64; LANES]) {
    let j: [f64; LANES] = std::array::from_fn(|l| fc.get(l).map_or(1.0, Mat3::determinant));
    let mut two = j.map(|j| taylor_start(j - 1.0));
    for _ in 0..2 {
        for (y, &j) in two.iter_mut().zip(&j) {
            *y = newton_step(j, *y);
        }
    }
    let mut a: [f64; LANES] = std::array::from_fn(|l| {
        let y = if (j[l] - 1.0).abs() <= TWO_STEPS {
            two[l]
        } else {
            newton_step(j[l], two[l])
        };
        y * y
    });
    for (a, &j) in a.iter_mut().zip(&j) {
        if (j - 1.0).abs() > THREE_STEPS || j.is_nan() {
            *a = j_pow_minus_two_thirds(j);
        }
    }
    (j, a)
}

/// Visits `(Kinematics of F_i, out_i)` for each of `fs` in order, the
/// powers of up to [`LANES`] points at a time from [`lane_powers`] (the
/// same bits as [`Kinematics::new`]): the batch evaluations' one loop.
#[inline(always)]
fn for_each_kinematics<O>(fs: &[Mat3], out: &mut [O], mut visit: impl FnMut(&Kinematics, &mut O)) {
    for (fc, oc) in fs.chunks(LANES).zip(out.chunks_mut(LANES)) {
        let (j, a) = lane_powers(fc);
        for (l, (f, o)) in fc.iter().zip(oc).enumerate() {
            visit(&Kinematics::with(f, j[l], a[l]), o);
        }
    }
}

impl Kinematics {
    #[inline(always)]
    fn new(f: &Mat3) -> Self {
        let j = f.determinant();
        Kinematics::with(f, j, j_pow_minus_two_thirds(j))
    }

    /// From `F`, `J = det F` and `a = J^(−2/3)`.
    #[inline(always)]
    fn with(f: &Mat3, j: f64, a: f64) -> Self {
        let i1 = f.norm_squared();
        // F^(−T) = cof(F) / J (NaN/inf for singular F, like the energy).
        let g = cofactor(f) / j;
        let d = a * (2.0 * f - (2.0 / 3.0) * i1 * g);
        Kinematics { j, i1, a, g, d }
    }

    #[inline(always)]
    fn i1_bar_minus_3(&self) -> f64 {
        self.i1 * self.a - 3.0
    }
}

impl MooneyRivlin {
    #[inline(always)]
    fn energy_from(&self, k: &Kinematics) -> f64 {
        let e = k.i1_bar_minus_3();
        let v = k.j - 1.0;
        self.c10 * e + self.c20 * e * e + 0.5 * self.bulk * v * v
    }

    #[inline(always)]
    fn w1(&self, k: &Kinematics) -> f64 {
        self.c10 + 2.0 * self.c20 * k.i1_bar_minus_3()
    }

    #[inline(always)]
    fn stress_from(&self, k: &Kinematics) -> Mat3 {
        self.w1(k) * k.d + self.bulk * (k.j - 1.0) * k.j * k.g
    }

    fn tangent_from(&self, f: &Mat3, k: &Kinematics) -> Tangent {
        let w1 = self.w1(k);
        let w2 = 2.0 * self.c20;
        let (g, d) = (&k.g, &k.d);
        let vol_gg = self.bulk * (2.0 * k.j - 1.0) * k.j;
        // coefficient of the G dFᵀ G term
        let c_gtg = w1 * k.a * (2.0 / 3.0) * k.i1 - self.bulk * (k.j - 1.0) * k.j;
        let mut t = Tangent::zeros();
        for l in 0..3 {
            for kk in 0..3 {
                let q = vec_index(kk, l);
                let (dq, gq, fq) = (d[(kk, l)], g[(kk, l)], f[(kk, l)]);
                for jj in 0..3 {
                    for i in 0..3 {
                        let p = vec_index(i, jj);
                        let (dp, gp) = (d[(i, jj)], g[(i, jj)]);
                        t[(p, q)] = w2 * dp * dq
                            - (2.0 / 3.0) * w1 * dp * gq
                            - (4.0 / 3.0) * w1 * k.a * gp * fq
                            + vol_gg * gp * gq
                            + c_gtg * g[(i, l)] * g[(kk, jj)];
                    }
                }
                t[(q, q)] += 2.0 * w1 * k.a;
            }
        }
        0.5 * (t + t.transpose())
    }
}

impl MooneyRivlin {
    /// The exact tangent at `F` in separable form (module docs), Pa.
    pub fn separable_tangent(&self, f: &Mat3) -> SeparableTangent {
        self.separable_from(&Kinematics::new(f))
    }

    #[inline(always)]
    fn separable_from(&self, k: &Kinematics) -> SeparableTangent {
        let w1 = self.w1(k);
        let w2 = 2.0 * self.c20;
        let cross = -(2.0 / 3.0) * w1;
        let gg = self.bulk * (2.0 * k.j - 1.0) * k.j - (4.0 / 9.0) * w1 * k.a * k.i1;
        SeparableTangent {
            identity: 2.0 * w1 * k.a,
            rank: 2,
            basis: [k.d, k.g],
            coefficients: [[w2, cross], [cross, gg]],
            swap: (2.0 / 3.0) * w1 * k.a * k.i1 - self.bulk * (k.j - 1.0) * k.j,
            swap_index: 1,
            orthogonal_basis: false,
        }
    }
}

impl Material for MooneyRivlin {
    fn energy_density(&self, f: &Mat3) -> f64 {
        let j = f.determinant();
        let e = f.norm_squared() * j_pow_minus_two_thirds(j) - 3.0;
        let v = j - 1.0;
        self.c10 * e + self.c20 * e * e + 0.5 * self.bulk * v * v
    }

    fn first_piola(&self, f: &Mat3) -> Mat3 {
        self.stress_from(&Kinematics::new(f))
    }

    fn tangent(&self, f: &Mat3) -> Tangent {
        self.tangent_from(f, &Kinematics::new(f))
    }

    fn stress_and_tangent(&self, f: &Mat3) -> (Mat3, Tangent) {
        let k = Kinematics::new(f);
        (self.stress_from(&k), self.tangent_from(f, &k))
    }

    #[inline(always)]
    fn energy_and_stress(&self, f: &Mat3) -> (f64, Mat3) {
        let k = Kinematics::new(f);
        (self.energy_from(&k), self.stress_from(&k))
    }

    fn energy_stress_tangent(&self, f: &Mat3) -> (f64, Mat3, Tangent) {
        let k = Kinematics::new(f);
        (
            self.energy_from(&k),
            self.stress_from(&k),
            self.tangent_from(f, &k),
        )
    }

    #[inline(always)]
    fn energy_stress_separable_tangent(&self, f: &Mat3) -> Option<(f64, Mat3, SeparableTangent)> {
        let k = Kinematics::new(f);
        Some((
            self.energy_from(&k),
            self.stress_from(&k),
            self.separable_from(&k),
        ))
    }

    /// The exact tangent (the law's definite tangent is the exact one).
    #[inline(always)]
    fn energy_stress_definite_separable_tangent(
        &self,
        f: &Mat3,
    ) -> Option<(f64, Mat3, SeparableTangent)> {
        self.energy_stress_separable_tangent(f)
    }

    /// As point by point, with the powers of [`lane_powers`].
    #[inline(always)]
    fn energies_and_stresses(&self, fs: &[Mat3], out: &mut [(f64, Mat3)]) {
        for_each_kinematics(fs, out, |k, o| {
            *o = (self.energy_from(k), self.stress_from(k));
        });
    }

    /// As point by point, with the powers of [`lane_powers`].
    #[inline(always)]
    fn energy_stress_separable_tangents(&self, fs: &[Mat3], out: &mut [SeparableEvaluation]) {
        for_each_kinematics(fs, out, |k, o| {
            *o = Some((
                self.energy_from(k),
                self.stress_from(k),
                self.separable_from(k),
            ));
        });
    }

    /// The exact tangent's, [`Material::energy_stress_separable_tangents`].
    #[inline(always)]
    fn energy_stress_definite_separable_tangents(
        &self,
        fs: &[Mat3],
        out: &mut [SeparableEvaluation],
    ) {
        self.energy_stress_separable_tangents(fs, out)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn j_to_the_minus_two_thirds_near_one_matches_cbrt() {
        // both tiers of Newton steps, their joint at 0.02 and the edge at 0.2
        for k in -20000..=20000 {
            let j = 1.0 + 1e-5 * f64::from(k);
            let c = j.cbrt();
            let reference = 1.0 / (c * c);
            let fast = j_pow_minus_two_thirds(j);
            assert!(
                (fast - reference).abs() <= 4.0 * f64::EPSILON * reference,
                "J = {j}: {fast} vs {reference}"
            );
        }
        for j in [0.5, 0.79, 1.21, 2.0, -0.5] {
            let c = f64::cbrt(j);
            assert_eq!(j_pow_minus_two_thirds(j), 1.0 / (c * c));
        }
    }

    /// The lanes' powers are the point-by-point ones, bit for bit, in
    /// every tier (and for inverted, singular and non-finite J), for
    /// whole and partial batches.
    #[test]
    fn lane_powers_are_the_pointwise_powers() {
        let js = [
            1.0,
            1.013,
            0.985,
            1.02,
            1.0200001,
            0.93,
            1.15,
            0.8,
            1.2,
            0.79,
            1.21,
            3.0,
            0.3,
            0.0,
            -0.4,
            -1.0,
            f64::NAN,
            f64::INFINITY,
            1e-300,
            1.0 - 1e-12,
        ];
        for len in [1, 5, LANES] {
            for start in 0..js.len() - len {
                let fs: Vec<Mat3> = js[start..start + len]
                    .iter()
                    .map(|&j| Mat3::from_diagonal(&Vector3::new(j, 1.0, 1.0)))
                    .collect();
                let (j, a) = lane_powers(&fs);
                for (l, f) in fs.iter().enumerate() {
                    let jl = f.determinant();
                    assert_eq!(j[l].to_bits(), jl.to_bits(), "J of lane {l}");
                    let pointwise = j_pow_minus_two_thirds(jl);
                    assert_eq!(
                        a[l].to_bits(),
                        pointwise.to_bits(),
                        "J = {jl}: {} vs {pointwise}",
                        a[l]
                    );
                }
            }
        }
    }

    use super::*;
    use crate::material::testing::{check_consistency, Rng};
    use nalgebra::Vector3;

    fn material() -> MooneyRivlin {
        MooneyRivlin {
            c10: 1.0e3,
            c20: 3.0e2,
            bulk: 2.0e4,
        }
    }

    /// The test material and a neo-Hookean, nearly incompressible one.
    fn materials() -> [MooneyRivlin; 2] {
        [
            material(),
            MooneyRivlin {
                c10: 1.0e3,
                c20: 0.0,
                bulk: 1.0e7,
            },
        ]
    }

    #[test]
    fn separable_tangent_is_the_tangent() {
        // independent expressions (module docs): to round-off, also inverted
        let mut rng = Rng::new(15);
        for m in materials() {
            for n in 0..100 {
                let mut f = rng.deformation(0.4, 2.2);
                if n % 5 == 0 {
                    f.column_mut(1).neg_mut();
                }
                let (w, p, t) = m.energy_stress_tangent(&f);
                let (ws, ps, ts) = m.energy_stress_separable_tangent(&f).unwrap();
                assert_eq!((w, p), (ws, ps));
                assert_eq!(ts, m.separable_tangent(&f));
                let err = (ts.to_tangent() - t).norm() / t.norm();
                assert!(err <= 1e-12, "rel err {err:e} at F = {f}");
                let def = m.energy_stress_definite_separable_tangent(&f).unwrap();
                assert_eq!(def, (ws, ps, ts));
            }
        }
    }

    #[test]
    fn rest_state_is_stress_free() {
        let m = material();
        assert!(m.energy_density(&Mat3::identity()).abs() < 1e-12);
        assert!(m.first_piola(&Mat3::identity()).norm() < 1e-12);
    }

    #[test]
    fn rigid_rotation_gives_zero_stress() {
        let m = material();
        let mut rng = Rng::new(11);
        for _ in 0..50 {
            let q = rng.rotation(std::f64::consts::PI);
            assert!(m.first_piola(&q).norm() < 1e-10 * m.c10);
            assert!(m.energy_density(&q).abs() < 1e-10 * m.c10);
        }
    }

    #[test]
    fn fd_consistency_large_deformations() {
        let mut rng = Rng::new(12);
        for m in materials() {
            for _ in 0..60 {
                let f = rng.deformation(0.4, 2.2);
                check_consistency(&m, &f, m.c10);
            }
        }
    }

    #[test]
    fn fd_consistency_inverted() {
        // The energy is smooth through J < 0 with the real cube root.
        let m = material();
        let mut rng = Rng::new(13);
        for _ in 0..20 {
            let mut f = rng.deformation(0.5, 1.5);
            f.column_mut(1).neg_mut();
            check_consistency(&m, &f, m.c10);
        }
    }

    /// Nominal stress of the compressible model in uniaxial stretch `l` with
    /// the lateral stretch solved for `P22 = 0` by bisection.
    fn uniaxial_nominal_stress(m: &MooneyRivlin, l: f64) -> (f64, f64) {
        let p22 = |t: f64| m.first_piola(&Mat3::from_diagonal(&Vector3::new(l, t, t)))[(1, 1)];
        let (mut lo, mut hi) = (0.2, 3.0);
        assert!(p22(lo) < 0.0 && p22(hi) > 0.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if p22(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let t = 0.5 * (lo + hi);
        let p = m.first_piola(&Mat3::from_diagonal(&Vector3::new(l, t, t)));
        assert!(p[(1, 1)].abs() < 1e-9 * p[(0, 0)].abs().max(m.c10));
        assert!(p[(2, 2)].abs() < 1e-9 * p[(0, 0)].abs().max(m.c10));
        (p[(0, 0)], t)
    }

    #[test]
    fn uniaxial_stretch_matches_incompressible_analytic() {
        let (c10, c20) = (1.0e3, 4.0e2);
        let m = MooneyRivlin {
            c10,
            c20,
            bulk: 1.0e4 * c10,
        };
        for l in [0.6, 0.8, 1.1, 1.5, 2.0] {
            let (p11, t) = uniaxial_nominal_stress(&m, l);
            let i1 = l * l + 2.0 / l;
            let analytic = 2.0 * (l - l.powi(-2)) * (c10 + 2.0 * c20 * (i1 - 3.0));
            // the law is compressible (κ = 1e4 c10): it departs from the
            // incompressible closed form by O(P/κ), measured 0.2-1.4 P/κ
            let rel = (p11 - analytic).abs() / analytic.abs();
            let tol = 3.0 * analytic.abs() / m.bulk;
            assert!(
                rel < tol,
                "λ = {l}: P11 {p11} vs {analytic} ({rel:.2e} > {tol:.2e})"
            );
            assert!((t - l.powf(-0.5)).abs() < 1e-2 * t, "lateral stretch {t}");
        }
    }
}
