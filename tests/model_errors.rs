//! Bad model files give an error that names the bad item; none panics.

use hydrostat_fmu::model::file::{ExciterSpec, ModelFile};
use hydrostat_fmu::model::{tentacle, ExciterMode, Model};

/// The tentacle's model file with `edit` applied, built.
fn edited(edit: impl FnOnce(&mut ModelFile)) -> Result<Model, String> {
    let mut f = tentacle::tentacle();
    edit(&mut f);
    Model::build(&f, ExciterMode::File).map_err(|e| e.to_string())
}

fn error_of(edit: impl FnOnce(&mut ModelFile)) -> String {
    match edited(edit) {
        Ok(_) => panic!("the edited model must be refused"),
        Err(e) => e,
    }
}

fn assert_has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} should contain {p:?}");
    }
}

#[test]
fn bad_node_index_is_named() {
    let msg = error_of(|f| f.elements[5].nodes[2] = 999);
    assert_has(&msg, &["element 5", "node index 999 out of range"]);
}

#[test]
fn nan_coordinate_is_named() {
    let msg = error_of(|f| f.nodes[7][1] = f64::NAN);
    assert_has(&msg, &["node 7", "not finite"]);
}

#[test]
fn inverted_element_is_named() {
    let msg = error_of(|f| {
        let n = &mut f.elements[3].nodes;
        n.swap(0, 4);
        n.swap(1, 5);
        n.swap(2, 6);
        n.swap(3, 7);
    });
    assert_has(&msg, &["element 3", "nverted"]);
}

#[test]
fn zero_volume_element_is_named() {
    let msg = error_of(|f| {
        // collapse the top face of element 0 onto its bottom face
        let n = f.elements[0].nodes.clone();
        for k in 0..4 {
            f.nodes[n[k + 4]] = f.nodes[n[k]];
        }
    });
    assert!(msg.contains("element 0"), "{msg}");
}

#[test]
fn unknown_bundle_in_exciter_is_named() {
    let msg = error_of(|f| {
        f.exciters.push(ExciterSpec {
            name: "extra".into(),
            bundles: vec!["nope".into()],
            fibres: vec![],
            weight: 1.0,
        })
    });
    assert_has(&msg, &["exciter \"extra\"", "unknown bundle \"nope\""]);
}

#[test]
fn duplicate_exciter_name_is_named() {
    let msg = error_of(|f| {
        let e = f.exciters[0].clone();
        f.exciters.push(e);
    });
    assert_has(&msg, &["exciter \"long_rp\"", "duplicate"]);
}

#[test]
fn duplicate_bundle_name_is_named() {
    let msg = error_of(|f| {
        let b = f.bundles[0].clone();
        f.bundles.push(b);
    });
    assert_has(&msg, &["bundle", "duplicate"]);
}

#[test]
fn unknown_material_is_named() {
    let msg = error_of(|f| f.elements[2].material = "bone".into());
    assert_has(&msg, &["element 2", "unknown material \"bone\""]);
}

#[test]
fn bad_json_and_wrong_tag_are_refused() {
    let e = Model::from_json("{ not json", ExciterMode::File)
        .unwrap_err()
        .to_string();
    assert_has(&e, &["model file", "not valid"]);
    let mut f = tentacle::tentacle();
    f.format = "something-else".into();
    let e = Model::from_json(&f.to_json(), ExciterMode::File)
        .unwrap_err()
        .to_string();
    assert_has(&e, &["format tag"]);
    f.format = "hydrostat-model".into();
    f.version = 99;
    let e = Model::from_json(&f.to_json(), ExciterMode::File)
        .unwrap_err()
        .to_string();
    assert_has(&e, &["version 99"]);
    let truncated = &tentacle::tentacle().to_json()[..5000];
    assert!(Model::from_json(truncated, ExciterMode::File).is_err());
}

#[test]
fn zero_matrix_reuse_is_refused() {
    let msg = error_of(|f| f.simulation.matrix_reuse = 0);
    assert_has(&msg, &["simulation", "matrix_reuse must be at least 1"]);
}

// Regression tests of an adversarial review (session 16): each of these
// models loaded, and then produced an FMU that was not valid XML, could
// not be instantiated, or tracked a point outside the body.

#[test]
fn exciter_names_that_no_fmi_variable_name_can_hold_are_refused() {
    for (name, expect) in [
        ("a\u{1}b", "'\\u{1}'"),
        ("génio", "'é'"),
        ("x`y", "'`'"),
        ("a.", "cannot be empty"),
        (".", "cannot be empty"),
        ("a..b", "cannot be empty"),
    ] {
        let msg = error_of(|f| f.exciters[0].name = name.into());
        assert_has(&msg, &[&format!("exciter {name:?}"), expect]);
    }
    // a bundle name becomes the prefix of its per-fibre exciters' names
    let mut f = tentacle::tentacle();
    let old = f.bundles[0].name.clone();
    f.bundles[0].name = "bad\u{7}".into();
    for x in f.fibres.iter_mut().filter(|x| x.bundle == old) {
        x.bundle = f.bundles[0].name.clone();
    }
    for e in &mut f.exciters {
        e.bundles.retain(|b| *b != old);
    }
    f.exciters
        .retain(|e| !e.bundles.is_empty() || !e.fibres.is_empty());
    let msg = Model::build(&f, ExciterMode::PerFibre)
        .unwrap_err()
        .to_string();
    assert_has(&msg, &["bundle \"bad\\u{7}\"", "per-fibre exciters"]);
}

#[test]
fn a_description_xml_cannot_hold_is_refused() {
    let msg = error_of(|f| f.description = "tentacle\u{1}".into());
    assert_has(&msg, &["description", "'\\u{1}'", "XML"]);
    // tabs and line breaks are text XML can hold
    let mut f = tentacle::tentacle();
    f.description = "line one\n\tline two".into();
    assert!(Model::build(&f, ExciterMode::File).is_ok());
}

#[test]
fn a_model_with_every_node_attached_is_refused() {
    let msg = error_of(|f| {
        let n = f.nodes.len();
        f.frames.truncate(1);
        f.frames[0].nodes = (0..n).collect();
    });
    assert_has(&msg, &["frames", "every node is attached"]);
}

#[test]
fn an_embedded_target_point_outside_its_element_is_refused() {
    use hydrostat_fmu::model::TargetPointSpec;
    for natural in [[5.0, 0.0, 0.0], [1e200; 3], [0.0, f64::NAN, 0.0]] {
        let msg = error_of(|f| {
            f.target_sets[0].points[0] = TargetPointSpec::Embedded {
                element: 4,
                natural,
            }
        });
        assert_has(&msg, &["point 0", "not inside the Hex8 element 4"]);
    }
    // on a face, within round-off, is inside
    let mut f = tentacle::tentacle();
    f.target_sets[0].points[0] = TargetPointSpec::Embedded {
        element: 4,
        natural: [1.0 + 1e-12, -1.0, 0.3],
    };
    assert!(Model::build(&f, ExciterMode::File).is_ok());
}

/// Regression (adversarial review, session 16): a material's unknown
/// fields were dropped silently (its law is flattened into the material,
/// where serde's deny_unknown_fields does not reach), unlike every other
/// item's; a misspelt parameter must not pass unnoticed.
#[test]
fn unknown_material_fields_are_refused() {
    let text = tentacle::tentacle().to_json();
    for (field, edited) in [
        (
            "foo",
            text.replacen("\"density\":", "\"foo\": 1, \"density\":", 1),
        ),
        (
            "bulk",
            text.replacen("\"density\":", "\"bulk\": 1e5, \"density\":", 1),
        ),
    ] {
        assert_ne!(edited, text, "the edit applies");
        let e = Model::from_json(&edited, ExciterMode::File)
            .unwrap_err()
            .to_string();
        assert_has(&e, &["model file", &format!("unknown field `{field}`")]);
    }
}

/// The edited model must be accepted (the boundary case of a check).
fn accepted(edit: impl FnOnce(&mut ModelFile)) {
    if let Err(e) = edited(edit) {
        panic!("the edited model must be accepted: {e}");
    }
}

#[test]
fn a_density_of_zero_is_refused() {
    let msg = error_of(|f| f.materials[0].density = 0.0);
    assert_has(&msg, &["material \"tissue\"", "density must be positive"]);
}

#[test]
fn an_element_with_a_node_twice_is_named() {
    let msg = error_of(|f| f.elements[6].nodes[3] = f.elements[6].nodes[0]);
    assert_has(&msg, &["element 6", "a node appears twice"]);
}

#[test]
fn a_fibre_whose_nodes_coincide_is_named() {
    let msg = error_of(|f| f.fibres[2].nodes[1] = f.fibres[2].nodes[0]);
    assert_has(&msg, &["fibre 2", "zero length"]);
}

#[test]
fn negative_fibre_force_and_damping_are_refused_and_zero_is_accepted() {
    let msg = error_of(|f| f.fibres[1].max_force = -1.0);
    assert_has(
        &msg,
        &["fibre 1", "max_force must be finite and non-negative"],
    );
    let msg = error_of(|f| f.fibres[1].damping = -0.5);
    assert_has(
        &msg,
        &["fibre 1", "damping must be finite and non-negative"],
    );
    accepted(|f| {
        f.fibres[1].max_force = 0.0;
        f.fibres[1].damping = 0.0;
    });
}

/// The last valid index is accepted and the first invalid one (the count)
/// is refused by name, without a panic, for every kind of index a model
/// file holds besides element nodes.
#[test]
fn indices_one_past_the_end_are_refused() {
    let (n_nodes, n_elements, n_fibres) = {
        let f = tentacle::tentacle();
        (f.nodes.len(), f.elements.len(), f.fibres.len())
    };
    let msg = error_of(|f| f.bundles[0].elements = vec![n_elements]);
    assert_has(
        &msg,
        &[&format!(
            "element index {n_elements} out of range ({n_elements} elements)"
        )],
    );
    accepted(|f| f.bundles[0].elements = vec![n_elements - 1]);
    let msg = error_of(|f| f.exciters[0].fibres = vec![n_fibres]);
    assert_has(
        &msg,
        &[
            "exciter",
            &format!("fibre index {n_fibres} out of range ({n_fibres} fibres)"),
        ],
    );
    accepted(|f| f.exciters[0].fibres = vec![n_fibres - 1]);
    use hydrostat_fmu::model::TargetPointSpec;
    let msg = error_of(|f| f.target_sets[0].points[0] = TargetPointSpec::Node { node: n_nodes });
    assert_has(
        &msg,
        &[
            "target set \"tip\" point 0",
            &format!("node index {n_nodes} out of range"),
        ],
    );
    let msg = error_of(|f| f.fibres[0].nodes[1] = n_nodes);
    assert_has(
        &msg,
        &["fibre 0", &format!("node index {n_nodes} out of range")],
    );
}

#[test]
fn an_exciter_weight_of_zero_is_refused() {
    let msg = error_of(|f| f.exciters[0].weight = 0.0);
    assert_has(
        &msg,
        &["exciter", "weight must be positive and finite, got 0"],
    );
}

#[test]
fn an_exciter_that_drives_no_fibre_is_named() {
    let msg = error_of(|f| {
        f.exciters.push(ExciterSpec {
            name: "idle".into(),
            bundles: vec![],
            fibres: vec![],
            weight: 1.0,
        })
    });
    assert_has(&msg, &["exciter \"idle\"", "it drives no fibre"]);
}

#[test]
fn bad_frames_are_named() {
    use hydrostat_fmu::model::file::FrameSpec;
    // node 0 is at the tip, free in the tentacle
    let frame = |name: &str, nodes: Vec<usize>, origin| FrameSpec {
        name: name.into(),
        nodes,
        origin,
    };
    let msg = error_of(|f| f.frames.push(frame("base", vec![0], None)));
    assert_has(&msg, &["frame \"base\"", "duplicate frame name"]);
    let msg = error_of(|f| f.frames.push(frame("tip", vec![], None)));
    assert_has(&msg, &["frame \"tip\"", "at least one node"]);
    let msg = error_of(|f| {
        let shared = f.frames[0].nodes[0];
        f.frames.push(frame("tip", vec![0, shared], None))
    });
    assert_has(&msg, &["frame \"tip\"", "is already attached to a frame"]);
    let msg = error_of(|f| {
        f.frames
            .push(frame("tip", vec![0], Some([0.0, f64::NAN, 0.0])))
    });
    assert_has(&msg, &["frame \"tip\"", "origin is not finite"]);
    accepted(|f| f.frames.push(frame("tip", vec![0], Some([0.0, 0.0, 0.0]))));
}

#[test]
fn a_free_node_without_an_element_is_named() {
    let msg = error_of(|f| f.nodes.push([0.5, 0.5, 0.5]));
    assert_has(&msg, &["has no mass"]);
    let n = tentacle::tentacle().nodes.len();
    assert_has(&msg, &[&format!("node {n}")]);
    // attached to a frame, it needs no mass
    accepted(|f| {
        f.nodes.push([0.5, 0.5, 0.5]);
        f.frames[0].nodes.push(n);
    });
}

#[test]
fn bad_target_sets_are_named() {
    let msg = error_of(|f| {
        let tip = f.target_sets[0].clone();
        f.target_sets.push(tip)
    });
    assert_has(&msg, &["target set \"tip\"", "duplicate target set name"]);
    let msg = error_of(|f| f.target_sets[0].points.clear());
    assert_has(&msg, &["target set \"tip\"", "it has no points"]);
}

#[test]
fn bad_simulation_settings_are_named() {
    let msg = error_of(|f| f.simulation.step = 0.0);
    assert_has(
        &msg,
        &["simulation", "step must be positive and finite, got 0"],
    );
    let msg = error_of(|f| f.simulation.rayleigh_stiffness = -0.01);
    assert_has(
        &msg,
        &[
            "simulation",
            "rayleigh_stiffness must be finite and non-negative",
        ],
    );
    let msg = error_of(|f| f.simulation.gravity[2] = f64::INFINITY);
    assert_has(&msg, &["simulation", "gravity is not finite"]);
    accepted(|f| {
        f.simulation.rayleigh_mass = 0.0;
        f.simulation.rayleigh_stiffness = 0.0;
    });
}
