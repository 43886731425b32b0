//! Muscles of the tongue: fibre segments, their maximum forces, bundles
//! and exciters.
//!
//! Each fibre polyline (fascicle) f of `Fibers.mac` with nodes n₀ … n_k
//! gives k point-to-point segments (n_{i}, n_{i+1}). A segment pulls its
//! two nodes together with the constant force a·F_s (N), a ∈ [0, 1] the
//! activation of its exciter, independent of length (the published
//! toolkit's `ConstantAxialMuscle`).
//!
//! **Muscle maximum** (N): F_m = the value of `MuscleMaxForce.txt` for the
//! muscle's pair, halved for a paired muscle (`X_L`, `X_R`), whole for SL.
//!
//! **Segment weight** (m³): w_s = Σ V_e over the elements e of the segment's
//! muscle that contain both of its nodes. Fallback when there is none (the
//! segment crosses elements of other muscles only, or ends at a styloid
//! point, which belongs to no element), in order:
//! 1. the mean volume of the muscle's elements that contain the first node
//!    (the published toolkit's rule, `HexTongueDemo.getSurroundingElemsVol`);
//! 2. the same for the second node (the toolkit would divide by zero);
//! 3. the mean element volume of the whole muscle.
//!
//! [`WeightRule`] records which rule gave each weight.
//!
//! **Force scaling** ([`ForceScaling`]), F_s = c_m w_s with
//! - *fascicle* (default, the published toolkit's `scaleByFascicle`):
//!   c_m = F_m / Σ_f max_{s∈f} w_s, so that the strongest segments of the
//!   muscle's fascicles (the fascicles act in parallel, the segments of one
//!   fascicle in series) add up to F_m;
//! - *volume share*: c_m = F_m / Σ_{s∈m} w_s, so that all segment forces of
//!   the muscle add up to F_m (on this model 2.0–6.6× weaker by muscle,
//!   3.37× summed over all, 3.87× for SL: `models/tongue/README.md`).

#![forbid(unsafe_code)]

use super::mesh;
use super::source::{is_paired, pair_name, Source};
use crate::model::file::{BundleSpec, ExciterSpec};
use std::collections::BTreeSet;

/// How a muscle's maximum force is shared among its segments.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ForceScaling {
    /// Σ over fascicles of the largest segment force = muscle maximum.
    #[default]
    Fascicle,
    /// Σ over segments = muscle maximum.
    VolumeShare,
}

/// How the exciters group the muscles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ExciterGrouping {
    /// One exciter per muscle (21), named like the muscle.
    #[default]
    PerMuscle,
    /// The left and right muscle of a pair driven together (10 pairs + SL =
    /// 11), named like the pair (`GGP`, …, `SL`).
    Bilateral,
}

/// Which rule gave a segment its weight (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WeightRule {
    /// Elements of the muscle containing both nodes.
    Surrounding,
    /// Fallback 1: mean of the muscle's elements containing the first node.
    FirstNodeMean,
    /// Fallback 2: mean of the muscle's elements containing the second node.
    SecondNodeMean,
    /// Fallback 3: the muscle's mean element volume.
    MuscleMean,
}

/// One point-to-point fibre segment.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Index of the muscle (bundle) in `muscleName` order.
    pub muscle: usize,
    /// Index of its fascicle (polyline) within the muscle.
    pub fascicle: usize,
    /// Model node indices (first, second), in polyline order.
    pub nodes: [usize; 2],
    /// Weight w_s, m³.
    pub weight: f64,
    pub rule: WeightRule,
}

/// The maximum force of each muscle, N (half its pair's value if paired).
pub fn muscle_max_forces(source: &Source) -> Result<Vec<f64>, String> {
    source
        .muscles
        .iter()
        .map(|m| {
            let f = source.pair_force(&m.name).ok_or_else(|| {
                format!(
                    "MuscleMaxForce.txt has no entry {:?} for muscle {}",
                    pair_name(&m.name),
                    m.name
                )
            })?;
            Ok(if is_paired(&m.name) { f / 2.0 } else { f })
        })
        .collect()
}

/// The segments of every muscle, in muscle, fascicle and polyline order,
/// with their weights.
pub fn segments(source: &Source, volumes: &[f64]) -> Result<Vec<Segment>, String> {
    let node_elements = mesh::node_elements(&source.hexes, mesh::MESH_NODES + mesh::STYLOIDS.len());
    let mut out = Vec::new();
    for (mi, m) in source.muscles.iter().enumerate() {
        if m.elements.is_empty() {
            return Err(format!("muscle {} has no elements", m.name));
        }
        let own: BTreeSet<usize> = m.elements.iter().copied().collect();
        let muscle_mean =
            m.elements.iter().map(|&e| volumes[e]).sum::<f64>() / m.elements.len() as f64;
        let own_around = |n: usize| -> Vec<usize> {
            node_elements[n]
                .iter()
                .copied()
                .filter(|e| own.contains(e))
                .collect()
        };
        for (fi, poly) in m.fibres.iter().enumerate() {
            let nodes = poly
                .iter()
                .map(|&a| {
                    mesh::model_node(a).ok_or_else(|| {
                        format!("muscle {} fibre {}: unknown node id {a}", m.name, fi + 1)
                    })
                })
                .collect::<Result<Vec<_>, String>>()?;
            for pair in nodes.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                if a == b {
                    return Err(format!(
                        "muscle {} fibre {}: a segment joins node {a} to itself",
                        m.name,
                        fi + 1
                    ));
                }
                let (around_a, around_b) = (own_around(a), own_around(b));
                let both: Vec<usize> = around_a
                    .iter()
                    .copied()
                    .filter(|e| around_b.contains(e))
                    .collect();
                let mean =
                    |es: &[usize]| es.iter().map(|&e| volumes[e]).sum::<f64>() / es.len() as f64;
                let (weight, rule) = if !both.is_empty() {
                    (
                        both.iter().map(|&e| volumes[e]).sum(),
                        WeightRule::Surrounding,
                    )
                } else if !around_a.is_empty() {
                    (mean(&around_a), WeightRule::FirstNodeMean)
                } else if !around_b.is_empty() {
                    (mean(&around_b), WeightRule::SecondNodeMean)
                } else {
                    (muscle_mean, WeightRule::MuscleMean)
                };
                out.push(Segment {
                    muscle: mi,
                    fascicle: fi,
                    nodes: [a, b],
                    weight,
                    rule,
                });
            }
        }
    }
    Ok(out)
}

/// The maximum force F_s (N) of every segment under a scaling rule.
pub fn segment_forces(segments: &[Segment], muscle_max: &[f64], scaling: ForceScaling) -> Vec<f64> {
    let mut denominator = vec![0.0; muscle_max.len()];
    match scaling {
        ForceScaling::VolumeShare => {
            for s in segments {
                denominator[s.muscle] += s.weight;
            }
        }
        ForceScaling::Fascicle => {
            let mut strongest: std::collections::BTreeMap<(usize, usize), f64> = Default::default();
            for s in segments {
                let w = strongest.entry((s.muscle, s.fascicle)).or_insert(0.0);
                *w = w.max(s.weight);
            }
            for (&(m, _), &w) in &strongest {
                denominator[m] += w;
            }
        }
    }
    segments
        .iter()
        .map(|s| muscle_max[s.muscle] * s.weight / denominator[s.muscle])
        .collect()
}

/// The bundles: one per muscle with its elements (for activation stiffening).
pub fn bundles(source: &Source) -> Vec<BundleSpec> {
    source
        .muscles
        .iter()
        .map(|m| BundleSpec {
            name: m.name.clone(),
            elements: m.elements.clone(),
        })
        .collect()
}

/// The exciters of a grouping, in `muscleName` order (a pair at its first
/// muscle), each of weight 1.
pub fn exciters(source: &Source, grouping: ExciterGrouping) -> Vec<ExciterSpec> {
    let mut out: Vec<ExciterSpec> = Vec::new();
    for m in &source.muscles {
        let name = match grouping {
            ExciterGrouping::PerMuscle => m.name.clone(),
            ExciterGrouping::Bilateral => pair_name(&m.name).to_string(),
        };
        match out.iter_mut().find(|e| e.name == name) {
            Some(e) => e.bundles.push(m.name.clone()),
            None => out.push(ExciterSpec {
                name,
                bundles: vec![m.name.clone()],
                fibres: vec![],
                weight: 1.0,
            }),
        }
    }
    out
}
