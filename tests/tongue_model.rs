//! The converted ICP tongue: counts, geometry, material, muscle forces,
//! exciters, target sets, the trajectory and the checked-in files.

use hydrostat_fmu::material::MaterialSpec;
use hydrostat_fmu::model::file::TargetPointSpec;
use hydrostat_fmu::model::tongue::{
    self, mesh, targets, Cubic, ForceScaling, Tongue, Variant, WeightRule,
};
use hydrostat_fmu::model::{ExciterMode, Incompressibility, Model};
use nalgebra::Vector3;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::OnceLock;

fn converted() -> &'static Tongue {
    static T: OnceLock<Tongue> = OnceLock::new();
    T.get_or_init(|| Tongue::load().expect("models/tongue/source converts"))
}

fn model(variant: Variant, mode: ExciterMode) -> Model {
    Model::build(&converted().model_file(variant), mode).expect("the converted model builds")
}

fn node_ids(set: &[TargetPointSpec]) -> Vec<usize> {
    set.iter()
        .map(|p| match p {
            TargetPointSpec::Node { node } => *node,
            other => panic!("expected a node target, got {other:?}"),
        })
        .collect()
}

#[test]
fn counts_match_the_published_model() {
    let t = converted();
    let file = t.model_file(Variant::TONGUE);
    assert_eq!(t.source.nodes.len(), 946, "mesh nodes");
    assert_eq!(file.nodes.len(), 946 + 2, "mesh nodes + 2 styloid points");
    assert_eq!(file.elements.len(), 740);
    assert_eq!(file.bundles.len(), 21);
    assert_eq!(file.fibres.len(), 1574);
    assert_eq!(
        t.source
            .muscles
            .iter()
            .map(|m| m.fibres.len())
            .sum::<usize>(),
        308,
        "fibre polylines"
    );
    let frame = |name: &str| {
        file.frames
            .iter()
            .find(|f| f.name == name)
            .unwrap()
            .nodes
            .clone()
    };
    assert_eq!(frame("jaw").len(), 59);
    assert_eq!(frame("hyoid").len(), 56);
    assert_eq!(frame("styloid"), vec![946, 947]);
    let names: Vec<&str> = file.bundles.iter().map(|b| b.name.as_str()).collect();
    let expected: Vec<String> = [
        "GGP", "GGM", "GGA", "STY", "GH", "MH", "HG", "VERT", "TRANS", "IL",
    ]
    .iter()
    .flat_map(|m| [format!("{m}_L"), format!("{m}_R")])
    .chain(["SL".to_string()])
    .collect();
    assert_eq!(names, expected);
    assert!(
        file.bundles.iter().all(|b| !b.elements.is_empty()),
        "every muscle has its elements"
    );

    let m = model(Variant::TONGUE, ExciterMode::File);
    assert_eq!(m.n_dofs, 2493, "831 free nodes");
    assert_eq!(m.n_exciters(), 21);
    assert_eq!(m.n_constraints(Incompressibility::Hard), 740);
    let per_fibre = model(Variant::TONGUE, ExciterMode::PerFibre);
    assert_eq!(per_fibre.n_exciters(), 1574);
    assert!(
        per_fibre.exciter_index("SL.0").is_some() && per_fibre.exciter_index("GH_L.35").is_some()
    );
}

#[test]
fn every_element_is_positive_and_the_volume_is_102_cm3() {
    let t = converted();
    let m = model(Variant::TONGUE, ExciterMode::File); // build rejects det J0 ≤ 0
    assert!(m
        .elements
        .iter()
        .all(|e| e.quadrature.iter().all(|q| q.weight > 0.0)));
    let volume: f64 = m.elements.iter().map(|e| e.rest_volume).sum();
    println!("total rest volume {:.4} cm³", volume * 1e6);
    assert!(
        (volume * 1e6 - 102.3).abs() < 0.05,
        "volume {} cm³",
        volume * 1e6
    );
    let converter: f64 = t.volumes.iter().sum();
    assert!((converter - volume).abs() < 1e-15);
    let mass: f64 = m.mass.iter().sum();
    assert!(
        (mass - tongue::DENSITY * volume).abs() < 1e-12,
        "mass {mass} kg"
    );
    assert_eq!(m.mass[946], 0.0, "styloid points have no mass");
    assert_eq!(
        mesh::max_face_sharing(&t.source.hexes),
        2,
        "a conforming mesh"
    );
}

#[test]
fn material_and_simulation_are_the_published_values() {
    let file = converted().model_file(Variant::TONGUE);
    assert_eq!(file.materials.len(), 1);
    assert_eq!(file.materials[0].density, 1040.0);
    assert_eq!(
        file.materials[0].law,
        MaterialSpec::MooneyRivlin {
            c10: 1037.0,
            c20: 486.0,
            bulk: 10370.0
        }
    );
    let s = &file.simulation;
    assert_eq!(
        (s.step, s.rayleigh_mass, s.rayleigh_stiffness),
        (0.01, 40.0, 0.03)
    );
    assert_eq!(s.incompressibility, Incompressibility::Hard);
    assert!(s.post_stabilisation);
    assert_eq!(s.activation_stiffening, 9.0);
    assert_eq!(s.gravity, [0.0; 3]);
    assert!(file.fibres.iter().all(|f| f.damping == 0.0));
}

#[test]
fn muscle_maxima_are_half_the_pair_value() {
    let t = converted();
    let pair: BTreeMap<&str, f64> = t
        .source
        .pair_max_force
        .iter()
        .map(|(n, f)| (n.as_str(), *f))
        .collect();
    assert_eq!(pair.len(), 11);
    for (m, mu) in t.source.muscles.iter().enumerate() {
        let expected = if mu.name == "SL" {
            19.0
        } else {
            pair[&mu.name[..mu.name.len() - 2]] / 2.0
        };
        assert_eq!(t.muscle_max[m], expected, "{}", mu.name);
    }
    assert_eq!(t.muscle_max[8], 8.75, "GH_L: 17.5 N / 2");
}

/// Per muscle: (Σ over fascicles of the largest segment force, Σ of all segment forces), N.
fn sums(t: &Tongue, forces: &[f64]) -> Vec<(f64, f64)> {
    let mut strongest: BTreeMap<(usize, usize), f64> = BTreeMap::new();
    let mut total = vec![0.0; t.muscle_max.len()];
    for (s, f) in t.segments.iter().zip(forces) {
        let e = strongest.entry((s.muscle, s.fascicle)).or_insert(0.0);
        *e = e.max(*f);
        total[s.muscle] += f;
    }
    let mut fascicle = vec![0.0; t.muscle_max.len()];
    for ((m, _), f) in strongest {
        fascicle[m] += f;
    }
    fascicle.into_iter().zip(total).collect()
}

#[test]
fn fascicle_scaling_sums_the_strongest_segment_of_each_fascicle() {
    let t = converted();
    let forces = t.segment_forces(ForceScaling::Fascicle);
    let file_forces: Vec<f64> = t
        .model_file(Variant::TONGUE)
        .fibres
        .iter()
        .map(|f| f.max_force)
        .collect();
    assert_eq!(
        forces, file_forces,
        "the checked-in variants use fascicle scaling"
    );
    for (m, (fascicle, total)) in sums(t, &forces).into_iter().enumerate() {
        let name = &t.source.muscles[m].name;
        println!(
            "{name:8} max {:6.2} N  Σ fascicle maxima {fascicle:8.4} N  Σ segments {total:8.3} N",
            t.muscle_max[m]
        );
        assert!(
            (fascicle - t.muscle_max[m]).abs() < 1e-12 * t.muscle_max[m],
            "{name}"
        );
        assert!(total > fascicle);
    }
}

#[test]
fn volume_share_scaling_sums_all_segments() {
    let t = converted();
    let forces = t.segment_forces(ForceScaling::VolumeShare);
    let file = t.model_file(Variant {
        scaling: ForceScaling::VolumeShare,
        ..Variant::TONGUE
    });
    assert_eq!(file.name, "tongue_volume_share");
    assert_eq!(
        file.fibres.iter().map(|f| f.max_force).collect::<Vec<_>>(),
        forces
    );
    for (m, (_, total)) in sums(t, &forces).into_iter().enumerate() {
        assert!(
            (total - t.muscle_max[m]).abs() < 1e-12 * t.muscle_max[m],
            "{}",
            t.source.muscles[m].name
        );
    }
    let fascicle = t.segment_forces(ForceScaling::Fascicle);
    let sl: Vec<usize> = (0..t.segments.len())
        .filter(|&s| t.source.muscles[t.segments[s].muscle].name == "SL")
        .collect();
    let ratio =
        sl.iter().map(|&s| fascicle[s]).sum::<f64>() / sl.iter().map(|&s| forces[s]).sum::<f64>();
    let overall = fascicle.iter().sum::<f64>() / forces.iter().sum::<f64>();
    println!("fascicle / volume share: SL {ratio:.3}, all muscles {overall:.3}");
    assert!((ratio - 3.87).abs() < 0.01, "SL ratio {ratio}");
    // each muscle's segments keep their proportions under both rules
    for &s in &sl {
        assert!((fascicle[s] / forces[s] - ratio).abs() < 1e-9);
    }
}

#[test]
fn fallback_weights_are_counted() {
    let t = converted();
    let mut by_muscle: BTreeMap<&str, usize> = BTreeMap::new();
    for s in t
        .segments
        .iter()
        .filter(|s| s.rule != WeightRule::Surrounding)
    {
        assert_eq!(
            s.rule,
            WeightRule::FirstNodeMean,
            "the first node always has elements of the muscle"
        );
        *by_muscle
            .entry(&t.source.muscles[s.muscle].name)
            .or_default() += 1;
    }
    println!("fallback segments: {} {by_muscle:?}", t.fallback_count());
    assert_eq!(t.fallback_count(), 28);
    // every styloglossus fascicle ends at its styloid point, outside all elements
    assert_eq!((by_muscle["STY_L"], by_muscle["STY_R"]), (9, 9));
    assert_eq!(
        (by_muscle["GGP_L"], by_muscle["GGP_R"], by_muscle["SL"]),
        (2, 2, 6)
    );
    assert!(t
        .segments
        .iter()
        .all(|s| s.weight > 0.0 && s.weight.is_finite()));
}

#[test]
fn styloid_points_end_the_styloglossus_fibres_on_their_side() {
    let t = converted();
    let file = t.model_file(Variant::TONGUE);
    assert_eq!(
        file.nodes[946],
        [0.144246, -0.041761, 0.130712],
        "STY_L (4037), y < 0"
    );
    assert_eq!(
        file.nodes[947],
        [0.144246, 0.041761, 0.130712],
        "STY_R (4042), y > 0"
    );
    for (node, name) in [(946, "STY_L"), (947, "STY_R")] {
        let users: BTreeSet<&str> = file
            .fibres
            .iter()
            .filter(|f| f.nodes.contains(&node))
            .map(|f| f.bundle.as_str())
            .collect();
        assert_eq!(users, BTreeSet::from([name]));
        let m = t
            .source
            .muscles
            .iter()
            .position(|m| m.name == name)
            .unwrap();
        let mut last: BTreeMap<usize, usize> = BTreeMap::new();
        for s in t.segments.iter().filter(|s| s.muscle == m) {
            last.insert(s.fascicle, s.nodes[1]);
        }
        assert_eq!(last.len(), 9);
        assert!(
            last.values().all(|&n| n == node),
            "{name}: each fascicle ends at the styloid point"
        );
    }
}

#[test]
fn exciters_per_muscle_and_bilateral() {
    let m = model(Variant::TONGUE, ExciterMode::File);
    for (j, ex) in m.exciters.iter().enumerate() {
        assert_eq!(ex.name, m.bundles[j].name);
        assert_eq!(ex.fibres, m.bundles[j].fibres);
    }
    let b = model(Variant::BILATERAL, ExciterMode::File);
    let names: Vec<&str> = b.exciters.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        ["GGP", "GGM", "GGA", "STY", "GH", "MH", "HG", "VERT", "TRANS", "IL", "SL"]
    );
    let bundle = |name: &str| &b.bundles[b.bundles.iter().position(|x| x.name == name).unwrap()];
    for ex in &b.exciters {
        let expected: BTreeSet<usize> = if ex.name == "SL" {
            bundle("SL").fibres.iter().copied().collect()
        } else {
            let (l, r) = (
                bundle(&format!("{}_L", ex.name)),
                bundle(&format!("{}_R", ex.name)),
            );
            assert!(!l.fibres.is_empty() && !r.fibres.is_empty());
            l.fibres.iter().chain(&r.fibres).copied().collect()
        };
        assert_eq!(
            ex.fibres.iter().copied().collect::<BTreeSet<_>>(),
            expected,
            "{} drives both sides",
            ex.name
        );
    }
    assert!(
        b.fibre_exciters.iter().all(|e| e.len() == 1),
        "every fibre in exactly one exciter"
    );
    // both sides: the paired exciters pull nodes with y < 0 and y > 0
    for ex in b.exciters.iter().filter(|e| e.name != "SL") {
        let ys: Vec<f64> = ex
            .fibres
            .iter()
            .flat_map(|&f| b.fibres[f].nodes)
            .map(|n| b.rest[n].y)
            .collect();
        assert!(
            ys.iter().any(|&y| y < 0.0) && ys.iter().any(|&y| y > 0.0),
            "{}",
            ex.name
        );
    }
}

#[test]
fn tip14_is_the_trajectory_nodes_in_column_order_at_rest() {
    let t = converted();
    let file = t.model_file(Variant::TONGUE);
    let tip14 = node_ids(
        &file
            .target_sets
            .iter()
            .find(|s| s.name == "tip14")
            .unwrap()
            .points,
    );
    let ids: Vec<usize> = tip14.iter().map(|n| n + 1).collect();
    assert_eq!(
        ids,
        [339, 340, 341, 342, 920, 360, 927, 362, 752, 753, 754, 755, 773, 775]
    );
    assert_eq!(ids, targets::TIP14_IDS);
    let traj = t.trajectory("tip14").unwrap();
    assert_eq!(traj.times, [0.0, 0.5, 1.0]);
    assert_eq!(traj.n_points(), 14);
    for (i, &n) in tip14.iter().enumerate() {
        assert_eq!(
            traj.knots[0][i],
            Vector3::from(file.nodes[n]),
            "t = 0 column {i} is exactly node {}",
            n + 1
        );
        let p = file.nodes[n];
        assert!(p[0] <= 0.06 && p[2] >= 0.089313537);
    }
    assert_eq!(
        traj.knots[2], traj.knots[0],
        "the arc returns to rest at 1 s"
    );
}

#[test]
fn tip40_is_the_most_anterior_free_surface_nodes() {
    let t = converted();
    let m = model(Variant::TONGUE, ExciterMode::File);
    // independent surface: faces of one element only
    let mut faces: BTreeMap<Vec<usize>, usize> = BTreeMap::new();
    for e in &m.elements {
        for f in [
            [0, 1, 2, 3],
            [4, 5, 6, 7],
            [0, 1, 5, 4],
            [1, 2, 6, 5],
            [2, 3, 7, 6],
            [3, 0, 4, 7],
        ] {
            let mut key: Vec<usize> = f.iter().map(|&a| e.nodes[a]).collect();
            key.sort();
            *faces.entry(key).or_default() += 1;
        }
    }
    let surface: BTreeSet<usize> = faces
        .into_iter()
        .filter(|(_, c)| *c == 1)
        .flat_map(|(f, _)| f)
        .collect();
    assert_eq!(surface, t.surface);
    let mut free: Vec<usize> = surface
        .into_iter()
        .filter(|&n| m.dof_base[n].is_some())
        .collect();
    free.sort_by(|&a, &b| m.rest[a].x.total_cmp(&m.rest[b].x).then(a.cmp(&b)));
    let tip40 = node_ids(&m_file_set(t, "tip40"));
    assert_eq!(tip40.len(), 40);
    assert_eq!(tip40, free[..40]);
    let tip14: BTreeSet<usize> = t.tip14.iter().copied().collect();
    assert_eq!(
        tip40[..14].iter().copied().collect::<BTreeSet<_>>(),
        tip14,
        "the 14 tip nodes are the most anterior"
    );
    let voids: BTreeSet<usize> = t.source.voids.iter().flatten().copied().collect();
    assert!(tip40
        .iter()
        .all(|n| !voids.contains(n) && !t.attached.contains(n)));
    println!(
        "tip40 x from {:.5} to {:.5} m; next free surface node at {:.5} m",
        m.rest[tip40[0]].x, m.rest[tip40[39]].x, m.rest[free[40]].x
    );
    assert_eq!(m.target_set("tip40").unwrap().points.len(), 40);
}

fn m_file_set(t: &Tongue, name: &str) -> Vec<TargetPointSpec> {
    t.model_file(Variant::TONGUE)
        .target_sets
        .into_iter()
        .find(|s| s.name == name)
        .unwrap()
        .points
}

#[test]
fn trajectories_follow_the_arc() {
    let t = converted();
    let tip14 = t.trajectory("tip14").unwrap();
    let tip40 = t.trajectory("tip40").unwrap();
    assert_eq!(tip14.cubic, Cubic::CatmullRom);
    assert_eq!(tip40.n_points(), 40);
    for (i, &n) in t.tip40.iter().enumerate() {
        assert_eq!(tip40.position(0.0)[i], Vector3::from(t.nodes[n]));
    }
    for &time in &[0.0, 0.13, 0.25, 0.5, 0.61, 0.9, 1.0, 1.5] {
        let (p14, v14) = tip14.sample(time);
        let (p40, v40) = tip40.sample(time);
        let mean = |p: &[Vector3<f64>], q: &[Vector3<f64>]| {
            p.iter().zip(q).map(|(a, b)| a - b).sum::<Vector3<f64>>() / p.len() as f64
        };
        let d14 = mean(&p14, &tip14.knots[0]);
        let v14m = v14.iter().sum::<Vector3<f64>>() / 14.0;
        for i in 0..40 {
            assert!(
                (p40[i] - tip40.knots[0][i] - d14).norm() < 1e-15,
                "t = {time}"
            );
            assert!((v40[i] - v14m).norm() < 1e-12);
        }
    }
    // the arc: up and backward, peak at 0.5 s
    let d = tip14.mean_displacement()[1];
    println!(
        "mean tip displacement at 0.5 s: ({:.2}, {:.2}, {:.2}) mm",
        d.x * 1e3,
        d.y * 1e3,
        d.z * 1e3
    );
    assert!(d.x > 0.015 && d.z > 0.02 && d.y.abs() < 1e-12);
    assert!(tip14.velocity(0.5).iter().all(|v| v.norm() < 1e-15));
    let rest = tip14.clone().with_cubic(Cubic::RestToRest);
    assert!(rest
        .velocity(0.0)
        .iter()
        .chain(&rest.velocity(1.0))
        .all(|v| v.norm() == 0.0));
}

#[test]
fn the_two_voids_are_reported() {
    let t = converted();
    assert_eq!(
        t.source.voids,
        vec![
            vec![411, 288, 412, 291, 287, 293],
            vec![824, 701, 825, 710, 700, 706]
        ]
    );
    // the right void mirrors the left one (node + 413) except the listed 291,
    // whose mirror would be 704: the left list's 291 stands for 297 (= 710 − 413)
    let (left, right) = (&t.source.voids[0], &t.source.voids[1]);
    for (l, r) in left.iter().zip(right) {
        let (pl, pr) = (t.nodes[*l], t.nodes[*r]);
        let mirrored = (pl[0] - pr[0]).abs() < 1e-12
            && (pl[1] + pr[1]).abs() < 1e-12
            && (pl[2] - pr[2]).abs() < 1e-12;
        assert_eq!(mirrored, *l != 291, "{l} ↔ {r}");
    }
    let p297 = t.nodes[297];
    let p710 = t.nodes[710];
    assert!(
        (p297[0] - p710[0]).abs() < 1e-12
            && (p297[1] + p710[1]).abs() < 1e-12
            && (p297[2] - p710[2]).abs() < 1e-12
    );
    assert!(
        right.iter().all(|n| t.surface.contains(n)),
        "the void's faces are boundary faces"
    );
    assert!(!t.surface.contains(&291) && t.surface.contains(&297));
}

#[test]
fn checked_in_models_match_the_converter() {
    let dir = tongue::models_dir();
    let generated = tongue::generate(&dir).expect("models/tongue/source converts");
    assert_eq!(generated.len(), 2);
    for (name, text) in generated {
        let path = dir.join(&name);
        let stored =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            stored == text,
            "models/tongue/{name} is stale: regenerate it with hydrostat_fmu::model::tongue::write_models (`fmu-build generate-tongue`)"
        );
        let file = hydrostat_fmu::model::ModelFile::from_json(&stored).unwrap();
        Model::build(&file, ExciterMode::File).unwrap();
    }
}

/// The lumped masses m_a = ∫ ρ N_a dV of the tongue's distorted hexes,
/// recomputed here independently (the trilinear shape functions written
/// out, a 3×3×3 Gauss rule where the model uses 2×2×2, exact either way
/// for N_a det J): per node to 1e-12 of the largest. A lumping of V/8 per
/// node kept the total (and the weight tests) but moved nodal masses by
/// up to 48 % on the tongue, and no test noticed (mutation audit; the
/// tentacle's regular grid cannot tell the two apart).
#[test]
fn lumped_masses_are_the_integrals_of_the_shape_functions() {
    use hydrostat_fmu::element::ElementKind;
    let m = model(Variant::TONGUE, ExciterMode::File);
    // (the node order is the element's convention; the rest is this test's)
    let corners = hydrostat_fmu::element::hex8::NODES;
    let r = (0.6f64).sqrt();
    let rule = [(-r, 5.0 / 9.0), (0.0, 8.0 / 9.0), (r, 5.0 / 9.0)];
    let mut mass = vec![0.0; m.rest.len()];
    for el in &m.elements {
        assert_eq!(el.kind, ElementKind::Hex8);
        let rho = m.materials[el.material].density;
        for &(x, wx) in &rule {
            for &(y, wy) in &rule {
                for &(z, wz) in &rule {
                    let xi = [x, y, z];
                    let f = |a: usize, d: usize| 1.0 + xi[d] * corners[a][d];
                    let mut jac = nalgebra::Matrix3::<f64>::zeros();
                    for (a, &n) in el.nodes.iter().enumerate() {
                        let c = corners[a];
                        let grad = Vector3::new(
                            c[0] * f(a, 1) * f(a, 2),
                            f(a, 0) * c[1] * f(a, 2),
                            f(a, 0) * f(a, 1) * c[2],
                        ) / 8.0;
                        jac += m.rest[n] * grad.transpose();
                    }
                    let dv = jac.determinant() * wx * wy * wz;
                    for (a, &n) in el.nodes.iter().enumerate() {
                        mass[n] += rho * f(a, 0) * f(a, 1) * f(a, 2) / 8.0 * dv;
                    }
                }
            }
        }
    }
    let largest = mass.iter().fold(0.0f64, |a, &b| a.max(b));
    let worst = mass
        .iter()
        .zip(&m.mass)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f64, f64::max);
    assert!(worst <= 1e-12 * largest, "{worst} kg against {largest} kg");
}
