//! `documentation/index.html` of an FMU, generated from its definition and
//! variable table.

use hydrostat_fmu::fmi::logger::Category;
use hydrostat_fmu::fmi::variables::{Binding, Causality};
use hydrostat_fmu::fmi::FmuDefinition;
use std::fmt::Write;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The page up to its title heading (`name` already escaped).
fn page_start(name: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{name}</title>\n\
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}}\
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}}\
code{{background:#f4f4f4}}</style>\n</head>\n<body>\n<h1>{name}</h1>\n",
    )
}

pub fn index_html(def: &FmuDefinition) -> String {
    let m = &def.model;
    let t = &def.variables;
    let name = esc(&def.config.name);
    let mut h = page_start(&name);
    let _ = writeln!(h, "<p>{}</p>", esc(&m.description));
    let _ = writeln!(
        h,
        "<p>FMI 2.0 co-simulation FMU of the model <b>{}</b>: {} nodes, {} elements, {} fibres, {} exciters ({}), \
target set <code>{}</code> with {} points. GUID <code>{}</code>.</p>",
        esc(&m.name),
        m.rest.len(),
        m.elements.len(),
        m.fibres.len(),
        m.n_exciters(),
        def.config.exciters.name(),
        esc(&def.config.target_set),
        t.n_points,
        esc(&def.guid)
    );
    h.push_str(
        "<h2>How to drive it</h2>\n<ul>\n\
<li><b>Inverse mode</b> (<code>mode = 0</code>, the default): set <code>target[i].x|y|z</code> (m) at every communication point \
to where the target points should be; the controller computes the muscle activations (<code>activation.*</code>, 0…1) \
that make the points (<code>marker[i].*</code>) follow. <code>tracking_error</code> is the RMS distance (m). In a step of <code>h</code> an activation rises at most as first-order activation dynamics allow (<code>activation_time</code>, default 15 ms: 0.49 of the way to full in 10 ms) and, with <code>deactivation_time</code> &gt; 0 (default 0), falls at most as they allow. \
A target is followed as well as the muscles allow; the step in which an exciter reaches full activation \
(0.99 of its range or more: the targets ask more of it than it gives, lastingly if they are out of reach) returns fmi2Warning \
with a message naming the exciters at full activation and the tracking error.</li>\n\
<li><b>Input derivatives</b>: the FMU declares <code>canInterpolateInputs</code>. When the master sets first derivatives of the \
target inputs (<code>fmi2SetRealInputDerivatives</code>, order 1, m/s; fmpy: <code>set_input_derivatives=True</code>, which in fmpy 0.3.32 fails with more than 9 \
continuous inputs, <code>ValueError: Can only assign sequence of same size</code>: the project's <code>python/fmpy_compat.py</code> has a work-around), the controller \
uses them as the target velocity and extrapolates the target linearly within the step. A derivative stays in force until the input is set again \
(a target whose value is never set again keeps moving at that rate over the following steps). An input set without a derivative is held \
over the step. First derivatives of the excitations are accepted and not needed (they are held over the step); \
higher orders are ignored (fmi2Warning).</li>\n\
<li><b>Forward mode</b> (<code>mode = 1</code>): the activations are the <code>excitation.*</code> inputs, clamped to [0, 1]; \
replaying recorded activations reproduces the motion.</li>\n\
<li><b>Bones</b>: every attachment frame <code>F</code> of the model has inputs <code>F.position.x|y|z</code> (m, the frame origin) \
and <code>F.rotation.x|y|z</code> (rad, rotation vector about it, world axes; start values = the rest pose): the attached nodes follow \
the frame exactly, moving within a step with the pose's input derivatives or, without them, with the difference of the last two poses set. \
Outputs <code>F.force.x|y|z</code> (N) and <code>F.moment.x|y|z</code> (N·m): <b>the force the tissue exerts on the bone</b> and its \
moment about the frame's origin at the end of the last communication step (the position input extrapolated to then), world axes, averaged over that step (at rest under gravity the forces of \
all frames add up to the tissue's weight). <code>target_frame = f</code> &gt; 0 makes the targets coordinates in the f-th frame's \
rest coordinates (they ride on the bone); markers stay world coordinates.</li>\n\
<li>A communication step may span several internal steps of at most <code>h</code> and may vary from call to call. \
An internal step that would compress the tissue at a quadrature point below 0.7 of its volume in one step (models with a Mooney-Rivlin material) \
is taken again as two of half the length, down to <code>h</code>/16 (where halving does not help, as for a jump of a frame's pose, \
it is taken as it is).</li>\n\
<li><b>Speed</b>: <code>matrix_reuse = N</code> &gt; 1 lets one assembled and factorised step matrix serve N internal steps, each with \
its own forces and volume-constraint gradients (a lagged-Jacobian step; replaced early when an activation moves by more than 0.1). Measured on the tongue /r/ with N = 4: \
about half the step time (faster than real time at h = 10 ms on one core) and the same tracking; the default 1 assembles a fresh matrix \
every step. <code>threads = T</code> &gt; 1 runs the element loop of assembly on up to T threads (one per 128 elements at \
least: up to five on the tongue's 740, none extra on the tentacle's 63); the default 1 keeps an instance on the master's thread.</li>\n\
<li>A step that diverges (a state that is not finite, or a node that would move farther in one internal step than the body is large) \
returns fmi2Discard; the outputs keep the last good state and \
<code>fmi2GetRealStatus(fmi2LastSuccessfulTime)</code> says when it was. Restore a saved FMU state or reset.</li>\n\
<li>FMU states can be saved, restored and serialised; serialised states carry a format version, the model hash and a checksum, \
and bytes of another model, version or corrupted bytes (also with a recomputed checksum but a non-finite field) are refused. \
Calls with an instance or FMU state pointer already freed (or never made by this FMU) return fmi2Error (a second fmi2FreeInstance does nothing); \
fmi2FreeInstance also frees the states of the instance that were not freed.</li>\n\
<li>Invalid inputs (NaN, infinite; in inverse mode also targets that the target frame's pose takes out of range at \
fmi2DoStep, and targets more than 10<sup>6</sup> body sizes from their points, at the step's start or extrapolated to the start of its last internal step, \
or moving faster than 10<sup>6</sup> body sizes per internal step), a communication point off the FMU's time by more than \
10<sup>-3</sup> of the step (or 10<sup>-9</sup> of the time), a step too short to move the clock, unknown value references \
and calls in the wrong state return fmi2Error with a log message and change nothing. A step needing more than 10<sup>6</sup> \
internal steps is discarded (fmi2Discard) without computing anything. Messages of every status other than fmi2OK are logged even with <code>loggingOn = false</code>.</li>\n</ul>\n",
    );
    h.push_str("<h2>Log categories</h2>\n<table>\n<tr><th>category</th><th>what</th></tr>\n");
    for c in Category::ALL {
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td></tr>",
            c.name(),
            esc(c.description())
        );
    }
    let _ = writeln!(
        h,
        "<tr><td><code>{}</code></td><td>{}</td></tr>\n</table>",
        Category::ALL_NAME,
        esc(Category::ALL_DESCRIPTION)
    );
    h.push_str(
        "<h2>Exciters</h2>\n<table>\n<tr><th>exciter</th><th>fibres</th><th>weight</th></tr>\n",
    );
    for e in &m.exciters {
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td></tr>",
            esc(&e.name),
            e.fibres.len(),
            e.weight
        );
    }
    h.push_str("</table>\n<h2>Variables</h2>\n<table>\n<tr><th>name</th><th>value reference</th><th>type</th><th>causality</th><th>variability</th><th>start</th><th>unit</th><th>description</th></tr>\n");
    for v in &t.variables {
        // long lists: the first two points, then a summary line
        let point = match v.binding {
            Binding::Target { point, .. } | Binding::Marker { point, .. } => Some(point),
            _ => None,
        };
        if let Some(p) = point {
            if p >= 2 {
                if p == 2 && v.name.ends_with(".x") {
                    let _ = writeln!(
                        h,
                        "<tr><td colspan=\"8\">… and so on up to point {} ({})</td></tr>",
                        t.n_points,
                        if v.causality == Causality::Input {
                            "target"
                        } else {
                            "marker"
                        }
                    );
                }
                continue;
            }
        }
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&v.name),
            v.value_reference,
            v.ty.name(),
            v.causality.name(),
            v.variability.name(),
            v.start.map(|s| s.xml()).unwrap_or_default(),
            v.unit.unwrap_or(""),
            esc(&v.description)
        );
    }
    h.push_str("</table>\n</body>\n</html>\n");
    h
}

/// `documentation/index.html` of a hinge FMU (`jaw.fmu`).
pub fn hinge_index_html(def: &hydrostat_fmu::fmi::HingeDefinition) -> String {
    let h = &def.hinge;
    let name = esc(&def.config.name);
    let mut s = page_start(&name);
    let _ = write!(
        s,
        "<p>FMI 2.0 co-simulation FMU of a rigid body (<b>{}</b>, {} kg) on a hinge: axis ({}, {}, {}) through ({}, {}, {}) m, \
hinge inertia J = {:.6e} kg m². GUID <code>{}</code>.</p>\n\
<pre>J q'' = tau_drive(t, q, q') + tau_w(q) + axis . (M + (p - o) x F)\n\
tau_w(q)    = axis . ((R(q) (c - o)) x m g)\n\
tau_drive   = kp (q_ref - q) + kd (q_ref' - q') + J q_ref'' - tau_w(q_ref)      (drive_on = true)\n\
q_ref(t)    = A s^2 (3 - 2 s),  s = clamp((t - start)/duration, 0, 1)</pre>\n\
<p>q &gt; 0 opens the jaw. Inputs <code>{name}.force</code> / <code>{name}.moment</code>: the force the tissue exerts on the bone \
and its moment about <code>{name}.position</code> (the hinge point, so p = o), as the tongue FMU's <code>jaw</code> frame outputs them; \
they are held over each communication step. Outputs: the pose (<code>{name}.position</code> constant, <code>{name}.rotation</code> = q·axis, \
<code>{name}.rotation_rate</code> = q'·axis) at the end of the step. Integration: RK4 with equal internal steps no longer than <code>h</code> \
(≤ 1 ms); a step needing more than 10<sup>6</sup> of them is discarded (fmi2Discard) without computing anything. FMU states can be saved, restored and serialised (magic <code>HSTATHNG</code>, version, model hash, checksum).</p>\n",
        esc(&h.name),
        h.mass,
        h.axis.x,
        h.axis.y,
        h.axis.z,
        h.point.x,
        h.point.y,
        h.point.z,
        h.inertia_about_axis(),
        esc(&def.guid)
    );
    s.push_str("<h2>Variables</h2>\n<table>\n<tr><th>name</th><th>value reference</th><th>causality</th><th>unit</th><th>start</th><th>description</th></tr>\n");
    for v in &def.variables.variables {
        let _ = writeln!(
            s,
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&v.name),
            v.value_reference,
            v.causality.name(),
            v.unit.unwrap_or(""),
            v.start.map(|x| x.xml()).unwrap_or_default(),
            esc(&v.description)
        );
    }
    s.push_str("</table>\n</body>\n</html>\n");
    s
}
