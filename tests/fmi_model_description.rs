//! The checked-in `modelDescription/<fmu>/modelDescription.xml` files are
//! what the code generates from the variable table (regenerate them with
//! `cargo run -p fmu-build -- write-model-descriptions`), and they follow
//! the FMI rules this FMU relies on.

use hydrostat_fmu::fmi::settings::Param;
use hydrostat_fmu::fmi::{model_description, Catalogue, FmuDefinition};
use quick_xml::events::Event;
use quick_xml::{Reader, XmlVersion};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn definitions() -> Vec<FmuDefinition> {
    let text = std::fs::read_to_string(root().join("fmu-build/fmus.json")).unwrap();
    let cat = Catalogue::from_json(&text).unwrap();
    assert!(cat.fmus.len() >= 2, "tentacle and tentacle_fibres");
    cat.fmus
        .iter()
        .map(|e| {
            let model = std::fs::read_to_string(root().join(&e.model_source))
                .unwrap_or_else(|err| panic!("{}: {err}", e.model_source));
            FmuDefinition::from_json(e.config(), &model)
                .unwrap_or_else(|err| panic!("FMU {}: {err}", e.name))
        })
        .collect()
}

fn checked_in(name: &str) -> PathBuf {
    root()
        .join("modelDescription")
        .join(name)
        .join("modelDescription.xml")
}

#[test]
fn checked_in_model_descriptions_are_up_to_date() {
    for def in definitions() {
        let path = checked_in(&def.config.name);
        let expected = model_description(&def);
        let actual = std::fs::read_to_string(&path).unwrap_or_default();
        if actual != expected {
            let line = expected
                .lines()
                .zip(actual.lines())
                .position(|(a, b)| a != b)
                .unwrap_or(0)
                + 1;
            panic!(
                "{} is stale (first difference at line {line}): regenerate it with `cargo run -p fmu-build -- write-model-descriptions`",
                path.display()
            );
        }
    }
}

/// (element name, attributes) of every start or empty tag.
fn elements(xml: &str) -> Vec<(String, HashMap<String, String>)> {
    let mut r = Reader::from_str(xml);
    let mut out = Vec::new();
    loop {
        match r.read_event().expect("well-formed XML") {
            Event::Start(e) | Event::Empty(e) => {
                let name = AsRef::<str>::as_ref(&e.name()).to_string();
                let attrs = e
                    .attributes()
                    .map(|a| {
                        let a = a.unwrap();
                        let key = AsRef::<str>::as_ref(&a.key).to_string();
                        (
                            key,
                            a.normalized_value(XmlVersion::Explicit1_0)
                                .unwrap()
                                .into_owned(),
                        )
                    })
                    .collect();
                out.push((name, attrs));
            }
            Event::Eof => break,
            _ => {}
        }
    }
    out
}

fn check(def: &FmuDefinition, path: &Path) {
    let xml = model_description(def);
    let els = elements(&xml);
    let root = &els[0];
    assert_eq!(root.0, "fmiModelDescription");
    assert_eq!(root.1["fmiVersion"], "2.0");
    assert_eq!(root.1["guid"], def.guid);
    let cs = els
        .iter()
        .find(|e| e.0 == "CoSimulation")
        .expect("CoSimulation")
        .1
        .clone();
    for (k, v) in [
        ("modelIdentifier", def.config.name.as_str()),
        ("canHandleVariableCommunicationStepSize", "true"),
        ("canGetAndSetFMUstate", "true"),
        ("canSerializeFMUstate", "true"),
        ("canNotUseMemoryManagementFunctions", "true"),
        ("canInterpolateInputs", "true"),
        ("maxOutputDerivativeOrder", "0"),
        ("needsExecutionTool", "false"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
    ] {
        assert_eq!(cs[k], v, "{}: {k}", path.display());
    }
    let units: Vec<_> = els
        .iter()
        .filter(|e| e.0 == "Unit")
        .map(|e| e.1["name"].clone())
        .collect();
    let de = &els.iter().find(|e| e.0 == "DefaultExperiment").unwrap().1;
    assert_eq!(
        (
            de["startTime"].as_str(),
            de["stopTime"].as_str(),
            de["stepSize"].as_str()
        ),
        ("0", "1", "0.01")
    );

    // variables: causality/variability/initial/start consistent, units declared
    let mut vars = Vec::new();
    let mut current: Option<HashMap<String, String>> = None;
    for (name, attrs) in &els {
        match name.as_str() {
            "ScalarVariable" => current = Some(attrs.clone()),
            "Real" | "Integer" | "Boolean" if current.is_some() => {
                let sv = current.take().unwrap();
                vars.push((sv, name.clone(), attrs.clone()));
            }
            _ => {}
        }
    }
    assert_eq!(vars.len(), def.variables.variables.len());
    let mut vrs = std::collections::HashSet::new();
    let mut outputs = Vec::new();
    for (k, (sv, ty, t)) in vars.iter().enumerate() {
        let name = &sv["name"];
        assert!(
            vrs.insert((ty.clone(), sv["valueReference"].clone())),
            "{name}: duplicate value reference"
        );
        let causality = sv["causality"].as_str();
        let variability = sv["variability"].as_str();
        match causality {
            "parameter" => {
                assert!(matches!(variability, "fixed" | "tunable"), "{name}");
                assert_eq!(
                    sv.get("initial").map(String::as_str),
                    Some("exact"),
                    "{name}"
                );
                assert!(
                    t.contains_key("start"),
                    "{name}: parameters need a start value"
                );
            }
            "input" => {
                assert!(
                    !sv.contains_key("initial"),
                    "{name}: inputs have no initial"
                );
                assert!(t.contains_key("start"), "{name}: inputs need a start value");
            }
            "output" => {
                assert_eq!(
                    sv.get("initial").map(String::as_str),
                    Some("calculated"),
                    "{name}"
                );
                assert!(
                    !t.contains_key("start"),
                    "{name}: calculated outputs have no start"
                );
                outputs.push(k + 1);
            }
            other => panic!("{name}: unexpected causality {other}"),
        }
        if ty != "Real" {
            assert_ne!(
                variability, "continuous",
                "{name}: only Reals can be continuous"
            );
        }
        if let Some(u) = t.get("unit") {
            assert!(units.contains(u), "{name}: unit {u} is not declared");
        }
        if let (Some(min), Some(max)) = (t.get("min"), t.get("max")) {
            assert!(min.parse::<f64>().unwrap() <= max.parse::<f64>().unwrap());
        }
    }
    // ModelStructure: every output listed in Outputs and InitialUnknowns, in index order
    let mut section = "";
    let mut listed: HashMap<&str, Vec<usize>> = HashMap::new();
    for (name, attrs) in &els {
        match name.as_str() {
            "Outputs" => section = "Outputs",
            "InitialUnknowns" => section = "InitialUnknowns",
            "Derivatives" => section = "Derivatives",
            "Unknown" => listed
                .entry(section)
                .or_default()
                .push(attrs["index"].parse().unwrap()),
            _ => {}
        }
    }
    assert_eq!(listed["Outputs"], outputs);
    assert_eq!(listed["InitialUnknowns"], outputs);
    assert!(!listed.contains_key("Derivatives"));
}

#[test]
fn model_descriptions_follow_the_fmi_rules() {
    for def in definitions() {
        check(&def, &checked_in(&def.config.name));
        let n_ex = def.model.n_exciters();
        assert_eq!(
            def.variables.variables.len(),
            Param::ALL.len() + 2 * 3 * def.variables.n_points + 2 * n_ex + 2 + 12 * def.model.frames.len(),
            "parameters, targets, markers, excitations, activations, tracking_error, qp_status, frame ports"
        );
        for frame in &def.model.frames {
            for q in ["position", "rotation", "force", "moment"] {
                for c in ["x", "y", "z"] {
                    let name = format!("{}.{q}.{c}", frame.name);
                    assert!(def.variables.by_name(&name).is_some(), "{name}");
                }
            }
        }
    }
}

#[test]
fn tentacle_variants_have_16_and_276_exciters() {
    let defs = definitions();
    let by_name: HashMap<_, _> = defs.iter().map(|d| (d.config.name.as_str(), d)).collect();
    assert_eq!(by_name["tentacle"].model.n_exciters(), 16);
    assert_eq!(by_name["tentacle_fibres"].model.n_exciters(), 276);
    assert!(by_name["tentacle"]
        .variables
        .by_name("activation.long_sa")
        .is_some());
    assert!(by_name["tentacle_fibres"]
        .variables
        .by_name("activation.long_rp[1]")
        .is_some());
    assert_ne!(by_name["tentacle"].guid, by_name["tentacle_fibres"].guid);
    assert_eq!(by_name["tentacle"].variables.n_points, 16);
}

/// The hinge FMUs (`hinges` of the catalogue, `jaw.fmu`): the checked-in
/// `modelDescription/<name>/modelDescription.xml` is what the hinge's
/// variable table generates.
#[test]
fn checked_in_hinge_model_descriptions_are_up_to_date() {
    let text = std::fs::read_to_string(root().join("fmu-build/fmus.json")).unwrap();
    let cat = Catalogue::from_json(&text).unwrap();
    assert!(
        cat.hinges.iter().any(|h| h.name == "jaw"),
        "the jaw FMU is in the catalogue"
    );
    for e in &cat.hinges {
        let model = std::fs::read_to_string(root().join(&e.model_source)).unwrap();
        let def = hydrostat_fmu::fmi::HingeDefinition::from_json(e.config(), &model).unwrap();
        let expected = def.model_description();
        let actual = std::fs::read_to_string(checked_in(&e.name)).unwrap_or_default();
        assert!(
            actual == expected,
            "{} is stale: regenerate it with `cargo run -p fmu-build -- write-model-descriptions`",
            checked_in(&e.name).display()
        );
        let els = elements(&expected);
        assert_eq!(els[0].1["guid"], def.guid);
    }
}
