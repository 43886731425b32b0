use super::*;
use hydrostat_fmu::model::tentacle::tentacle;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn tongue() -> (ModelFile, Model) {
    let text = std::fs::read_to_string(repo().join("models/tongue/tongue.json")).unwrap();
    let file = ModelFile::from_json(&text).unwrap();
    let model = Model::build(&file, ExciterMode::PerFibre).unwrap();
    (file, model)
}

fn config(text: &str) -> CustomConfig {
    CustomConfig::from_json(text, Path::new("/cfg")).unwrap()
}

fn config_err(text: &str) -> String {
    CustomConfig::from_json(text, Path::new("/cfg")).unwrap_err()
}

/// Σ_a N_a(ξ) X_a of an embedded point.
fn position(model: &Model, element: usize, natural: [f64; 3]) -> [f64; 3] {
    let el = &model.elements[element];
    let w = el.kind.shape(natural);
    let mut p = [0.0; 3];
    for (&n, wa) in el.nodes.iter().zip(&w) {
        for (d, pd) in p.iter_mut().enumerate() {
            *pd += wa * model.rest[n][d];
        }
    }
    p
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (0..3).all(|d| (a[d] - b[d]).abs() <= tol)
}

#[test]
fn an_embedded_position_is_reproduced_by_its_shape_function_weights() {
    let (_, model) = tongue();
    // points inside elements spread over the mesh, at off-centre natural coordinates
    let mut points: Vec<[f64; 3]> = (0..model.elements.len())
        .step_by(37)
        .map(|e| position(&model, e, [0.3, -0.55, 0.8]))
        .collect();
    points.push([0.06, 0.0, 0.098]); // the issue's example
    for p in points {
        let (element, natural) = embed(&model, p).expect("inside the tongue");
        assert!(
            model.elements[element]
                .kind
                .contains_natural(natural, NATURAL_TOLERANCE),
            "{natural:?}"
        );
        let w = model.elements[element].kind.shape(natural);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let got = position(&model, element, natural);
        assert!(close(got, p, 1e-12), "{got:?} vs {p:?}");
        // and the first element that contains it (the lowest index)
        for e in 0..element {
            let x: Vec<_> = model.elements[e]
                .nodes
                .iter()
                .map(|&n| model.rest[n])
                .collect();
            assert!(
                natural_coordinates(model.elements[e].kind, &x, &p.into(), NATURAL_TOLERANCE)
                    .is_none(),
                "element {e} < {element} contains {p:?}"
            );
        }
    }
}

#[test]
fn a_point_on_shared_faces_goes_to_the_first_element_that_has_it() {
    let (_, model) = tongue();
    // an interior node: shared by up to 8 hexahedra, it is a corner of each
    let node = model.elements[370].nodes[6];
    let p = node_position(&model, node);
    let sharing: Vec<usize> = (0..model.elements.len())
        .filter(|&e| model.elements[e].nodes.contains(&node))
        .collect();
    assert!(sharing.len() > 1, "{sharing:?}");
    let (element, natural) = embed(&model, p).unwrap();
    assert_eq!(element, sharing[0]);
    assert!(close(position(&model, element, natural), p, 1e-12));
    // the mid-point of a face shared by two elements
    let a = position(&model, element, [1.0, 0.0, 0.0]);
    let (e2, xi2) = embed(&model, a).unwrap();
    assert!(e2 <= element);
    assert!(close(position(&model, e2, xi2), a, 1e-12));
}

#[test]
fn a_point_outside_the_mesh_is_an_error_naming_it() {
    let (file, model) = tongue();
    let cfg = config(
        r#"{"name": "t", "model": "m.json", "targets": [{"node": 3}, {"position": [0.2, 0.01, 0.1]}]}"#,
    );
    let e = customise(&cfg, &file, &model).unwrap_err();
    assert!(
        e.contains("targets[1]")
            && e.contains("target[2]")
            && e.contains("[0.2, 0.01, 0.1]")
            && e.contains("outside the mesh")
            && e.contains("nearest node")
            && e.contains(" mm away"),
        "{e}"
    );
    // just outside the surface: 0.1 mm beyond the node of smallest x
    let tip = (0..model.rest.len())
        .min_by(|&a, &b| model.rest[a][0].total_cmp(&model.rest[b][0]))
        .unwrap();
    let x = node_position(&model, tip);
    assert!(embed(&model, x).is_some());
    assert!(embed(&model, [x[0] - 1e-4, x[1], x[2]]).is_none());
    let e = target_point(&model, 0, &Target::Position([f64::NAN, 0.0, 0.0])).unwrap_err();
    assert!(e.contains("not finite"), "{e}");
}

#[test]
fn node_targets_and_their_range() {
    let (file, model) = tongue();
    let cfg = config(
        r#"{"name": "t", "model": "m.json", "targets": [{"node": 339}, {"position": [0.06, 0.0, 0.098]}]}"#,
    );
    let out = customise(&cfg, &file, &model).unwrap();
    assert_eq!(out.target_sets.len(), 1);
    let set = &out.target_sets[0];
    assert_eq!(set.name, TARGET_SET);
    assert_eq!(set.points[0], TargetPointSpec::Node { node: 339 });
    assert!(matches!(set.points[1], TargetPointSpec::Embedded { .. }));
    assert_eq!(out.exciters, file.exciters, "no exciters: the model's own");
    let e = target_point(&model, 4, &Target::Node(948)).unwrap_err();
    assert!(
        e.contains("targets[4]") && e.contains("node 948") && e.contains("948 nodes"),
        "{e}"
    );
}

#[test]
fn exciters_from_muscles_and_fibres_and_their_errors() {
    let (file, model) = tongue();
    let base = r#"{"name": "t", "model": "m.json", "targets": [{"node": 339}], "exciters": "#;
    let with = |ex: &str| config(&format!("{base}{ex}}}"));
    let cfg = with(
        r#"[{"name": "SL", "muscles": ["SL"]}, {"name": "GG", "muscles": ["GGP_L", "GGP_R", "GGM_L", "GGM_R"], "weight": 2},
            {"name": "few", "fibres": [0, 5, 9]}]"#,
    );
    let out = customise(&cfg, &file, &model).unwrap();
    let built = Model::build(&out, ExciterMode::File).unwrap();
    let names: Vec<&str> = built.exciters.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["SL", "GG", "few"]);
    assert_eq!(built.exciters[2].fibres, [0, 5, 9]);
    assert_eq!(built.exciters[1].weight, 2.0);
    let gg: usize = ["GGP_L", "GGP_R", "GGM_L", "GGM_R"]
        .iter()
        .map(|b| {
            built
                .bundles
                .iter()
                .find(|x| x.name == *b)
                .unwrap()
                .fibres
                .len()
        })
        .sum();
    assert_eq!(built.exciters[1].fibres.len(), gg);

    let err = |ex: &str| customise(&with(ex), &file, &model).unwrap_err();
    let e =
        err(r#"[{"name": "SL", "muscles": ["SL"]}, {"name": "X", "muscles": ["GGP_L", "XYZ"]}]"#);
    assert!(
        e.contains("exciters[1] \"X\"")
            && e.contains("unknown muscle \"XYZ\"")
            && e.contains("GGP_L, GGP_R")
            && e.contains("SL"),
        "{e}"
    );
    let e = err(r#"[{"name": "few", "fibres": [0, 1574]}]"#);
    assert!(
        e.contains("fibre index 1574 out of range") && e.contains("1574 fibres"),
        "{e}"
    );
    let e = err(r#"[{"name": "A", "muscles": ["SL"]}, {"name": "A", "fibres": [1]}]"#);
    assert!(
        e.contains("exciters[1] \"A\": duplicate exciter name") && e.contains("exciters[0]"),
        "{e}"
    );
    assert!(err(r#"[{"name": "A"}]"#).contains("drives no fibre"));
    assert!(err(r#"[{"name": "A", "fibres": [1], "weight": 0}]"#).contains("weight"));
    assert!(err("[]").contains("leave the field out"));
}

#[test]
fn config_errors_name_the_field() {
    let ok = r#""model": "m.json", "targets": [{"node": 1}]"#;
    assert!(config_err(&format!(r#"{{"name": "9lives", {ok}}}"#)).contains("C identifier"));
    assert!(config_err(&format!(r#"{{"name": "a-b", {ok}}}"#)).contains("C identifier"));
    assert!(config_err(&format!(r#"{{"name": "a", {ok}, "extra": 1}}"#))
        .contains("unknown field \"extra\""));
    assert!(
        config_err(r#"{"name": "a", "model": "m.json", "targets": []}"#)
            .contains("no target point")
    );
    assert!(config_err(r#"{"name": "a", "targets": [{"node": 1}]}"#).contains("\"model\""));
    let e = config_err(
        r#"{"name": "a", "model": "m", "targets": [{"node": 1, "position": [0, 0, 0]}]}"#,
    );
    assert!(e.contains("targets[0]") && e.contains("position"), "{e}");
    let e = config_err(r#"{"name": "a", "model": "m", "targets": [{"node": -1}]}"#);
    assert!(
        e.contains("targets[0].node") && e.contains("0-based"),
        "{e}"
    );
    let e = config_err(r#"{"name": "a", "model": "m", "targets": [{"position": [0, 0]}]}"#);
    assert!(
        e.contains("targets[0].position") && e.contains("3 coordinates"),
        "{e}"
    );
    let e = config_err(
        r#"{"name": "a", "model": "m", "targets": [{"node": 1}], "exciters": [{"name": "x", "muscle": ["SL"]}]}"#,
    );
    assert!(e.contains("exciters[0]") && e.contains("\"muscle\""), "{e}");
    // paths: relative to the config's folder, absolute ones kept
    let c = config(
        r#"{"name": "a", "model": "../m.json", "targets": [{"node": 1}], "documentation": ["doc.md"]}"#,
    );
    assert_eq!(c.model, Path::new("/cfg/../m.json"));
    assert_eq!(c.documentation, Some(vec![PathBuf::from("/cfg/doc.md")]));
    let c = config(r#"{"name": "a", "model": "/abs/m.json", "targets": [{"node": 1}]}"#);
    assert_eq!(c.model, Path::new("/abs/m.json"));
    assert_eq!(c.exciters, None);
    assert_eq!(c.documentation, None);
}

#[test]
fn the_example_config_builds() {
    let built = load(&repo().join("fmu-build/custom-example.json")).unwrap();
    let def = &built.def;
    assert_eq!(def.config.name, "tongue_ema");
    assert_eq!(def.config.target_set, TARGET_SET);
    assert!(def.variables.n_points >= 2);
    assert!(built.warnings.is_empty(), "{:?}", built.warnings);
    assert!(
        built.documentation.iter().any(|d| d.ends_with("README.md")),
        "{:?}",
        built.documentation
    );
    // the packaged model file is what the FMU will load
    let again = FmuDefinition::from_json(def.config.clone(), &built.model_text).unwrap();
    assert_eq!(again.guid, def.guid);
}

/// The example's config copied to another folder no longer finds its
/// model (`../models/…` from there): the error says which folder the
/// relative path was taken from (it showed only the relative path, which
/// read as relative to the current folder: documented-commands run).
#[test]
fn a_model_file_not_found_names_the_config_folder_it_was_taken_from() {
    let dir = std::env::temp_dir().join(format!("custom-moved-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let moved = dir.join("my-ema.json");
    std::fs::copy(repo().join("fmu-build/custom-example.json"), &moved).unwrap();
    let e = load(&moved).err().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(e.contains("cannot read the model file"), "{e}");
    assert!(
        e.contains(&format!(
            "relative to the config file's folder, {}",
            dir.display()
        )),
        "{e}"
    );
}

#[test]
fn packages_a_custom_fmu_like_the_catalogue_ones() {
    let dir = std::env::temp_dir().join(format!("fmu-build custom {}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("models")).unwrap();
    let mut file = tentacle();
    file.target_sets.clear(); // the custom set replaces them anyway
    std::fs::write(dir.join("models/t.json"), file.to_json()).unwrap();
    std::fs::write(dir.join("models/README.md"), "# t\n").unwrap();
    let cfg = dir.join("cfg.json");
    std::fs::write(
        &cfg,
        r#"{"name": "t_custom", "model": "models/t.json",
            "targets": [{"node": 5}, {"position": [0.05, 0.0, 0.0]}],
            "exciters": [{"name": "longs", "muscles": ["long_rp", "long_lp"]}, {"name": "f", "fibres": [3]}]}"#,
    )
    .unwrap();
    let lib = dir.join("fake.so");
    std::fs::write(&lib, b"not really a library").unwrap();
    let args: Vec<String> = [
        "custom",
        cfg.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
        "--lib",
        lib.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    crate::run(&args).unwrap();
    let mut z = crate::tests::open_fmu(
        &dir.join("out/t_custom.fmu"),
        "t_custom",
        &["documentation/README.md"],
    );
    let read = crate::tests::read_entry;
    let config = FmuConfig::from_json(&read(&mut z, "resources/fmu.json")).unwrap();
    assert_eq!(config.target_set, TARGET_SET);
    let def = FmuDefinition::from_json(config, &read(&mut z, "resources/model.json")).unwrap();
    assert_eq!(def.variables.n_points, 2);
    assert_eq!(def.model.n_exciters(), 2);
    let xml = read(&mut z, "modelDescription.xml");
    assert!(
        xml.contains(&def.guid) && xml.contains("activation.longs"),
        "{xml}"
    );
    // a bad config stops before anything is written
    std::fs::write(
        &cfg,
        r#"{"name": "t_bad", "model": "models/t.json", "targets": [{"position": [1, 1, 1]}]}"#,
    )
    .unwrap();
    let mut bad = args.clone();
    bad[5] = "/nonexistent/lib.so".into();
    let e = crate::run(&bad).unwrap_err();
    assert!(
        e.contains("cfg.json") && e.contains("outside the mesh"),
        "{e}"
    );
    assert!(!dir.join("out/t_bad.fmu").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
