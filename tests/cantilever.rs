//! A quasi-static cantilever under a small tip load converges under mesh
//! refinement toward Euler–Bernoulli beam theory, δ = P L³ / (3 E I).
//!
//! The static solve reuses the step machinery: with h = 1 s, no damping and
//! a negligible density, the step matrix is the stiffness K at rest, so one
//! solve with the load on the right-hand side gives the displacement.

use faer::Mat;
use hydrostat_fmu::assembly::{Assembly, StepParams};
use hydrostat_fmu::element::ElementKind;
use hydrostat_fmu::material::MaterialSpec;
use hydrostat_fmu::model::file::*;
use hydrostat_fmu::model::{ExciterMode, Model};
use hydrostat_fmu::state::State;
use nalgebra::Vector3;

const L: f64 = 0.1; // m
const T: f64 = 0.01; // m, square cross-section side
const E: f64 = 1.0e4; // Pa
const P: f64 = 1.0e-6; // N, total tip load along −z

fn beam(nx: usize, ny: usize) -> ModelFile {
    let id = |i: usize, j: usize, k: usize| (i * (ny + 1) + j) * (ny + 1) + k;
    let mut nodes = Vec::new();
    for i in 0..=nx {
        for j in 0..=ny {
            for k in 0..=ny {
                nodes.push([
                    L * i as f64 / nx as f64,
                    T * (j as f64 / ny as f64 - 0.5),
                    T * (k as f64 / ny as f64 - 0.5),
                ]);
            }
        }
    }
    let mut elements = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..ny {
                let n = vec![
                    id(i, j, k),
                    id(i + 1, j, k),
                    id(i + 1, j + 1, k),
                    id(i, j + 1, k),
                    id(i, j, k + 1),
                    id(i + 1, j, k + 1),
                    id(i + 1, j + 1, k + 1),
                    id(i, j + 1, k + 1),
                ];
                elements.push(ElementSpec {
                    kind: ElementKind::Hex8,
                    nodes: n,
                    material: "m".into(),
                });
            }
        }
    }
    let clamp = (0..=ny)
        .flat_map(|j| (0..=ny).map(move |k| id(0, j, k)))
        .collect();
    ModelFile {
        format: FORMAT_TAG.into(),
        version: FORMAT_VERSION,
        name: format!("beam{nx}x{ny}"),
        description: String::new(),
        nodes,
        materials: vec![NamedMaterial {
            name: "m".into(),
            density: 1e-12,
            law: MaterialSpec::CorotatedLinear {
                young: E,
                poisson: 0.0,
            },
        }],
        elements,
        bundles: vec![],
        fibres: vec![],
        exciters: vec![],
        frames: vec![FrameSpec {
            name: "clamp".into(),
            nodes: clamp,
            origin: None,
        }],
        target_sets: vec![],
        simulation: SimulationSpec {
            step: 1.0,
            ..SimulationSpec::default()
        },
    }
}

/// Tip deflection (mean z displacement of the tip face) of an nx × ny × ny mesh.
fn tip_deflection(nx: usize, ny: usize) -> f64 {
    let m = Model::build(&beam(nx, ny), ExciterMode::File).unwrap();
    let p = StepParams::from_model(&m);
    let mut asm = Assembly::new(&m, p.incompressibility).unwrap();
    asm.assemble(&m, &State::rest(&m), &p, true);
    asm.kkt.factorise().unwrap();
    // consistent nodal load of a uniform traction on the bilinear tip face
    let w1 = |j: usize| if j == 0 || j == ny { 0.5 } else { 1.0 } / ny as f64;
    let tip: Vec<(usize, f64)> = (0..=ny)
        .flat_map(|j| (0..=ny).map(move |k| (j, k)))
        .map(|(j, k)| ((nx * (ny + 1) + j) * (ny + 1) + k, w1(j) * w1(k)))
        .collect();
    let mut b = Mat::zeros(asm.kkt.dim(), 1);
    for &(n, w) in &tip {
        b[(m.dof_base[n].unwrap() + 2, 0)] = -P * w;
    }
    let mut x = b.clone();
    asm.kkt.solve_in_place(x.as_mut());
    let residual = asm.kkt.relative_residual(x.as_ref(), b.as_ref());
    assert!(
        residual < 1e-12,
        "relative residual {residual:e} (n_c {})",
        asm.kkt.n_c()
    );
    let u: Vec<Vector3<f64>> = tip
        .iter()
        .map(|&(n, _)| Vector3::new(0.0, 0.0, x[(m.dof_base[n].unwrap() + 2, 0)]))
        .collect();
    -u.iter().map(|v| v.z).sum::<f64>() / u.len() as f64
}

#[test]
fn cantilever_converges_to_euler_bernoulli() {
    let exact = P * L.powi(3) / (3.0 * E * T.powi(4) / 12.0);
    let mut previous_error = f64::INFINITY;
    for (nx, ny) in [(10, 1), (20, 2), (40, 4), (80, 8)] {
        let d = tip_deflection(nx, ny);
        let error = (d - exact).abs() / exact;
        println!("mesh {nx}x{ny}x{ny}: tip deflection {d:.6e} m, Euler-Bernoulli {exact:.6e} m, relative error {error:.4}");
        assert!(error < previous_error, "refinement must reduce the error");
        previous_error = error;
    }
    assert!(previous_error < 0.05, "finest mesh error {previous_error}");
}
