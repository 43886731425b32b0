//! The rotation of the polar decomposition by Horn's quaternion method,
//! for one matrix or several at once.
//!
//! `tr(R(q)ᵀ F) = qᵀ B q` for the unit quaternion `q = (w, x, y, z)` and a
//! symmetric, traceless 4×4 matrix `B(F)`, so the proper rotation `R`
//! maximising `tr(Rᵀ F)` comes from the eigenvector of the largest
//! eigenvalue `λ = σ₁ + σ₂ + σ₃ = tr S` of `B` (signed `σ`; the other
//! eigenvalues are `σ_i − σ_j − σ_k`). `λ` is the largest root of the
//! characteristic polynomial
//!
//! ```text
//! p(λ) = λ⁴ − 2‖F‖² λ² − 8 det F λ + ‖F‖⁴ − 4‖cof F‖²
//! ```
//!
//! found by Newton's method from the upper bound `√3 ‖F‖` (monotone for a
//! polynomial with real roots; stopped once the error predicted after the
//! step, `p''/(2p') step²`, is at round-off). The eigenvector is the
//! column of `adj(B − λ I) = c q qᵀ` with the largest diagonal entry
//! (`|c| = 8 |(σ₁+σ₂)(σ₁+σ₃)(σ₂+σ₃)|`, the product of the gaps).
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
//! Each stage (Horn's matrix, the Newton steps, the eigenvector) is one
//! loop over the lanes, with the lanes' data in arrays, branch-free
//! within a Newton step (a settled lane keeps its root), and compiled for
//! the widest instruction set the processor has (`pulp` dispatch); the
//! eigenvector takes its column from the four diagonal and six
//! off-diagonal cofactors of the symmetric `adj(B − λ I)`, so no lane
//! branches on which minors to evaluate; the lanes' flags are integers
//! (bool arrays do not vectorise). Measured (callgrind, the tentacle's
//! forward step): about 700 → 360 instructions a rotation, the corotated
//! hex element with stiffness 17.7k → 14.9k instructions. The lanes'
//! validity (root, gap, finite `R`) is one integer flag per lane, ANDed
//! over the nine entries in lane loops, instead of a test of each lane's
//! assembled `R` (measured, session 26: 8 rotations at once 30.5 → 26.4–27.2
//! ns each, the same bits).

use super::Mat3;
use std::array;

/// Relative floor (dimensionless) of the spectral gap of Horn's matrix
/// below which [`nearest_rotation`] gives up (and
/// [`rotation`](super::corotated::rotation) falls back to the SVD): the
/// largest diagonal cofactor of `B − λ I`, about
/// `8 (σ₁+σ₂)(σ₁+σ₃)(σ₂+σ₃)`, is compared with `‖F‖³`. Horn's `R` is
/// accurate to about `ε / g²` for a relative gap `g = min(σ_i+σ_j)/‖F‖`
/// (the quartic's root to `ε / g`, the eigenvector to that over `g`), the
/// SVD's to `ε / g`; with this floor Horn's stays within ~1e-12.
pub const HORN_GAP_FLOOR: f64 = 1e-2;

/// Newton iterations after which a root that has not settled counts as a
/// failure (2–4 are typical; this only bounds pathological input).
const MAX_NEWTON: usize = 100;

/// The proper rotation `R` maximising `tr(Rᵀ F)`, i.e. the rotation of the
/// polar decomposition with signed singular values (for an inverted `F` the
/// smallest singular value is the negative one), by Horn's method (module
/// docs). Returns `None` when `F` is not finite or zero, when Newton does
/// not settle, or when `λ` is (nearly) a multiple eigenvalue (two signed
/// singular values summing to ~0, [`HORN_GAP_FLOOR`]), where `R` is not
/// well defined. About 300 flops.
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

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        let horn = Horn::new(self.0);
        let roots = horn.largest_roots();
        horn.rotations(&roots)
    }
}

/// Horn's matrices `B` of `L` matrices `F` and the coefficients of their
/// characteristic polynomials, one array entry per lane (so that each
/// stage is one loop over the lanes, which the compiler vectorises).
struct Horn<const L: usize> {
    /// the diagonals `b_ii`, quaternion order (w, x, y, z)
    diagonal: [[f64; L]; 4],
    /// `b01, b02, b03, b12, b13, b23`
    off: [[f64; L]; 6],
    /// `‖F‖²` and `‖F‖`
    n2: [f64; L],
    norm: [f64; L],
    /// `p(λ) = λ⁴ + k2 λ² + k1 λ + k0`
    k: [[f64; L]; 3],
}

impl<const L: usize> Horn<L> {
    #[inline(always)]
    fn new(f: [&Mat3; L]) -> Self {
        // m[3j + i][l] = F_l[(i, j)]
        let m: [[f64; L]; 9] = array::from_fn(|e| array::from_fn(|l| f[l][(e % 3, e / 3)]));
        let at = |i: usize, j: usize| &m[3 * j + i];
        let (f00, f11, f22) = (at(0, 0), at(1, 1), at(2, 2));
        let diagonal = [
            lanes(|l| f00[l] + f11[l] + f22[l]),
            lanes(|l| f00[l] - f11[l] - f22[l]),
            lanes(|l| f11[l] - f00[l] - f22[l]),
            lanes(|l| f22[l] - f00[l] - f11[l]),
        ];
        let diff =
            |a: (usize, usize), b: (usize, usize)| lanes(|l| at(a.0, a.1)[l] - at(b.0, b.1)[l]);
        let sum =
            |a: (usize, usize), b: (usize, usize)| lanes(|l| at(a.0, a.1)[l] + at(b.0, b.1)[l]);
        let off = [
            diff((2, 1), (1, 2)),
            diff((0, 2), (2, 0)),
            diff((1, 0), (0, 1)),
            sum((0, 1), (1, 0)),
            sum((0, 2), (2, 0)),
            sum((1, 2), (2, 1)),
        ];
        // per lane: ‖F‖², ‖cof F‖² (the columns' cross products) and det F
        let mut n2 = [0.0; L];
        let mut cof2 = [0.0; L];
        let mut det = [0.0; L];
        for l in 0..L {
            let c = |j: usize| [m[3 * j][l], m[3 * j + 1][l], m[3 * j + 2][l]];
            let (c0, c1, c2) = (c(0), c(1), c(2));
            n2[l] = dot(c0, c0) + dot(c1, c1) + dot(c2, c2);
            let (x12, x20, x01) = (cross(c1, c2), cross(c2, c0), cross(c0, c1));
            cof2[l] = dot(x12, x12) + dot(x20, x20) + dot(x01, x01);
            det[l] = dot(c0, x12);
        }
        Horn {
            diagonal,
            off,
            norm: lanes(|l| n2[l].sqrt()),
            k: [
                lanes(|l| -2.0 * n2[l]),
                lanes(|l| -8.0 * det[l]),
                lanes(|l| n2[l] * n2[l] - 4.0 * cof2[l]),
            ],
            n2,
        }
    }

    /// The largest root of each lane's polynomial by Newton's method from
    /// `√3 ‖F‖`, the lanes stepped together; `None` for a lane whose `‖F‖²`
    /// is not finite and positive, a non-finite step or no convergence in
    /// [`MAX_NEWTON`] iterations.
    #[inline(always)]
    fn largest_roots(&self) -> [Option<f64>; L] {
        let mut lambda: [f64; L] = lanes(|l| (3.0 * self.n2[l]).sqrt());
        // per lane: still iterating, and whether it settled (as 0 or 1:
        // integer lanes vectorise where bool arrays do not)
        let mut running: [u64; L] =
            array::from_fn(|l| u64::from(self.n2[l].is_finite() && self.n2[l] > 0.0));
        let mut settled = [0u64; L];
        let [k2, k1, k0] = &self.k;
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
                let eps = f64::EPSILON * self.norm[l];
                let done = (ddp / dp * step * step).abs() <= eps || step.abs() <= eps;
                let go = running[l] & u64::from(finite);
                lambda[l] = if go != 0 { x - step } else { x };
                settled[l] |= go & u64::from(done);
                running[l] = go & u64::from(!done);
            }
        }
        array::from_fn(|l| (settled[l] != 0).then_some(lambda[l]))
    }

    /// Each lane's `R` from its largest root (module docs), or `None` where
    /// there is no root, the eigenvalue is (nearly) multiple or `R` comes
    /// out non-finite. Each stage is a loop of plain arithmetic and
    /// selects over the lanes.
    #[inline(always)]
    fn rotations(&self, roots: &[Option<f64>; L]) -> [Option<Mat3>; L] {
        let [b00, b11, b22, b33] = &self.diagonal;
        let [b01, b02, b03, b12, b13, b23] = &self.off;
        let lambda: [f64; L] = lanes(|l| roots[l].unwrap_or(0.0));
        // A = B − λ I; adj(A) = c q qᵀ (symmetric): its diagonal cofactors
        // d_i = c q_i², the off-diagonal ones c_ij = c q_i q_j
        let mut d = [[0.0; L]; 4];
        let mut c = [[0.0; L]; 6];
        for l in 0..L {
            let (b01, b02, b03, b12, b13, b23) = (b01[l], b02[l], b03[l], b12[l], b13[l], b23[l]);
            let (a00, a11, a22, a33) = (
                b00[l] - lambda[l],
                b11[l] - lambda[l],
                b22[l] - lambda[l],
                b33[l] - lambda[l],
            );
            d[0][l] = det3([a11, b12, b13], [b12, a22, b23], [b13, b23, a33]);
            d[1][l] = det3([a00, b02, b03], [b02, a22, b23], [b03, b23, a33]);
            d[2][l] = det3([a00, b01, b03], [b01, a11, b13], [b03, b13, a33]);
            d[3][l] = det3([a00, b01, b02], [b01, a11, b12], [b02, b12, a22]);
            // c10, c20, c30, c21, c31, c32
            c[0][l] = -det3([b01, b12, b13], [b02, a22, b23], [b03, b23, a33]);
            c[1][l] = det3([b01, a11, b13], [b02, b12, b23], [b03, b13, a33]);
            c[2][l] = -det3([b01, a11, b12], [b02, b12, a22], [b03, b13, b23]);
            c[3][l] = -det3([a00, b01, b03], [b02, b12, b23], [b03, b13, a33]);
            c[4][l] = det3([a00, b01, b02], [b02, b12, a22], [b03, b13, b23]);
            c[5][l] = -det3([a00, b01, b02], [b01, a11, b12], [b03, b13, b23]);
        }
        // q: the column (= row) k of adj(A) with the largest diagonal
        // entry d_k (the first on ties)
        let [c10, c20, c30, c21, c31, c32] = &c;
        let columns = [
            [&d[0], c10, c20, c30],
            [c10, &d[1], c21, c31],
            [c20, c21, &d[2], c32],
            [c30, c31, c32, &d[3]],
        ];
        let mut q = columns[0].map(|e| *e);
        let mut dk = d[0];
        for (column, dc) in columns.iter().zip(&d).skip(1) {
            for l in 0..L {
                let better = dc[l].abs() > dk[l].abs();
                dk[l] = if better { dc[l] } else { dk[l] };
                for (qi, ci) in q.iter_mut().zip(column) {
                    qi[l] = if better { ci[l] } else { qi[l] };
                }
            }
        }
        // R(q / |q|) = I + 2 w [v]× + 2 [v]×², v = (x, y, z), row-major
        let mut r = [[0.0; L]; 9];
        for l in 0..L {
            let [w, x, y, z] = [q[0][l], q[1][l], q[2][l], q[3][l]];
            let s = 2.0 / (w * w + x * x + y * y + z * z);
            let (xx, yy, zz) = (s * x * x, s * y * y, s * z * z);
            let (xy, xz, yz) = (s * x * y, s * x * z, s * y * z);
            let (wx, wy, wz) = (s * w * x, s * w * y, s * w * z);
            let entries = [
                1.0 - (yy + zz),
                xy - wz,
                xz + wy,
                xy + wz,
                1.0 - (xx + zz),
                yz - wx,
                xz - wy,
                yz + wx,
                1.0 - (xx + yy),
            ];
            for (re, e) in r.iter_mut().zip(entries) {
                re[l] = e;
            }
        }
        // per lane, as an integer (bool arrays do not vectorise): a root,
        // a gap above the floor (false for a NaN d_k too), a finite R
        let mut ok: [u64; L] = array::from_fn(|l| {
            u64::from(
                roots[l].is_some() && dk[l].abs() > HORN_GAP_FLOOR * self.n2[l] * self.norm[l],
            )
        });
        for re in &r {
            for (o, v) in ok.iter_mut().zip(re) {
                *o &= u64::from(v.is_finite());
            }
        }
        array::from_fn(|l| (ok[l] != 0).then(|| Mat3::from_fn(|i, j| r[3 * i + j][l])))
    }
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

/// Determinant of the 3×3 matrix with rows `r0`, `r1`, `r2`.
#[inline(always)]
fn det3(r0: [f64; 3], r1: [f64; 3], r2: [f64; 3]) -> f64 {
    r0[0] * (r1[1] * r2[2] - r1[2] * r2[1]) - r0[1] * (r1[0] * r2[2] - r1[2] * r2[0])
        + r0[2] * (r1[0] * r2[1] - r1[1] * r2[0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    /// Rotated stretches, an inverted one, a zero and a non-finite matrix:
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
        let single: Vec<Option<Mat3>> = fs.iter().map(nearest_rotation).collect();
        assert!(single[5].is_none() && single[9].is_none());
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
