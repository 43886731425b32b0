//! Reductions over `f64` slices in independent accumulators, so that they
//! vectorise: a single running sum or maximum is a chain of dependent
//! operations (measured: 0.8 ms over the tongue's factor, against a
//! fraction of that in [`LANES`] lanes).

#![forbid(unsafe_code)]

/// Independent accumulators of the vectorised passes.
pub const LANES: usize = 8;

/// `f` folded over `values` in [`LANES`] independent accumulators, each
/// starting from 0.
pub fn fold_lanes(values: &[f64], f: impl Fn(f64, f64) -> f64) -> [f64; LANES] {
    let mut acc = [0.0f64; LANES];
    let chunks = values.chunks_exact(LANES);
    let rest = chunks.remainder();
    for chunk in chunks {
        for i in 0..LANES {
            acc[i] = f(acc[i], chunk[i]);
        }
    }
    for (a, &v) in acc.iter_mut().zip(rest) {
        *a = f(*a, v);
    }
    acc
}

/// Whether every value is finite: v·0 is 0 for a finite v, NaN for NaN or
/// ±∞ (so no sum can overflow into a false alarm).
pub fn all_finite(values: &[f64]) -> bool {
    fold_lanes(values, |z, v| z + v * 0.0)
        .iter()
        .all(|&z| z == 0.0)
}

/// The largest magnitude (0 for no values), NaN if any value is NaN:
/// unlike `f64::max`, which drops a NaN, the NaN sticks (and a comparison
/// costs less per lane than `f64::max`'s NaN rule).
pub fn max_abs(values: &[f64]) -> f64 {
    let larger = |m: f64, v: f64| {
        let a = v.abs();
        if a > m || a.is_nan() {
            a
        } else {
            m
        }
    };
    fold_lanes(values, larger).into_iter().fold(0.0, larger)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_abs_is_the_largest_magnitude_and_keeps_a_nan_wherever_it_is() {
        let mut v: Vec<f64> = (0..2 * LANES + 3).map(|i| (i as f64) - 9.5).collect();
        assert_eq!(max_abs(&v), 9.5);
        assert_eq!(max_abs(&[]), 0.0);
        for i in 0..v.len() {
            let keep = v[i];
            v[i] = f64::NAN;
            assert!(max_abs(&v).is_nan(), "NaN at {i}");
            v[i] = f64::NEG_INFINITY;
            assert_eq!(max_abs(&v), f64::INFINITY, "-inf at {i}");
            v[i] = keep;
        }
    }

    #[test]
    fn all_finite_finds_a_non_finite_value_in_any_lane_and_the_tail() {
        let mut v = vec![1e308; 2 * LANES + 3];
        assert!(all_finite(&v));
        for i in 0..v.len() {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let keep = v[i];
                v[i] = bad;
                assert!(!all_finite(&v), "{bad} at {i}");
                v[i] = keep;
            }
        }
        assert!(all_finite(&[]));
    }
}
