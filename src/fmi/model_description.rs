//! `modelDescription.xml`, generated from the variable table with an XML
//! writer (quick-xml: attribute values are escaped by the writer).
//!
//! Capability flags: variable communication step sizes, get/set and
//! serialise FMU state, input interpolation (order-1 input derivatives);
//! `canNotUseMemoryManagementFunctions = true` (the FMU allocates through
//! Rust, not the master's callbacks; the attribute's default, false, would
//! promise the opposite); no output derivatives, no directional
//! derivatives, no asynchronous steps; not tied to a tool and instantiable
//! many times per process.
//!
//! `<ModelStructure>`: every output is listed in `<Outputs>` with
//! `dependencies=""` (the outputs are results of the last step: no direct
//! feedthrough from inputs to outputs) and in `<InitialUnknowns>`; there
//! only `tracking_error` depends on the target inputs (before the first
//! step it compares the markers with the current inputs).

#![forbid(unsafe_code)]

use super::definition::FmuDefinition;
use super::logger::Category;
use super::variables::{Binding, Causality, Variable, UNITS};
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, BytesText, Event};
use quick_xml::Writer;

/// The `<DefaultExperiment>`: start, stop, step size (s).
pub const DEFAULT_EXPERIMENT: (f64, f64, f64) = (0.0, 1.0, 0.01);

struct Xml {
    w: Writer<Vec<u8>>,
}

impl Xml {
    fn ev(&mut self, e: Event<'_>) {
        self.w
            .write_event(e)
            .expect("writing to a Vec does not fail");
    }

    fn start(&mut self, name: &str, attrs: &[(&str, String)]) {
        let mut s = BytesStart::new(name);
        for (k, v) in attrs {
            s.push_attribute((*k, v.as_str()));
        }
        self.ev(Event::Start(s));
    }

    fn empty(&mut self, name: &str, attrs: &[(&str, String)]) {
        let mut s = BytesStart::new(name);
        for (k, v) in attrs {
            s.push_attribute((*k, v.as_str()));
        }
        self.ev(Event::Empty(s));
    }

    fn end(&mut self, name: &str) {
        self.ev(Event::End(BytesEnd::new(name)));
    }

    fn comment(&mut self, text: &str) {
        self.ev(Event::Comment(BytesText::new(text)));
    }
}

fn a(k: &'static str, v: impl ToString) -> (&'static str, String) {
    (k, v.to_string())
}

/// The `modelDescription.xml` text of an FMU.
pub fn model_description(def: &FmuDefinition) -> String {
    let model = &def.model;
    let table = &def.variables;
    let mut x = Xml {
        w: Writer::new_with_indent(Vec::new(), b' ', 2),
    };
    x.ev(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)));
    let exciters = match def.config.exciters {
        super::config::Exciters::File => {
            format!("{} exciters of the model file", model.n_exciters())
        }
        super::config::Exciters::PerFibre => {
            format!("{} exciters, one per fibre", model.n_exciters())
        }
    };
    let description = format!(
        "{} Inverse-dynamics muscle controller FMU: inputs are the target positions of the {} points of target set {:?}, outputs the activations of the {exciters}.",
        model.description.trim(),
        table.n_points,
        def.config.target_set
    );
    x.start(
        "fmiModelDescription",
        &[
            a("fmiVersion", "2.0"),
            a("modelName", &def.config.name),
            a("guid", &def.guid),
            a("description", description.trim()),
            a(
                "generationTool",
                concat!("hydrostat-fmu ", env!("CARGO_PKG_VERSION")),
            ),
            a("version", env!("CARGO_PKG_VERSION")),
            a("variableNamingConvention", "structured"),
            a("numberOfEventIndicators", 0),
        ],
    );
    x.empty(
        "CoSimulation",
        &[
            a("modelIdentifier", &def.config.name),
            a("needsExecutionTool", false),
            a("canHandleVariableCommunicationStepSize", true),
            a("canInterpolateInputs", true),
            a("maxOutputDerivativeOrder", 0),
            a("canBeInstantiatedOnlyOncePerProcess", false),
            a("canNotUseMemoryManagementFunctions", true),
            a("canGetAndSetFMUstate", true),
            a("canSerializeFMUstate", true),
            a("providesDirectionalDerivative", false),
        ],
    );
    x.start("UnitDefinitions", &[]);
    for (name, [kg, m, s]) in UNITS {
        x.start("Unit", &[a("name", name)]);
        let mut attrs = Vec::new();
        for (k, e) in [("kg", kg), ("m", m), ("s", s)] {
            if e != 0 {
                attrs.push(a(k, e));
            }
        }
        x.empty("BaseUnit", &attrs);
        x.end("Unit");
    }
    x.end("UnitDefinitions");
    x.start("LogCategories", &[]);
    for c in Category::ALL {
        x.empty(
            "Category",
            &[a("name", c.name()), a("description", c.description())],
        );
    }
    x.empty(
        "Category",
        &[
            a("name", Category::ALL_NAME),
            a("description", Category::ALL_DESCRIPTION),
        ],
    );
    x.end("LogCategories");
    let (start, stop, step) = DEFAULT_EXPERIMENT;
    x.empty(
        "DefaultExperiment",
        &[
            a("startTime", start),
            a("stopTime", stop),
            a("stepSize", step),
        ],
    );
    x.start("ModelVariables", &[]);
    for (k, v) in table.variables.iter().enumerate() {
        x.comment(&format!(" {} ", k + 1));
        scalar_variable(&mut x, v);
    }
    x.end("ModelVariables");
    x.start("ModelStructure", &[]);
    let outputs: Vec<(usize, &Variable)> = table
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(k, v)| (k + 1, v))
        .collect();
    x.start("Outputs", &[]);
    for (index, _) in &outputs {
        x.empty("Unknown", &[a("index", index), a("dependencies", "")]);
    }
    x.end("Outputs");
    let targets: Vec<String> = table
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v.binding, Binding::Target { .. }))
        .map(|(k, _)| (k + 1).to_string())
        .collect();
    x.start("InitialUnknowns", &[]);
    for (index, v) in &outputs {
        let deps = if v.binding == Binding::TrackingError {
            targets.join(" ")
        } else {
            String::new()
        };
        x.empty("Unknown", &[a("index", index), a("dependencies", deps)]);
    }
    x.end("InitialUnknowns");
    x.end("ModelStructure");
    x.end("fmiModelDescription");
    let mut text = String::from_utf8(x.w.into_inner()).expect("the writer writes UTF-8");
    text.push('\n');
    text
}

fn scalar_variable(x: &mut Xml, v: &Variable) {
    let mut attrs = vec![
        a("name", &v.name),
        a("valueReference", v.value_reference),
        a("description", &v.description),
    ];
    attrs.push(a("causality", v.causality.name()));
    attrs.push(a("variability", v.variability.name()));
    if let Some(i) = v.initial {
        attrs.push(a("initial", i.name()));
    }
    x.start("ScalarVariable", &attrs);
    let mut t = Vec::new();
    if let Some(s) = v.start {
        t.push(a("start", s.xml()));
    }
    if let Some(u) = v.unit {
        t.push(a("unit", u));
    }
    if let Some(m) = v.min {
        t.push(a("min", m.xml()));
    }
    if let Some(m) = v.max {
        t.push(a("max", m.xml()));
    }
    x.empty(v.ty.name(), &t);
    x.end("ScalarVariable");
}
