//! The coupling ports: one pose input and one wrench output per attachment
//! frame of the model (the tongue's `jaw`, `hyoid`, `styloid`; the
//! tentacle's `base`), so that a skeletal or jaw model simulated elsewhere
//! moves the bones and receives the tissue's reaction.
//!
//! | value reference | variable | causality | unit |
//! |---|---|---|---|
//! | 5 000 000 + 16 f + c | `<frame>.position.x|y|z` | input | m |
//! | 5 000 000 + 16 f + 3 + c | `<frame>.rotation.x|y|z` | input | rad |
//! | 5 000 000 + 16 f + 6 + c | `<frame>.force.x|y|z` | output | N |
//! | 5 000 000 + 16 f + 9 + c | `<frame>.moment.x|y|z` | output | N.m |
//!
//! (f the 0-based frame index in the model file, c = 0, 1, 2 for x, y, z.)
//!
//! **Pose** ([`crate::frame`]): the position of the frame's origin `o`
//! (documented per model: the tongue's jaw frame has the temporomandibular
//! hinge as its origin) and a rotation vector θ (rad) about it, world axes;
//! an attached node with rest position X is at `p + exp([θ]×) (X − o)`.
//! Start values: the rest pose (`p = o`, θ = 0). The attached nodes follow
//! the pose exactly; within a communication step the pose moves linearly
//! with its rate: the input derivative (order 1) when the master sets one,
//! otherwise the difference of the last two poses set over the time
//! between them (zero until a second pose arrives); a pose not set again
//! keeps moving with its last rate.
//!
//! The pose set at a communication point is where the frame is then: the
//! first internal step moves the attached nodes from where the last step
//! left them (the previous pose extrapolated) to the new pose's path. Start
//! in the rest pose: a different pose set before the first step is reached
//! in the first internal step, as a jump of the attached nodes.
//!
//! **Wrench** (sign convention): the force the tissue exerts **on the
//! bone** and its moment about the frame's origin at the end of the last
//! communication step (the position input extrapolated with its rate to
//! then; for a jaw whose origin is the fixed hinge, the hinge), world axes,
//! averaged over that step (the impulse over the step divided by its
//! length). At rest under gravity the forces of all frames add up to the
//! tissue's weight.

#![forbid(unsafe_code)]

use super::variables::{Binding, Variable};
use crate::model::Model;

pub const VR_FRAME_BASE: u32 = 5_000_000;
/// value references per frame
pub const VR_FRAME_STRIDE: u32 = 16;

const AXES: [&str; 3] = ["x", "y", "z"];

/// What a port variable is: `k` = 0..6 the pose (position, rotation), 6..12
/// the wrench (force, moment).
fn binding(frame: usize, k: usize) -> Binding {
    if k < 6 {
        Binding::FramePose { frame, k }
    } else {
        Binding::FrameWrench { frame, k: k - 6 }
    }
}

/// The port variables of every frame of the model.
pub fn port_variables(model: &Model) -> Vec<Variable> {
    let mut v = Vec::new();
    for (f, frame) in model.frames.iter().enumerate() {
        let o = frame.origin;
        let name = &frame.name;
        for k in 0..12 {
            let (quantity, unit, what) = match k / 3 {
                0 => ("position", "m", format!("Position {} of the origin of frame {name:?} (at rest ({}, {}, {}) m; its {} attached nodes follow the frame rigidly)", AXES[k % 3], o.x, o.y, o.z, frame.nodes.len())),
                1 => ("rotation", "rad", format!("Rotation vector {} of frame {name:?} about its origin, world axes (rest 0)", AXES[k % 3])),
                2 => ("force", "N", format!("Force {} that the tissue exerts on frame {name:?}, mean over the last communication step", AXES[k % 3])),
                _ => ("moment", "N.m", format!("Moment {} of the tissue's action on frame {name:?} about the frame's origin at the end of the last communication step (world axes), mean over that step", AXES[k % 3])),
            };
            let start = (k < 6).then(|| if k < 3 { o[k] } else { 0.0 });
            v.push(Variable::continuous_real(
                format!("{name}.{quantity}.{}", AXES[k % 3]),
                VR_FRAME_BASE + VR_FRAME_STRIDE * f as u32 + k as u32,
                unit,
                start,
                what,
                binding(f, k),
            ));
        }
    }
    v
}
