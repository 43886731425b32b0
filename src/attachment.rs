//! Moving attachments: the coupling of the free unknowns with the
//! prescribed velocities of attached nodes, and the reaction the tissue
//! exerts on each frame.
//!
//! The attached nodes (index set `a`) follow their frames, so their
//! velocities `u_a = (x_a(t + h) − q_a)/h` over a step are known (m/s) and
//! the step's system (see [`crate::assembly`]) is solved for the free ones
//! `f` only, with the known part moved to the right-hand side:
//!
//! ```text
//!   A_ff u_f + G_fᵀ μ = b₀_f + hΛ_f a − A_fa u_a          (kg·m/s)
//!   G_f  u_f          = c − G_a u_a                         (m³/s, scaled)
//! ```
//!
//! The rows of `a` that the elimination drops say what the frames must
//! supply: the impulse `h R_a` the frame applies to its nodes over the step
//! is the residual of those rows,
//!
//! ```text
//!   h R_a = A_aa u_a + A_af u_f + G_aᵀ μ − b₀_a − hΛ_a a    (N·s)
//! ```
//!
//! with `A_aa` including the lumped mass `(1 + hα) m_a` of the attached
//! nodes (they belong to the tissue and move with the bone). The tissue
//! exerts `−R_a` on the frame; summed over a frame's nodes, with the
//! moment about the frame's origin `p` at the end of the step,
//! `F = −Σ R_a`, `M = −Σ (x_a − p) × R_a` ([`crate::frame::Wrench`]). In a
//! static equilibrium the internal, pressure and fibre forces sum to zero
//! over all nodes, so the wrenches of all frames balance the tissue's
//! weight exactly.
//!
//! Only elements and fibres with an attached node take part: their scaled
//! local blocks are kept from the assembly of the step matrix, for the
//! coupling terms and the reaction (a reused step matrix keeps its
//! stiffness blocks and takes the G rows of each step's own q_k, as the
//! system the step solves does: every row of a step then comes from the
//! same system, and the reactions balance the tissue's momentum to the
//! residual the step's solve ends at: round-off with a fresh matrix, the
//! refinement's with a reused one, see [`crate::integrator`]).

#![forbid(unsafe_code)]

use crate::frame::{Pose, Wrench};
use crate::model::Model;
use nalgebra::{DMatrix, Matrix3, Vector3};

/// The attached-node parts of one step's system.
pub struct Attachment {
    /// per element: its slot in `elements` when it has an attached node
    element_slot: Vec<Option<usize>>,
    /// per fibre: its slot in `fibres` when an end is attached
    fibre_slot: Vec<Option<usize>>,
    /// per boundary element: its index and its scaled `(hβ + h²) K_e`
    elements: Vec<(usize, DMatrix<f64>)>,
    /// per boundary element with volume constraints: the scaled `s_e ∂V/∂x`
    gradients: Vec<Vec<Vector3<f64>>>,
    /// per boundary fibre: its index and `B` (the 6×6 block is `[B −B; −B B]`)
    fibres: Vec<(usize, Matrix3<f64>)>,
    /// per node (attached ones only): `b₀ = m u_k + h (f_e + m g)`
    momentum: Vec<Vector3<f64>>,
    /// per exciter: Λ at unit activation on attached nodes (node, N)
    exciter_forces: Vec<Vec<(usize, Vector3<f64>)>>,
    /// per node: the prescribed velocity of the step (attached nodes), m/s
    pub velocity: Vec<Vector3<f64>>,
    /// per node: the position at the end of the step (attached nodes), m
    pub position: Vec<Vector3<f64>>,
}

impl Attachment {
    pub fn new(model: &Model) -> Attachment {
        let attached = |nodes: &[usize]| nodes.iter().any(|&n| model.dof_base[n].is_none());
        let (element_slot, elements) = slots(
            model.elements.iter().map(|el| attached(&el.nodes)),
            DMatrix::zeros(0, 0),
        );
        let (fibre_slot, fibres) = slots(
            model.fibres.iter().map(|fib| attached(&fib.nodes)),
            Matrix3::zeros(),
        );
        let n = model.rest.len();
        Attachment {
            element_slot,
            fibre_slot,
            gradients: vec![Vec::new(); elements.len()],
            elements,
            fibres,
            momentum: vec![Vector3::zeros(); n],
            exciter_forces: Vec::new(),
            velocity: vec![Vector3::zeros(); n],
            position: vec![Vector3::zeros(); n],
        }
    }

    /// Sets the end positions and prescribed velocities of the attached
    /// nodes for a step of `h` s that ends with the frames at `end`.
    pub fn prescribe(&mut self, model: &Model, q: &[Vector3<f64>], end: &[Pose], h: f64) {
        for (frame, pose) in model.frames.iter().zip(end) {
            let place = pose.placer(frame.origin);
            for &n in &frame.nodes {
                self.position[n] = place(&model.rest[n]);
                self.velocity[n] = (self.position[n] - q[n]) / h;
            }
        }
    }

    pub fn is_boundary_element(&self, e: usize) -> bool {
        self.element_slot[e].is_some()
    }

    /// Keeps a boundary element's scaled stiffness `k` (the block of the
    /// step matrix that couples it with attached dofs).
    pub fn keep_element(&mut self, e: usize, k: &DMatrix<f64>) {
        let slot = self.element_slot[e].expect("a boundary element");
        self.elements[slot].1.clone_from(k);
    }

    /// Keeps a boundary element's scaled gradient `g` (its row of G, at
    /// every step's own q_k, also with a reused step matrix).
    pub fn keep_gradient(&mut self, e: usize, g: &[Vector3<f64>]) {
        let slot = self.element_slot[e].expect("a boundary element");
        self.gradients[slot].clear();
        self.gradients[slot].extend_from_slice(g);
    }

    /// Keeps a boundary fibre's block `B`.
    pub fn keep_fibre(&mut self, f: usize, block: &Matrix3<f64>) {
        let slot = self.fibre_slot[f].expect("a boundary fibre");
        self.fibres[slot].1 = *block;
    }

    /// Adds the coupling terms of the kept blocks with the prescribed
    /// velocities to the right-hand side `rhs`: `−(A_fa u_a)` on the free
    /// dofs and `−G_a u_a` on the constraint rows (which start at `n_u`).
    /// Nothing when every attached node is at rest (a fixed base: measured,
    /// the tentacle's right-hand-side assembly spent 4 % of its time adding
    /// these zeros).
    pub fn couple(&self, model: &Model, n_u: usize, rhs: &mut [f64]) {
        if self.velocity.iter().all(|u| *u == Vector3::zeros()) {
            return;
        }
        for (slot, (e, k)) in self.elements.iter().enumerate() {
            let nodes = &model.elements[*e].nodes;
            for (a, &na) in nodes.iter().enumerate() {
                let Some(base) = model.dof_base[na] else {
                    continue;
                };
                for i in 0..3 {
                    let mut s = 0.0;
                    for (b, &nb) in nodes.iter().enumerate() {
                        if model.dof_base[nb].is_none() {
                            let u = self.velocity[nb];
                            s += (0..3)
                                .map(|j| k[(3 * a + i, 3 * b + j)] * u[j])
                                .sum::<f64>();
                        }
                    }
                    rhs[base + i] -= s;
                }
            }
            let g = &self.gradients[slot];
            if !g.is_empty() {
                for (b, &nb) in nodes.iter().enumerate() {
                    if model.dof_base[nb].is_none() {
                        rhs[n_u + e] -= g[b].dot(&self.velocity[nb]);
                    }
                }
            }
        }
        for (f, block) in &self.fibres {
            let ends = model.fibres[*f].nodes;
            for (i, &ni) in ends.iter().enumerate() {
                let Some(base) = model.dof_base[ni] else {
                    continue;
                };
                // the other end is attached: row i gets −(−B) u_other
                let v = block * self.velocity[ends[1 - i]];
                for c in 0..3 {
                    rhs[base + c] += v[c];
                }
            }
        }
    }

    pub fn is_boundary_fibre(&self, f: usize) -> bool {
        self.fibre_slot[f].is_some()
    }

    /// Keeps `b₀` of an attached node.
    pub fn set_momentum(&mut self, n: usize, b0: Vector3<f64>) {
        self.momentum[n] = b0;
    }

    /// The attached-node parts of the exciter columns (one list per
    /// exciter of (node, force at unit activation)), refilled by the
    /// assembly at every step.
    pub fn exciter_forces_mut(&mut self) -> &mut Vec<Vec<(usize, Vector3<f64>)>> {
        &mut self.exciter_forces
    }

    /// The wrench the tissue exerts on each frame over the step, from the
    /// velocities `u` of every node at the end of the step (m/s), the
    /// scaled multipliers `mu`, the activations `a`, the node positions `q`
    /// and frame poses `end` at the end of the step.
    #[allow(clippy::too_many_arguments)]
    pub fn wrenches(
        &self,
        model: &Model,
        h: f64,
        rayleigh_mass: f64,
        u: &[Vector3<f64>],
        mu: &[f64],
        a: &[f64],
        q: &[Vector3<f64>],
        end: &[Pose],
    ) -> Vec<Wrench> {
        // h R for every node (only attached entries are filled)
        let mut impulse = vec![Vector3::zeros(); q.len()];
        for frame in &model.frames {
            for &n in &frame.nodes {
                impulse[n] = (1.0 + h * rayleigh_mass) * model.mass[n] * u[n] - self.momentum[n];
            }
        }
        for (slot, (e, k)) in self.elements.iter().enumerate() {
            let nodes = &model.elements[*e].nodes;
            for (a, &na) in nodes.iter().enumerate() {
                if model.dof_base[na].is_some() {
                    continue;
                }
                for (b, &nb) in nodes.iter().enumerate() {
                    let m = k.fixed_view::<3, 3>(3 * a, 3 * b);
                    impulse[na] += m * u[nb];
                }
                if let (Some(g), Some(&m)) = (self.gradients[slot].get(a), mu.get(*e)) {
                    impulse[na] += g * m;
                }
            }
        }
        for (f, block) in &self.fibres {
            let [n0, n1] = model.fibres[*f].nodes;
            let stretch = block * (u[n0] - u[n1]);
            if model.dof_base[n0].is_none() {
                impulse[n0] += stretch;
            }
            if model.dof_base[n1].is_none() {
                impulse[n1] -= stretch;
            }
        }
        for (col, &aj) in self.exciter_forces.iter().zip(a) {
            if aj != 0.0 {
                for (n, f) in col {
                    impulse[*n] -= f * (h * aj);
                }
            }
        }
        model
            .frames
            .iter()
            .zip(end)
            .map(|(frame, pose)| {
                let mut w = Wrench::default();
                for &n in &frame.nodes {
                    let r = impulse[n] / h;
                    w.force -= r;
                    w.moment -= (q[n] - pose.position).cross(&r);
                }
                w
            })
            .collect()
    }
}

/// For items flagged as touching an attached node: each item's slot (or
/// `None`) and, per slot, the item's index with an initial `block`.
fn slots<T: Clone>(
    flags: impl Iterator<Item = bool>,
    block: T,
) -> (Vec<Option<usize>>, Vec<(usize, T)>) {
    let mut kept = Vec::new();
    let slot = flags
        .enumerate()
        .map(|(i, on)| {
            on.then(|| {
                kept.push((i, block.clone()));
                kept.len() - 1
            })
        })
        .collect();
    (slot, kept)
}
