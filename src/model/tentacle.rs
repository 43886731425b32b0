//! Generator of the tentacle model (`models/tentacle/tentacle.json`), with
//! the values of the published hydrostat demo.
//!
//! - A beam 0.1 m long along x, cross-section 0.04 × 0.04 m centred on the x
//!   axis: 7 × 3 × 3 trilinear hexahedra, 8 × 4 × 4 = 128 nodes, node
//!   (i, j, k) = 16 i + 4 j + k with i along x (i = 0 is the tip face
//!   x = −0.05 m), j along y, k along z.
//! - The 16 nodes of the base face x = +0.05 m (i = 7) are attached to the
//!   frame `base`: 112 free nodes, 336 degrees of freedom.
//! - Corotated linear tissue, E = 6912 Pa, ν = 0.49, ρ = 1000 kg/m³;
//!   Rayleigh α = 1.22 s⁻¹, β = 0.05 s; no gravity; h = 0.01 s; soft
//!   incompressibility by default (hard is a parameter).
//! - 276 fibres of Fmax = 1 N: 84 longitudinal (the 12 peripheral node lines
//!   of the cross-section, 7 segments each), 96 transverse horizontal (along
//!   y) and 96 transverse vertical (along z), 8 layers × 4 lines × 3 segments
//!   each.
//! - 16 exciters: `long_{r,l,s,i}{p,m,a}` — longitudinal fibres by side
//!   (right = +y, left = −y, superior = +z, inferior = −z) and by third of the
//!   length (segments 0–1 from the tip: anterior `a`; 2–4: middle `m`; 5–6:
//!   posterior `p`, at the base). As in the published demo the four
//!   *corner* lines belong to the superior or inferior side (`s`/`i` have 4
//!   lines each, `r`/`l` the 2 lines between the corners); every fibre is in
//!   exactly one bundle, and each bundle is one exciter. `vert_a`, `vert_p`, `horz_a`, `horz_p`: the
//!   transverse fibres of layers 0–3 (anterior) and 4–7 (posterior); the 24
//!   of layer 7 join base nodes and do nothing.
//! - Target set `tip`: the 16 nodes of the tip face.

#![forbid(unsafe_code)]

use super::file::*;
use crate::element::ElementKind;
use crate::material::MaterialSpec;

/// Number of hexahedra along x, y, z.
pub const CELLS: [usize; 3] = [7, 3, 3];
/// m
pub const LENGTH: f64 = 0.1;
/// m
pub const WIDTH: f64 = 0.04;

fn node(i: usize, j: usize, k: usize) -> usize {
    16 * i + 4 * j + k
}

/// Third of the length of longitudinal segment `i` (0 = at the tip).
fn third(i: usize) -> &'static str {
    match i {
        0 | 1 => "a",
        2..=4 => "m",
        _ => "p",
    }
}

/// The side of a peripheral cross-section node line (j, k); corners go to
/// the superior (k = 3) or inferior (k = 0) side. `None` for inner lines.
fn side(j: usize, k: usize) -> Option<char> {
    match (j, k) {
        (_, 3) => Some('s'),
        (_, 0) => Some('i'),
        (3, _) => Some('r'),
        (0, _) => Some('l'),
        _ => None,
    }
}

/// Builds the tentacle model file.
pub fn tentacle() -> ModelFile {
    let [nx, ny, nz] = CELLS;
    let mut nodes = Vec::new();
    for i in 0..=nx {
        for j in 0..=ny {
            for k in 0..=nz {
                nodes.push([
                    -LENGTH / 2.0 + LENGTH * i as f64 / nx as f64,
                    -WIDTH / 2.0 + WIDTH * j as f64 / ny as f64,
                    -WIDTH / 2.0 + WIDTH * k as f64 / nz as f64,
                ]);
            }
        }
    }
    let mut elements = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                // bottom face (z = k) counter-clockwise seen from +z, then top
                let n = [
                    node(i, j, k),
                    node(i + 1, j, k),
                    node(i + 1, j + 1, k),
                    node(i, j + 1, k),
                    node(i, j, k + 1),
                    node(i + 1, j, k + 1),
                    node(i + 1, j + 1, k + 1),
                    node(i, j + 1, k + 1),
                ];
                elements.push(ElementSpec {
                    kind: ElementKind::Hex8,
                    nodes: n.to_vec(),
                    material: "tissue".into(),
                });
            }
        }
    }

    let mut fibres = Vec::new();
    let mut bundles: Vec<BundleSpec> = Vec::new();
    let mut add = |fibres: &mut Vec<FibreSpec>, a: usize, b: usize, bundle: String| {
        if !bundles.iter().any(|x| x.name == bundle) {
            bundles.push(BundleSpec {
                name: bundle.clone(),
                elements: vec![],
            });
        }
        fibres.push(FibreSpec {
            nodes: [a, b],
            max_force: 1.0,
            bundle,
            damping: 0.0,
        });
    };
    // longitudinal: bundle = side and third, e.g. "long_sa"
    for j in 0..=ny {
        for k in 0..=nz {
            if let Some(side) = side(j, k) {
                for i in 0..nx {
                    add(
                        &mut fibres,
                        node(i, j, k),
                        node(i + 1, j, k),
                        format!("long_{side}{}", third(i)),
                    );
                }
            }
        }
    }
    for i in 0..=nx {
        let half = if i < 4 { "a" } else { "p" };
        for k in 0..=nz {
            for j in 0..ny {
                add(
                    &mut fibres,
                    node(i, j, k),
                    node(i, j + 1, k),
                    format!("horz_{half}"),
                );
            }
        }
        for j in 0..=ny {
            for k in 0..nz {
                add(
                    &mut fibres,
                    node(i, j, k),
                    node(i, j, k + 1),
                    format!("vert_{half}"),
                );
            }
        }
    }

    // one exciter per bundle, in the published order
    let mut order: Vec<String> = ['r', 'l', 's', 'i']
        .iter()
        .flat_map(|side| {
            ["p", "m", "a"]
                .iter()
                .map(move |t| format!("long_{side}{t}"))
        })
        .collect();
    order.extend(["vert_a", "vert_p", "horz_a", "horz_p"].map(String::from));
    let exciters = order
        .into_iter()
        .map(|name| ExciterSpec {
            bundles: vec![name.clone()],
            name,
            fibres: vec![],
            weight: 1.0,
        })
        .collect();

    let base: Vec<usize> = (0..=ny)
        .flat_map(|j| (0..=nz).map(move |k| node(nx, j, k)))
        .collect();
    let tip: Vec<TargetPointSpec> = (0..=ny)
        .flat_map(|j| {
            (0..=nz).map(move |k| TargetPointSpec::Node {
                node: node(0, j, k),
            })
        })
        .collect();

    ModelFile {
        format: FORMAT_TAG.into(),
        version: FORMAT_VERSION,
        name: "tentacle".into(),
        description: "Muscular-hydrostat tentacle: a 0.1 m hexahedral beam with longitudinal and transverse fibres \
                      (values of the published hydrostat demo). Generated by hydrostat_fmu::model::tentacle."
            .into(),
        nodes,
        materials: vec![NamedMaterial {
            name: "tissue".into(),
            density: 1000.0,
            law: MaterialSpec::CorotatedLinear { young: 6912.0, poisson: 0.49 },
        }],
        elements,
        bundles,
        fibres,
        exciters,
        frames: vec![FrameSpec { name: "base".into(), nodes: base, origin: None }],
        target_sets: vec![TargetSetSpec { name: "tip".into(), points: tip }],
        simulation: SimulationSpec {
            step: 0.01,
            rayleigh_mass: 1.22,
            rayleigh_stiffness: 0.05,
            gravity: [0.0; 3],
            incompressibility: Incompressibility::Soft,
            post_stabilisation: true,
            activation_stiffening: 0.0,
            matrix_reuse: 1,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{ExciterMode, Model};

    #[test]
    fn tentacle_counts_match_the_published_demo() {
        let m = Model::build(&tentacle(), ExciterMode::File).unwrap();
        assert_eq!(m.rest.len(), 128);
        assert_eq!(m.elements.len(), 63);
        assert_eq!(m.n_dofs, 336);
        assert_eq!(m.fibres.len(), 276);
        assert_eq!(m.exciters.len(), 16);
        let count = |p: &str| {
            m.fibres
                .iter()
                .filter(|f| m.bundles[f.bundle].name.starts_with(p))
                .count()
        };
        assert_eq!((count("long"), count("horz"), count("vert")), (84, 96, 96));
        assert_eq!(m.target_set("tip").unwrap().points.len(), 16);
        // superior/inferior: 4 lines with the corners; right/left: the 2 between
        let len = |name: &str| m.exciters[m.exciter_index(name).unwrap()].fibres.len();
        assert_eq!(
            (len("long_sa"), len("long_sm"), len("long_ip")),
            (4 * 2, 4 * 3, 4 * 2)
        );
        assert_eq!(
            (len("long_ra"), len("long_lm"), len("long_rp")),
            (2 * 2, 2 * 3, 2 * 2)
        );
        assert!(
            m.fibre_exciters.iter().all(|e| e.len() == 1),
            "each fibre in exactly one exciter"
        );
        let total_mass: f64 = m.mass.iter().sum();
        assert!((total_mass - 1000.0 * 0.1 * 0.04 * 0.04).abs() < 1e-12);
        let per_fibre = Model::build(&tentacle(), ExciterMode::PerFibre).unwrap();
        assert_eq!(per_fibre.exciters.len(), 276);
    }

    #[test]
    fn checked_in_tentacle_file_matches_the_generator() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/tentacle/tentacle.json");
        let text = std::fs::read_to_string(path).expect("models/tentacle/tentacle.json exists");
        assert!(
            text == tentacle().to_json(),
            "models/tentacle/tentacle.json is stale: regenerate it with `cargo run -p fmu-build -- generate-tentacle`"
        );
    }
}
