//! Assembly of one step's KKT matrix and right-hand side into the fixed
//! sparsity pattern.
//!
//! With h the step (s), M the lumped mass, K_e the material tangent and
//! K_f the fibre tangent at q_k (fibre tensions from the *previous* step's
//! activations, the same in forward and inverse mode), D = αM + βK_e + D_f
//! the Rayleigh damping plus the fibre dashpots:
//!
//! ```text
//!   A  = (1 + hα) M + (hβ + h²) K_e + h² K_f + h D_f          (kg)
//!   b₀ = M u_k + h (f_e(q_k) + M g)                             (kg·m/s)
//!   G  = ∂V/∂q (one row per element, hard incompressibility)   (m²)
//!   c  = −(V(q_k) − V₀)/h                                       (m³/s)
//!   Λ_j: nodal forces of exciter j at unit activation           (N)
//! ```
//!
//! so that the step solves `[A Gᵀ; G 0] [u; μ] = [b₀ + hΛa; c]`.
//!
//! Each constraint row (of G and c) is multiplied by a constant
//! s_e = m̄_e / ‖∂V_e/∂x‖∞ at rest (m̄_e the mean lumped mass of the
//! element's nodes, kg/m²), which brings G to the magnitude of A: the
//! equilibrated system factorises to a residual near round-off with one
//! refinement step. The scale changes μ only, never u.
//!
//! Attached nodes move with their frames at prescribed velocities: their
//! coupling with the free unknowns goes to the right-hand side and the
//! blocks that touch them are kept for the frames' reactions
//! ([`crate::attachment`]).
//!
//! A step that reuses the previous matrix ([`StepParams::matrix_reuse`],
//! [`crate::integrator`]) assembles the right-hand side, b₀, c and Λ at
//! its own q_k, with no element stiffness, and the attachment coupling
//! from the stiffness blocks kept with the matrix; G, its part in the
//! attachment included, it assembles at q_k too (the factors keep theirs:
//! see [`crate::kkt`]).
//!
//! Each element's and fibre's local matrix is added through a scatter map
//! computed once (local dof pair → stored entry of the upper triangle: for
//! elements, the stored position of each entry of the local upper
//! triangle, in the order the element pass emits them, which it adds
//! straight into the stored values ([`element::Scatter`]); for fibres, a
//! list of the stored pairs only, in local order with each entry's sign
//! in the fibre's [B −B; −B B]), so a step never sorts or searches. A
//! fibre's direction at q_k is computed once, for its tangent and for its
//! exciter's column of Λ.

#![forbid(unsafe_code)]

mod elements;

use crate::attachment::Attachment;
use crate::element;
use crate::kkt::{KktError, KktSolver};
use crate::model::{Incompressibility, Model};
use crate::muscle;
use crate::state::State;
use elements::{ElementLoop, ElementMaps};
use nalgebra::{Matrix3, Vector3};

/// Marks a local entry that is not stored (an attached dof, or the lower
/// triangle twin of a stored entry); the element scatter's own mark.
const SKIP: u32 = element::NOT_STORED;

/// The parameters of one step that assembly needs.
#[derive(Clone, Debug, PartialEq)]
pub struct StepParams {
    /// s
    pub h: f64,
    /// 1/s
    pub rayleigh_mass: f64,
    /// s
    pub rayleigh_stiffness: f64,
    /// m/s²
    pub gravity: Vector3<f64>,
    pub incompressibility: Incompressibility,
    pub post_stabilisation: bool,
    /// element moduli × (1 + s·a)
    pub activation_stiffening: f64,
    /// Steps one assembled and factorised step matrix serves (≥ 1; 1: a
    /// fresh matrix every step, the linearised backward Euler of
    /// [`crate::integrator`]; more: its lagged-matrix variant).
    pub matrix_reuse: u32,
    /// Threads the element loop of assembly runs on (≥ 1; 1 by default:
    /// an FMU instance takes no core its master did not give it; how the
    /// elements are shared out: `src/assembly/elements.rs`).
    pub threads: u32,
}

impl StepParams {
    /// The model's defaults.
    pub fn from_model(model: &Model) -> StepParams {
        let s = &model.simulation;
        StepParams {
            h: s.step,
            rayleigh_mass: s.rayleigh_mass,
            rayleigh_stiffness: s.rayleigh_stiffness,
            gravity: Vector3::from(s.gravity),
            incompressibility: s.incompressibility,
            post_stabilisation: s.post_stabilisation,
            activation_stiffening: s.activation_stiffening,
            matrix_reuse: s.matrix_reuse,
            threads: 1,
        }
    }
}

/// The fixed pattern, its scatter maps, and the assembled step quantities.
pub struct Assembly {
    pub kkt: KktSolver,
    pub n_u: usize,
    pub n_c: usize,
    element_maps: ElementMaps,
    element_loop: ElementLoop,
    /// per fibre: (stored entry, index into the column-major signed
    /// blocks [B, −B]) of each stored entry of its 6 × 6 tangent
    /// [B −B; −B B], in local row-major order
    fibre_maps: Vec<Vec<(u32, u8)>>,
    /// per fibre at q_k: unit direction and length (m)
    fibre_directions: Vec<(Vector3<f64>, f64)>,
    diagonal: Vec<u32>,
    /// b₀ followed by c (length n_u + n_c)
    pub rhs0: Vec<f64>,
    /// sparse columns of Λ in dof space: (dof, N at unit activation)
    pub exciter_columns: Vec<Vec<(usize, f64)>>,
    /// elastic energy at q_k, J
    pub elastic_energy: f64,
    /// per element, V(q_k) (m³; with volume constraints)
    volume: Vec<f64>,
    /// per element, its scaled row of G at q_k (`MAX_NODES` per element;
    /// with volume constraints)
    gradient: Vec<Vector3<f64>>,
    /// the attached nodes' prescribed velocities and coupling blocks
    pub attachment: Attachment,
}

fn local_dofs(model: &Model, nodes: &[usize]) -> Vec<Option<usize>> {
    nodes
        .iter()
        .flat_map(|&n| (0..3).map(move |c| (n, c)))
        .map(|(n, c)| model.dof_base[n].map(|b| b + c))
        .collect()
}

impl Assembly {
    /// Builds the pattern and the scatter maps for the given incompressibility.
    pub fn new(model: &Model, incompressibility: Incompressibility) -> Result<Assembly, KktError> {
        let n_u = model.n_dofs;
        let n_c = model.n_constraints(incompressibility);
        let mut entries = Vec::new();
        let add_block = |dofs: &[Option<usize>], entries: &mut Vec<(usize, usize)>| {
            for &r in dofs.iter().flatten() {
                for &c in dofs.iter().flatten() {
                    if r <= c {
                        entries.push((r, c));
                    }
                }
            }
        };
        let element_dofs: Vec<_> = model
            .elements
            .iter()
            .map(|e| local_dofs(model, &e.nodes))
            .collect();
        let fibre_dofs: Vec<_> = model
            .fibres
            .iter()
            .map(|f| local_dofs(model, &f.nodes))
            .collect();
        for d in element_dofs.iter().chain(&fibre_dofs) {
            add_block(d, &mut entries);
        }
        if n_c > 0 {
            for (e, d) in element_dofs.iter().enumerate() {
                entries.extend(d.iter().flatten().map(|&r| (r, n_u + e)));
            }
        }
        let kkt = KktSolver::new(n_u, n_c, &entries)?;
        let map_block = |dofs: &[Option<usize>]| -> Vec<u32> {
            let m = dofs.len();
            let mut map = vec![SKIP; m * m];
            for a in 0..m {
                for b in 0..m {
                    if let (Some(r), Some(c)) = (dofs[a], dofs[b]) {
                        if r < c || a == b {
                            map[a * m + b] = kkt.position(r, c).expect("entry in pattern") as u32;
                        }
                    }
                }
            }
            map
        };
        let stiffness = element_dofs
            .iter()
            .map(|d| {
                element::upper_entries(d.len() / 3)
                    .into_iter()
                    .map(|(c, r)| match (d[r], d[c]) {
                        (Some(r), Some(c)) => {
                            let (lo, hi) = (r.min(c), r.max(c));
                            kkt.position(lo, hi).expect("entry in pattern") as u32
                        }
                        _ => SKIP,
                    })
                    .collect()
            })
            .collect();
        let fibre_maps = fibre_dofs
            .iter()
            .map(|d| {
                let map = map_block(d);
                (0..36)
                    .filter(|&k| map[k] != SKIP)
                    .map(|k| {
                        let (a, b) = (k / 6, k % 6);
                        let entry = (b % 3) * 3 + a % 3;
                        let negative = (a < 3) != (b < 3);
                        (map[k], (entry + 9 * usize::from(negative)) as u8)
                    })
                    .collect()
            })
            .collect();
        let constraint = if n_c > 0 {
            element_dofs
                .iter()
                .enumerate()
                .map(|(e, d)| {
                    d.iter()
                        .map(|r| {
                            r.map_or(SKIP, |r| kkt.position(r, n_u + e).expect("G entry") as u32)
                        })
                        .collect()
                })
                .collect()
        } else {
            Vec::new()
        };
        let constraint_scale = if n_c > 0 {
            constraint_scales(model)
        } else {
            Vec::new()
        };
        let diagonal = (0..n_u)
            .map(|i| kkt.position(i, i).expect("diagonal") as u32)
            .collect();
        Ok(Assembly {
            kkt,
            n_u,
            n_c,
            element_maps: ElementMaps {
                stiffness,
                constraint,
                constraint_scale,
            },
            element_loop: ElementLoop::new(),
            fibre_maps,
            fibre_directions: Vec::new(),
            diagonal,
            rhs0: vec![0.0; n_u + n_c],
            exciter_columns: Vec::new(),
            elastic_energy: 0.0,
            volume: vec![0.0; if n_c > 0 { model.elements.len() } else { 0 }],
            gradient: vec![
                Vector3::zeros();
                if n_c > 0 {
                    model.elements.len() * element::MAX_NODES
                } else {
                    0
                }
            ],
            attachment: Attachment::new(model),
        })
    }

    /// Assembles b₀, c, G and Λ at the state's q_k, u_k and, with
    /// `matrix`, A there too (without, the stored A and the attachment's
    /// kept stiffness blocks stay: a reused step matrix). The fibre
    /// tangent and the stiffening use `state.activation` (the previous
    /// step's activations). The attached nodes' velocities are
    /// `self.attachment.velocity` ([`Attachment::prescribe`]).
    pub fn assemble(&mut self, model: &Model, state: &State, p: &StepParams, matrix: bool) {
        let h = p.h;
        let n_u = self.n_u;
        let q = &state.q;
        let stiffening = self.stiffening_factors(model, state, p);
        let mut no_values = [];
        let values: &mut [f64] = if matrix {
            let v = self.kkt.values_mut();
            v.fill(0.0);
            v
        } else {
            &mut no_values
        };
        self.rhs0.fill(0.0);
        self.fibre_directions.clear();
        self.fibre_directions
            .extend(model.fibres.iter().map(|f| muscle::direction(q, f.nodes)));

        // mass, damping-by-mass, momentum, gravity
        let mut force = vec![Vector3::zeros(); q.len()];
        for (n, &m) in model.mass.iter().enumerate() {
            force[n] += p.gravity * m;
            if let Some(b) = model.dof_base[n] {
                for c in 0..3 {
                    if matrix {
                        values[self.diagonal[b + c] as usize] += (1.0 + h * p.rayleigh_mass) * m;
                    }
                    self.rhs0[b + c] += m * state.u[n][c];
                }
            }
        }

        // elements: K_e into A, f_e into b₀, G rows and c
        let input = elements::Inputs {
            model,
            q,
            stiffening: &stiffening,
            k_scale: h * p.rayleigh_stiffness + h * h,
            matrix,
        };
        let energy = self.element_loop.run(
            p.threads as usize,
            &self.element_maps,
            &input,
            &mut self.attachment,
            values,
            &mut force,
            &mut self.volume,
            &mut self.gradient,
        );
        if self.n_c > 0 {
            let nnz_a = self.kkt.nnz_a();
            let g_values = self.kkt.constraint_values_mut();
            for (e, el) in model.elements.iter().enumerate() {
                self.rhs0[n_u + e] =
                    -self.element_maps.constraint_scale[e] * (self.volume[e] - el.rest_volume) / h;
                let row = &self.gradient[e * element::MAX_NODES..][..el.nodes.len()];
                let positions = &self.element_maps.constraint[e];
                for (&pos, &v) in positions.iter().zip(row.iter().flat_map(|g| g.iter())) {
                    if pos != SKIP {
                        g_values[pos as usize - nnz_a] = v;
                    }
                }
            }
        }
        self.elastic_energy = energy;

        if matrix {
            self.add_fibre_tangents(model, state, h);
        }
        self.attachment.couple(model, n_u, &mut self.rhs0);
        for (n, f) in force.iter().enumerate() {
            match model.dof_base[n] {
                Some(b) => {
                    for c in 0..3 {
                        self.rhs0[b + c] += h * f[c];
                    }
                }
                None => self
                    .attachment
                    .set_momentum(n, state.u[n] * model.mass[n] + f * h),
            }
        }

        // Λ in dof space, refilled in place (no allocation per exciter)
        let n_ex = model.exciters.len();
        self.exciter_columns.resize_with(n_ex, Vec::new);
        let attached = self.attachment.exciter_forces_mut();
        attached.resize_with(n_ex, Vec::new);
        for (j, (col, att)) in self.exciter_columns.iter_mut().zip(attached).enumerate() {
            col.clear();
            att.clear();
            for (n, f) in muscle::exciter_column(model, &self.fibre_directions, j) {
                match model.dof_base[n] {
                    Some(b) => col.extend((0..3).map(|c| (b + c, f[c]))),
                    None => att.push((n, f)),
                }
            }
        }
    }

    /// Adds the fibre tangents (tensions from `state.activation`, the
    /// previous step's activations; directions at q_k) and dashpots to A,
    /// keeping the blocks of fibres with an attached end.
    fn add_fibre_tangents(&mut self, model: &Model, state: &State, h: f64) {
        let alpha_prev = muscle::fibre_activations(model, &state.activation);
        let values = self.kkt.values_mut();
        for (f, fib) in model.fibres.iter().enumerate() {
            let tension = alpha_prev[f] * fib.max_force;
            let idle = tension == 0.0 && fib.damping == 0.0;
            let block = if idle {
                Matrix3::zeros()
            } else {
                let (n, l) = self.fibre_directions[f];
                muscle::stiffness_block(&n, l, tension) * (h * h)
                    + n * n.transpose() * (h * fib.damping)
            };
            if self.attachment.is_boundary_fibre(f) {
                self.attachment.keep_fibre(f, &block);
            }
            if idle {
                continue;
            }
            let mut signed = [0.0; 18];
            for (k, &v) in block.as_slice().iter().enumerate() {
                (signed[k], signed[k + 9]) = (v, -v);
            }
            for &(pos, k) in &self.fibre_maps[f] {
                values[pos as usize] += signed[k as usize];
            }
        }
    }

    /// Per-element modulus factor 1 + s·max_b ᾱ_b over the bundles b that
    /// occupy the element, ᾱ_b the mean fibre activation of bundle b (from
    /// the previous step's activations).
    fn stiffening_factors(&self, model: &Model, state: &State, p: &StepParams) -> Vec<f64> {
        let mut factor = vec![1.0; model.elements.len()];
        if p.activation_stiffening == 0.0 {
            return factor;
        }
        let alpha = muscle::fibre_activations(model, &state.activation);
        for b in &model.bundles {
            if b.fibres.is_empty() {
                continue;
            }
            let mean = b.fibres.iter().map(|&f| alpha[f]).sum::<f64>() / b.fibres.len() as f64;
            for &e in &b.elements {
                factor[e] = f64::max(factor[e], 1.0 + p.activation_stiffening * mean);
            }
        }
        factor
    }
}

/// The row scale of each element's volume constraint (see the module doc).
fn constraint_scales(model: &Model) -> Vec<f64> {
    model
        .elements
        .iter()
        .map(|el| {
            let x: Vec<Vector3<f64>> = el.nodes.iter().map(|&n| model.rest[n]).collect();
            let mut g = vec![Vector3::zeros(); x.len()];
            element::volume_gradient(&el.quadrature, &x, &mut g);
            let gmax = g.iter().map(|v| v.amax()).fold(0.0, f64::max);
            let mass = el.nodes.iter().map(|&n| model.mass[n]).sum::<f64>() / el.nodes.len() as f64;
            mass / gmax
        })
        .collect()
}

#[cfg(test)]
mod tests;
