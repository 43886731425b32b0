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
/// well defined. About 200 flops.
pub fn nearest_rotation(f: &Mat3) -> Option<Mat3> {
    let [r] = nearest_rotations([f]);
    r
}

/// [`nearest_rotation`] of `L` matrices, the same bits, with their Newton
/// iterations interleaved (module docs).
pub fn nearest_rotations<const L: usize>(f: [&Mat3; L]) -> [Option<Mat3>; L] {
    let horn = f.map(Horn::new);
    let roots = largest_roots(&horn);
    array::from_fn(|l| roots[l].and_then(|lambda| horn[l].rotation(lambda)))
}

/// Horn's matrix `B` of one `F` and the coefficients of its characteristic
/// polynomial.
struct Horn {
    /// the diagonal `b_ii`, quaternion order (w, x, y, z)
    diagonal: [f64; 4],
    /// `b01, b02, b03, b12, b13, b23`
    off: [f64; 6],
    /// `‖F‖²` and `‖F‖`
    n2: f64,
    norm: f64,
    /// `p(λ) = λ⁴ + k2 λ² + k1 λ + k0`
    k: [f64; 3],
    /// whether `‖F‖²` is finite and positive
    valid: bool,
}

impl Horn {
    fn new(f: &Mat3) -> Horn {
        let m = |i: usize, j: usize| f[(i, j)];
        let diagonal = [
            m(0, 0) + m(1, 1) + m(2, 2),
            m(0, 0) - m(1, 1) - m(2, 2),
            m(1, 1) - m(0, 0) - m(2, 2),
            m(2, 2) - m(0, 0) - m(1, 1),
        ];
        let off = [
            m(2, 1) - m(1, 2),
            m(0, 2) - m(2, 0),
            m(1, 0) - m(0, 1),
            m(0, 1) + m(1, 0),
            m(0, 2) + m(2, 0),
            m(1, 2) + m(2, 1),
        ];
        let n2 = f.norm_squared();
        let (c0, c1, c2) = (f.column(0), f.column(1), f.column(2));
        let cof2 = c1.cross(&c2).norm_squared()
            + c2.cross(&c0).norm_squared()
            + c0.cross(&c1).norm_squared();
        Horn {
            diagonal,
            off,
            n2,
            norm: n2.sqrt(),
            k: [-2.0 * n2, -8.0 * f.determinant(), n2 * n2 - 4.0 * cof2],
            valid: n2.is_finite() && n2 > 0.0,
        }
    }

    /// `R` from the largest root `lambda` (module docs), or `None` if the
    /// eigenvalue is (nearly) multiple or `R` comes out non-finite.
    fn rotation(&self, lambda: f64) -> Option<Mat3> {
        let [b00, b11, b22, b33] = self.diagonal;
        let [b01, b02, b03, b12, b13, b23] = self.off;
        // A = B − λ I; its diagonal cofactors are c q_i².
        let (a00, a11, a22, a33) = (b00 - lambda, b11 - lambda, b22 - lambda, b33 - lambda);
        let d = [
            det3([a11, b12, b13], [b12, a22, b23], [b13, b23, a33]),
            det3([a00, b02, b03], [b02, a22, b23], [b03, b23, a33]),
            det3([a00, b01, b03], [b01, a11, b13], [b03, b13, a33]),
            det3([a00, b01, b02], [b01, a11, b12], [b02, b12, a22]),
        ];
        let mut k = 0;
        for i in 1..4 {
            if d[i].abs() > d[k].abs() {
                k = i;
            }
        }
        if d[k].is_nan() || d[k].abs() <= HORN_GAP_FLOOR * self.n2 * self.norm {
            return None;
        }
        // Column k of adj(A): entry i is (−1)^(i+k) det(A without row k, column i).
        let q = match k {
            0 => [
                d[0],
                -det3([b01, b12, b13], [b02, a22, b23], [b03, b23, a33]),
                det3([b01, a11, b13], [b02, b12, b23], [b03, b13, a33]),
                -det3([b01, a11, b12], [b02, b12, a22], [b03, b13, b23]),
            ],
            1 => [
                -det3([b01, b02, b03], [b12, a22, b23], [b13, b23, a33]),
                d[1],
                -det3([a00, b01, b03], [b02, b12, b23], [b03, b13, a33]),
                det3([a00, b01, b02], [b02, b12, a22], [b03, b13, b23]),
            ],
            2 => [
                det3([b01, b02, b03], [a11, b12, b13], [b13, b23, a33]),
                -det3([a00, b02, b03], [b01, b12, b13], [b03, b23, a33]),
                d[2],
                -det3([a00, b01, b02], [b01, a11, b12], [b03, b13, b23]),
            ],
            _ => [
                -det3([b01, b02, b03], [a11, b12, b13], [b12, a22, b23]),
                det3([a00, b02, b03], [b01, b12, b13], [b02, a22, b23]),
                -det3([a00, b01, b03], [b01, a11, b13], [b02, b12, b23]),
                d[3],
            ],
        };
        // R(q / |q|) = I + 2 w [v]× + 2 [v]×², v = (x, y, z)
        let s = 2.0 / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        let [w, x, y, z] = q;
        let (xx, yy, zz) = (s * x * x, s * y * y, s * z * z);
        let (xy, xz, yz) = (s * x * y, s * x * z, s * y * z);
        let (wx, wy, wz) = (s * w * x, s * w * y, s * w * z);
        let r = Mat3::new(
            1.0 - (yy + zz),
            xy - wz,
            xz + wy,
            xy + wz,
            1.0 - (xx + zz),
            yz - wx,
            xz - wy,
            yz + wx,
            1.0 - (xx + yy),
        );
        r.iter().all(|v| v.is_finite()).then_some(r)
    }
}

/// The largest root of each lane's polynomial by Newton's method from
/// `√3 ‖F‖`, the lanes stepped together; `None` for an invalid lane, a
/// non-finite step or no convergence in [`MAX_NEWTON`] iterations.
fn largest_roots<const L: usize>(horn: &[Horn; L]) -> [Option<f64>; L] {
    let mut lambda: [f64; L] = array::from_fn(|l| (3.0 * horn[l].n2).sqrt());
    // per lane: still iterating, and whether it settled
    let mut running: [bool; L] = array::from_fn(|l| horn[l].valid);
    let mut settled = [false; L];
    for _ in 0..MAX_NEWTON {
        if !running.contains(&true) {
            break;
        }
        for l in 0..L {
            if !running[l] {
                continue;
            }
            let ([k2, k1, k0], norm) = (horn[l].k, horn[l].norm);
            let x = lambda[l];
            let l2 = x * x;
            let p = (l2 + k2) * l2 + k1 * x + k0;
            let dp = (4.0 * l2 + 2.0 * k2) * x + k1;
            let ddp = 12.0 * l2 + 2.0 * k2;
            let step = p / dp;
            if !step.is_finite() {
                running[l] = false;
                continue;
            }
            lambda[l] = x - step;
            // error left after the step ≈ (p''/2p') step² (quadratic convergence)
            if (ddp / dp * step * step).abs() <= f64::EPSILON * norm
                || step.abs() <= f64::EPSILON * norm
            {
                running[l] = false;
                settled[l] = true;
            }
        }
    }
    array::from_fn(|l| settled[l].then_some(lambda[l]))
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
