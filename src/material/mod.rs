//! Hyperelastic materials: strain energy density `W(F)`, first Piola-Kirchhoff
//! stress `P = ∂W/∂F` and its exact derivative `∂P/∂F`.
//!
//! Units (SI): `F` is dimensionless, `W` is J/m^3 (energy per *reference*
//! volume), `P` and all moduli are Pa, the tangent `∂P/∂F` is Pa.
//!
//! The tangent is stored as a 9×9 matrix acting on `vec(F)`, with the
//! column-major index `i + 3*j` for `F[(i, j)]` (the order of nalgebra's
//! storage), so that `vec(dP) = T · vec(dF)`. Because `T` is the Hessian of
//! `W`, it is symmetric; implementations return it exactly symmetric.
//!
//! Models:
//! - [`CorotatedLinear`]: `W = μ‖F − R‖² + (λ/2)(tr S − 3)²` with the polar
//!   decomposition `F = R S` (see [`corotated`]);
//! - [`MooneyRivlin`]: `W = C10 (Ī1 − 3) + C20 (Ī1 − 3)² + (κ/2)(J − 1)²`
//!   (see [`mooney_rivlin`]).
//!
//! [`MaterialSpec`] is the serialisable description used in model files; it
//! also implements [`Material`] by a `match` (no allocation), and
//! [`MaterialSpec::build`] gives a boxed trait object.
//!
//! ## Separable tangents
//!
//! Both laws' tangents (the corotated one in its warped, definite form) are
//! sums of a few simple 4th-order tensors of 3×3 matrices,
//!
//! ```text
//! T = σ 𝕀 + Σ_{m,n<r} c_mn M_m ⊗ M_n + τ 𝒮(M_s)         r ≤ 2, c symmetric
//! 𝕀[(i,j),(k,l)] = δ_ik δ_jl,  (A ⊗ B)[(i,j),(k,l)] = A_ij B_kl,
//! 𝒮(N)[(i,j),(k,l)] = N_il N_kj          (𝒮(N) : dF = N dFᵀ N)
//! ```
//!
//! ([`SeparableTangent`]). Contracted with two shape-function gradients, as
//! an element stiffness block `K_ab[i,k] = Σ_jl T[(i,j),(k,l)] g_a,j g_b,l`
//! needs, each term becomes a 3×3 outer product of 3-vectors:
//!
//! ```text
//! K_ab = σ (g_a · g_b) I + Σ_mn c_mn (M_m g_a)(M_n g_b)ᵀ + τ (M_s g_b)(M_s g_a)ᵀ
//! ```
//!
//! so the element never forms the 9×9 tangent (see `element::internal_force`).
//! [`Material::energy_stress_separable_tangent`] (and its definite twin)
//! return this form where a law has one; the default is `None`, and callers
//! use the 9×9 [`Tangent`].

#![forbid(unsafe_code)]

pub mod corotated;
mod horn;
pub mod mooney_rivlin;
#[cfg(test)]
pub(crate) mod testing;

pub use corotated::CorotatedLinear;
pub use mooney_rivlin::MooneyRivlin;

/// A 3×3 real matrix (deformation gradient, stress).
pub type Mat3 = nalgebra::Matrix3<f64>;

/// `∂P/∂F` as a 9×9 matrix; `vec(F)` index = `i + 3*j` for `F[(i, j)]`
/// (column-major, like nalgebra's storage). Unit: Pa.
pub type Tangent = nalgebra::SMatrix<f64, 9, 9>;

/// Index of `F[(i, j)]` in `vec(F)`.
#[inline]
pub const fn vec_index(i: usize, j: usize) -> usize {
    i + 3 * j
}

/// Cofactor matrix `cof(F) = ∂ det F / ∂F = det(F) F^(−T)`, columns
/// `f₁ × f₂`, `f₂ × f₀`, `f₀ × f₁` of the columns `f_i` of `F`.
pub fn cofactor(f: &Mat3) -> Mat3 {
    let (c0, c1, c2) = (f.column(0), f.column(1), f.column(2));
    let mut cof = Mat3::zeros();
    cof.set_column(0, &c1.cross(&c2));
    cof.set_column(1, &c2.cross(&c0));
    cof.set_column(2, &c0.cross(&c1));
    cof
}

/// A tangent `∂P/∂F` in the separable form of the module docs:
/// `T = σ 𝕀 + Σ_{m,n<rank} c_mn M_m ⊗ M_n + τ 𝒮(M_s)`. Units: `σ`, `c`, `τ`
/// in Pa times whatever makes `c_mn M_m ⊗ M_n` and `τ 𝒮` Pa.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeparableTangent {
    /// `σ`, the coefficient of the identity `𝕀`.
    pub identity: f64,
    /// Number `r ≤ 2` of basis matrices used.
    pub rank: usize,
    /// The basis matrices `M_m` (entries past `rank` unused).
    pub basis: [Mat3; 2],
    /// The symmetric coefficients `c_mn`.
    pub coefficients: [[f64; 2]; 2],
    /// `τ`, the coefficient of the swap term `𝒮(M_s)`.
    pub swap: f64,
    /// `s < rank`, which basis matrix the swap term uses.
    pub swap_index: usize,
    /// Whether `M_0` is orthogonal (to round-off): then
    /// `(M_0 g_a) · (M_0 g_b) = g_a · g_b`, and the element contraction may
    /// take the identity term's node products from those of the basis
    /// term (`element::force`).
    pub orthogonal_basis: bool,
}

impl SeparableTangent {
    /// The 9×9 tangent (exactly symmetric).
    pub fn to_tangent(&self) -> Tangent {
        let mut t = Tangent::zeros();
        let ns = &self.basis[self.swap_index];
        for l in 0..3 {
            for k in 0..3 {
                let q = vec_index(k, l);
                for j in 0..3 {
                    for i in 0..3 {
                        let p = vec_index(i, j);
                        let mut v = self.swap * ns[(i, l)] * ns[(k, j)];
                        for m in 0..self.rank {
                            for n in 0..self.rank {
                                v += self.coefficients[m][n]
                                    * self.basis[m][(i, j)]
                                    * self.basis[n][(k, l)];
                            }
                        }
                        if p == q {
                            v += self.identity;
                        }
                        t[(p, q)] = v;
                    }
                }
            }
        }
        0.5 * (t + t.transpose())
    }
}

/// A hyperelastic material law.
pub trait Material: Send + Sync {
    /// Strain energy per reference volume `W(F)`, J/m^3.
    fn energy_density(&self, f: &Mat3) -> f64;

    /// First Piola-Kirchhoff stress `P = ∂W/∂F`, Pa.
    fn first_piola(&self, f: &Mat3) -> Mat3;

    /// `∂P/∂F` (exact, consistent with [`Material::first_piola`]), Pa.
    fn tangent(&self, f: &Mat3) -> Tangent;

    /// `(P, ∂P/∂F)` at once; override to share work.
    fn stress_and_tangent(&self, f: &Mat3) -> (Mat3, Tangent) {
        (self.first_piola(f), self.tangent(f))
    }

    /// `(W, P)` at once; override to share work.
    fn energy_and_stress(&self, f: &Mat3) -> (f64, Mat3) {
        (self.energy_density(f), self.first_piola(f))
    }

    /// `(W, P, ∂P/∂F)` at once; override to share work.
    fn energy_stress_tangent(&self, f: &Mat3) -> (f64, Mat3, Tangent) {
        let (p, t) = self.stress_and_tangent(f);
        (self.energy_density(f), p, t)
    }

    /// `(W, P, T)` with `T` a positive-semidefinite approximation of `∂P/∂F`
    /// where the exact tangent can be indefinite (corotated elasticity under
    /// compression); the integrator's step matrix uses it so that the KKT
    /// velocity block stays positive definite. Default: the exact tangent.
    fn energy_stress_definite_tangent(&self, f: &Mat3) -> (f64, Mat3, Tangent) {
        self.energy_stress_tangent(f)
    }

    /// `(W, P, T)` with `T` = the exact tangent of
    /// [`Material::energy_stress_tangent`] in [`SeparableTangent`] form
    /// (equal to round-off), or `None` if the law has no such form (then use
    /// [`Material::energy_stress_tangent`]). Default: `None`.
    fn energy_stress_separable_tangent(&self, f: &Mat3) -> Option<(f64, Mat3, SeparableTangent)> {
        let _ = f;
        None
    }

    /// `(W, P, T)` with `T` = the tangent of
    /// [`Material::energy_stress_definite_tangent`] in [`SeparableTangent`]
    /// form, or `None`. Default: `None` (not the exact separable tangent, so
    /// that a law overriding only the definite 9×9 tangent stays correct; a
    /// law whose definite tangent is the exact one overrides both).
    fn energy_stress_definite_separable_tangent(
        &self,
        f: &Mat3,
    ) -> Option<(f64, Mat3, SeparableTangent)> {
        let _ = f;
        None
    }

    /// [`Material::energy_stress_separable_tangent`] at each of `fs`, into
    /// `out` (as long). Default: point by point; a law evaluates several
    /// points at once where that is faster, with the same results.
    #[inline(always)]
    fn energy_stress_separable_tangents(&self, fs: &[Mat3], out: &mut [SeparableEvaluation]) {
        for (f, o) in fs.iter().zip(out) {
            *o = self.energy_stress_separable_tangent(f);
        }
    }

    /// [`Material::energy_and_stress`] at each of `fs`, into `out`, as
    /// [`Material::energy_stress_separable_tangents`].
    #[inline(always)]
    fn energies_and_stresses(&self, fs: &[Mat3], out: &mut [(f64, Mat3)]) {
        for (f, o) in fs.iter().zip(out) {
            *o = self.energy_and_stress(f);
        }
    }

    /// [`Material::energy_stress_definite_separable_tangent`] at each of
    /// `fs`, as [`Material::energy_stress_separable_tangents`].
    #[inline(always)]
    fn energy_stress_definite_separable_tangents(
        &self,
        fs: &[Mat3],
        out: &mut [SeparableEvaluation],
    ) {
        for (f, o) in fs.iter().zip(out) {
            *o = self.energy_stress_definite_separable_tangent(f);
        }
    }
}

/// `(W, P, T)` of a law with a separable tangent at one point, or `None`.
pub type SeparableEvaluation = Option<(f64, Mat3, SeparableTangent)>;

/// A material whose tangent is its [`Material::energy_stress_definite_tangent`]
/// (energy and stress unchanged): what the integrator assembles.
pub struct Definite<'a, M: Material + ?Sized>(pub &'a M);

impl<M: Material + ?Sized> Material for Definite<'_, M> {
    fn energy_density(&self, f: &Mat3) -> f64 {
        self.0.energy_density(f)
    }
    fn first_piola(&self, f: &Mat3) -> Mat3 {
        self.0.first_piola(f)
    }
    fn tangent(&self, f: &Mat3) -> Tangent {
        self.0.energy_stress_definite_tangent(f).2
    }
    fn energy_and_stress(&self, f: &Mat3) -> (f64, Mat3) {
        self.0.energy_and_stress(f)
    }
    fn energy_stress_tangent(&self, f: &Mat3) -> (f64, Mat3, Tangent) {
        self.0.energy_stress_definite_tangent(f)
    }
    fn energy_stress_separable_tangent(&self, f: &Mat3) -> Option<(f64, Mat3, SeparableTangent)> {
        self.0.energy_stress_definite_separable_tangent(f)
    }
    fn energy_stress_definite_separable_tangent(
        &self,
        f: &Mat3,
    ) -> Option<(f64, Mat3, SeparableTangent)> {
        self.0.energy_stress_definite_separable_tangent(f)
    }
    #[inline(always)]
    fn energies_and_stresses(&self, fs: &[Mat3], out: &mut [(f64, Mat3)]) {
        self.0.energies_and_stresses(fs, out)
    }
    #[inline(always)]
    fn energy_stress_separable_tangents(&self, fs: &[Mat3], out: &mut [SeparableEvaluation]) {
        self.0.energy_stress_definite_separable_tangents(fs, out)
    }
    #[inline(always)]
    fn energy_stress_definite_separable_tangents(
        &self,
        fs: &[Mat3],
        out: &mut [SeparableEvaluation],
    ) {
        self.0.energy_stress_definite_separable_tangents(fs, out)
    }
}

/// Serialisable description of a material, as written in model files.
///
/// JSON form: `{"type": "corotated_linear", "young": 1e4, "poisson": 0.45}` or
/// `{"type": "mooney_rivlin", "c10": 1e3, "c20": 0.0, "bulk": 1e5}`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum MaterialSpec {
    /// Corotated linear elasticity: Young's modulus `young` (Pa) and
    /// Poisson's ratio `poisson` (dimensionless).
    CorotatedLinear { young: f64, poisson: f64 },
    /// Mooney-Rivlin (deviatoric `c10`, `c20`, Pa) with a volumetric penalty
    /// of bulk modulus `bulk` (κ, Pa).
    MooneyRivlin { c10: f64, c20: f64, bulk: f64 },
}

impl MaterialSpec {
    /// Checks the parameters: all finite, `young > 0`, `-1 < poisson < 0.5`,
    /// `c10 > 0`, `c20 >= 0`, `bulk >= 0`.
    pub fn validate(&self) -> Result<(), String> {
        fn check(name: &str, value: f64, ok: bool, rule: &str) -> Result<(), String> {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(format!(
                    "material parameter `{name}` = {value} must be finite and {rule}"
                ))
            }
        }
        match *self {
            MaterialSpec::CorotatedLinear { young, poisson } => {
                check("young", young, young > 0.0, "> 0 Pa")?;
                check(
                    "poisson",
                    poisson,
                    poisson > -1.0 && poisson < 0.5,
                    "in (-1, 0.5)",
                )
            }
            MaterialSpec::MooneyRivlin { c10, c20, bulk } => {
                check("c10", c10, c10 > 0.0, "> 0 Pa")?;
                check("c20", c20, c20 >= 0.0, ">= 0 Pa")?;
                check("bulk", bulk, bulk >= 0.0, ">= 0 Pa")
            }
        }
    }

    /// The same material with every modulus (Pa) multiplied by `factor`
    /// (dimensionless; activation stiffening uses `1 + 9a`). Poisson's
    /// ratio is unchanged. Does not validate.
    pub fn scaled(&self, factor: f64) -> MaterialSpec {
        match *self {
            MaterialSpec::CorotatedLinear { young, poisson } => MaterialSpec::CorotatedLinear {
                young: young * factor,
                poisson,
            },
            MaterialSpec::MooneyRivlin { c10, c20, bulk } => MaterialSpec::MooneyRivlin {
                c10: c10 * factor,
                c20: c20 * factor,
                bulk: bulk * factor,
            },
        }
    }

    /// A boxed material for this description. For a non-allocating
    /// evaluation use the spec itself: it implements [`Material`].
    pub fn build(&self) -> Box<dyn Material> {
        match *self {
            MaterialSpec::CorotatedLinear { young, poisson } => {
                Box::new(CorotatedLinear::from_young_poisson(young, poisson))
            }
            MaterialSpec::MooneyRivlin { c10, c20, bulk } => {
                Box::new(MooneyRivlin { c10, c20, bulk })
            }
        }
    }
}

/// Dispatches to the concrete law; building the law is a few flops.
macro_rules! dispatch {
    ($spec:expr, $m:ident => $body:expr) => {
        match *$spec {
            MaterialSpec::CorotatedLinear { young, poisson } => {
                let $m = CorotatedLinear::from_young_poisson(young, poisson);
                $body
            }
            MaterialSpec::MooneyRivlin { c10, c20, bulk } => {
                let $m = MooneyRivlin { c10, c20, bulk };
                $body
            }
        }
    };
}

impl Material for MaterialSpec {
    fn energy_density(&self, f: &Mat3) -> f64 {
        dispatch!(self, m => m.energy_density(f))
    }
    fn first_piola(&self, f: &Mat3) -> Mat3 {
        dispatch!(self, m => m.first_piola(f))
    }
    fn tangent(&self, f: &Mat3) -> Tangent {
        dispatch!(self, m => m.tangent(f))
    }
    fn stress_and_tangent(&self, f: &Mat3) -> (Mat3, Tangent) {
        dispatch!(self, m => m.stress_and_tangent(f))
    }
    fn energy_and_stress(&self, f: &Mat3) -> (f64, Mat3) {
        dispatch!(self, m => m.energy_and_stress(f))
    }
    fn energy_stress_tangent(&self, f: &Mat3) -> (f64, Mat3, Tangent) {
        dispatch!(self, m => m.energy_stress_tangent(f))
    }
    fn energy_stress_definite_tangent(&self, f: &Mat3) -> (f64, Mat3, Tangent) {
        dispatch!(self, m => m.energy_stress_definite_tangent(f))
    }
    fn energy_stress_separable_tangent(&self, f: &Mat3) -> Option<(f64, Mat3, SeparableTangent)> {
        dispatch!(self, m => m.energy_stress_separable_tangent(f))
    }
    fn energy_stress_definite_separable_tangent(
        &self,
        f: &Mat3,
    ) -> Option<(f64, Mat3, SeparableTangent)> {
        dispatch!(self, m => m.energy_stress_definite_separable_tangent(f))
    }
    #[inline(always)]
    fn energies_and_stresses(&self, fs: &[Mat3], out: &mut [(f64, Mat3)]) {
        dispatch!(self, m => m.energies_and_stresses(fs, out))
    }
    #[inline(always)]
    fn energy_stress_separable_tangents(&self, fs: &[Mat3], out: &mut [SeparableEvaluation]) {
        dispatch!(self, m => m.energy_stress_separable_tangents(fs, out))
    }
    #[inline(always)]
    fn energy_stress_definite_separable_tangents(
        &self,
        fs: &[Mat3],
        out: &mut [SeparableEvaluation],
    ) {
        dispatch!(self, m => m.energy_stress_definite_separable_tangents(fs, out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::testing::Rng;

    #[test]
    fn spec_serde_round_trip_uses_snake_case_tag() {
        let spec = MaterialSpec::MooneyRivlin {
            c10: 1.0e3,
            c20: 5.0,
            bulk: 1.0e5,
        };
        let json = serde_json::to_string(&spec).unwrap();
        assert!(json.contains("\"type\":\"mooney_rivlin\""), "{json}");
        assert_eq!(serde_json::from_str::<MaterialSpec>(&json).unwrap(), spec);
        let co: MaterialSpec =
            serde_json::from_str(r#"{"type":"corotated_linear","young":2e4,"poisson":0.3}"#)
                .unwrap();
        assert_eq!(
            co,
            MaterialSpec::CorotatedLinear {
                young: 2e4,
                poisson: 0.3
            }
        );
    }

    #[test]
    fn validate_accepts_good_and_rejects_bad_parameters() {
        let good = [
            MaterialSpec::CorotatedLinear {
                young: 1e4,
                poisson: 0.49,
            },
            MaterialSpec::CorotatedLinear {
                young: 1e4,
                poisson: -0.9,
            },
            MaterialSpec::MooneyRivlin {
                c10: 1e3,
                c20: 0.0,
                bulk: 0.0,
            },
        ];
        for spec in &good {
            assert_eq!(spec.validate(), Ok(()), "{spec:?}");
        }
        let bad = [
            (
                MaterialSpec::CorotatedLinear {
                    young: 0.0,
                    poisson: 0.3,
                },
                "young",
            ),
            (
                MaterialSpec::CorotatedLinear {
                    young: 1e4,
                    poisson: 0.5,
                },
                "poisson",
            ),
            (
                MaterialSpec::CorotatedLinear {
                    young: f64::NAN,
                    poisson: 0.3,
                },
                "young",
            ),
            (
                MaterialSpec::MooneyRivlin {
                    c10: 0.0,
                    c20: 0.0,
                    bulk: 1.0,
                },
                "c10",
            ),
            (
                MaterialSpec::MooneyRivlin {
                    c10: 1.0,
                    c20: -1.0,
                    bulk: 1.0,
                },
                "c20",
            ),
            (
                MaterialSpec::MooneyRivlin {
                    c10: 1.0,
                    c20: 0.0,
                    bulk: f64::INFINITY,
                },
                "bulk",
            ),
        ];
        for (spec, name) in &bad {
            let err = spec.validate().unwrap_err();
            assert!(err.contains(name), "{spec:?}: {err}");
        }
    }

    #[test]
    fn scaled_multiplies_moduli_and_stress() {
        let f = Mat3::new(1.2, 0.1, 0.0, -0.2, 0.9, 0.3, 0.05, 0.0, 1.1);
        let specs = [
            MaterialSpec::CorotatedLinear {
                young: 1e4,
                poisson: 0.3,
            },
            MaterialSpec::MooneyRivlin {
                c10: 1e3,
                c20: 2e2,
                bulk: 1e4,
            },
        ];
        for spec in &specs {
            let s = spec.scaled(10.0);
            let (p, p10) = (spec.first_piola(&f), s.first_piola(&f));
            assert!((p10 - 10.0 * p).norm() <= 1e-12 * p10.norm(), "{spec:?}");
            let w = spec.energy_density(&f);
            assert!((s.energy_density(&f) - 10.0 * w).abs() <= 1e-12 * w.abs());
        }
    }

    /// One spec of each law.
    fn both_laws() -> [MaterialSpec; 2] {
        [
            MaterialSpec::CorotatedLinear {
                young: 3e4,
                poisson: 0.4,
            },
            MaterialSpec::MooneyRivlin {
                c10: 1e3,
                c20: 1e2,
                bulk: 1e5,
            },
        ]
    }

    #[test]
    fn separable_tangents_dispatch_and_match_the_9x9_ones() {
        let f = Mat3::new(1.1, 0.2, 0.0, -0.1, 0.95, 0.3, 0.0, 0.1, 1.05);
        for spec in both_laws() {
            let boxed = spec.build();
            // the definite forms, directly, through the spec and through Definite
            let (w, p, t) = spec.energy_stress_definite_tangent(&f);
            let def = Definite(boxed.as_ref());
            for form in [
                spec.energy_stress_definite_separable_tangent(&f),
                boxed.energy_stress_definite_separable_tangent(&f),
                def.energy_stress_separable_tangent(&f),
                def.energy_stress_definite_separable_tangent(&f),
            ] {
                let (ws, ps, ts) = form.expect("both laws have a separable definite tangent");
                assert_eq!((ws, ps), (w, p), "{spec:?}");
                let ts = ts.to_tangent();
                assert!((ts - t).norm() <= 1e-12 * t.norm(), "{spec:?}");
            }
            // the exact forms
            let t = spec.tangent(&f);
            match spec.energy_stress_separable_tangent(&f) {
                Some((_, _, ts)) => {
                    assert!((ts.to_tangent() - t).norm() <= 1e-12 * t.norm(), "{spec:?}")
                }
                None => assert!(matches!(spec, MaterialSpec::CorotatedLinear { .. })),
            }
        }
    }

    /// The batch evaluations (the corotated law's interleaved rotations)
    /// give the bits of point-by-point calls, through the spec and
    /// `Definite`: a full batch of 8 and a tail of 3, each with an `F` whose
    /// rotation falls back to the SVD (a mirror).
    #[test]
    fn batch_evaluations_give_the_bits_of_single_points() {
        let mut rng = Rng::new(21);
        let mut fs: Vec<Mat3> = (0..11)
            .map(|_| rng.rotation(3.0) * rng.deformation(0.2, 1.4))
            .collect();
        for i in [5, 9] {
            fs[i] = Mat3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, -1.0));
        }
        let bits = |v: &dyn std::fmt::Debug| format!("{v:?}");
        for spec in both_laws() {
            let def = Definite(&spec);
            let mut separable = vec![None; fs.len()];
            def.energy_stress_separable_tangents(&fs, &mut separable);
            let mut plain = vec![(0.0, Mat3::zeros()); fs.len()];
            def.energies_and_stresses(&fs, &mut plain);
            for (i, f) in fs.iter().enumerate() {
                let one = def.energy_stress_separable_tangent(f);
                assert!(one.is_some(), "{spec:?}");
                assert_eq!(bits(&separable[i]), bits(&one), "{spec:?}, point {i}");
                assert_eq!(
                    bits(&plain[i]),
                    bits(&def.energy_and_stress(f)),
                    "{spec:?}, point {i}"
                );
            }
        }
    }

    #[test]
    fn spec_dispatch_matches_built_material() {
        let f = Mat3::new(1.1, 0.2, 0.0, -0.1, 0.95, 0.3, 0.0, 0.1, 1.05);
        for spec in both_laws() {
            let boxed = spec.build();
            assert_eq!(boxed.energy_density(&f), spec.energy_density(&f));
            assert_eq!(boxed.first_piola(&f), spec.first_piola(&f));
            let (w, p, t) = spec.energy_stress_tangent(&f);
            assert_eq!(w, boxed.energy_density(&f));
            assert_eq!(p, boxed.first_piola(&f));
            assert_eq!(t, boxed.tangent(&f));
        }
    }

    #[test]
    fn validate_rejects_a_negative_bulk_modulus_and_poisson_at_minus_one() {
        // documented: bulk >= 0, -1 < poisson
        for bulk in [-1e-3, -1.0, -1e4] {
            let spec = MaterialSpec::MooneyRivlin {
                c10: 1e3,
                c20: 0.0,
                bulk,
            };
            let err = spec.validate().unwrap_err();
            assert!(err.contains("bulk"), "{spec:?}: {err}");
        }
        let spec = MaterialSpec::CorotatedLinear {
            young: 1e4,
            poisson: -1.0,
        };
        assert!(spec.validate().unwrap_err().contains("poisson"));
    }
}
