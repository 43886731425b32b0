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
//! `<ModelStructure>`: every output is listed in `<Outputs>` and in
//! `<InitialUnknowns>`. The tissue's outputs are results of the last step
//! (`dependencies=""` in `<Outputs>`: no direct feedthrough), except
//! `tracking_error`, which depends on the target inputs: before the first
//! step it compares the markers with the current inputs, also after
//! initialisation (after a step it is the step's, so the dependency is
//! then conservative); initially it depends on them and, in a model with
//! frames, on `target_frame`.
//!
//! The writer itself ([`write_model_description`]) takes an identity, the
//! units, the variables and their initial dependencies: the tissue FMUs pass their
//! [`super::variables::VariableTable`], the hinge FMU
//! ([`super::hinge`]) its own table of the same [`Variable`] type.

#![forbid(unsafe_code)]

use super::definition::FmuDefinition;
use super::logger::Category;
use super::settings::Param;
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

/// What `<fmiModelDescription>` and `<CoSimulation>` say about an FMU.
pub struct Identity<'a> {
    /// `modelName` and `modelIdentifier`
    pub name: &'a str,
    pub guid: &'a str,
    pub description: &'a str,
    /// `canInterpolateInputs` (the FMU uses order-1 input derivatives)
    pub can_interpolate_inputs: bool,
}

/// The `modelDescription.xml` text of a tissue FMU.
pub fn model_description(def: &FmuDefinition) -> String {
    let model = &def.model;
    let table = &def.variables;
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
    let index_of = |keep: &dyn Fn(&Binding) -> bool| -> Vec<usize> {
        let vars = table.variables.iter().enumerate();
        vars.filter(|(_, v)| keep(&v.binding))
            .map(|(k, _)| k + 1)
            .collect()
    };
    let targets = index_of(&|b| matches!(b, Binding::Target { .. }));
    // which frame the targets are in (only with frames: without, it is 0)
    let mut initial_targets = targets.clone();
    if !model.frames.is_empty() {
        initial_targets.extend(index_of(&|b| *b == Binding::Param(Param::TargetFrame)));
        initial_targets.sort_unstable();
    }
    write_model_description(
        &Identity {
            name: &def.config.name,
            guid: &def.guid,
            description: description.trim(),
            can_interpolate_inputs: true,
        },
        &UNITS,
        &table.variables,
        |v| match v.binding {
            Binding::TrackingError => targets.clone(),
            _ => Vec::new(),
        },
        |v| match v.binding {
            Binding::TrackingError => initial_targets.clone(),
            _ => Vec::new(),
        },
    )
}

/// The `modelDescription.xml` text of any FMU of this library;
/// `output_dependencies` gives, for an output, the 1-based indices of the
/// inputs it depends on directly at a communication point (`<Outputs>`),
/// `initial_dependencies` those of the variables its initial value depends
/// on (`<InitialUnknowns>`).
pub fn write_model_description<B>(
    id: &Identity,
    units: &[(&str, [i32; 3])],
    vars: &[Variable<B>],
    output_dependencies: impl Fn(&Variable<B>) -> Vec<usize>,
    initial_dependencies: impl Fn(&Variable<B>) -> Vec<usize>,
) -> String {
    let mut x = Xml {
        w: Writer::new_with_indent(Vec::new(), b' ', 2),
    };
    x.ev(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)));
    x.start(
        "fmiModelDescription",
        &[
            a("fmiVersion", "2.0"),
            a("modelName", id.name),
            a("guid", id.guid),
            a("description", id.description),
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
            a("modelIdentifier", id.name),
            a("needsExecutionTool", false),
            a("canHandleVariableCommunicationStepSize", true),
            a("canInterpolateInputs", id.can_interpolate_inputs),
            a("maxOutputDerivativeOrder", 0),
            a("canBeInstantiatedOnlyOncePerProcess", false),
            a("canNotUseMemoryManagementFunctions", true),
            a("canGetAndSetFMUstate", true),
            a("canSerializeFMUstate", true),
            a("providesDirectionalDerivative", false),
        ],
    );
    x.start("UnitDefinitions", &[]);
    for (name, [kg, m, s]) in units {
        x.start("Unit", &[a("name", name)]);
        let mut attrs = Vec::new();
        for (k, e) in [("kg", kg), ("m", m), ("s", s)] {
            if *e != 0 {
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
    for (k, v) in vars.iter().enumerate() {
        x.comment(&format!(" {} ", k + 1));
        scalar_variable(&mut x, v);
    }
    x.end("ModelVariables");
    x.start("ModelStructure", &[]);
    let outputs: Vec<(usize, &Variable<B>)> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(k, v)| (k + 1, v))
        .collect();
    let list = |deps: Vec<usize>| {
        deps.iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    };
    x.start("Outputs", &[]);
    for (index, v) in &outputs {
        let deps = list(output_dependencies(v));
        x.empty("Unknown", &[a("index", index), a("dependencies", deps)]);
    }
    x.end("Outputs");
    x.start("InitialUnknowns", &[]);
    for (index, v) in &outputs {
        let deps = list(initial_dependencies(v));
        x.empty("Unknown", &[a("index", index), a("dependencies", deps)]);
    }
    x.end("InitialUnknowns");
    x.end("ModelStructure");
    x.end("fmiModelDescription");
    let mut text = String::from_utf8(x.w.into_inner()).expect("the writer writes UTF-8");
    text.push('\n');
    text
}

fn scalar_variable<B>(x: &mut Xml, v: &Variable<B>) {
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
