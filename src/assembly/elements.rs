//! The element loop of assembly: per element, the internal force f_e, the
//! elastic energy, with volume constraints the volume V_e and the scaled
//! constraint row s_e ∂V_e/∂x (at every step, also with a reused step
//! matrix: see [`crate::kkt`]), and, for a fresh step matrix, the scaled
//! tangent (hβ + h²) K_e, added into the stored values through the
//! scatter maps of [`super::Assembly`].
//!
//! **Threads** ([`super::StepParams::threads`] = T > 1): the elements are
//! cut into S = min(T, n / [`MIN_ELEMENTS_PER_SHARE`]) shares of about
//! n / S elements, fixed per model and thread count (S = 1: all elements
//! in model order on the calling thread, the serial loop). The first
//! share runs on the calling thread and writes the solver's values
//! directly; it holds every boundary element (one with an attached node),
//! whose blocks the attachment keeps. Each other share is a job of
//! [`crate::parallel::run`] (a thread of its own, or the calling thread
//! if it gets there first) and writes its own copy of the stored values,
//! the nodal forces and the volumes, which are then added to the first
//! share's in share order. The sums are therefore the same bits for a
//! given T whatever the scheduling, and differ between thread counts by
//! round-off only (their order of addition).

#![forbid(unsafe_code)]

use crate::attachment::Attachment;
use crate::element;
use crate::material::{Definite, MaterialSpec};
use crate::model::Model;
use crate::parallel;
use nalgebra::{DMatrix, Vector3};

/// Fewest elements a share is given: 128. A share's thread costs about
/// 50 µs to start and its values about 0.1 ms to add (tongue), while an
/// element costs 3–5 µs: measured, two threads take the tongue's
/// assembly (740 elements) from 3.55 to 2.0 ms when repeated alone, and
/// 0.3–1.9 ms off its step; nothing off the tentacle's (63). With the
/// SIMD stiffness contraction (elements about 1.5× cheaper), on a machine
/// half as fast, two threads still take the tongue's assembly within the
/// step from 5.7–6.2 to 4.0–4.6 ms.
pub const MIN_ELEMENTS_PER_SHARE: usize = 128;

/// The fixed per-element maps into the stored values.
pub(super) struct ElementMaps {
    /// per element: the stored position of each entry of its local upper
    /// triangle in [`element::upper_entries`] order
    /// ([`SKIP`](super::SKIP): not stored)
    pub stiffness: Vec<Vec<u32>>,
    /// per element, the stored positions of its 8 (or 4) × 3 G entries
    /// (empty without volume constraints)
    pub constraint: Vec<Vec<u32>>,
    /// row scale s_e of each volume constraint (kg/m², see the module doc
    /// of [`super`]; empty without volume constraints)
    pub constraint_scale: Vec<f64>,
}

impl ElementMaps {
    /// Element `e`'s stiffness, times `scale`, into `values`.
    fn scatter<'a>(&'a self, e: usize, values: &'a mut [f64], scale: f64) -> element::Scatter<'a> {
        element::Scatter {
            values,
            positions: &self.stiffness[e],
            scale,
        }
    }
}

/// What one step's element loop reads.
pub(super) struct Inputs<'a> {
    pub model: &'a Model,
    pub q: &'a [Vector3<f64>],
    /// per element: modulus factor 1 + s·ᾱ
    pub stiffening: &'a [f64],
    /// hβ + h² (s²)
    pub k_scale: f64,
    /// whether to assemble A and G (a fresh step matrix)
    pub matrix: bool,
}

/// What a share of the elements adds.
struct Sums<'a> {
    /// A's stored values (empty without `matrix`)
    values: &'a mut [f64],
    /// per node, N
    force: &'a mut [Vector3<f64>],
    /// per element, m³ (only this share's elements are written)
    volume: &'a mut [f64],
    /// per element, its scaled constraint row s_e ∂V_e/∂x_a at
    /// `MAX_NODES e + a` (only this share's elements are written)
    gradient: &'a mut [Vector3<f64>],
}

/// A share's own buffers (every share but the first).
#[derive(Default)]
struct Buffers {
    values: Vec<f64>,
    force: Vec<Vector3<f64>>,
    volume: Vec<f64>,
    gradient: Vec<Vector3<f64>>,
    energy: f64,
}

/// The element loop's partition and its scratch buffers.
pub(super) struct ElementLoop {
    /// the share count `shares` was cut for
    count: usize,
    /// elements per share; one share: all elements in model order
    pub(super) shares: Vec<Vec<usize>>,
    buffers: Vec<Buffers>,
}

impl ElementLoop {
    pub fn new() -> ElementLoop {
        ElementLoop {
            count: 0,
            shares: Vec::new(),
            buffers: Vec::new(),
        }
    }

    /// Runs the element loop with `threads` shares (see the module doc):
    /// adds into `values` and `force`, writes `volume` and `gradient` (per
    /// element, see [`Sums`]), keeps the boundary elements' blocks in
    /// `attachment`; returns the elastic energy (J).
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &mut self,
        threads: usize,
        maps: &ElementMaps,
        input: &Inputs,
        attachment: &mut Attachment,
        values: &mut [f64],
        force: &mut [Vector3<f64>],
        volume: &mut [f64],
        gradient: &mut [Vector3<f64>],
    ) -> f64 {
        let n = input.model.elements.len();
        let shares = threads.min(n / MIN_ELEMENTS_PER_SHARE).max(1);
        self.partition(shares, input.model, attachment);
        let (first, rest) = self.shares.split_first().expect("one share at least");
        let jobs: Vec<_> = self
            .buffers
            .iter_mut()
            .zip(rest)
            .map(|(b, elements)| {
                b.values.clear();
                b.values.resize(values.len(), 0.0);
                b.force.clear();
                b.force.resize(force.len(), Vector3::zeros());
                b.volume.resize(volume.len(), 0.0);
                b.gradient.resize(gradient.len(), Vector3::zeros());
                move || {
                    let mut sums = Sums {
                        values: &mut b.values,
                        force: &mut b.force,
                        volume: &mut b.volume,
                        gradient: &mut b.gradient,
                    };
                    b.energy = add_elements(maps, input, elements, &mut sums, None);
                }
            })
            .collect();
        let mut own = Sums {
            values,
            force,
            volume,
            gradient,
        };
        let mut energy = 0.0;
        parallel::run(jobs, || {
            energy = add_elements(maps, input, first, &mut own, Some(attachment))
        });
        for (b, elements) in self.buffers.iter().zip(rest) {
            for (v, w) in own.values.iter_mut().zip(&b.values) {
                *v += w;
            }
            for (f, g) in own.force.iter_mut().zip(&b.force) {
                *f += g;
            }
            if !own.volume.is_empty() {
                for &e in elements {
                    own.volume[e] = b.volume[e];
                    let rows = e * element::MAX_NODES..(e + 1) * element::MAX_NODES;
                    own.gradient[rows.clone()].copy_from_slice(&b.gradient[rows]);
                }
            }
            energy += b.energy;
        }
        energy
    }

    /// Cuts the elements into `shares` shares (kept while the count
    /// stays): one share is model order; with more, the first share holds
    /// every boundary element (it alone keeps their blocks) and inner ones
    /// up to ⌈n / shares⌉, and the other shares split the remaining inner
    /// elements evenly.
    pub(super) fn partition(&mut self, shares: usize, model: &Model, attachment: &Attachment) {
        if self.count == shares {
            return;
        }
        self.count = shares;
        let n = model.elements.len();
        self.shares = if shares == 1 {
            vec![(0..n).collect()]
        } else {
            let (mut first, inner): (Vec<usize>, Vec<usize>) =
                (0..n).partition(|&e| attachment.is_boundary_element(e));
            let fill = n
                .div_ceil(shares)
                .saturating_sub(first.len())
                .min(inner.len());
            first.extend(&inner[..fill]);
            let rest = &inner[fill..];
            let size = rest.len().div_ceil(shares - 1).max(1);
            let mut all = vec![first];
            all.extend(rest.chunks(size).map(<[usize]>::to_vec));
            all
        };
        debug_assert!(self.shares[1..]
            .iter()
            .flatten()
            .all(|&e| !attachment.is_boundary_element(e)));
        self.buffers = (1..self.shares.len()).map(|_| Buffers::default()).collect();
    }
}

/// Adds the elements `elements` into `sums`; with `attachment`, keeps the
/// blocks of the boundary elements among them. Returns their elastic
/// energy (J).
fn add_elements(
    maps: &ElementMaps,
    input: &Inputs,
    elements: &[usize],
    sums: &mut Sums,
    mut attachment: Option<&mut Attachment>,
) -> f64 {
    let model = input.model;
    let mut energy = 0.0;
    let constrained = !maps.constraint_scale.is_empty();
    let mut k_local = DMatrix::zeros(0, 0);
    for &e in elements {
        let el = &model.elements[e];
        let nn = el.nodes.len();
        let nd = 3 * nn;
        let mut x_buf = [Vector3::zeros(); element::MAX_NODES];
        for (xa, &n) in x_buf.iter_mut().zip(&el.nodes) {
            *xa = input.q[n];
        }
        let x = &x_buf[..nn];
        let mut f_buf = [Vector3::zeros(); element::MAX_NODES];
        let f_local = &mut f_buf[..nn];
        if input.matrix && k_local.nrows() != nd {
            // (overwritten by the element pass: not cleared per element)
            k_local = DMatrix::zeros(nd, nd);
        }
        let stiffness = input.matrix.then_some(&mut k_local);
        // a boundary element's matrix is kept: scattered once written
        let boundary = attachment
            .as_deref()
            .is_some_and(|a| a.is_boundary_element(e));
        let law = &model.materials[el.material].law;
        let scaled;
        let material: &MaterialSpec = if input.stiffening[e] != 1.0 {
            scaled = law.scaled(input.stiffening[e]);
            &scaled
        } else {
            law
        };
        // with volume constraints, V and ∂V/∂x from the same pass
        let mut g_buf = [Vector3::zeros(); element::MAX_NODES];
        let g = &mut g_buf[..nn];
        let (w, v) = element::element_matrices(
            &el.quadrature,
            x,
            &Definite(material),
            f_local,
            stiffness,
            (input.matrix && !boundary).then(|| maps.scatter(e, sums.values, input.k_scale)),
            constrained.then_some(&mut *g),
        );
        energy += w;
        if constrained {
            sums.volume[e] = v;
            let scale = maps.constraint_scale[e];
            let row = &mut sums.gradient[e * element::MAX_NODES..][..nn];
            for (r, ga) in row.iter_mut().zip(g.iter()) {
                *r = ga * scale;
            }
            if let Some(attachment) = attachment.as_deref_mut().filter(|_| boundary) {
                attachment.keep_gradient(e, row);
            }
        }
        for (a, &n) in el.nodes.iter().enumerate() {
            sums.force[n] += f_local[a];
        }
        if !input.matrix {
            continue;
        }
        if let Some(attachment) = attachment.as_deref_mut().filter(|_| boundary) {
            maps.scatter(e, sums.values, input.k_scale)
                .add_matrix(k_local.as_slice(), nd);
            k_local *= input.k_scale;
            attachment.keep_element(e, &k_local);
        }
    }
    energy
}
