use super::*;
use crate::model::tongue::checked_in_model as tongue;
use crate::model::ExciterMode;

/// A deformed, moving, active state, with the attached nodes moving too
/// (so the blocks the attachment keeps enter the right-hand side).
fn assembled(model: &Model, threads: u32) -> (Vec<f64>, Vec<f64>, f64, usize) {
    let mut state = State::rest(model);
    for (n, (x, u)) in state.q.iter_mut().zip(&mut state.u).enumerate() {
        let s = (n as f64 * 0.37).sin();
        *x += Vector3::new(1e-3 * s, -5e-4 * s * s, 2e-4);
        *u = Vector3::new(0.01 * s, 0.02, -0.01 * s);
    }
    state.activation = (0..model.n_exciters()).map(|j| 0.05 * j as f64).collect();
    let p = StepParams {
        threads,
        ..StepParams::from_model(model)
    };
    let mut assembly = Assembly::new(model, p.incompressibility).unwrap();
    for (n, v) in assembly.attachment.velocity.iter_mut().enumerate() {
        if model.dof_base[n].is_none() {
            *v = Vector3::new(0.0, 0.05, 0.01 * n as f64);
        }
    }
    assembly.assemble(model, &state, &p, true);
    let shares = assembly.element_loop.shares.len();
    let values = assembly.kkt.values_mut().to_vec();
    (values, assembly.rhs0, assembly.elastic_energy, shares)
}

fn max_relative_difference(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, f64::max)
}

/// Two threads (the tongue's 740 elements make two shares) assemble the
/// matrix, the right-hand side with the attachment's coupling, and the
/// energy of one thread, to round-off (the order of the sums differs), and
/// the same bits every time.
#[test]
fn two_threads_assemble_what_one_does() {
    let model = tongue();
    let (a1, b1, w1, s1) = assembled(&model, 1);
    let (a2, b2, w2, s2) = assembled(&model, 2);
    assert_eq!((s1, s2), (1, 2), "shares made");
    let (da, db) = (
        max_relative_difference(&a1, &a2),
        max_relative_difference(&b1, &b2),
    );
    println!("tongue assembly, 2 threads against 1: matrix {da:.1e}, rhs {db:.1e} (relative to the largest entry)");
    assert!(da <= 1e-14 && db <= 1e-14, "{da:e} {db:e}");
    assert!((w1 - w2).abs() <= 1e-12 * w1.abs(), "{w1} {w2}");
    let (a3, b3, w3, _) = assembled(&model, 2);
    assert!(
        a2 == a3 && b2 == b3 && w2 == w3,
        "two-thread assembly is not repeatable"
    );
}

/// Five threads (the most the tongue's 740 elements allow) against one.
#[test]
fn five_threads_assemble_what_one_does() {
    let model = tongue();
    let (a1, b1, _, _) = assembled(&model, 1);
    let (a5, b5, _, shares) = assembled(&model, 5);
    assert_eq!(shares, 5);
    let (da, db) = (
        max_relative_difference(&a1, &a5),
        max_relative_difference(&b1, &b5),
    );
    assert!(da <= 1e-14 && db <= 1e-14, "{da:e} {db:e}");
}

/// However many shares, the first holds every boundary element (their
/// blocks are kept by it alone), each element is in one share, and the
/// shares are about equal: on the tongue (142 boundary elements of 740)
/// cut into 6, more than a sixth are boundary elements.
#[test]
fn the_first_share_holds_every_boundary_element() {
    let model = tongue();
    let attachment = Attachment::new(&model);
    let boundary = (0..model.elements.len())
        .filter(|&e| attachment.is_boundary_element(e))
        .count();
    for shares in [2, 6, 12] {
        let mut l = elements::ElementLoop::new();
        l.partition(shares, &model, &attachment);
        let first = &l.shares[0];
        assert_eq!(
            first
                .iter()
                .filter(|&&e| attachment.is_boundary_element(e))
                .count(),
            boundary
        );
        let mut all: Vec<usize> = l.shares.iter().flatten().copied().collect();
        all.sort_unstable();
        assert_eq!(all, (0..model.elements.len()).collect::<Vec<_>>());
        let size = model.elements.len().div_ceil(shares).max(boundary);
        assert!(l.shares.iter().all(|s| s.len() <= size), "{shares}");
    }
}

/// A model too small for two shares of [`elements::MIN_ELEMENTS_PER_SHARE`]
/// (the tentacle, 63 elements) stays on one thread, in model order: the
/// same bits as one thread.
#[test]
fn a_small_model_assembles_on_one_thread_whatever_the_setting() {
    let model = Model::build(&crate::model::tentacle::tentacle(), ExciterMode::File).unwrap();
    let (a1, b1, _, _) = assembled(&model, 1);
    let (a2, b2, _, shares) = assembled(&model, 8);
    assert_eq!(shares, 1);
    assert!(a1 == a2 && b1 == b2);
}

/// With idle fibres (no activation, no dashpots: the tentacle's) and soft
/// incompressibility, the assembled step matrix is
/// A = (1 + hα) M + (hβ + h²) Σ_e K_e, each K_e from the element's own
/// dense stiffness (`element::internal_force`) scattered by global dof:
/// every stored entry, the boundary elements' and the inner ones' alike,
/// to round-off, and nothing outside the pattern.
#[test]
fn the_step_matrix_is_the_mass_plus_the_element_stiffnesses() {
    use crate::material::Definite;
    use nalgebra::DMatrix;
    let model = Model::build(&crate::model::tentacle::tentacle(), ExciterMode::File).unwrap();
    assert!(model.fibres.iter().all(|f| f.damping == 0.0));
    let mut state = State::rest(&model);
    for (n, x) in state.q.iter_mut().enumerate() {
        let s = (n as f64 * 0.37).sin();
        *x += Vector3::new(2e-3 * s, -1e-3 * s * s, 5e-4 * s);
    }
    let p = StepParams {
        incompressibility: Incompressibility::Soft,
        ..StepParams::from_model(&model)
    };
    let mut assembly = Assembly::new(&model, p.incompressibility).unwrap();
    assembly.assemble(&model, &state, &p, true);
    let n_u = model.n_dofs;
    let mut reference = DMatrix::<f64>::zeros(n_u, n_u);
    for (n, &m) in model.mass.iter().enumerate() {
        if let Some(b) = model.dof_base[n] {
            for c in 0..3 {
                reference[(b + c, b + c)] += (1.0 + p.h * p.rayleigh_mass) * m;
            }
        }
    }
    let k_scale = p.h * p.rayleigh_stiffness + p.h * p.h;
    for el in &model.elements {
        let x: Vec<_> = el.nodes.iter().map(|&n| state.q[n]).collect();
        let nd = 3 * x.len();
        let mut f = vec![Vector3::zeros(); x.len()];
        let mut k = DMatrix::zeros(nd, nd);
        let law = &model.materials[el.material].law;
        element::internal_force(&el.quadrature, &x, &Definite(law), &mut f, Some(&mut k));
        let dofs = local_dofs(&model, &el.nodes);
        for (r, dr) in dofs.iter().enumerate() {
            for (c, dc) in dofs.iter().enumerate() {
                if let (Some(i), Some(j)) = (dr, dc) {
                    reference[(*i, *j)] += k_scale * k[(r, c)];
                }
            }
        }
    }
    let scale = reference.amax();
    let values = assembly.kkt.values_mut().to_vec();
    let mut stored = 0;
    for j in 0..n_u {
        for i in 0..=j {
            let want = reference[(i, j)];
            match assembly.kkt.position(i, j) {
                Some(pos) => {
                    stored += 1;
                    let d = (values[pos] - want).abs() / scale;
                    assert!(d <= 1e-14, "A[{i}, {j}] = {} against {want}", values[pos]);
                }
                None => assert_eq!(want, 0.0, "A[{i}, {j}] outside the pattern"),
            }
        }
    }
    assert_eq!(stored, values.len(), "every stored entry compared");
}

/// A fibre dashpot of c (N·s/m) adds h c [n nᵀ −n nᵀ; −n nᵀ n nᵀ] (kg) at
/// its nodes' dofs, n its direction at q_k, and nothing elsewhere (every
/// shipped fibre has c = 0, so no other test sees the term).
#[test]
fn a_fibre_dashpot_adds_h_c_n_n_in_the_fibre_pattern() {
    let mut model = Model::build(&crate::model::tentacle::tentacle(), ExciterMode::File).unwrap();
    let f = (model.fibres.iter())
        .position(|fib| fib.nodes.iter().all(|&n| model.dof_base[n].is_some()))
        .expect("a fibre with both ends free");
    let mut state = State::rest(&model);
    for (n, x) in state.q.iter_mut().enumerate() {
        let s = (n as f64 * 0.37).sin();
        *x += Vector3::new(2e-3 * s, -1e-3 * s * s, 5e-4 * s);
    }
    let p = StepParams::from_model(&model);
    let matrix = |model: &Model| {
        let mut assembly = Assembly::new(model, p.incompressibility).unwrap();
        assembly.assemble(model, &state, &p, true);
        let values = assembly.kkt.values_mut().to_vec();
        (assembly, values)
    };
    let (_, without) = matrix(&model);
    let c = 3.0;
    model.fibres[f].damping = c;
    let (assembly, with) = matrix(&model);
    let (n, _) = muscle::direction(&state.q, model.fibres[f].nodes);
    let nn = n * n.transpose() * (p.h * c);
    let dofs = local_dofs(&model, &model.fibres[f].nodes);
    let mut expected = vec![0.0; with.len()];
    for (r, dr) in dofs.iter().enumerate() {
        for (s, ds) in dofs.iter().enumerate() {
            let (i, j) = (dr.unwrap(), ds.unwrap());
            if i <= j {
                let sign = if (r < 3) == (s < 3) { 1.0 } else { -1.0 };
                expected[assembly.kkt.position(i, j).unwrap()] += sign * nn[(r % 3, s % 3)];
            }
        }
    }
    for (k, ((w, o), e)) in with.iter().zip(&without).zip(&expected).enumerate() {
        assert!(
            (w - o - e).abs() <= 1e-12 * w.abs().max(1.0),
            "entry {k}: {} against {e}",
            w - o
        );
    }
    assert!(expected.iter().any(|&e| e != 0.0));
}

/// An element in several muscles is stiffened by the most active of them,
/// 1 + s·max_b ᾱ_b, in either order of the bundles (the tongue has 270
/// such elements; a factor taken from the last bundle alone went
/// unnoticed: mutation audit).
#[test]
fn an_element_in_two_muscles_is_stiffened_by_the_more_active_one() {
    let model = tongue();
    let p = StepParams::from_model(&model);
    assert!(p.activation_stiffening > 0.0);
    let exciter_of = |b: usize| {
        let f = model.bundles[b].fibres[0];
        model
            .exciters
            .iter()
            .position(|e| e.fibres.contains(&f))
            .unwrap()
    };
    let (e, first, second) = (0..model.elements.len())
        .find_map(|e| {
            let of: Vec<usize> = (0..model.bundles.len())
                .filter(|&b| model.bundles[b].elements.contains(&e))
                .collect();
            (of.len() == 2).then(|| (e, of[0], of[1]))
        })
        .expect("an element in exactly two muscles");
    let assembly = Assembly::new(&model, p.incompressibility).unwrap();
    for (a_first, a_second) in [(0.6, 0.2), (0.2, 0.6)] {
        let mut state = State::rest(&model);
        state.activation[exciter_of(first)] = a_first;
        state.activation[exciter_of(second)] = a_second;
        let factor = assembly.stiffening_factors(&model, &state, &p)[e];
        let expected = 1.0 + p.activation_stiffening * 0.6;
        assert!(
            (factor - expected).abs() < 1e-12,
            "element {e} in bundles {first} ({a_first}) and {second} ({a_second}): {factor} against {expected}"
        );
    }
}
