//! Small deterministic problem generator shared by the backend tests, and
//! the box check they all make.

use faer::Mat;

use super::LsqBoxProblem;

/// xorshift64* — deterministic and dependency free.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// Approximately standard normal (sum of uniforms).
    pub fn normal(&mut self) -> f64 {
        (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
    }
}

/// Owned problem data.
#[derive(Clone, Debug)]
pub struct OwnedProblem {
    pub a: Mat<f64>,
    pub b: Vec<f64>,
    pub diag: Vec<f64>,
    pub linear: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

impl OwnedProblem {
    pub fn view(&self) -> LsqBoxProblem<'_> {
        LsqBoxProblem {
            a: self.a.as_ref(),
            b: &self.b,
            diag: &self.diag,
            linear: &self.linear,
            lower: &self.lower,
            upper: &self.upper,
        }
    }

    /// The problem with one variable appended: its column of `A`, its
    /// `d`, `c` and bounds.
    pub fn with_variable(
        &self,
        column: &[f64],
        diag: f64,
        linear: f64,
        (lower, upper): (f64, f64),
    ) -> OwnedProblem {
        let (m, n) = (self.a.nrows(), self.a.ncols());
        assert_eq!(column.len(), m);
        let mut with = self.clone();
        with.a = Mat::from_fn(
            m,
            n + 1,
            |i, j| if j < n { self.a[(i, j)] } else { column[i] },
        );
        with.diag.push(diag);
        with.linear.push(linear);
        with.lower.push(lower);
        with.upper.push(upper);
        with
    }
}

/// Kind of box for [`random_problem`].
#[derive(Clone, Copy, Debug)]
pub enum BoxKind {
    /// Activations in [0, 1], target partly out of reach.
    Unit,
    /// Narrow random boxes: most bounds active.
    Tight,
    /// Wide boxes: few bounds active.
    #[allow(dead_code)]
    Loose,
}

/// Random muscle-like problem: `zero_d_fraction` of the `dᵢ` are zero.
pub fn random_problem(
    rng: &mut Rng,
    m: usize,
    n: usize,
    zero_d_fraction: f64,
    kind: BoxKind,
) -> OwnedProblem {
    let a = Mat::from_fn(m, n, |_, _| rng.normal());
    // A target reachable by an interior activation plus an unreachable
    // part, so that some bounds are active.
    let x_true: Vec<f64> = (0..n).map(|_| rng.range(-0.5, 1.5)).collect();
    let b: Vec<f64> = (0..m)
        .map(|i| (0..n).map(|j| a[(i, j)] * x_true[j]).sum::<f64>() + 0.3 * rng.normal())
        .collect();
    let diag: Vec<f64> = (0..n)
        .map(|_| {
            if rng.uniform() < zero_d_fraction {
                0.0
            } else {
                rng.range(1e-3, 1.0)
            }
        })
        .collect();
    let linear: Vec<f64> = (0..n).map(|_| 0.5 * rng.normal()).collect();
    let (lower, upper): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|_| match kind {
            BoxKind::Unit => (0.0, 1.0),
            BoxKind::Tight => {
                let c = rng.range(-0.5, 1.5);
                let w = rng.range(0.0, 0.2);
                (c - w, c + w)
            }
            BoxKind::Loose => (-10.0, 10.0),
        })
        .unzip();
    OwnedProblem {
        a,
        b,
        diag,
        linear,
        lower,
        upper,
    }
}

/// Whether every entry of `x` is finite and inside the box of `p`.
pub fn in_box(p: &LsqBoxProblem<'_>, x: &[f64]) -> bool {
    x.iter()
        .enumerate()
        .all(|(i, &v)| v.is_finite() && v >= p.lower[i] && v <= p.upper[i])
}
