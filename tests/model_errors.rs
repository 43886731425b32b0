//! Bad model files give an error that names the bad item; none panics.

use hydrostat_fmu::model::file::{ExciterSpec, ModelFile};
use hydrostat_fmu::model::{tentacle, ExciterMode, Model};

fn error_of(edit: impl FnOnce(&mut ModelFile)) -> String {
    let mut f = tentacle::tentacle();
    edit(&mut f);
    match Model::build(&f, ExciterMode::File) {
        Ok(_) => panic!("the edited model must be refused"),
        Err(e) => e.to_string(),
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
