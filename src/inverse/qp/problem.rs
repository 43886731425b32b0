//! The problem data ([`LsqBoxProblem`]) and the backend-independent functions
//! on it: input validation, the objective, the scaled KKT error of the
//! [parent module](super) documentation, and the small vector helpers the
//! backends share with them.

use crate::lanes::all_finite;
use faer::MatRef;

/// One instance of the box-constrained least-squares QP (see the
/// [module documentation](super) for the meaning and units of each field).
#[derive(Clone, Copy, Debug)]
pub struct LsqBoxProblem<'a> {
    /// `m × n` sensitivity matrix, weights already folded in.
    pub a: MatRef<'a, f64>,
    /// Target vector, length `m`.
    pub b: &'a [f64],
    /// Diagonal regulariser `d ≥ 0`, length `n`.
    pub diag: &'a [f64],
    /// Linear term `c`, length `n`.
    pub linear: &'a [f64],
    /// Lower bounds, length `n`.
    pub lower: &'a [f64],
    /// Upper bounds, length `n` (`lower ≤ upper`, both finite).
    pub upper: &'a [f64],
}

impl LsqBoxProblem<'_> {
    /// Number of target rows `m`.
    pub fn nrows(&self) -> usize {
        self.a.nrows()
    }

    /// Number of variables (exciters) `n`.
    pub fn nvars(&self) -> usize {
        self.a.ncols()
    }
}

/// Checks dimensions, finiteness of all data, `d ≥ 0` and `lower ≤ upper`.
pub fn validate(p: &LsqBoxProblem<'_>) -> Result<(), String> {
    let (m, n) = (p.nrows(), p.nvars());
    for (name, len, want) in [
        ("b", p.b.len(), m),
        ("diag", p.diag.len(), n),
        ("linear", p.linear.len(), n),
        ("lower", p.lower.len(), n),
        ("upper", p.upper.len(), n),
    ] {
        if len != want {
            return Err(format!("qp: `{name}` has length {len}, expected {want}"));
        }
    }
    for j in 0..n {
        let col = p.a.col(j);
        // the vectorised check on contiguous columns (entry by entry, the
        // check was 1 % of the 276-fibre tentacle step); the search for the
        // culprit only when it fails
        if col
            .try_as_col_major()
            .is_some_and(|c| all_finite(c.as_slice()))
        {
            continue;
        }
        if let Some(i) = (0..m).find(|&i| !col[i].is_finite()) {
            return Err(format!("qp: A[{i}, {j}] = {} is not finite", col[i]));
        }
    }
    for (name, v) in [
        ("b", p.b),
        ("diag", p.diag),
        ("linear", p.linear),
        ("lower", p.lower),
        ("upper", p.upper),
    ] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(format!("qp: {name}[{i}] = {} is not finite", v[i]));
        }
    }
    if let Some(i) = p.diag.iter().position(|&d| d < 0.0) {
        return Err(format!("qp: diag[{i}] = {} is negative", p.diag[i]));
    }
    if let Some(i) = (0..n).find(|&i| p.lower[i] > p.upper[i]) {
        return Err(format!(
            "qp: lower[{i}] = {} exceeds upper[{i}] = {}",
            p.lower[i], p.upper[i]
        ));
    }
    Ok(())
}

/// Whether a backend can attempt `p` from the point `x`: the data pass
/// [`validate`] and `x` has one entry per variable.
pub(crate) fn accepts(p: &LsqBoxProblem<'_>, x: &[f64]) -> bool {
    validate(p).is_ok() && x.len() == p.nvars()
}

/// `f(x) = ‖A x − b‖² + Σ dᵢ xᵢ² + cᵀx`, evaluated through the residual (no
/// cancellation against `‖b‖²`). Panics only if the lengths are inconsistent.
pub fn objective(p: &LsqBoxProblem<'_>, x: &[f64]) -> f64 {
    let r = residual(p, x);
    let mut f = r.iter().map(|v| v * v).sum::<f64>();
    for (j, &xj) in x.iter().enumerate().take(p.nvars()) {
        f += (p.diag[j] * xj + p.linear[j]) * xj;
    }
    f
}

/// Scaled projected-gradient violation at `x` (see the
/// [module documentation](super)): `maxⱼ vⱼ / √F`, dimensionless, `0` at
/// an exact minimiser, the same for every rescaling of single variables.
/// Points outside the box are treated as sitting on the bound they
/// violate. Returns `+∞` if anything is not finite.
pub fn kkt_error(p: &LsqBoxProblem<'_>, x: &[f64]) -> f64 {
    let (m, n) = (p.nrows(), p.nvars());
    let r = residual(p, x);
    let ax: Vec<f64> = (0..m).map(|i| r[i] + p.b[i]).collect();
    let dx2: f64 = (0..n).map(|j| p.diag[j] * x[j] * x[j]).sum();
    let mut measure = KktMeasure::new(ax.iter().map(|v| v * v).sum::<f64>() + dx2);
    for (j, &xj) in x.iter().enumerate().take(n) {
        let col = p.a.col(j);
        let (mut atax, mut atb, mut norm2) = (0.0, 0.0, 0.0);
        for i in 0..m {
            let aij = col[i];
            atax += aij * ax[i];
            atb += aij * p.b[i];
            norm2 += aij * aij;
        }
        let q = p.linear[j] - 2.0 * atb;
        let g = 2.0 * (atax + p.diag[j] * xj) + q;
        let (lo, hi) = (p.lower[j], p.upper[j]);
        let curvature = 2.0 * (norm2 + p.diag[j]);
        measure.add_size(size_root(curvature, hi - lo, q));
        measure.add(projected_gradient(g, xj, lo, hi), curvature, hi - lo);
    }
    measure.value()
}

/// [`kkt_error`] summed up variable by variable (the dense backend's
/// workspace gives it its own, rescaled, copy of the problem: the measure
/// is invariant under that). `√F` is kept as the largest root of its
/// terms, so that boxes up to the largest float do not overflow it.
pub(crate) struct KktMeasure {
    violation: f64,
    /// `√F` so far
    root_size: f64,
}

impl KktMeasure {
    /// With `‖Ax‖² + Σ dⱼxⱼ²`.
    pub(crate) fn new(quadratic: f64) -> KktMeasure {
        KktMeasure {
            violation: 0.0,
            root_size: quadratic.abs().sqrt(),
        }
    }

    /// Takes the terms of `F` that do not depend on `x`: [`size_root`] of
    /// a variable, or the largest of several.
    #[inline]
    pub(crate) fn add_size(&mut self, root: f64) {
        self.root_size = max_abs([self.root_size, root]);
    }

    /// Adds a variable's violation: its projected gradient `pgⱼ`, its
    /// curvature `Qⱼⱼ ≥ 0` and its box width `wⱼ`.
    #[inline]
    pub(crate) fn add(&mut self, projected: f64, curvature: f64, width: f64) {
        let pg = projected.abs();
        // min(|pg|/√Q, √(|pg| w)); the first is +∞ for Q = 0
        let v = (pg / curvature.sqrt()).min(pg.sqrt() * width.sqrt());
        self.violation = max_abs([self.violation, if pg == 0.0 { 0.0 } else { v }]);
    }

    /// The measure of the variables added.
    pub(crate) fn value(&self) -> f64 {
        scaled_violation(self.violation, self.root_size)
    }
}

/// The root of a variable's terms of `F` that do not depend on `x`,
/// `max(√(|qⱼ| wⱼ), √(Qⱼⱼ/2) wⱼ)`, from its curvature `Qⱼⱼ ≥ 0`, its box
/// width `wⱼ` and its linear coefficient `qⱼ = cⱼ − 2aⱼᵀb`.
#[inline]
pub(crate) fn size_root(curvature: f64, width: f64, q: f64) -> f64 {
    max_abs([
        q.abs().sqrt() * width.sqrt(),
        (0.5 * curvature).sqrt() * width,
    ])
}

/// Projected gradient of one coordinate (see the
/// [module documentation](super)).
#[inline]
pub(crate) fn projected_gradient(g: f64, x: f64, lo: f64, hi: f64) -> f64 {
    if lo >= hi {
        0.0
    } else if x <= lo {
        g.min(0.0)
    } else if x >= hi {
        g.max(0.0)
    } else {
        g
    }
}

/// `viol / scale` with the conventions of [`kkt_error`]: `0/0 = 0`, anything
/// non-finite maps to `+∞`.
#[inline]
pub(crate) fn scaled_violation(viol: f64, scale: f64) -> f64 {
    if !(viol.is_finite() && scale.is_finite()) {
        f64::INFINITY
    } else if viol == 0.0 {
        0.0
    } else if scale > 0.0 {
        viol / scale
    } else {
        f64::INFINITY
    }
}

/// Largest box width `maxᵢ (upperᵢ − lowerᵢ)` (`0` for no variables).
pub(crate) fn max_width(lower: &[f64], upper: &[f64]) -> f64 {
    lower
        .iter()
        .zip(upper)
        .map(|(lo, hi)| hi - lo)
        .fold(0.0_f64, f64::max)
}

/// Largest magnitude; NaN if any entry is NaN (unlike `f64::max`).
pub(crate) fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0_f64, |acc, x| {
        if x.is_nan() || acc.is_nan() {
            f64::NAN
        } else {
            acc.max(x.abs())
        }
    })
}

#[inline]
pub(crate) fn inf_norm(v: &[f64]) -> f64 {
    max_abs(v.iter().copied())
}

/// `A x − b` (column-oriented loop, `A` may have any strides).
pub(crate) fn residual(p: &LsqBoxProblem<'_>, x: &[f64]) -> Vec<f64> {
    let mut r: Vec<f64> = p.b.iter().map(|v| -v).collect();
    for (j, &xj) in x.iter().enumerate().take(p.nvars()) {
        if xj != 0.0 {
            let col = p.a.col(j);
            for (i, ri) in r.iter_mut().enumerate() {
                *ri += col[i] * xj;
            }
        }
    }
    r
}

/// Makes `x` finite and, as far as the bounds allow, inside the box: NaN
/// entries (and, when a bound is unusable, ±∞) go to the lower bound, the rest
/// are clamped. Non-finite bounds are ignored; crossed bounds give the lower
/// one. Never panics, whatever the lengths.
pub(crate) fn sanitize_into_box(p: &LsqBoxProblem<'_>, x: &mut [f64]) {
    for (i, xi) in x.iter_mut().enumerate() {
        let lo = p.lower.get(i).copied().filter(|v| v.is_finite());
        let hi = p.upper.get(i).copied().filter(|v| v.is_finite());
        let mut v = *xi;
        if v.is_nan() {
            v = lo.or(hi).unwrap_or(0.0);
        }
        if let Some(h) = hi {
            v = v.min(h);
        }
        if let Some(l) = lo {
            v = v.max(l);
        }
        if !v.is_finite() {
            v = 0.0;
        }
        *xi = v;
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::*;
    use faer::Mat;

    #[test]
    fn validate_rejects_bad_input() {
        let mut rng = Rng::new(3);
        let good = random_problem(&mut rng, 4, 3, 0.0, BoxKind::Unit);
        assert!(validate(&good.view()).is_ok());

        let mut bad = good.clone();
        bad.b[1] = f64::NAN;
        assert!(validate(&bad.view()).is_err());
        let mut bad = good.clone();
        bad.a[(2, 1)] = f64::INFINITY;
        assert!(validate(&bad.view()).is_err());
        let mut bad = good.clone();
        bad.lower[0] = 2.0;
        assert!(validate(&bad.view()).is_err());
        let mut bad = good.clone();
        bad.diag[2] = -1.0;
        assert!(validate(&bad.view()).is_err());
        let mut bad = good.clone();
        bad.linear.pop();
        assert!(validate(&bad.view()).is_err());
    }

    #[test]
    fn objective_and_kkt_error_by_hand() {
        // f(x) = (2x − 1)² + x² + x on [0, 1]: f' = 10x − 3, minimiser 0.3.
        let a = Mat::from_fn(1, 1, |_, _| 2.0);
        let p = LsqBoxProblem {
            a: a.as_ref(),
            b: &[1.0],
            diag: &[1.0],
            linear: &[1.0],
            lower: &[0.0],
            upper: &[1.0],
        };
        assert!((objective(&p, &[0.5]) - (0.0 + 0.25 + 0.5)).abs() < 1e-15);
        assert_eq!(kkt_error(&p, &[0.3]), 0.0);
        // At x = 0 the gradient −3 points into the box: violation
        // min(3/√Q₀₀, √(3·width)) = 3/√10, F = max(‖Ax‖² = 0,
        // |c − 2aᵀb|·width = 3, Q₀₀·width²/2 = 5) = 5.
        assert!((kkt_error(&p, &[0.0]) - 3.0 / 50f64.sqrt()).abs() < 1e-15);
        // With the upper bound 0.2, at x = 0.2 the gradient −1 (descent
        // towards larger x) points out of the box: no violation.
        let p_upper = LsqBoxProblem { upper: &[0.2], ..p };
        assert_eq!(kkt_error(&p_upper, &[0.2]), 0.0);
        assert_eq!(kkt_error(&p, &[f64::NAN]), f64::INFINITY);
    }

    #[test]
    fn sanitize_handles_nan_and_bad_bounds() {
        let a = Mat::<f64>::zeros(0, 3);
        let p = LsqBoxProblem {
            a: a.as_ref(),
            b: &[],
            diag: &[0.0; 3],
            linear: &[0.0; 3],
            lower: &[0.0, f64::NAN, 1.0],
            upper: &[1.0, 2.0, 0.0],
        };
        let mut x = [f64::NAN, f64::NEG_INFINITY, 0.5];
        sanitize_into_box(&p, &mut x);
        assert_eq!(x, [0.0, 0.0, 1.0]);
        assert!(x.iter().all(|v| v.is_finite()));
        let good = LsqBoxProblem {
            lower: &[0.0; 3],
            upper: &[1.0; 3],
            ..p
        };
        let mut y = [f64::NAN, f64::INFINITY, -3.0];
        sanitize_into_box(&good, &mut y);
        assert!(in_box(&good, &y));
        assert_eq!(y, [0.0, 1.0, 0.0]);
    }
}
