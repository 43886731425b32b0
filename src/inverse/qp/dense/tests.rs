//! Tests of the dense backend on its own: analytic solutions, warm starts,
//! the interior-point fallback and crossover, hard (singular, badly scaled)
//! problems, and the workspace's KKT evaluation.

use super::*;
use crate::inverse::qp::test_support::*;
use crate::inverse::qp::{kkt_error, objective, ClarabelSolver};
use faer::Mat;

#[test]
fn diagonal_problem_matches_analytic_solution() {
    // A = diag(a), so f separates: xᵢ* = clamp((2aᵢbᵢ − cᵢ) / (2(aᵢ² + dᵢ))).
    let n = 6;
    let av = [1.0, 2.0, 0.5, 3.0, 1.5, 0.0];
    let b = [0.5, -1.0, 4.0, 0.9, 0.3, 1.0];
    let d = [0.1, 0.0, 0.2, 0.0, 1.0, 0.5];
    let c = [0.0, 0.3, -0.1, 0.2, 0.0, -0.4];
    let lo = [0.0; 6];
    let hi = [1.0; 6];
    let a = Mat::from_fn(n, n, |i, j| if i == j { av[i] } else { 0.0 });
    let p = LsqBoxProblem {
        a: a.as_ref(),
        b: &b,
        diag: &d,
        linear: &c,
        lower: &lo,
        upper: &hi,
    };
    let expect: Vec<f64> = (0..n)
        .map(|i| ((2.0 * av[i] * b[i] - c[i]) / (2.0 * (av[i] * av[i] + d[i]))).clamp(lo[i], hi[i]))
        .collect();
    let mut solver = DenseSolver::new();
    for warm in [[0.0; 6], [1.0; 6], [0.5; 6]] {
        let mut x = warm;
        let rep = solver.solve(&p, &mut x);
        assert_eq!(rep.status, QpStatus::Optimal);
        for i in 0..n {
            assert!(
                (x[i] - expect[i]).abs() < 1e-14,
                "x[{i}] = {} vs {}",
                x[i],
                expect[i]
            );
        }
        assert!(rep.kkt_error <= 1e-14);
        assert!((rep.objective - objective(&p, &x)).abs() <= 1e-14 * (1.0 + rep.objective.abs()));
    }
    // The reference backend agrees to its own accuracy.
    let mut x = [0.5; 6];
    let rep = ClarabelSolver::new().solve(&p, &mut x);
    assert_eq!(rep.status, QpStatus::Optimal);
    for i in 0..n {
        assert!(
            (x[i] - expect[i]).abs() < 1e-7,
            "clarabel x[{i}] = {}",
            x[i]
        );
    }
    // Some of them sit on a bound, some inside: the test covers both.
    assert!(expect.iter().any(|&v| v == 0.0 || v == 1.0));
    assert!(expect.iter().any(|&v| v > 0.0 && v < 1.0));
}

/// Regression test for the initial active set: predicting it from the warm
/// start's multipliers freed many correlated exciters at once, and PDAS then
/// needed several exchanges per controller step (4.7 per solve for the
/// tentacle's 276 fibres). Starting on the bounds the warm start lies on
/// keeps a slowly drifting problem with correlated columns (fibres of 21
/// muscles) at 1.5 iterations per step; the prediction needed 3.6
/// (measured with it before it was removed).
#[test]
fn drifting_correlated_problem_stays_at_few_iterations_from_the_warm_bounds() {
    let mut rng = Rng::new(5);
    let (m, n, muscles) = (42, 400, 21);
    let base = Mat::from_fn(m, muscles, |_, _| rng.normal());
    let mut prob = random_problem(&mut rng, m, n, 0.0, BoxKind::Unit);
    prob.a = Mat::from_fn(m, n, |i, j| base[(i, j % muscles)] + 0.15 * rng.normal());
    for d in prob.diag.iter_mut() {
        *d *= 1e-2;
    }
    let mut solver = DenseSolver::new();
    let mut x = vec![0.0; n];
    assert_eq!(solver.solve(&prob.view(), &mut x).status, QpStatus::Optimal);
    let steps = 40;
    let mut total = 0;
    for _ in 0..steps {
        for v in prob.b.iter_mut() {
            *v += 0.1 * rng.normal();
        }
        for j in 0..n {
            for i in 0..m {
                prob.a[(i, j)] += 1e-3 * rng.normal();
            }
        }
        let report = solver.solve(&prob.view(), &mut x);
        assert_eq!(report.status, QpStatus::Optimal);
        total += report.iterations;
    }
    let mean = total as f64 / steps as f64;
    assert!(mean <= 2.5, "{mean} iterations per step");
}

#[test]
fn warm_start_needs_fewer_iterations_than_cold() {
    let mut rng = Rng::new(11);
    let mut solver = DenseSolver::new();
    let (mut cold_total, mut warm_total) = (0, 0);
    for &(m, n) in &[(48, 16), (48, 120), (42, 400)] {
        let mut prob = random_problem(&mut rng, m, n, 0.0, BoxKind::Unit);
        let mut x = vec![0.0; n];
        let first = solver.solve(&prob.view(), &mut x);
        assert_eq!(first.status, QpStatus::Optimal);
        // Small perturbation of the target, as between two time steps.
        for v in prob.b.iter_mut() {
            *v += 1e-3 * rng.normal();
        }
        let mut xc = vec![0.0; n];
        let cold = solver.solve(&prob.view(), &mut xc);
        let warm = solver.solve(&prob.view(), &mut x);
        assert_eq!(cold.status, QpStatus::Optimal);
        assert_eq!(warm.status, QpStatus::Optimal);
        assert!(
            warm.iterations <= cold.iterations,
            "m={m} n={n}: warm {} cold {}",
            warm.iterations,
            cold.iterations
        );
        assert!(
            warm.iterations <= 3,
            "warm start took {} iterations",
            warm.iterations
        );
        let rel = (warm.objective - cold.objective).abs() / cold.objective.abs().max(1.0);
        assert!(rel < 1e-10);
        cold_total += cold.iterations;
        warm_total += warm.iterations;
    }
    assert!(
        warm_total < cold_total,
        "warm {warm_total} cold {cold_total}"
    );
}

#[test]
fn interior_point_fallback_alone_reaches_the_optimum() {
    // With no active-set iterations the interior-point method and the
    // crossover must do all the work; compare with the normal path.
    let mut rng = Rng::new(5);
    let opts = DenseOptions {
        max_active_set_iter: 0,
        ..DenseOptions::default()
    };
    let mut fallback = DenseSolver::with_options(opts);
    let mut plain = DenseSolver::new();
    for &(m, n, z, kind) in &[
        (30, 10, 0.0, BoxKind::Unit),
        (20, 60, 0.3, BoxKind::Tight),
        (10, 40, 1.0, BoxKind::Unit),
        (42, 300, 0.0, BoxKind::Unit),
    ] {
        let prob = random_problem(&mut rng, m, n, z, kind);
        let mut x1 = vec![0.0; n];
        let mut x2 = vec![0.0; n];
        let r1 = fallback.solve(&prob.view(), &mut x1);
        let r2 = plain.solve(&prob.view(), &mut x2);
        assert_eq!(r1.status, QpStatus::Optimal, "{r1:?}");
        assert_eq!(r2.status, QpStatus::Optimal, "{r2:?}");
        assert!(kkt_error(&prob.view(), &x1) <= 1e-9);
        assert!(r1.iterations <= 60, "{r1:?}");
        let rel = (r1.objective - r2.objective).abs() / r2.objective.abs().max(1.0);
        assert!(rel < 1e-9, "{} vs {}", r1.objective, r2.objective);
    }
}

#[test]
fn hard_problems_converge() {
    // Singular Hessians (d = 0, m < n, duplicate columns) and rows scaled
    // over six orders of magnitude: PDAS gives up on many of these and
    // the fallback must still deliver a KKT point no worse than
    // Clarabel's.
    let mut rng = Rng::new(77);
    let mut dense = DenseSolver::new();
    let mut clar = ClarabelSolver::new();
    let mut worst = 0;
    for rep in 0..3 {
        for &(m, n) in &[(16, 48), (30, 30), (5, 60), (42, 300), (60, 59)] {
            for zero_d in [0.0, 0.3, 1.0] {
                for kind in [BoxKind::Unit, BoxKind::Tight, BoxKind::Loose] {
                    let mut prob = random_problem(&mut rng, m, n, zero_d, kind);
                    if rep == 1 {
                        for i in 0..m {
                            let s = 10f64.powf(rng.range(-3.0, 3.0));
                            for j in 0..n {
                                prob.a[(i, j)] *= s;
                            }
                            prob.b[i] *= s;
                        }
                    }
                    if rep == 2 {
                        for j in 1..n {
                            if rng.uniform() < 0.3 {
                                for i in 0..m {
                                    prob.a[(i, j)] = prob.a[(i, j - 1)];
                                }
                            }
                        }
                    }
                    let p = prob.view();
                    let tag = format!("rep={rep} m={m} n={n} zero_d={zero_d} {kind:?}");
                    let mut x = vec![0.0; n];
                    let r = dense.solve(&p, &mut x);
                    assert_eq!(r.status, QpStatus::Optimal, "{tag}: {r:?}");
                    assert!(kkt_error(&p, &x) <= 1e-9, "{tag}: {r:?}");
                    worst = worst.max(r.iterations);
                    let mut xc = vec![0.0; n];
                    let rc = clar.solve(&p, &mut xc);
                    let scale = r.objective.abs().max(1.0);
                    assert!(
                        r.objective <= rc.objective + 1e-9 * scale,
                        "{tag}: {r:?} vs {rc:?}"
                    );
                }
            }
        }
    }
    assert!(worst <= 400, "worst case took {worst} iterations");
}

#[test]
fn workspace_kkt_matches_public_function() {
    let mut rng = Rng::new(8);
    let mut solver = DenseSolver::new();
    for &(m, n) in &[(12, 5), (5, 12)] {
        let prob = random_problem(&mut rng, m, n, 0.2, BoxKind::Tight);
        let mut x = vec![0.5; n];
        let rep = solver.solve(&prob.view(), &mut x);
        let k = kkt_error(&prob.view(), &x);
        assert!(
            (rep.kkt_error - k).abs() <= 1e-13,
            "{} vs {k}",
            rep.kkt_error
        );
        assert!(
            (rep.objective - objective(&prob.view(), &x)).abs()
                <= 1e-12 * rep.objective.abs().max(1.0)
        );
    }
}

/// The workspace keeps its buffers between solves and does not clear
/// those it overwrites (`workspace::fit`): a solver that has just solved
/// larger and differently shaped problems (Gram and Woodbury mode, faces
/// with and without unregularised variables; the active-set method, and
/// with no active-set iterations the interior-point method and the
/// crossover) must give the same bits as a fresh one. It fails where a
/// stale entry changes the result (checked by leaving the copy of A's
/// last column out); a stale entry in an interior-point direction only
/// perturbs the path, which the crossover to the exact face solution can
/// absorb (leaving one entry of its right-hand side out was not caught).
#[test]
fn a_reused_workspace_gives_the_bits_of_a_fresh_one() {
    let shapes = [
        (42, 300),
        (16, 48),
        (48, 16),
        (42, 120),
        (20, 20),
        (8, 60),
        (3, 10),
    ];
    let fallback = DenseOptions {
        max_active_set_iter: 0,
        ..DenseOptions::default()
    };
    for options in [DenseOptions::default(), fallback] {
        let mut rng = Rng::new(31);
        let mut reused = DenseSolver::with_options(options.clone());
        for &(m, n) in &shapes {
            for zero_d in [0.0, 0.5] {
                let prob = random_problem(&mut rng, m, n, zero_d, BoxKind::Tight);
                let warm: Vec<f64> = (0..n).map(|i| (i % 3) as f64 * 0.5).collect();
                let (mut x_reused, mut x_fresh) = (warm.clone(), warm);
                let r = reused.solve(&prob.view(), &mut x_reused);
                let f =
                    DenseSolver::with_options(options.clone()).solve(&prob.view(), &mut x_fresh);
                let tag = format!("{options:?} m={m} n={n} zero_d={zero_d}");
                assert_eq!(f.status, QpStatus::Optimal, "{tag}: {f:?}");
                assert_eq!(
                    (r.status, r.iterations, r.objective.to_bits()),
                    (f.status, f.iterations, f.objective.to_bits()),
                    "{tag}"
                );
                let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&x_reused), bits(&x_fresh), "{tag}");
            }
        }
    }
}

/// Regression (session 21): with the columns of A scaled over 10⁻³…10³
/// (an exciter's units, or muscles a thousand times weaker than others),
/// the unweighed KKT measure let the short columns' gradients, 10¹² below
/// the long ones', pass every tolerance, and the solver reported `Optimal`
/// up to 8.2 times the minimum. The minimum is that of the same problem
/// with its columns unscaled (the variables' units changed back).
#[test]
fn columns_scaled_over_six_decades() {
    let mut rng = Rng::new(77);
    let mut solver = DenseSolver::new();
    for &(m, n) in &[(16, 48), (30, 30), (5, 60), (42, 300), (60, 59), (48, 16)] {
        for zero_d in [0.0, 0.3, 1.0] {
            for kind in [BoxKind::Unit, BoxKind::Tight, BoxKind::Loose] {
                let plain = random_problem(&mut rng, m, n, zero_d, kind);
                let s: Vec<f64> = (0..n).map(|_| 10f64.powf(rng.range(-3.0, 3.0))).collect();
                let mut scaled = plain.clone();
                for (j, &sj) in s.iter().enumerate() {
                    for i in 0..m {
                        scaled.a[(i, j)] *= sj;
                    }
                    scaled.diag[j] *= sj * sj;
                    scaled.linear[j] *= sj;
                    scaled.lower[j] /= sj;
                    scaled.upper[j] /= sj;
                }
                let tag = format!("m={m} n={n} zero_d={zero_d} {kind:?}");
                let mut x = vec![0.0; n];
                let reference = solver.solve(&plain.view(), &mut x);
                assert_eq!(reference.status, QpStatus::Optimal, "{tag}");
                // cold, and warm from the middle of the box (the review's
                // iteration limits came from such starts)
                for middle in [false, true] {
                    let mut y: Vec<f64> = (0..n)
                        .map(|j| {
                            let (lo, hi) = (scaled.lower[j], scaled.upper[j]);
                            if middle {
                                0.5 * (lo + hi)
                            } else {
                                0.0
                            }
                        })
                        .collect();
                    let r = solver.solve(&scaled.view(), &mut y);
                    assert_eq!(r.status, QpStatus::Optimal, "{tag} {middle}: {r:?}");
                    assert!(in_box(&scaled.view(), &y), "{tag}");
                    let gap =
                        (r.objective - reference.objective) / reference.objective.abs().max(1.0);
                    assert!(gap.abs() <= 1e-9, "{tag} {middle}: gap {gap:e}, {r:?}");
                }
                // the measure is the same in either units (at the box's
                // middle, where it is far from round-off)
                let mid: Vec<f64> = (0..n)
                    .map(|j| 0.5 * (plain.lower[j] + plain.upper[j]))
                    .collect();
                let k = kkt_error(&plain.view(), &mid);
                let mid_s: Vec<f64> = mid.iter().zip(&s).map(|(v, sj)| v / sj).collect();
                let ks = kkt_error(&scaled.view(), &mid_s);
                assert!(
                    k > 1e-6 && (k - ks).abs() <= 1e-9 * k,
                    "{tag}: {k:e} vs {ks:e}"
                );
            }
        }
    }
}

#[test]
fn unit_gradient_scales_are_exact_and_normalise() {
    let mut rng = Rng::new(12);
    for k in -1022..=1023 {
        for mantissa in [1.0, 1.3, 1.999] {
            let gamma = mantissa * 2f64.powi(k);
            let s = super::workspace::unit_gradient(gamma);
            let unit = gamma * s;
            let top = if k == 1023 { 4.0 } else { 2.0 };
            assert!((1.0..top).contains(&unit), "{gamma:e}: γ s = {unit}");
            // a power of two: dividing and multiplying back is exact
            let v = rng.range(-1.0, 1.0);
            assert_eq!((v / s) * s, v, "{gamma:e}: s = {s:e}");
        }
    }
    for gamma in [0.0, 1e-310, f64::INFINITY, f64::NAN] {
        assert_eq!(super::workspace::unit_gradient(gamma), 1.0, "{gamma}");
    }
}

/// Regression (review, session 21): a variable of tiny curvature and a
/// nonzero `c` (a column of 1e-12, `c = 1`) made the first weighed
/// measure's scale 1e11 times too large, so that the cold start passed as
/// optimal, 1.35e-3 above the minimum. Its minimum is the problem's
/// without it (the variable sits at 0, the bound `c` favours).
#[test]
fn a_variable_of_tiny_curvature_does_not_hide_the_others() {
    for (seed, m, n, column) in [(5, 16, 48, 1e-12), (5, 48, 16, 1e-14), (9, 42, 300, 1e-12)] {
        let mut rng = Rng::new(seed);
        let base = random_problem(&mut rng, m, n, 0.0, BoxKind::Unit);
        let tiny: Vec<f64> = (0..m).map(|_| column * rng.normal()).collect();
        let with = base.with_variable(&tiny, 0.0, 1.0, (0.0, 1.0));
        let mut solver = DenseSolver::new();
        let mut x = vec![0.0; n];
        let reference = solver.solve(&base.view(), &mut x);
        let mut y = vec![0.0; n + 1];
        let r = solver.solve(&with.view(), &mut y);
        assert_eq!(r.status, QpStatus::Optimal, "{m}x{n}: {r:?}");
        let gap = (r.objective - reference.objective) / reference.objective.abs().max(1.0);
        assert!(gap.abs() <= 1e-9, "{m}x{n}: gap {gap:e}, {r:?}");
        // the cold start is far from optimal by the measure
        assert!(kkt_error(&with.view(), &vec![0.0; n + 1]) > 1e-3);
    }
}

/// Regression (review, session 21): bounds near the smallest float, which
/// the rescaling would round, keep their units; the result stays inside
/// the box.
#[test]
fn bounds_near_the_smallest_float_are_kept() {
    for (column, upper) in [(1e-12, 1.7e-301), (1e-150, 2.5e-160)] {
        let a = Mat::from_fn(3, 1, |i, _| column * (i + 1) as f64);
        let p = LsqBoxProblem {
            a: a.as_ref(),
            b: &[1.0, 2.0, 3.0],
            diag: &[0.0],
            linear: &[-1.0],
            lower: &[0.0],
            upper: &[upper],
        };
        let mut x = [0.0];
        let r = DenseSolver::new().solve(&p, &mut x);
        assert_eq!(r.status, QpStatus::Optimal, "{r:?}");
        assert_eq!(x[0], upper);
    }
}

/// The measure is the same in any units of a variable outside the
/// quadratic (zero column, `d = 0`), which the first weighed measure gave
/// the weight 1 (review, session 21: 0.99 down to 7.8e-12).
#[test]
fn the_measure_does_not_depend_on_the_units_of_a_linear_variable() {
    let mut rng = Rng::new(4);
    let base = random_problem(&mut rng, 10, 6, 0.0, BoxKind::Unit);
    let mut values = Vec::new();
    for sigma in [1.0, 1e3, 1e6, 1e12] {
        let p = base.with_variable(&[0.0; 10], 0.0, 0.5 * sigma, (0.0, 1.0 / sigma));
        let mut x = vec![0.5; 6];
        x.push(0.5 / sigma);
        values.push(kkt_error(&p.view(), &x));
    }
    for v in &values {
        assert!((v - values[0]).abs() <= 1e-12 * values[0], "{values:?}");
    }
}

/// Regression (review, session 21): the gradient scale of the solver's
/// slack tests took the largest curvature times the widest box, which in
/// the variables' units belong to different variables: a linear variable
/// with `c = 1e16` (its box 4.5e15 wide in its units) made it 10¹⁵ times
/// too large, and PDAS stopped at its iteration limit with one variable
/// 1e-14 off its bound; a box of 1e300 made the measure overflow; a unit
/// of 2⁵²⁰ made a curvature overflow.
#[test]
fn extreme_units_and_widths_are_solved() {
    // (with the old scale: the iteration limit in 12 of these 16 solves)
    for seed in 0..8 {
        let mut rng = Rng::new(seed);
        let (m, n) = (42, 21);
        let base = random_problem(&mut rng, m, n, 0.0, BoxKind::Unit);
        let with = base.with_variable(&vec![0.0; m], 0.0, 1e16, (0.0, 1.0));
        let mut x = vec![0.5; n];
        let reference = DenseSolver::new().solve(&base.view(), &mut x);
        for fallback in [false, true] {
            let options = DenseOptions {
                max_active_set_iter: if fallback { 0 } else { 50 },
                ..DenseOptions::default()
            };
            let mut y = vec![0.5; n + 1];
            let r = DenseSolver::with_options(options).solve(&with.view(), &mut y);
            assert_eq!(r.status, QpStatus::Optimal, "seed {seed} {fallback}: {r:?}");
            assert_eq!(y[n], 0.0);
            let gap = (r.objective - reference.objective) / reference.objective.abs().max(1.0);
            assert!(gap.abs() <= 1e-10, "seed {seed} {fallback}: gap {gap:e}");
        }
    }

    // f = (x − 0.5)² + x² on boxes up to the largest floats: x = 0.25
    // (from inside the box; from a bound of a box 1e300 wide every gradient
    // is below the box-relative tolerances, as before session 21)
    let a = Mat::from_fn(1, 1, |_, _| 1.0);
    for (lo, hi) in [(-1e300, 1e300), (-1e160, 1e160)] {
        let p = LsqBoxProblem {
            a: a.as_ref(),
            b: &[0.5],
            diag: &[1.0],
            linear: &[0.0],
            lower: &[lo],
            upper: &[hi],
        };
        let mut x = [0.0];
        let r = DenseSolver::new().solve(&p, &mut x);
        assert_eq!(r.status, QpStatus::Optimal, "[{lo:e}, {hi:e}]: {r:?}");
        assert!((x[0] - 0.25).abs() < 1e-15, "[{lo:e}, {hi:e}]: {}", x[0]);
    }

    // ‖a‖² s² would overflow for the unit 2⁵²⁰ of a box 2⁻⁵²⁰ wide
    let p = LsqBoxProblem {
        a: a.as_ref(),
        b: &[0.0],
        diag: &[0.0],
        linear: &[0.0],
        lower: &[0.0],
        upper: &[2f64.powi(-520)],
    };
    let mut x = [2f64.powi(-521)];
    let r = DenseSolver::new().solve(&p, &mut x);
    assert_eq!(r.status, QpStatus::Optimal, "{r:?}");
    assert_eq!(x[0], 0.0);
}

/// Guards the reuse of the gradient (session 27): the setup of a new
/// problem forgets the last one's gradient, also where the iterate is the
/// same bit for bit (the zero warm start, zero in every problem's units,
/// as a controller's warm start is the previous step's solution).
#[test]
fn a_new_problem_does_not_reuse_the_last_problems_gradient() {
    let mut rng = Rng::new(11);
    let first = random_problem(&mut rng, 5, 8, 0.2, BoxKind::Unit);
    let mut second = first.clone();
    for v in &mut second.b {
        *v += 1.0;
    }
    let zero = [0.0; 8];
    let gradient_at_zero = |w: &mut workspace::Work, p: &OwnedProblem| {
        w.setup(&p.view(), &zero);
        assert!(w.x.iter().all(|&v| v == 0.0));
        w.gradient();
        w.g.clone()
    };
    let mut reused = workspace::Work::default();
    let of_first = gradient_at_zero(&mut reused, &first);
    let of_second = gradient_at_zero(&mut reused, &second);
    let fresh = gradient_at_zero(&mut workspace::Work::default(), &second);
    assert_ne!(of_first, fresh, "the two problems' gradients differ at 0");
    assert_eq!(of_second, fresh);
}
