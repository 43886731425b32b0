//! The capacitance matrix of Woodbury mode,
//!
//! ```text
//! M = I + B Bᵀ = I + Σ_{i ∈ F₊} aᵢ aᵢᵀ / dfacᵢ      (m × m)
//! ```
//!
//! kept from one face solve to the next. Forming it costs `m² |F₊| / 2`
//! flops, the bulk of a PDAS iteration; consecutive faces differ in few
//! variables (on the tongue's 1574 fibres about 80 exchanges against
//! 900 variables in `F₊`), so the next `M` is the last one plus the
//! outer products of the variables that joined `F₊` minus those of the
//! variables that left it: `m² k / 2` flops for `k` changes, one
//! triangular matrix product over the changed columns signed.
//!
//! `M ≥ I`, so the subtraction cannot make it indefinite in exact
//! arithmetic; in floating point each changed column leaves an error of
//! about `ε |bᵢ|²`, and the split of `F₊` bounds `|bᵢ|²` by ≈ 10⁸ (see the
//! parent module). `M` is formed afresh once the columns changed since it
//! was formed would reach `|F₊|`: the updates' accumulated error then
//! stays below the rounding of a freshly formed `M` (`ε |F₊|` such
//! terms), and their accumulated cost below one forming. The face solve's
//! refinement steps absorb both. Should the factorisation of an updated
//! `M` fail all the same, the caller forms it afresh. `M` is only kept
//! while `dfac` is fixed (PDAS and the crossover; the interior-point
//! method forms it unkept and invalidates it when it ends) and never
//! across solves.

use faer::linalg::matmul::triangular::{self as tri_matmul, BlockStructure};
use faer::{Accum, MatMut, MatRef, Par};

/// `M` for the variables in `member`, and the scratch of its updates.
#[derive(Default)]
pub(super) struct Capacitance {
    /// Lower triangle of `M` (column-major `m × m`; the strict upper
    /// triangle stays zero).
    mat: Vec<f64>,
    /// Whether variable `i` is in the `F₊` that `mat` was formed for.
    member: Vec<bool>,
    /// Whether `mat` and `member` describe the current problem and `dfac`.
    valid: bool,
    /// Columns changed by the updates since `mat` was formed.
    changed: usize,
    /// Membership of the requested `F₊` (scratch, swapped into `member`).
    next: Vec<bool>,
    /// The changed columns `± bᵢ` (sign: + joined, − left) and `bᵢ`.
    signed: Vec<f64>,
    plain: Vec<f64>,
}

/// Inputs of [`Capacitance::form`]: the problem's `A` (column-major
/// `m × n`) and `dfac`, the requested `F₊`, and `B` over it.
pub(super) struct Plus<'a> {
    pub a: &'a [f64],
    pub dfac: &'a [f64],
    pub m: usize,
    pub plus: &'a [usize],
    pub bmat: &'a [f64],
}

impl Capacitance {
    /// Forgets `M` (a new problem, or `dfac` about to change).
    pub(super) fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Writes `M` for `p.plus` into `out` (`m × m`, column-major, strict
    /// upper triangle zero): updated from the kept `M` while the columns
    /// changed since it was formed stay below `|F₊|` (module doc), else
    /// formed from `p.bmat`. With `keep` false (the interior-point method,
    /// whose `dfac` changes every iteration) it is formed and not kept.
    /// Returns whether it was updated.
    pub(super) fn form(&mut self, p: &Plus<'_>, keep: bool, out: &mut Vec<f64>) -> bool {
        let (m, n) = (p.m, p.dfac.len());
        let updated = keep && self.valid && self.member.len() == n && self.update(p);
        if !updated {
            self.mat.clear();
            self.mat.resize(m * m, 0.0);
            for i in 0..m {
                self.mat[i + i * m] = 1.0;
            }
            let bm = MatRef::from_column_major_slice(&p.bmat[..m * p.plus.len()], m, p.plus.len());
            add_lower_product(&mut self.mat, m, bm, bm);
            self.member.clear();
            self.member.resize(n, false);
            for &i in p.plus {
                self.member[i] = true;
            }
            self.valid = keep;
            self.changed = 0;
        }
        out.clear();
        out.extend_from_slice(&self.mat);
        updated
    }

    /// Updates `mat` to `p.plus` unless that would bring the columns
    /// changed since it was formed to `|F₊|`; whether it did.
    fn update(&mut self, p: &Plus<'_>) -> bool {
        let (m, n) = (p.m, p.dfac.len());
        self.next.clear();
        self.next.resize(n, false);
        for &i in p.plus {
            self.next[i] = true;
        }
        let changed = (0..n).filter(|&i| self.member[i] != self.next[i]).count();
        if self.changed + changed >= p.plus.len() {
            return false;
        }
        self.changed += changed;
        self.signed.clear();
        self.plain.clear();
        for i in (0..n).filter(|&i| self.member[i] != self.next[i]) {
            let s = 1.0 / p.dfac[i].sqrt();
            let sign = if self.next[i] { s } else { -s };
            let col = &p.a[i * m..(i + 1) * m];
            self.signed.extend(col.iter().map(|v| v * sign));
            self.plain.extend(col.iter().map(|v| v * s));
        }
        let lhs = MatRef::from_column_major_slice(&self.signed, m, changed);
        let rhs = MatRef::from_column_major_slice(&self.plain, m, changed);
        add_lower_product(&mut self.mat, m, lhs, rhs);
        std::mem::swap(&mut self.member, &mut self.next);
        true
    }
}

/// The lower triangle of `mat` (`m × m`) += `lhs · rhsᵀ`.
fn add_lower_product(mat: &mut [f64], m: usize, lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>) {
    tri_matmul::matmul(
        MatMut::from_column_major_slice_mut(&mut mat[..m * m], m, m),
        BlockStructure::TriangularLower,
        Accum::Add,
        lhs,
        BlockStructure::Rectangular,
        rhs.transpose(),
        BlockStructure::Rectangular,
        1.0,
        Par::Seq,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::qp::test_support::Rng;

    /// [`Capacitance::form`] for `plus`, with `B` over it (columns
    /// `aᵢ / √dfacᵢ`).
    fn form(
        c: &mut Capacitance,
        (a, dfac, m): (&[f64], &[f64], usize),
        plus: &[usize],
        keep: bool,
        out: &mut Vec<f64>,
    ) -> bool {
        let bmat: Vec<f64> = plus
            .iter()
            .flat_map(|&i| {
                a[i * m..(i + 1) * m]
                    .iter()
                    .map(move |v| v / dfac[i].sqrt())
            })
            .collect();
        let p = Plus {
            a,
            dfac,
            m,
            plus,
            bmat: &bmat,
        };
        c.form(&p, keep, out)
    }

    #[test]
    fn updated_matrix_matches_the_one_formed_afresh() {
        let mut rng = Rng::new(9);
        let (m, n) = (7, 40);
        let a: Vec<f64> = (0..m * n).map(|_| rng.normal()).collect();
        let dfac: Vec<f64> = (0..n).map(|_| rng.range(1e-3, 1.0)).collect();
        let mut kept = Capacitance::default();
        let mut fresh = Capacitance::default();
        let (mut out, mut want) = (Vec::new(), Vec::new());
        let mut plus: Vec<usize> = (0..n).filter(|i| i % 2 == 0).collect();
        let mut updates = 0;
        for step in 0..12 {
            // a few variables join, a few leave
            let j = (step * 7 + 3) % n;
            if let Some(k) = plus.iter().position(|&i| i == j) {
                plus.remove(k);
            } else {
                plus.push(j);
            }
            if step % 3 == 0 {
                plus.retain(|&i| i != (step * 5 + 1) % n);
            }
            let problem = (&a[..], &dfac[..], m);
            updates += usize::from(form(&mut kept, problem, &plus, true, &mut out));
            fresh.invalidate();
            assert!(!form(&mut fresh, problem, &plus, true, &mut want));
            for c in 0..m {
                for r in 0..m {
                    let (got, exp) = (out[r + c * m], want[r + c * m]);
                    if r < c {
                        assert_eq!(got, 0.0, "upper triangle at ({r}, {c})");
                    } else {
                        assert!(
                            (got - exp).abs() <= 1e-12 * exp.abs().max(1.0),
                            "({r}, {c})"
                        );
                    }
                }
            }
        }
        assert_eq!(updates, 11, "every step after the first is an update");
    }

    #[test]
    fn updates_stop_before_their_changed_columns_reach_the_free_set() {
        let mut rng = Rng::new(4);
        let (m, n) = (3, 50);
        let a: Vec<f64> = (0..m * n).map(|_| rng.normal()).collect();
        let dfac = vec![1.0; n];
        let problem = (&a[..], &dfac[..], m);
        let mut c = Capacitance::default();
        let mut out = Vec::new();
        // 20 variables in F₊, one swapped for an outsider per step: two
        // changed columns an update, so every tenth form is fresh; the
        // repeated set in between changes nothing and costs no budget
        let mut plus: Vec<usize> = (0..20).collect();
        let mut fresh = Vec::new();
        for step in 0..30 {
            plus[step % 20] = 20 + step;
            if !form(&mut c, problem, &plus, true, &mut out) {
                fresh.push(step);
            }
            assert!(
                form(&mut c, problem, &plus, true, &mut out),
                "unchanged set"
            );
        }
        assert_eq!(fresh, vec![0, 10, 20]);
    }

    #[test]
    fn an_unkept_or_invalidated_matrix_is_formed_afresh() {
        let (m, n) = (2, 3);
        let a = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let dfac = vec![1.0; n];
        let mut c = Capacitance::default();
        let mut out = Vec::new();
        let plus = [0, 1, 2];
        let problem = (&a[..], &dfac[..], m);
        form(&mut c, problem, &plus, false, &mut out);
        assert!(
            !form(&mut c, problem, &plus, true, &mut out),
            "not kept by the unkept form"
        );
        // M = I + e₁e₁ᵀ + e₂e₂ᵀ + (1,1)(1,1)ᵀ, lower triangle
        assert_eq!(out, vec![3.0, 1.0, 0.0, 3.0]);
        assert!(
            form(&mut c, problem, &plus, true, &mut out),
            "nothing changed: an (empty) update"
        );
        c.invalidate();
        assert!(!form(&mut c, problem, &plus, true, &mut out));
    }
}
