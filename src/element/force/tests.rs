//! Tests of the element force and stiffness: finite differences, patch
//! tests, rigid motions and uniaxial stretch.

use super::*;
use crate::element::testing::{affine, deformed, distorted_hex, distorted_tet, unit_cube};
use crate::element::{hex8, rest_quadrature, ElementKind};
use crate::material::testing::Rng;
use crate::material::{CorotatedLinear, MooneyRivlin};
use crate::material::{SeparableTangent, Tangent};

fn materials() -> Vec<Box<dyn Material>> {
    vec![
        Box::new(CorotatedLinear::from_young_poisson(2.0e4, 0.45)),
        Box::new(MooneyRivlin {
            c10: 1.0e3,
            c20: 2.0e2,
            bulk: 3.0e4,
        }),
    ]
}

fn eval(
    qps: &[QuadPoint],
    x: &[Vector3<f64>],
    m: &dyn Material,
    with_k: bool,
) -> (f64, Vec<Vector3<f64>>, DMatrix<f64>) {
    let n = x.len();
    let mut f = vec![Vector3::zeros(); n];
    let mut k = DMatrix::zeros(3 * n, 3 * n);
    let w = internal_force(qps, x, m, &mut f, with_k.then_some(&mut k));
    (w, f, k)
}

fn perturbed(x: &[Vector3<f64>], a: usize, i: usize, h: f64) -> Vec<Vector3<f64>> {
    let mut y = x.to_vec();
    y[a][i] += h;
    y
}

#[test]
fn force_and_stiffness_match_finite_differences() {
    let mut rng = Rng::new(61);
    for m in materials() {
        for (kind, rest) in [
            (ElementKind::Hex8, distorted_hex(&mut rng, 0.2)),
            (ElementKind::Tet4, distorted_tet(&mut rng, 0.2)),
        ] {
            let qps = rest_quadrature(kind, &rest).unwrap();
            for _ in 0..3 {
                let x = deformed(&mut rng, &rest, 0.1);
                let (_, f, k) = eval(&qps, &x, m.as_ref(), true);
                let (_, f_only, _) = eval(&qps, &x, m.as_ref(), false);
                let n = x.len();
                let h = 1e-6;
                let (mut ef, mut ek): (f64, f64) = (0.0, 0.0);
                for a in 0..n {
                    assert!((f[a] - f_only[a]).norm() <= 1e-13 * f[a].norm().max(1.0));
                    for i in 0..3 {
                        let (xp, xm) = (perturbed(&x, a, i, h), perturbed(&x, a, i, -h));
                        let (wp, fp, _) = eval(&qps, &xp, m.as_ref(), false);
                        let (wm, fm, _) = eval(&qps, &xm, m.as_ref(), false);
                        ef = ef.max(((wp - wm) / (2.0 * h) + f[a][i]).abs());
                        for b in 0..n {
                            for kk in 0..3 {
                                let fd = -(fp[b][kk] - fm[b][kk]) / (2.0 * h);
                                ek = ek.max((fd - k[(3 * b + kk, 3 * a + i)]).abs());
                            }
                        }
                    }
                }
                let f_scale = f.iter().map(|v| v.amax()).fold(0.0, f64::max);
                assert!(
                    ef <= 1e-6 * f_scale,
                    "{kind:?} force: {ef:e} vs {f_scale:e}"
                );
                assert!(
                    ek <= 1e-6 * k.amax(),
                    "{kind:?} stiffness: {ek:e} vs {:e}",
                    k.amax()
                );
                assert_eq!(k, k.transpose(), "stiffness must be exactly symmetric");
                // Accumulation: a second call adds the same again.
                let mut f2 = f.clone();
                let mut k2 = k.clone();
                internal_force(&qps, &x, m.as_ref(), &mut f2, Some(&mut k2));
                assert!((k2 - 2.0 * &k).amax() <= 1e-12 * k.amax());
                for (a, b) in f2.iter().zip(&f) {
                    assert!((a - 2.0 * b).norm() <= 1e-12 * f_scale);
                }
            }
        }
    }
}

#[test]
fn affine_deformation_gives_uniform_stress() {
    let mut rng = Rng::new(62);
    for m in materials() {
        let rest = distorted_hex(&mut rng, 0.25);
        let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
        let a = rng.deformation(0.7, 1.4);
        let x = affine(&rest, &a, &rng.vector(5.0));
        let pa = m.first_piola(&a);
        for qp in &qps {
            let p = m.first_piola(&deformation_gradient(qp, &x));
            assert!((p - pa).norm() <= 1e-10 * pa.norm());
        }
        let (_, f, _) = eval(&qps, &x, m.as_ref(), false);
        let sum: Vector3<f64> = f.iter().sum();
        assert!(sum.norm() <= 1e-10 * pa.norm());
    }
}

#[test]
fn affine_unit_cube_forces_are_consistent_tractions() {
    // For a cube of side 1 each face has ∫ N_a dA = 1/4 at its 4 nodes, so
    // f_a = −P Σ_faces(a) n / 4 = −P s_a / 4, s_a the node's natural coords.
    let mut rng = Rng::new(63);
    let rest = unit_cube();
    let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
    for m in materials() {
        let a = rng.deformation(0.7, 1.4);
        let x = affine(&rest, &a, &rng.vector(1.0));
        let p = m.first_piola(&a);
        let (_, f, _) = eval(&qps, &x, m.as_ref(), false);
        for (fa, s) in f.iter().zip(&hex8::NODES) {
            let expected = -0.25 * p * Vector3::from(*s);
            assert!((fa - expected).norm() <= 1e-10 * p.norm());
        }
    }
}

/// `∫ N_a N dA` over the face `ξ_d = sign` of a hex at rest (outward `N`),
/// exact with 2×2 Gauss for bilinear faces.
fn face_area_vectors(rest: &[Vector3<f64>], d: usize, sign: f64) -> Vec<Vector3<f64>> {
    let g = 1.0 / 3f64.sqrt();
    let (d1, d2) = ((d + 1) % 3, (d + 2) % 3);
    let mut out = vec![Vector3::zeros(); 8];
    for s in [-g, g] {
        for t in [-g, g] {
            let mut xi = [0.0; 3];
            (xi[d], xi[d1], xi[d2]) = (sign, s, t);
            let n = ElementKind::Hex8.shape(xi);
            let dn = ElementKind::Hex8.shape_grad_natural(xi);
            let (mut xs, mut xt) = (Vector3::zeros(), Vector3::zeros());
            for (xa, ga) in rest.iter().zip(&dn) {
                xs += xa * ga[d1];
                xt += xa * ga[d2];
            }
            let nda = sign * xs.cross(&xt);
            for (o, na) in out.iter_mut().zip(&n) {
                *o += nda * *na;
            }
        }
    }
    out
}

#[test]
fn two_hex_patch_shared_face_contributions_cancel() {
    // Two distorted hexes sharing the face x = 1. Under x = A X + c the
    // assembled forces equal the consistent tractions −P ∫ N_a N dA of the
    // *outer* boundary only: the shared face's contributions cancel.
    let mut rng = Rng::new(64);
    let mut grid = Vec::new(); // node (i, j, k) at index i + 3 (j + 2 k)
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..3 {
                grid.push(Vector3::new(i as f64, j as f64, k as f64) + rng.vector(0.2));
            }
        }
    }
    let id = |i: usize, j: usize, k: usize| i + 3 * (j + 2 * k);
    let elems: Vec<[usize; 8]> = (0..2)
        .map(|e| {
            hex8::NODES.map(|s| {
                id(
                    e + (s[0] > 0.0) as usize,
                    (s[1] > 0.0) as usize,
                    (s[2] > 0.0) as usize,
                )
            })
        })
        .collect();
    for m in materials() {
        let a = rng.deformation(0.7, 1.4);
        let c = rng.vector(1.0);
        let p = m.first_piola(&a);
        let mut assembled = vec![Vector3::zeros(); grid.len()];
        let mut traction = vec![Vector3::zeros(); grid.len()];
        for (e, conn) in elems.iter().enumerate() {
            let rest: Vec<_> = conn.iter().map(|&i| grid[i]).collect();
            let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
            let (_, f, _) = eval(&qps, &affine(&rest, &a, &c), m.as_ref(), false);
            for (&node, fa) in conn.iter().zip(&f) {
                assembled[node] += fa;
            }
            for d in 0..3 {
                for sign in [-1.0, 1.0] {
                    let shared = d == 0 && sign == if e == 0 { 1.0 } else { -1.0 };
                    if shared {
                        continue;
                    }
                    for (&node, v) in conn.iter().zip(face_area_vectors(&rest, d, sign)) {
                        traction[node] -= p * v;
                    }
                }
            }
        }
        for (node, (f, t)) in assembled.iter().zip(&traction).enumerate() {
            assert!(
                (f - t).norm() <= 1e-10 * p.norm(),
                "node {node}: {f} vs {t}"
            );
        }
        // the four shared-face nodes really do get an interface term per element
        assert!(traction[id(1, 0, 0)].norm() > 1e-3 * p.norm());
    }
}

#[test]
fn eight_hex_patch_interior_node_force_vanishes() {
    // 2×2×2 distorted hexes around one interior node: under an affine
    // deformation the assembled force on it is zero.
    let mut rng = Rng::new(65);
    let id = |i: usize, j: usize, k: usize| i + 3 * (j + 3 * k);
    let mut grid = Vec::new();
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..3 {
                grid.push(Vector3::new(i as f64, j as f64, k as f64) * 0.5 + rng.vector(0.12));
            }
        }
    }
    for m in materials() {
        let a = rng.deformation(0.7, 1.4);
        let c = rng.vector(1.0);
        let mut interior = Vector3::zeros();
        let mut scale: f64 = 0.0;
        for e in 0..8 {
            let (ei, ej, ek) = (e % 2, (e / 2) % 2, e / 4);
            let conn = hex8::NODES.map(|s| {
                id(
                    ei + (s[0] > 0.0) as usize,
                    ej + (s[1] > 0.0) as usize,
                    ek + (s[2] > 0.0) as usize,
                )
            });
            let rest: Vec<_> = conn.iter().map(|&i| grid[i]).collect();
            let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
            let (_, f, _) = eval(&qps, &affine(&rest, &a, &c), m.as_ref(), false);
            for (&node, fa) in conn.iter().zip(&f) {
                scale = scale.max(fa.norm());
                if node == id(1, 1, 1) {
                    interior += fa;
                }
            }
        }
        assert!(scale > 0.0);
        assert!(interior.norm() <= 1e-12 * scale, "{interior} vs {scale}");
    }
}

#[test]
fn rigid_motion_gives_zero_force() {
    let mut rng = Rng::new(66);
    for m in materials() {
        for (kind, rest) in [
            (ElementKind::Hex8, distorted_hex(&mut rng, 0.2)),
            (ElementKind::Tet4, distorted_tet(&mut rng, 0.2)),
        ] {
            let qps = rest_quadrature(kind, &rest).unwrap();
            let q = rng.rotation(std::f64::consts::PI);
            let x = affine(&rest, &q, &rng.vector(10.0));
            let (w, f, _) = eval(&qps, &x, m.as_ref(), false);
            assert!(w.abs() <= 1e-9, "{kind:?}: energy {w}");
            for fa in &f {
                assert!(fa.norm() <= 1e-9, "{kind:?}: force {fa}");
            }
        }
    }
}

#[test]
fn mooney_rivlin_cube_uniaxial_face_force() {
    // Unit cube stretched by l along x with the lateral stretch that makes
    // the material's P22 vanish; the reaction on the face X = 1 equals the
    // analytic incompressible nominal stress (area 1 m^2) within 3 P/κ.
    let (c10, c20) = (1.0e3, 3.0e2);
    let m = MooneyRivlin {
        c10,
        c20,
        bulk: 1.0e4 * c10,
    };
    let rest = unit_cube();
    let qps = rest_quadrature(ElementKind::Hex8, &rest).unwrap();
    for l in [0.7, 1.3, 1.8] {
        let f_of = |t: f64| Matrix3::from_diagonal(&Vector3::new(l, t, t));
        let (mut lo, mut hi) = (0.2, 3.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if m.first_piola(&f_of(mid))[(1, 1)] < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let x = affine(&rest, &f_of(0.5 * (lo + hi)), &Vector3::zeros());
        let (_, f, _) = eval(&qps, &x, &m, false);
        let reaction: f64 = rest
            .iter()
            .zip(&f)
            .filter(|(xr, _)| xr.x > 0.5)
            .map(|(_, fa)| -fa.x)
            .sum();
        let i1 = l * l + 2.0 / l;
        let analytic = 2.0 * (l - l.powi(-2)) * (c10 + 2.0 * c20 * (i1 - 3.0));
        // within the compressible law's O(P/κ) of the closed form (see the
        // material's uniaxial test)
        let rel = (reaction - analytic).abs() / analytic.abs();
        let tol = 3.0 * analytic.abs() / m.bulk;
        assert!(
            rel < tol,
            "λ = {l}: {reaction} vs {analytic} ({rel:.2e} > {tol:.2e})"
        );
        let lateral: f64 = f
            .iter()
            .zip(&rest)
            .filter(|(_, xr)| xr.y > 0.5)
            .map(|(fa, _)| fa.y)
            .sum();
        assert!(lateral.abs() < 1e-6 * analytic.abs());
    }
}

/// Hides a law's separable tangent, so that `internal_force` takes the
/// 9×9 path: the reference for the separable one.
struct NineByNine<'a>(&'a dyn Material);

impl Material for NineByNine<'_> {
    fn energy_density(&self, f: &Matrix3<f64>) -> f64 {
        self.0.energy_density(f)
    }
    fn first_piola(&self, f: &Matrix3<f64>) -> Matrix3<f64> {
        self.0.first_piola(f)
    }
    fn tangent(&self, f: &Matrix3<f64>) -> Tangent {
        self.0.tangent(f)
    }
    fn energy_and_stress(&self, f: &Matrix3<f64>) -> (f64, Matrix3<f64>) {
        self.0.energy_and_stress(f)
    }
    fn energy_stress_tangent(&self, f: &Matrix3<f64>) -> (f64, Matrix3<f64>, Tangent) {
        self.0.energy_stress_tangent(f)
    }
}

/// How [`Scrambled`] rewrites a separable tangent.
#[derive(Clone, Copy, Debug)]
enum Scramble {
    /// all coefficients × `1 + 0.1 sin(10³ F₀₁)` (varying between points)
    Scale,
    /// the swap coefficient alone × `1 + 0.1 sin(10³ F₀₁)`, so that the
    /// points of a corotated batch differ in `τ / c₀₀` (the separable
    /// contraction then forms the swap products itself)
    SwapScale,
    /// the basis order reversed (the swap term on `M₀`)
    Swap,
    /// reversed or not, or absent, pseudo-randomly per point
    Mixed,
}

/// A law whose separable tangent is rewritten per [`Scramble`] (to reach
/// every branch of the separable path), from the Mooney-Rivlin or warped
/// corotated form of the base law. Its 9×9 tangent is the same tensor.
struct Scrambled(Box<dyn Material>, Scramble);

impl Scrambled {
    fn form(&self, f: &Matrix3<f64>) -> Option<(f64, Matrix3<f64>, SeparableTangent)> {
        let (w, p, mut t) = self.0.energy_stress_definite_separable_tangent(f)?;
        let hash = |x: f64| (1e3 * x).sin();
        let swap = match self.1 {
            Scramble::Scale => {
                let s = 1.0 + 0.1 * hash(f[(0, 1)]);
                t.identity *= s;
                t.swap *= s;
                t.coefficients = t.coefficients.map(|r| r.map(|c| c * s));
                false
            }
            Scramble::SwapScale => {
                t.swap *= 1.0 + 0.1 * hash(f[(0, 1)]);
                false
            }
            Scramble::Swap => true,
            Scramble::Mixed => {
                if hash(f[(2, 0)]) > 0.6 {
                    return None;
                }
                hash(f[(1, 2)]) > 0.0
            }
        };
        if swap && t.rank == 2 {
            t.basis.swap(0, 1);
            let c = t.coefficients;
            t.coefficients = [[c[1][1], c[1][0]], [c[0][1], c[0][0]]];
            t.swap_index = 1 - t.swap_index;
        }
        Some((w, p, t))
    }
}

impl Material for Scrambled {
    fn energy_density(&self, f: &Matrix3<f64>) -> f64 {
        self.0.energy_density(f)
    }
    fn first_piola(&self, f: &Matrix3<f64>) -> Matrix3<f64> {
        self.0.first_piola(f)
    }
    fn tangent(&self, f: &Matrix3<f64>) -> Tangent {
        self.energy_stress_tangent(f).2
    }
    fn energy_stress_tangent(&self, f: &Matrix3<f64>) -> (f64, Matrix3<f64>, Tangent) {
        match self.form(f) {
            Some((w, p, t)) => (w, p, t.to_tangent()),
            None => self.0.energy_stress_definite_tangent(f),
        }
    }
    fn energy_stress_separable_tangent(
        &self,
        f: &Matrix3<f64>,
    ) -> Option<(f64, Matrix3<f64>, SeparableTangent)> {
        self.form(f)
    }
}

/// The laws as the integrator assembles them (definite tangents, also
/// through `MaterialSpec` with activation scaling).
fn definite_laws() -> Vec<(&'static str, Box<dyn Material>)> {
    use crate::material::{Definite, MaterialSpec};
    struct Def(MaterialSpec);
    impl Material for Def {
        fn energy_density(&self, f: &Matrix3<f64>) -> f64 {
            Definite(&self.0).energy_density(f)
        }
        fn first_piola(&self, f: &Matrix3<f64>) -> Matrix3<f64> {
            Definite(&self.0).first_piola(f)
        }
        fn tangent(&self, f: &Matrix3<f64>) -> Tangent {
            Definite(&self.0).tangent(f)
        }
        fn energy_and_stress(&self, f: &Matrix3<f64>) -> (f64, Matrix3<f64>) {
            Definite(&self.0).energy_and_stress(f)
        }
        fn energy_stress_tangent(&self, f: &Matrix3<f64>) -> (f64, Matrix3<f64>, Tangent) {
            Definite(&self.0).energy_stress_tangent(f)
        }
        fn energy_stress_separable_tangent(
            &self,
            f: &Matrix3<f64>,
        ) -> Option<(f64, Matrix3<f64>, SeparableTangent)> {
            Definite(&self.0).energy_stress_separable_tangent(f)
        }
    }
    let co = MaterialSpec::CorotatedLinear {
        young: 2.0e4,
        poisson: 0.45,
    };
    let mr = MaterialSpec::MooneyRivlin {
        c10: 1.0e3,
        c20: 2.0e2,
        bulk: 3.0e4,
    };
    let plain: Vec<(&'static str, Box<dyn Material>)> = vec![
        ("corotated (definite)", Box::new(Def(co.clone()))),
        ("corotated × 4.6 (definite)", Box::new(Def(co.scaled(4.6)))),
        ("mooney-rivlin", Box::new(Def(mr.clone()))),
        (
            "mooney-rivlin × 2 (definite)",
            Box::new(Def(mr.scaled(2.0))),
        ),
    ];
    plain
        .into_iter()
        .chain(
            [
                Scramble::Scale,
                Scramble::SwapScale,
                Scramble::Swap,
                Scramble::Mixed,
            ]
            .into_iter()
            .flat_map(|mode| {
                let co: Box<dyn Material> = Box::new(Scrambled(
                    Box::new(CorotatedLinear::from_young_poisson(2.0e4, 0.45)),
                    mode,
                ));
                let mr: Box<dyn Material> = Box::new(Scrambled(
                    Box::new(MooneyRivlin {
                        c10: 1.0e3,
                        c20: 2.0e2,
                        bulk: 3.0e4,
                    }),
                    mode,
                ));
                [("scrambled corotated", co), ("scrambled mooney-rivlin", mr)]
            }),
        )
        .collect()
}

fn assert_same_element(qps: &[QuadPoint], x: &[Vector3<f64>], m: &dyn Material, what: &str) {
    let (w, f, k) = eval(qps, x, m, true);
    let (w9, f9, k9) = eval(qps, x, &NineByNine(m), true);
    assert_eq!(w, w9, "{what}: energy");
    assert_eq!(f, f9, "{what}: force");
    assert_eq!(
        k,
        k.transpose(),
        "{what}: stiffness must be exactly symmetric"
    );
    // The two paths sum different products in different orders (the
    // separable one with fused multiply-adds where the processor has
    // them); on the arbitrary point data below the worst seen is 2.2e-12.
    let err = (&k - &k9).amax();
    assert!(
        err <= 1e-11 * k9.amax(),
        "{what}: separable vs 9×9 stiffness {err:e} (of {:e})",
        k9.amax()
    );
}

#[test]
fn separable_stiffness_matches_the_generic_contraction() {
    let mut rng = Rng::new(67);
    for (name, m) in definite_laws() {
        for (kind, rest) in [
            (ElementKind::Hex8, distorted_hex(&mut rng, 0.2)),
            (ElementKind::Hex8, unit_cube()),
            (ElementKind::Tet4, distorted_tet(&mut rng, 0.2)),
        ] {
            let qps = rest_quadrature(kind, &rest).unwrap();
            for amp in [0.0, 0.1, 0.3] {
                let x = deformed(&mut rng, &rest, amp);
                assert_same_element(&qps, &x, m.as_ref(), &format!("{name}, {kind:?}"));
            }
            // at rest
            assert_same_element(
                &qps,
                &rest,
                m.as_ref(),
                &format!("{name}, {kind:?} at rest"),
            );
        }
    }
}

#[test]
fn separable_stiffness_without_partition_of_unity_and_with_many_points() {
    // Arbitrary point data: Σ_a ∇N_a ≠ 0 (no translation invariance) and
    // 11 points (a full batch of 8 and a partial one of 3).
    let mut rng = Rng::new(68);
    for (name, m) in definite_laws() {
        for n in [8, 4, 3] {
            let qps: Vec<QuadPoint> = (0..11)
                .map(|_| QuadPoint {
                    weight: rng.range(0.01, 0.2),
                    shape: vec![1.0 / n as f64; n],
                    grad: (0..n).map(|_| rng.vector(1.5)).collect(),
                })
                .collect();
            let x: Vec<_> = (0..n).map(|_| rng.vector(0.3)).collect();
            // keep F near the identity plus a rotation
            let q = rng.rotation(1.0);
            let x: Vec<_> = x.iter().map(|v| q * v * 0.2).collect();
            assert_same_element(&qps, &x, m.as_ref(), &format!("{name}, {n} nodes"));
        }
    }
}

#[test]
fn fused_volume_is_bit_identical_to_the_separate_passes() {
    use crate::element::{volume, volume_gradient};
    let mut rng = Rng::new(69);
    for (name, m) in definite_laws() {
        for (kind, rest) in [
            (ElementKind::Hex8, distorted_hex(&mut rng, 0.2)),
            (ElementKind::Tet4, distorted_tet(&mut rng, 0.2)),
        ] {
            let qps = rest_quadrature(kind, &rest).unwrap();
            let x = deformed(&mut rng, &rest, 0.1);
            let n = x.len();
            let mut g_ref = vec![Vector3::zeros(); n];
            volume_gradient(&qps, &x, &mut g_ref);
            let v_ref = volume(&qps, &x);
            for with_k in [false, true] {
                let (w_ref, f_ref, k_ref) = eval(&qps, &x, m.as_ref(), with_k);
                let mut f = vec![Vector3::zeros(); n];
                let mut k = DMatrix::zeros(3 * n, 3 * n);
                let mut g = vec![Vector3::repeat(7.0); n]; // overwritten
                let (w, v) = internal_force_and_volume(
                    &qps,
                    &x,
                    m.as_ref(),
                    &mut f,
                    with_k.then_some(&mut k),
                    &mut g,
                );
                assert_eq!((w, v), (w_ref, v_ref), "{name}, {kind:?}");
                assert_eq!(f, f_ref, "{name}, {kind:?}");
                assert_eq!(g, g_ref, "{name}, {kind:?}");
                assert_eq!(k, k_ref, "{name}, {kind:?}");
            }
        }
    }
}

/// With a scatter, `element_matrices` adds to the stored values exactly
/// what scattering its matrix adds (the same bits, skipped entries
/// skipped), whether the contraction goes there directly (one separable
/// batch) or through the matrix (the 9×9 path, two batches).
#[test]
fn element_matrices_scatter_the_bits_of_their_matrix() {
    let mut rng = Rng::new(71);
    let check = |qps: &[QuadPoint], x: &[Vector3<f64>], m: &dyn Material, what: &str| {
        let n = x.len();
        let count = upper_count(n);
        // every entry its own position but every seventh, which is skipped
        let positions: Vec<u32> = (0..count as u32)
            .map(|t| if t % 7 == 3 { NOT_STORED } else { t })
            .collect();
        let scale = 0.37;
        let mut k = DMatrix::zeros(3 * n, 3 * n);
        let mut f = vec![Vector3::zeros(); n];
        let (w, _) = element_matrices(qps, x, m, &mut f, Some(&mut k), None, None);
        let mut expected = vec![0.25; count];
        for (&(c, r), &pos) in upper_entries(n).iter().zip(&positions) {
            if let Some(v) = expected.get_mut(pos as usize) {
                *v += scale * k[(r, c)];
            }
        }
        let mut values = vec![0.25; count];
        let mut scratch = DMatrix::from_element(3 * n, 3 * n, f64::NAN);
        let mut f2 = vec![Vector3::zeros(); n];
        let scatter = Scatter {
            values: &mut values,
            positions: &positions,
            scale,
        };
        let (w2, _) = element_matrices(qps, x, m, &mut f2, Some(&mut scratch), Some(scatter), None);
        assert_eq!((w2, &f2), (w, &f), "{what}: energy and forces");
        assert_eq!(values, expected, "{what}: scattered stiffness");
    };
    // the definite laws include points without a separable tangent among
    // separable ones (`Scramble::Mixed`): a batch the contraction must not
    // take directly
    let laws = materials()
        .into_iter()
        .map(|m| ("plain", m))
        .chain(definite_laws());
    each_element_case(&mut rng, laws, check);
}

/// `check(points, x, law, what)` for each law on a distorted hex and a
/// distorted tet (also through the 9×9 path) and on an 8-node element of
/// 11 arbitrary points (two separable batches).
fn each_element_case<'a>(
    rng: &mut Rng,
    laws: impl IntoIterator<Item = (&'a str, Box<dyn Material>)>,
    check: impl Fn(&[QuadPoint], &[Vector3<f64>], &dyn Material, &str),
) {
    for (name, m) in laws {
        for (kind, rest) in [
            (ElementKind::Hex8, distorted_hex(rng, 0.2)),
            (ElementKind::Tet4, distorted_tet(rng, 0.2)),
        ] {
            let qps = rest_quadrature(kind, &rest).unwrap();
            let x = deformed(rng, &rest, 0.1);
            check(&qps, &x, m.as_ref(), &format!("{name}, {kind:?}"));
            let nine = NineByNine(m.as_ref());
            check(&qps, &x, &nine, &format!("{name}, {kind:?}, 9×9"));
        }
        let qps: Vec<QuadPoint> = (0..11)
            .map(|_| QuadPoint {
                weight: rng.range(0.01, 0.2),
                shape: vec![0.125; 8],
                grad: (0..8).map(|_| rng.vector(1.5)).collect(),
            })
            .collect();
        let x: Vec<_> = (0..8).map(|_| rng.vector(0.3)).collect();
        check(&qps, &x, m.as_ref(), &format!("{name}, 11 points"));
    }
}

/// The assembly entry point overwrites a stale stiffness (NaNs here, which
/// any read would spread): the same energy, forces and matrix as the adding
/// `internal_force` into zeros, for the separable contraction in one batch
/// (the hex's 2×2×2 rule) and in two (11 points), and the 9×9 path.
#[test]
fn element_matrices_overwrite_a_stale_stiffness() {
    let mut rng = Rng::new(70);
    let check = |qps: &[QuadPoint], x: &[Vector3<f64>], m: &dyn Material, what: &str| {
        let (w, f, k) = eval(qps, x, m, true);
        let n = x.len();
        for with_volume in [false, true] {
            let mut f2 = vec![Vector3::zeros(); n];
            let mut k2 = DMatrix::from_element(3 * n, 3 * n, f64::NAN);
            let mut g = vec![Vector3::zeros(); n];
            let (w2, _) = element_matrices(
                qps,
                x,
                m,
                &mut f2,
                Some(&mut k2),
                None,
                with_volume.then_some(&mut g[..]),
            );
            assert_eq!((w2, &f2), (w, &f), "{what}: energy and forces");
            assert_eq!(k2, k, "{what}, volume {with_volume}: stiffness");
        }
    };
    let laws = materials().into_iter().map(|m| ("plain", m));
    each_element_case(&mut rng, laws, check);
}
