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
