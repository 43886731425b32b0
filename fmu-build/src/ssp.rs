//! The SSP systems of the catalogue (`systems` in `fmu-build/fmus.json`):
//! `dist/<name>.ssp`, a zip with `SystemStructure.ssd` and the two FMUs
//! under `resources/`.
//!
//! The system couples a hinge FMU (`jaw.fmu`) with a tissue FMU
//! (`tongue.fmu`) through the tissue's attachment frame `<frame>`:
//!
//! | from | to |
//! |---|---|
//! | hinge `<frame>.rotation.x|y|z` | tissue `<frame>.rotation.x|y|z` |
//! | tissue `<frame>.force.x|y|z` | hinge `<frame>.force.x|y|z` |
//! | tissue `<frame>.moment.x|y|z` | hinge `<frame>.moment.x|y|z` |
//!
//! `<frame>.position` is **not** connected: it is constant (the hinge
//! point), and the build checks that it equals the tissue frame's origin,
//! which is the start value of the tissue's position input. A connection
//! would be exact for a master that starts connectors from the outputs'
//! initial values, but fmpy 0.3.32's `simulate_ssp` starts every connector
//! at 0.0 and sets the inputs before the first exchange: the tissue would
//! see its jaw frame at the world origin (13 cm away) in the first step.
//!
//! The system's parameter binding (inline `ssv:ParameterSet`, hierarchical
//! names) sets the tissue's `mode` (1 = forward: with the excitations at
//! their start value 0, a passive tissue). fmpy's `simulate_ssp` does not
//! apply bindings by itself: pass `ssd.system.parameterBindings[0]
//! .parameterValues[0]` as its `parameter_set` (tests/python/test_ssp.py).
//! The `DefaultExperiment` gives the stop time; the communication step
//! (the `step_size` of the catalogue) is in the system's description and
//! is the `step_size` argument of `simulate_ssp`.

use hydrostat_fmu::fmi::{FmuDefinition, HingeDefinition, SystemEntry};
use std::fmt::Write;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Checks that the tissue has the frame and that its origin is the hinge
/// point (the unconnected position inputs keep their start values).
pub fn check(
    sys: &SystemEntry,
    hinge: &HingeDefinition,
    tissue: &FmuDefinition,
) -> Result<(), String> {
    let frame = tissue
        .model
        .frames
        .iter()
        .find(|f| f.name == sys.frame)
        .ok_or_else(|| {
            format!(
                "system {:?}: the tissue {:?} has no frame {:?}",
                sys.name, sys.tissue, sys.frame
            )
        })?;
    let d = (frame.origin - hinge.hinge.point).norm();
    if d > 1e-12 {
        return Err(format!(
            "system {:?}: the origin of frame {:?} of {:?} is {:e} m from the hinge point of {:?}",
            sys.name, sys.frame, sys.tissue, d, sys.hinge
        ));
    }
    if hinge.config.name != sys.frame {
        return Err(format!(
            "system {:?}: the hinge FMU's ports are named {:?}.*, not {:?}.*",
            sys.name, hinge.config.name, sys.frame
        ));
    }
    for q in ["rotation", "force", "moment"] {
        for c in ["x", "y", "z"] {
            let name = format!("{}.{q}.{c}", sys.frame);
            if tissue.variables.by_name(&name).is_none() || hinge.variables.by_name(&name).is_none()
            {
                return Err(format!(
                    "system {:?}: {name} is missing in one of the FMUs",
                    sys.name
                ));
            }
        }
    }
    Ok(())
}

/// `SystemStructure.ssd` of a system.
pub fn ssd(sys: &SystemEntry) -> String {
    let (h, t, f) = (&sys.hinge, &sys.tissue, &sys.frame);
    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        s,
        r#"<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{}" generationTool="{}">"#,
        esc(&sys.name),
        concat!("hydrostat-fmu fmu-build ", env!("CARGO_PKG_VERSION"))
    );
    let description = format!(
        "{h}.fmu (rigid body on a hinge) coupled with {t}.fmu (mode = {}) through the frame {f}: {h}.{f}.rotation drives {t}'s frame, {t}'s {f}.force and {f}.moment load {h}. {f}.position is constant (the hinge point = the frame origin, checked at build) and not connected. Communication step {} s (fixed-step Jacobi: fmpy.ssp.simulation.simulate_ssp(..., step_size={}, parameter_set=read_ssd(path).system.parameterBindings[0].parameterValues[0]); without parameter_set fmpy applies no binding and {t} runs in its default mode).",
        sys.tissue_mode, sys.step_size, sys.step_size
    );
    let _ = writeln!(
        s,
        r#"  <ssd:System name="{}" description="{}">"#,
        esc(&sys.name),
        esc(&description)
    );
    let _ = writeln!(
        s,
        "    <ssd:ParameterBindings>\n      <ssd:ParameterBinding>\n        <ssd:ParameterValues>"
    );
    let _ = writeln!(
        s,
        r#"          <ssv:ParameterSet version="1.0" name="{}_parameters">"#,
        esc(&sys.name)
    );
    let _ = writeln!(s, "            <ssv:Parameters>");
    let _ = writeln!(
        s,
        r#"              <ssv:Parameter name="{}.mode"><ssv:Integer value="{}"/></ssv:Parameter>"#,
        esc(t),
        sys.tissue_mode
    );
    let _ = writeln!(
        s,
        "            </ssv:Parameters>\n          </ssv:ParameterSet>"
    );
    let _ = writeln!(s, "        </ssd:ParameterValues>\n      </ssd:ParameterBinding>\n    </ssd:ParameterBindings>");
    let _ = writeln!(s, "    <ssd:Elements>");
    let connector = |s: &mut String, name: String, kind: &str| {
        let _ = writeln!(
            s,
            r#"          <ssd:Connector name="{}" kind="{kind}"><ssc:Real/></ssd:Connector>"#,
            esc(&name)
        );
    };
    // (component, its inputs, its outputs)
    let components: [(&String, &[&str], &[&str]); 2] = [
        (h, &["force", "moment"], &["rotation"]),
        (t, &["rotation"], &["force", "moment"]),
    ];
    for (comp, ins, outs) in components {
        let _ = writeln!(
            s,
            r#"      <ssd:Component name="{}" source="resources/{}.fmu" type="application/x-fmu-sharedlibrary">"#,
            esc(comp),
            esc(comp)
        );
        let _ = writeln!(s, "        <ssd:Connectors>");
        for q in ins {
            for c in ["x", "y", "z"] {
                connector(&mut s, format!("{f}.{q}.{c}"), "input");
            }
        }
        for q in outs {
            for c in ["x", "y", "z"] {
                connector(&mut s, format!("{f}.{q}.{c}"), "output");
            }
        }
        let _ = writeln!(s, "        </ssd:Connectors>\n      </ssd:Component>");
    }
    let _ = writeln!(s, "    </ssd:Elements>\n    <ssd:Connections>");
    let conn = |s: &mut String, from: &str, to: &str, name: String| {
        let _ = writeln!(
            s,
            r#"      <ssd:Connection startElement="{}" startConnector="{}" endElement="{}" endConnector="{}"/>"#,
            esc(from),
            esc(&name),
            esc(to),
            esc(&name)
        );
    };
    for c in ["x", "y", "z"] {
        conn(&mut s, h, t, format!("{f}.rotation.{c}"));
    }
    for q in ["force", "moment"] {
        for c in ["x", "y", "z"] {
            conn(&mut s, t, h, format!("{f}.{q}.{c}"));
        }
    }
    let _ = writeln!(s, "    </ssd:Connections>\n  </ssd:System>");
    let _ = writeln!(
        s,
        r#"  <ssd:DefaultExperiment startTime="0.0" stopTime="{:?}"/>"#,
        sys.stop_time
    );
    let _ = writeln!(s, "</ssd:SystemStructureDescription>");
    s
}
