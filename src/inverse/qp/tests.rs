//! Contract tests of the [`QpSolver`] backends (both must honour the same
//! guarantees on the same problems) and of the backend and status enums.

use super::test_support::*;
use super::*;
use faer::Mat;

#[test]
fn backend_codes_round_trip() {
    for b in [QpBackend::Dense, QpBackend::Clarabel] {
        assert_eq!(QpBackend::from_code(b.code()), Some(b));
        let json = serde_json::to_string(&b).unwrap();
        assert_eq!(json, format!("\"{}\"", b.name()));
        let back: QpBackend = serde_json::from_str(&json).unwrap();
        assert_eq!(back, b);
        assert_eq!(b.solver().name(), b.name());
    }
    assert_eq!(QpBackend::from_code(7), None);
    assert_eq!(QpBackend::default(), QpBackend::Dense);
    assert_eq!(QpStatus::IterationLimit.code(), 1);
    assert_eq!(QpStatus::NumericalFailure.to_string(), "numerical failure");
}

fn both() -> [Box<dyn QpSolver>; 2] {
    [QpBackend::Dense.solver(), QpBackend::Clarabel.solver()]
}

#[test]
fn backends_agree_on_random_problems() {
    let mut rng = Rng::new(2024);
    let mut dense = DenseSolver::new();
    let mut clar = ClarabelSolver::new();
    let sizes = [
        (48, 16),
        (16, 48),
        (20, 20),
        (10, 3),
        (3, 10),
        (42, 300),
        (1, 5),
        (6, 1),
    ];
    let mut cases = 0;
    let mut active = 0;
    for &(m, n) in &sizes {
        for zero_d in [0.0, 0.5, 1.0] {
            for kind in [BoxKind::Unit, BoxKind::Tight, BoxKind::Loose] {
                let prob = random_problem(&mut rng, m, n, zero_d, kind);
                let p = prob.view();
                let mut xd = vec![0.0; n];
                let mut xc = vec![0.0; n];
                let rd = dense.solve(&p, &mut xd);
                let rc = clar.solve(&p, &mut xc);
                let tag = format!("m={m} n={n} zero_d={zero_d} {kind:?}");
                assert_eq!(rd.status, QpStatus::Optimal, "dense {tag}: {rd:?}");
                assert_eq!(rc.status, QpStatus::Optimal, "clarabel {tag}: {rc:?}");
                assert!(in_box(&p, &xd) && in_box(&p, &xc), "{tag}");
                let kd = kkt_error(&p, &xd);
                assert!(kd <= 1e-9, "dense kkt {kd:e} {tag}");
                let (fd, fc) = (objective(&p, &xd), objective(&p, &xc));
                let scale = fd.abs().max(1.0);
                assert!(
                    (fd - fc).abs() <= 1e-6 * scale,
                    "{tag}: dense {fd} clarabel {fc}"
                );
                // The exact active-set solution is never worse than the
                // interior-point one (beyond rounding).
                assert!(fd <= fc + 1e-12 * scale, "{tag}: dense {fd} clarabel {fc}");
                assert!((rd.objective - fd).abs() <= 1e-12 * scale);
                active += (0..n)
                    .filter(|&i| xd[i] == p.lower[i] || xd[i] == p.upper[i])
                    .count();
                cases += 1;
            }
        }
    }
    assert_eq!(cases, sizes.len() * 9);
    assert!(active > 0, "no bound was active in any case");
}

#[test]
fn unreachable_target_ends_on_the_bounds() {
    // A = [I; I] (m = 6, n = 3) and its transpose-shaped sibling (m = 2,
    // n = 4): the target needs x = ±10 but the box is [0, 1].
    let tall = Mat::from_fn(6, 3, |i, j| if i % 3 == j { 1.0 } else { 0.0 });
    let wide = Mat::from_fn(2, 4, |i, j| if j % 2 == i { 1.0 } else { 0.0 });
    for (a, b, want) in [
        (
            tall.as_ref(),
            vec![10.0, -10.0, 10.0, 10.0, -10.0, 10.0],
            vec![1.0, 0.0, 1.0],
        ),
        (wide.as_ref(), vec![20.0, -20.0], vec![1.0, 0.0, 1.0, 0.0]),
    ] {
        let n = a.ncols();
        let (d, c) = (vec![1e-3; n], vec![0.0; n]);
        let (lo, hi) = (vec![0.0; n], vec![1.0; n]);
        let p = LsqBoxProblem {
            a,
            b: &b,
            diag: &d,
            linear: &c,
            lower: &lo,
            upper: &hi,
        };
        for mut s in both() {
            let mut x = vec![0.5; n];
            let rep = s.solve(&p, &mut x);
            assert_eq!(rep.status, QpStatus::Optimal, "{}", s.name());
            assert_eq!(x, want, "{}", s.name());
            assert_eq!(rep.kkt_error, 0.0, "{}", s.name());
        }
    }
}

#[test]
fn degenerate_problems() {
    let mut rng = Rng::new(99);
    // n = 1.
    let one = random_problem(&mut rng, 3, 1, 0.0, BoxKind::Unit);
    // All-zero A, with and without regularisation: x = clamp(−c / 2d),
    // or the bound favoured by c when d = 0 as well.
    let zero_a = |d: f64| OwnedProblem {
        a: Mat::zeros(4, 5),
        b: vec![1.0, -2.0, 3.0, 0.5],
        diag: vec![d; 5],
        linear: vec![1.0, -1.0, 0.5, -0.25, 0.0],
        lower: vec![-1.0; 5],
        upper: vec![1.0; 5],
    };
    // lower == upper everywhere, and for some variables only.
    let mut all_fixed = random_problem(&mut rng, 8, 5, 0.0, BoxKind::Unit);
    all_fixed.upper = vec![0.3, 0.0, 1.0, 0.5, 0.7];
    all_fixed.lower = all_fixed.upper.clone();
    let mut some_fixed = random_problem(&mut rng, 6, 20, 0.3, BoxKind::Unit);
    for i in (0..20).step_by(3) {
        some_fixed.lower[i] = 0.25;
        some_fixed.upper[i] = 0.25;
    }
    // No target rows at all (m = 0).
    let mut no_rows = random_problem(&mut rng, 0, 4, 0.0, BoxKind::Loose);
    no_rows.diag = vec![1.0, 0.5, 2.0, 1.0];
    // Rank-deficient A (duplicate columns) with d = 0 and m > n.
    let mut dup = random_problem(&mut rng, 10, 4, 1.0, BoxKind::Unit);
    for i in 0..10 {
        dup.a[(i, 3)] = dup.a[(i, 0)];
    }

    let cases: Vec<(&str, OwnedProblem, Option<Vec<f64>>)> = vec![
        ("n = 1", one, None),
        (
            "zero A, d > 0",
            zero_a(1.0),
            Some(vec![-0.5, 0.5, -0.25, 0.125, 0.0]),
        ),
        (
            "zero A, d = 0",
            zero_a(0.0),
            Some(vec![-1.0, 1.0, -1.0, 1.0, f64::NAN]),
        ),
        ("all fixed", all_fixed, Some(vec![0.3, 0.0, 1.0, 0.5, 0.7])),
        ("some fixed", some_fixed, None),
        ("m = 0", no_rows, None),
        ("duplicate columns", dup, None),
    ];
    for (name, prob, want) in &cases {
        let p = prob.view();
        let mut results = Vec::new();
        for mut s in both() {
            let n = p.nvars();
            let mut x = vec![0.1; n];
            let rep = s.solve(&p, &mut x);
            let who = format!("{name} / {}", s.name());
            assert_eq!(rep.status, QpStatus::Optimal, "{who}: {rep:?}");
            assert!(in_box(&p, &x), "{who}: {x:?}");
            if let Some(w) = want {
                for (i, (&xi, &wi)) in x.iter().zip(w).enumerate() {
                    // NaN: any value in the box is optimal.
                    assert!(
                        wi.is_nan() || (xi - wi).abs() <= 1e-7,
                        "{who}: x[{i}] = {xi}"
                    );
                }
            }
            for (i, &xi) in x.iter().enumerate() {
                if p.lower[i] == p.upper[i] {
                    assert_eq!(xi, p.lower[i], "{who}");
                }
            }
            results.push(objective(&p, &x));
            if s.name() == "dense" {
                assert!(rep.kkt_error <= 1e-9, "{who}: {rep:?}");
            }
        }
        let scale = results[0].abs().max(1.0);
        assert!(
            (results[0] - results[1]).abs() <= 1e-6 * scale,
            "{name}: {results:?}"
        );
    }
}

#[test]
fn bad_input_fails_cleanly() {
    let mut rng = Rng::new(7);
    let good = random_problem(&mut rng, 5, 8, 0.0, BoxKind::Unit);
    let mut nan_b = good.clone();
    nan_b.b[2] = f64::NAN;
    let mut nan_a = good.clone();
    nan_a.a[(1, 1)] = f64::NAN;
    let mut inf_c = good.clone();
    inf_c.linear[0] = f64::INFINITY;
    for (name, prob) in [
        ("NaN in b", &nan_b),
        ("NaN in A", &nan_a),
        ("Inf in c", &inf_c),
    ] {
        let p = prob.view();
        for mut s in both() {
            let mut x = vec![0.5, f64::NAN, 2.0, -1.0, f64::INFINITY, 0.2, 0.3, 0.4];
            let rep = s.solve(&p, &mut x);
            assert_eq!(
                rep.status,
                QpStatus::NumericalFailure,
                "{name} / {}",
                s.name()
            );
            assert!(in_box(&p, &x), "{name} / {}: {x:?}", s.name());
            assert_eq!(x, [0.5, 0.0, 1.0, 0.0, 1.0, 0.2, 0.3, 0.4]);
            assert!(!rep.objective.is_nan() && !rep.kkt_error.is_nan());
        }
    }
    // Wrong length of x: no panic, failure reported.
    for mut s in both() {
        let mut x = vec![0.5; 3];
        let rep = s.solve(&good.view(), &mut x);
        assert_eq!(rep.status, QpStatus::NumericalFailure);
        assert!(x.iter().all(|v| v.is_finite()));
    }
    // A NaN warm start on a valid problem is simply replaced.
    for mut s in both() {
        let mut x = vec![f64::NAN; 8];
        let rep = s.solve(&good.view(), &mut x);
        assert_eq!(rep.status, QpStatus::Optimal, "{}", s.name());
        assert!(in_box(&good.view(), &x));
    }
}
