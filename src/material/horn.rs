//! The rotation of the polar decomposition from the largest eigenvalue of
//! Horn's quaternion matrix, for one matrix or several at once.
//!
//! `tr(R(q)ᵀ F) = qᵀ B q` for the unit quaternion `q = (w, x, y, z)` and a
//! symmetric, traceless 4×4 matrix `B(F)`, so the proper rotation `R`
//! maximising `tr(Rᵀ F)` belongs to the largest eigenvalue
//! `λ = σ₁ + σ₂ + σ₃ = tr S` of `B` (signed `σ`; the other eigenvalues are
//! `σ_i − σ_j − σ_k`). `λ` is the largest root of the characteristic
//! polynomial
//!
//! ```text
//! p(λ) = λ⁴ − 2‖F‖² λ² − 8 det F λ + ‖F‖⁴ − 4‖cof F‖²
//! ```
//!
//! found by Newton's method from the upper bound `√3 ‖F‖` (monotone for a
//! polynomial with real roots; stopped once the error predicted after the
//! step, `p''/(2p') step²`, is at round-off).
//!
//! `R` then follows from `λ` without an eigenvector. With `F = R S`, the
//! invariants of `S` are `I₁ = λ`, `I₂ = (λ² − ‖F‖²)/2`, `I₃ = det F`, and
//! `cof F = I₃ R S⁻¹`, `F FᵀF = R S³`. The combination
//! `x F + y cof F + z F FᵀF = R (x S + y I₃ S⁻¹ + z S³)` is `R` when
//! `x σ + y I₃/σ + z σ³ = 1` at each eigenvalue `σ` of `S`, i.e. when the
//! quartic `z σ⁴ + x σ² − σ + y I₃` has the roots `σ₁, σ₂, σ₃` (and `−I₁`):
//!
//! ```text
//! R = ((I₁² − I₂) F + I₁ cof F − F FᵀF) / D,   D = I₁ I₂ − I₃ = (σ₁+σ₂)(σ₁+σ₃)(σ₂+σ₃)
//! ```
//!
//! No division by `det F`: like the eigenvector, this is ill-conditioned
//! only where the product of the gaps `D` is small ([`HORN_GAP_FLOOR`]).
//! Its `R` is not exactly orthogonal (the quaternion's is): measured on
//! 2·10⁵ random `F` (stretches 0.05–2.5, a third inverted), `RᵀR` is
//! within 5e-15 of `I` where `8 |D| / ‖F‖³ > 2` (12.3 at rest), and
//! within 3e-13 to 1e-14 below, where one Björck step
//! `R ← R (3 I − RᵀR) / 2` brings it to 5e-15 ([`POLISH_GAP`]). `R`'s
//! distance from the SVD's is the same as the eigenvector's was (at most
//! 2.8e-15 / g², `g = min(σ_i+σ_j)/‖F‖`). Measured against the
//! eigenvector from the adjugate of `B − λ I` (ten 3×3 cofactors, a column
//! choice and the quaternion's `R`), 8 rotations at once: 350 → 240
//! instructions a rotation (callgrind), 45–73 → 30–48 ns (interleaved
//! runs on a noisy spell); the tentacle's assembly 4 % fewer instructions
//! with stiffness, 10 % fewer without.
//!
//! Newton's iteration is a serial chain of divisions (2–4 iterations), so
//! one matrix at a time leaves the processor mostly waiting.
//! [`nearest_rotations`] runs the iterations of several matrices in lanes,
//! each lane doing exactly the operations of [`nearest_rotation`] (which
//! is its one-lane case), so the results are the same bits. Measured: 8
//! matrices at once take 46–62 ns each against 103–115 ns one by one
//! (alone, in a loop); within the corotated hex element with stiffness
//! (its 8 Gauss points one batch) the element goes from 2.43 to 2.20 µs
//! (best of 8 interleaved runs), and the tentacle's assembly by 8–10 %.
//!
//! Each stage (the invariants, the Newton steps, `R`) is one loop over
//! the lanes, with the lanes' data in local arrays, branch-free within a
//! Newton step (a settled lane keeps its root), and compiled for the
//! widest instruction set the processor has (`pulp` dispatch); the Björck
//! step runs when a lane of the batch needs it and is kept by the lanes
//! that do. The lanes' flags are integers (bool arrays do not vectorise),
//! and each lane's validity (root, gap, finite `R`) is one flag, ANDed
//! over the nine entries in lane loops.

use super::Mat3;
use std::array;

/// Relative floor (dimensionless) of the spectral gaps below which
/// [`nearest_rotation`] gives up (and
/// [`rotation`](super::corotated::rotation) falls back to the SVD):
/// `8 |D| = 8 |(σ₁+σ₂)(σ₁+σ₃)(σ₂+σ₃)|`, the gaps between the largest
/// eigenvalue of Horn's matrix and the others, is compared with `‖F‖³`.
/// The `R` of this module is accurate to about `ε / g²` for a relative
/// gap `g = min(σ_i+σ_j)/‖F‖` (the quartic's root to `ε / g`, `R` to that
/// over `g`), the SVD's to `ε / g`; with this floor it stays within
/// ~1e-12.
pub const HORN_GAP_FLOOR: f64 = 1e-2;

/// The relative gap `8 |D| / ‖F‖³` below which `R` is orthogonalised by a
/// Björck step: 2 (12.3 at rest). Above it the formula's `R` is orthogonal
/// to 5e-15; below, to 1e-14 down to 1, 6e-14 down to 0.3, 3e-13 down to
/// 0.1 (measured, module docs).
const POLISH_GAP: f64 = 2.0;

/// Newton iterations after which a root that has not settled counts as a
/// failure (2–4 are typical; this only bounds pathological input).
const MAX_NEWTON: usize = 100;

/// The proper rotation `R` maximising `tr(Rᵀ F)`, i.e. the rotation of the
/// polar decomposition with signed singular values (for an inverted `F` the
/// smallest singular value is the negative one), from the largest
/// eigenvalue of Horn's matrix (module docs). Returns `None` when `F` is
/// not finite or zero, when Newton does not settle, or when `λ` is
/// (nearly) a multiple eigenvalue (two signed singular values summing to
/// ~0, [`HORN_GAP_FLOOR`]), where `R` is not well defined. About 250
/// flops.
pub fn nearest_rotation(f: &Mat3) -> Option<Mat3> {
    let [r] = nearest_rotations([f]);
    r
}

/// [`nearest_rotation`] of `L` matrices, the same bits, each stage done
/// for all lanes at once (module docs).
pub fn nearest_rotations<const L: usize>(f: [&Mat3; L]) -> [Option<Mat3>; L] {
    pulp::Arch::new().dispatch(Batch(f))
}

/// The matrices of one [`nearest_rotations`] call, for `pulp` dispatch.
struct Batch<'a, const L: usize>([&'a Mat3; L]);

impl<const L: usize> pulp::WithSimd for Batch<'_, L> {
    type Output = [Option<Mat3>; L];

    /// The stages, each a loop over the lanes (one array entry per lane,
    /// which the compiler vectorises), on locals (a struct of the lanes
    /// built by moving them cost 150 instructions a batch of 8).
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        // F column by column: f[3j + i][l] = F_l[(i, j)]
        let f: [[f64; L]; 9] = array::from_fn(|e| array::from_fn(|l| self.0[l][(e % 3, e / 3)]));
        let [n2, det, cof2] = invariants(&f);
        let norm = lanes(|l| n2[l].sqrt());
        let (lambda, settled) = largest_roots(&n2, &norm, &det, &cof2);
        rotations(&f, &n2, &norm, &det, &lambda, &settled)
    }
}

/// Per lane: `‖F‖²`, `det F` and `‖cof F‖²` (`cof F = det F · F⁻ᵀ`, whose
/// columns are the cross products of `F`'s columns).
#[inline(always)]
fn invariants<const L: usize>(f: &[[f64; L]; 9]) -> [[f64; L]; 3] {
    let [mut n2, mut det, mut cof2] = [[0.0; L]; 3];
    for (l, ((n2, det), cof2)) in n2.iter_mut().zip(&mut det).zip(&mut cof2).enumerate() {
        let [c0, c1, c2] = columns(f, l);
        let x = [cross(c1, c2), cross(c2, c0), cross(c0, c1)];
        *n2 = dot(c0, c0) + dot(c1, c1) + dot(c2, c2);
        *det = dot(c0, x[0]);
        *cof2 = dot(x[0], x[0]) + dot(x[1], x[1]) + dot(x[2], x[2]);
    }
    [n2, det, cof2]
}

/// The largest root `λ` of each lane's polynomial
/// `p(λ) = λ⁴ − 2‖F‖² λ² − 8 det F λ + ‖F‖⁴ − 4‖cof F‖²` by Newton's method
/// from `√3 ‖F‖`, the lanes stepped together, and whether it settled (1;
/// 0 for a lane whose `‖F‖²` is not finite and positive, a non-finite
/// step or no convergence in [`MAX_NEWTON`] iterations). Flags are
/// integers: bool arrays do not vectorise.
#[inline(always)]
fn largest_roots<const L: usize>(
    n2: &[f64; L],
    norm: &[f64; L],
    det: &[f64; L],
    cof2: &[f64; L],
) -> ([f64; L], [u64; L]) {
    let k2: [f64; L] = lanes(|l| -2.0 * n2[l]);
    let k1: [f64; L] = lanes(|l| -8.0 * det[l]);
    let k0: [f64; L] = lanes(|l| n2[l] * n2[l] - 4.0 * cof2[l]);
    let mut lambda: [f64; L] = lanes(|l| (3.0 * n2[l]).sqrt());
    // still iterating: ‖F‖² finite and positive (a NaN fails both tests)
    let mut running: [u64; L] =
        array::from_fn(|l| u64::from(n2[l] > 0.0) & u64::from(n2[l] <= f64::MAX));
    let mut settled = [0u64; L];
    for _ in 0..MAX_NEWTON {
        if running.iter().fold(0, |a, &r| a | r) == 0 {
            break;
        }
        for l in 0..L {
            let x = lambda[l];
            let l2 = x * x;
            let p = (l2 + k2[l]) * l2 + k1[l] * x + k0[l];
            let dp = (4.0 * l2 + 2.0 * k2[l]) * x + k1[l];
            let ddp = 12.0 * l2 + 2.0 * k2[l];
            let step = p / dp;
            let finite = step.is_finite();
            // error left after the step ≈ (p''/2p') step² (quadratic convergence)
            let eps = f64::EPSILON * norm[l];
            let done = (ddp / dp * step * step).abs() <= eps || step.abs() <= eps;
            let go = running[l] & u64::from(finite);
            lambda[l] = if go != 0 { x - step } else { x };
            settled[l] |= go & u64::from(done);
            running[l] = go & u64::from(!done);
        }
    }
    (lambda, settled)
}

/// Each lane's `R` from its largest root `λ = tr S` (module docs), or
/// `None` where the root did not settle, the gap product `D` is below the
/// floor or `R` comes out non-finite.
#[inline(always)]
fn rotations<const L: usize>(
    f: &[[f64; L]; 9],
    n2: &[f64; L],
    norm: &[f64; L],
    det: &[f64; L],
    lambda: &[f64; L],
    settled: &[u64; L],
) -> [Option<Mat3>; L] {
    let mut r = [[0.0; L]; 9];
    let mut ok = [0u64; L];
    let mut polish = [0u64; L];
    for l in 0..L {
        // the invariants of S: I₁ = λ, I₂ = (λ² − ‖F‖²)/2, I₃ = det F
        let i1 = lambda[l];
        let i2 = 0.5 * (i1 * i1 - n2[l]);
        let d = i1 * i2 - det[l];
        let a = i1 * i1 - i2;
        let inv = 1.0 / d;
        let c = columns(f, l);
        let [c0, c1, c2] = c;
        // F FᵀF and cof F (the columns of F crossed), column by column
        let fc = times_gram(c);
        let cof = [cross(c1, c2), cross(c2, c0), cross(c0, c1)];
        for k in 0..3 {
            for i in 0..3 {
                r[3 * k + i][l] = (a * c[k][i] + i1 * cof[k][i] - fc[k][i]) * inv;
            }
        }
        // a root and a gap above the floor (false for a NaN D too)
        let gap = 8.0 * d.abs() / (n2[l] * norm[l]);
        ok[l] = settled[l] & u64::from(gap > HORN_GAP_FLOOR);
        polish[l] = u64::from(gap <= POLISH_GAP);
    }
    if polish.iter().any(|&p| p != 0) {
        // R ← R (3 I − RᵀR) / 2 (Björck), where this lane needs it
        for l in 0..L {
            let c = columns(&r, l);
            let rs = times_gram(c);
            for k in 0..3 {
                for i in 0..3 {
                    let polished = 1.5 * c[k][i] - 0.5 * rs[k][i];
                    let e = &mut r[3 * k + i][l];
                    *e = if polish[l] != 0 { polished } else { *e };
                }
            }
        }
    }
    // and a finite R
    for re in &r {
        for (o, v) in ok.iter_mut().zip(re) {
            *o &= u64::from(v.is_finite());
        }
    }
    array::from_fn(|l| (ok[l] != 0).then(|| Mat3::from_fn(|i, j| r[3 * j + i][l])))
}

/// Lane `l`'s matrix (stored column by column, `[3j + i]`) as its columns.
#[inline(always)]
fn columns<const L: usize>(m: &[[f64; L]; 9], l: usize) -> [[f64; 3]; 3] {
    array::from_fn(|j| [m[3 * j][l], m[3 * j + 1][l], m[3 * j + 2][l]])
}

/// `X XᵀX`, column by column, for the matrix `X` with columns `c`: the
/// product with its Gram matrix (`F FᵀF = R S³`; `R RᵀR` for the Björck
/// step).
#[inline(always)]
fn times_gram(c: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let [c0, c1, c2] = c;
    let (s00, s11, s22) = (dot(c0, c0), dot(c1, c1), dot(c2, c2));
    let (s01, s02, s12) = (dot(c0, c1), dot(c0, c2), dot(c1, c2));
    let gram = [[s00, s01, s02], [s01, s11, s12], [s02, s12, s22]];
    // (loops: `map` here was kept out of line, and the lanes unvectorised)
    let mut out = [[0.0; 3]; 3];
    for (o, g) in out.iter_mut().zip(&gram) {
        for (i, v) in o.iter_mut().enumerate() {
            *v = c0[i] * g[0] + c1[i] * g[1] + c2[i] * g[2];
        }
    }
    out
}

/// One value per lane.
#[inline(always)]
fn lanes<const L: usize>(value: impl Fn(usize) -> f64) -> [f64; L] {
    array::from_fn(value)
}

/// `a · b` on plain arrays: nalgebra's `Vector3` in the lane loop of
/// [`Horn::new`] cost 10 % more instructions per rotation (measured,
/// callgrind: 2.88k against 3.16k per 8 rotations).
#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    /// Rotated stretches, inverted ones, a zero and a non-finite matrix:
    /// the lanes give exactly what one call each gives.
    #[test]
    fn lanes_give_the_bits_of_single_calls() {
        let mut fs: Vec<Mat3> = (0..13)
            .map(|i| {
                let t = i as f64;
                let r = Rotation3::from_euler_angles(0.3 + 0.4 * t, -0.2 * t, 0.7 * t.sin());
                let s = Mat3::new(
                    1.0 + 0.3 * t.sin(),
                    0.05 * t,
                    0.0,
                    0.02,
                    0.8 - 0.04 * t,
                    0.01,
                    0.0,
                    0.04 * t.cos(),
                    1.2,
                );
                r.into_inner() * s
            })
            .collect();
        fs[3][(2, 2)] = -fs[3][(2, 2)];
        fs[5] = Mat3::zeros();
        fs[9][(1, 0)] = f64::NAN;
        // inverted with a small gap: 8 |D| / ‖F‖³ = 0.19, above the floor
        // and below POLISH_GAP, so the batches that hold it take the Björck
        // step, which only this lane keeps
        fs[7] = Rotation3::from_euler_angles(0.4, 1.1, -0.3).into_inner()
            * Mat3::from_diagonal(&nalgebra::Vector3::new(1.0, 0.5, -0.45));
        let single: Vec<Option<Mat3>> = fs.iter().map(nearest_rotation).collect();
        assert!(single[5].is_none() && single[9].is_none() && single[7].is_some());
        assert!(single.iter().filter(|r| r.is_some()).count() >= 10);
        for chunk in 0..fs.len() - 7 {
            let lanes: [&Mat3; 8] = array::from_fn(|l| &fs[chunk + l]);
            let batch = nearest_rotations(lanes);
            for l in 0..8 {
                let (a, b) = (batch[l], single[chunk + l]);
                assert_eq!(a.is_some(), b.is_some(), "lane {l} of chunk {chunk}");
                if let (Some(a), Some(b)) = (a, b) {
                    assert!(
                        a.iter()
                            .zip(b.iter())
                            .all(|(x, y)| x.to_bits() == y.to_bits()),
                        "lane {l} of chunk {chunk}"
                    );
                }
            }
        }
    }
}
