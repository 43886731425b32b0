use super::*;
use faer::Mat;

/// A small saddle-point system: A = tridiagonal SPD, one constraint row
/// on the first three velocities.
fn small_system() -> (KktSolver, Vec<(usize, usize, f64)>) {
    let n_u = 6;
    let mut entries = Vec::new();
    for i in 0..n_u {
        entries.push((i, i, 4.0 + i as f64));
        if i + 1 < n_u {
            entries.push((i, i + 1, -1.0));
        }
        if i < 3 {
            entries.push((i, n_u, 1.0 + 0.1 * i as f64));
        }
    }
    let pattern: Vec<_> = entries.iter().map(|&(r, c, _)| (r, c)).collect();
    let mut kkt = KktSolver::new(n_u, 1, &pattern).unwrap();
    for &(r, c, v) in &entries {
        let p = kkt.position(r, c).unwrap();
        kkt.values_mut()[p] += v;
    }
    (kkt, entries)
}

#[test]
fn saddle_point_solve_reaches_round_off() {
    let (mut kkt, _) = small_system();
    kkt.factorise().unwrap();
    let b = Mat::from_fn(7, 2, |i, j| (i as f64 + 1.0) * (j as f64 + 0.5));
    let mut x = b.clone();
    kkt.solve_in_place(x.as_mut());
    let res = kkt.relative_residual(x.as_ref(), b.as_ref());
    assert!(res < 1e-14, "residual {res}");
}

/// The condensed solve against a dense LU solution of the full KKT
/// matrix: a 2-D grid Laplacian plus mass (SPD A, 30 unknowns, in a
/// scrambled numbering so that the AMD order is not the identity) and 5
/// overlapping constraint rows of 6 unknowns each.
#[test]
fn condensed_solve_matches_the_dense_kkt_solution() {
    let (nx, n_c) = (6, 5);
    let n_u = nx * 5;
    let id = |i: usize, j: usize| (7 * (i * nx + j)) % n_u; // 7 ⟂ 30
    let mut entries: Vec<(usize, usize, f64)> = Vec::new();
    for i in 0..5 {
        for j in 0..nx {
            entries.push((id(i, j), id(i, j), 4.5 + 0.1 * j as f64));
            if j + 1 < nx {
                entries.push((id(i, j), id(i, j + 1), -1.0));
            }
            if i + 1 < 5 {
                entries.push((id(i, j), id(i + 1, j), -1.0));
            }
        }
    }
    for e in 0..n_c {
        for k in 0..6 {
            let u = (5 * e + k) % n_u;
            entries.push((u, n_u + e, 0.5 + 0.25 * k as f64 - 0.1 * e as f64));
        }
    }
    let upper = |&(r, c, v): &(usize, usize, f64)| (r.min(c), r.max(c), v);
    let entries: Vec<_> = entries.iter().map(upper).collect();
    let pattern: Vec<_> = entries.iter().map(|&(r, c, _)| (r, c)).collect();
    let mut kkt = KktSolver::new(n_u, n_c, &pattern).unwrap();
    let n = n_u + n_c;
    let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
    for &(r, c, v) in &entries {
        let p = kkt.position(r, c).unwrap();
        kkt.values_mut()[p] += v;
        dense[(r, c)] += v;
        if r != c {
            dense[(c, r)] += v;
        }
    }
    kkt.factorise().unwrap();
    let b = Mat::from_fn(n, 3, |i, j| ((3 * i + 5 * j) % 11) as f64 - 5.0);
    let mut x = b.clone();
    kkt.solve_in_place(x.as_mut());
    let mut unrefined = b.clone();
    kkt.back_substitute(unrefined.as_mut());
    let lu = dense.lu();
    for j in 0..3 {
        let bj = nalgebra::DVector::from_fn(n, |i, _| b[(i, j)]);
        let reference = lu.solve(&bj).unwrap();
        let scale = reference.amax();
        let err = (0..n).fold(0.0f64, |m, i| m.max((x[(i, j)] - reference[i]).abs()));
        let err0 = (0..n).fold(0.0f64, |m, i| {
            m.max((unrefined[(i, j)] - reference[i]).abs())
        });
        assert!(err <= 1e-13 * scale, "column {j}: refined error {err:e}");
        // measured 6e-16 refined, 6e-8 unrefined (the compliance w⁻¹)
        assert!(err0 <= 1e-6 * scale, "column {j}: unrefined error {err0:e}");
    }
    // right-hand sides on a few unknowns only: the pruned forward
    // substitution gives the full one's result
    let support = [id(0, 0), id(4, 5), id(2, 3)];
    let b = Mat::from_fn(
        n,
        3,
        |i, j| if i == support[j] { 1.0 + j as f64 } else { 0.0 },
    );
    let (mut full, mut pruned) = (b.clone(), b.clone());
    kkt.back_substitute(full.as_mut());
    kkt.back_substitute_supported(pruned.as_mut(), &support);
    let diff = (&full - &pruned).norm_max();
    assert!(
        diff <= 1e-14 * full.norm_max(),
        "pruned solve differs by {diff:e}"
    );
}

#[test]
fn position_is_symmetric_and_none_outside_pattern() {
    let (kkt, _) = small_system();
    assert_eq!(kkt.position(0, 1), kkt.position(1, 0));
    assert_eq!(kkt.position(0, 6), kkt.position(6, 0));
    assert!(kkt.position(0, 4).is_none());
    assert!(
        kkt.position(6, 6).is_none(),
        "the constraint block is not stored"
    );
    // the condensation couples the unknowns of a constraint row
    assert!(kkt.position(0, 2).is_some());
}

#[test]
fn non_finite_value_is_reported() {
    let (mut kkt, _) = small_system();
    let p = kkt.position(2, 2).unwrap();
    kkt.values_mut()[p] = f64::NAN;
    assert_eq!(kkt.factorise(), Err(KktError::NonFinite { position: p }));
}

/// Regression: the residual's maxima were `f64::max` folds, which drop a
/// NaN, so a solution with a NaN entry could report a small residual.
#[test]
fn relative_residual_of_a_solution_with_a_nan_is_nan() {
    let (mut kkt, _) = small_system();
    kkt.factorise().unwrap();
    let b = Mat::from_fn(7, 1, |i, _| i as f64 + 1.0);
    let mut x = b.clone();
    kkt.solve_in_place(x.as_mut());
    assert!(kkt.relative_residual(x.as_ref(), b.as_ref()) < 1e-14);
    for i in 0..7 {
        let mut bad = x.clone();
        bad[(i, 0)] = f64::NAN;
        let res = kkt.relative_residual(bad.as_ref(), b.as_ref());
        assert!(res.is_nan(), "NaN at row {i}: residual {res}");
    }
}

/// `refine_until` takes at most `max_steps` refinement steps: with none
/// it leaves the solution as it is and reports its residual; with one,
/// from zero, it reaches the condensed solve's accuracy.
#[test]
fn refine_until_takes_at_most_max_steps() {
    let (mut kkt, _) = small_system();
    kkt.factorise().unwrap();
    let b = Mat::from_fn(7, 1, |i, _| i as f64 + 1.0);
    let mut x = Mat::<f64>::zeros(7, 1);
    let res = kkt.refine_until(x.as_mut(), b.as_ref(), 0, 0.0);
    assert_eq!(x, Mat::<f64>::zeros(7, 1));
    assert_eq!(res, kkt.relative_residual(x.as_ref(), b.as_ref()));
    assert_eq!(res, 1.0);
    let res = kkt.refine_until(x.as_mut(), b.as_ref(), 1, 0.0);
    assert!(res < 1e-8, "residual {res} after one step");
    assert_eq!(res, kkt.relative_residual(x.as_ref(), b.as_ref()));
}

/// A finite matrix whose Cholesky factor overflows (a tiny first pivot
/// under a huge coupling: L₂₁ = 1e308 / 1e-5) is refused as such, not
/// handed on with infinite factors.
#[test]
fn a_factor_that_overflows_is_refused() {
    let entries = [(0, 0, 1e-10), (0, 1, 1e308), (1, 1, 1.0)];
    let pattern: Vec<_> = entries.iter().map(|&(r, c, _)| (r, c)).collect();
    let mut kkt = KktSolver::new(2, 0, &pattern).unwrap();
    for &(r, c, v) in &entries {
        let p = kkt.position(r, c).unwrap();
        kkt.values_mut()[p] = v;
    }
    assert_eq!(kkt.factorise(), Err(KktError::NonFiniteFactor));
    assert_eq!(kkt.factorisation_id(), 0, "not marked as factorised");
}
