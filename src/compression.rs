//! How far one step may compress the tissue at a quadrature point.
//!
//! The step linearises the forces once, at q_k. Where a step compresses a
//! quadrature point's volume, J = det F, to a fraction of what it was
//! (or inverts it), that linearisation no longer follows the material, and
//! for the Mooney-Rivlin law the next step matrix may not be factorisable
//! at all: its volumetric tangent coefficient κ (2J − 1) J changes sign at
//! J = 1/2. Measured on the tongue in forward mode, excitations jumping
//! from rest at h = 10 ms:
//!
//! | excitation | J₁/J₀ of the first step | then |
//! |---|---|---|
//! | SL 0.2 | 0.83 | runs |
//! | SL 0.3 | 0.68 | runs |
//! | SL 0.4 | 0.35 | the second step's matrix cannot be factorised |
//! | all 0.2 | 0.15 | the second step's matrix cannot be factorised |
//! | all 0.3 | −3.5 (inverted) | the second step's matrix cannot be factorised |
//!
//! and at h = 5 ms the first steps give 0.84 (SL 0.4) and 0.39 (all
//! 0.3), and both run. So a step that leaves a point below
//! [`MIN_JACOBIAN_RATIO`] of its start is refused
//! ([`crate::integrator::StepError::Crushing`]) and
//! [`crate::sim::Simulation::advance`] takes it again as two of half the
//! length (or, where halving does not help, as it is): the three failing
//! cases then run.
//!
//! A bound of 1/2, where the volumetric coefficient changes sign, was not
//! enough (session 23): a step that passed it could still leave the
//! tissue where the next matrix could not be factorised, or diverge.
//! Measured on the tongue in forward mode, each left–right pair of
//! muscles (and SL) excited from rest, 30 intervals of 10 ms at
//! h = 10 ms, by the bound:
//!
//! | bound | fails at 0.5 | fails at 1.0 |
//! |---|---|---|
//! | 0.5 | GGA (its 2nd interval: a node would move 8.6e63 m, refused as diverged) | MH and GH (1st: the first quarter of the halved step left det F = 0.519, where no step down to h/16 could be factorised), TRANS (2nd), STY (5th) |
//! | 0.6 | none | GH (1st), TRANS (2nd), STY (5th) |
//! | 0.7 | none | GH (16th), STY (5th) |
//! | 0.8 | none | GH (16th), STY (5th) |
//!
//! and every pair at 0.1–0.4 runs with each. So the bound is 0.7; the
//! failures left come from deformation built up over several steps, which
//! the error names ([`crate::integrator`]), and SL 0.3's first step (0.68)
//! is now halved too. They are not the step's (session 24): GH and STY at
//! full activation fail as well with h = 5 and 2.5 ms and with the
//! excitation ramped over 0.1 or 0.3 s (GH at det F = 0.59–0.63, STY in
//! element 9 at 0.29–0.37). Without the Rayleigh stiffness damping
//! (β = 0, or 0.01 instead of 0.03) GH runs at h = 2.5 ms (βK with an
//! indefinite K damps some modes negatively); STY fails in every variant. The check applies to models with a law whose assembled tangent
//! can be indefinite (Mooney-Rivlin); the corotated law's warped tangent is
//! positive semi-definite at any deformation, so its step matrices always
//! factorise and the check would only cost time.
//!
//! **Cost.** A hex's J at its 2×2×2 Gauss points comes from its trilinear
//! map x(ξ) = c + Σ ξ_i e_i + ξ₂ξ₃ h₁ + ξ₁ξ₃ h₂ + ξ₁ξ₂ h₃ + ξ₁ξ₂ξ₃ h₄
//! (each vector (1/8) Σ_a ±x_a): J_q = w_q det(∂x/∂ξ(ξ_q)) / W_q, with the
//! rule's weight w_q and the stored weight W_q = w_q det(∂X/∂ξ), from the
//! node positions and one number a point, both kept compactly here, the
//! points as SIMD lanes under `pulp` dispatch: 0.049 ms for the tongue's
//! 5920 points on a fast spell of the machine (measured; through each
//! point's deformation gradient, 0.2 ms; without the dispatch 130 against
//! 108 µs on a slow one). The J of a step's end are kept for the next
//! step's start, so a step computes them once: in the tongue's forward
//! step, 1 % of it (0.14–0.19 ms of 16 ms, three interleaved runs on a
//! slow spell, check on and off).

#![forbid(unsafe_code)]

use crate::element::{deformation_gradient, hex8, ElementKind};
use crate::material::MaterialSpec;
use crate::model::Model;
use nalgebra::Vector3;

/// The smallest ratio J_{k+1}/J_k at any quadrature point that a step may
/// leave (dimensionless): 0.7 (measured, module doc; 1/2, where the
/// Mooney-Rivlin volumetric tangent changes sign, let a jump of the
/// mylohyoid to full activation fail its first interval and one of the
/// anterior genioglossus to 0.5 diverge). Points already inverted at the
/// step's start (J_k ≤ 0) are not judged.
pub const MIN_JACOBIAN_RATIO: f64 = 0.7;

/// Whether a model's steps are checked: some element has a law whose
/// assembled tangent can be indefinite.
pub fn checked(model: &Model) -> bool {
    model.elements.iter().any(|el| {
        matches!(
            model.materials[el.material].law,
            MaterialSpec::MooneyRivlin { .. }
        )
    })
}

/// A hex with the 2×2×2 rule: its nodes and, per point, `w_q / W_q`.
struct Hex {
    nodes: [u32; 8],
    scale: [f64; 8],
}

/// The check of one model's steps, with the J of the positions it last
/// accepted.
pub struct Compression {
    /// per element: `Some` for a hex with the 2×2×2 rule (fast path)
    hexes: Vec<Option<Hex>>,
    /// the positions `jacobians` belong to (empty: none yet)
    at: Vec<Vector3<f64>>,
    /// J at every quadrature point, element by element
    jacobians: Vec<f64>,
    next: Vec<f64>,
}

impl Compression {
    /// The check for `model`, or `None` if its steps are not checked
    /// ([`checked`]).
    pub fn new(model: &Model) -> Option<Compression> {
        if !checked(model) {
            return None;
        }
        let rule = ElementKind::Hex8.quadrature_rule();
        let hexes = (model.elements.iter())
            .map(|el| {
                let fast = el.kind == ElementKind::Hex8 && el.quadrature.len() == rule.len();
                fast.then(|| Hex {
                    nodes: std::array::from_fn(|a| el.nodes[a] as u32),
                    scale: std::array::from_fn(|q| rule[q].1 / el.quadrature[q].weight),
                })
            })
            .collect();
        Some(Compression {
            hexes,
            at: Vec::new(),
            jacobians: Vec::new(),
            next: Vec::new(),
        })
    }

    /// The element and ratio J₁/J₀ of the most compressed quadrature point
    /// from positions `q0` to `q1`, if it is below [`MIN_JACOBIAN_RATIO`]
    /// (or not a number). When there is none, `q1` and its J are kept for
    /// the next call, whose `q0` they usually are.
    pub fn crushed(
        &mut self,
        model: &Model,
        q0: &[Vector3<f64>],
        q1: &[Vector3<f64>],
    ) -> Option<(usize, f64)> {
        if self.at != q0 {
            let mut j0 = std::mem::take(&mut self.jacobians);
            self.jacobians_into(model, q0, &mut j0);
            self.jacobians = j0;
            // the kept J are q0's now, whether this step passes or not
            // (review, session 22: left at the last accepted end, a refused
            // check from elsewhere had a later step from that end judged
            // against the other start's J)
            self.at.clear();
            self.at.extend_from_slice(q0);
        }
        let mut j1 = std::mem::take(&mut self.next);
        self.jacobians_into(model, q1, &mut j1);
        let mut worst: Option<(usize, f64)> = None;
        let mut k = 0;
        'elements: for (e, el) in model.elements.iter().enumerate() {
            for _ in 0..el.quadrature.len() {
                let (j0, j1) = (self.jacobians[k], j1[k]);
                k += 1;
                if j0 <= 0.0 {
                    continue;
                }
                let ratio = j1 / j0;
                if ratio.is_nan() {
                    worst = Some((e, ratio));
                    break 'elements;
                }
                if ratio < MIN_JACOBIAN_RATIO && worst.is_none_or(|(_, r)| ratio < r) {
                    worst = Some((e, ratio));
                }
            }
        }
        if worst.is_none() {
            self.at.clear();
            self.at.extend_from_slice(q1);
            self.next = std::mem::replace(&mut self.jacobians, j1);
        } else {
            self.next = j1;
        }
        worst
    }

    /// J at every quadrature point of positions `q`, into `out`, compiled
    /// for the widest instruction set the processor has (`pulp` dispatch,
    /// as the element pass: the same bits, Rust fuses no multiply-adds).
    fn jacobians_into(&self, model: &Model, q: &[Vector3<f64>], out: &mut Vec<f64>) {
        out.clear();
        pulp::Arch::new().dispatch(Jacobians {
            check: self,
            model,
            q,
            out,
        });
    }
}

struct Jacobians<'a> {
    check: &'a Compression,
    model: &'a Model,
    q: &'a [Vector3<f64>],
    out: &'a mut Vec<f64>,
}

impl pulp::WithSimd for Jacobians<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let Jacobians {
            check,
            model,
            q,
            out,
        } = self;
        let mut x = Vec::new();
        for (el, hex) in model.elements.iter().zip(&check.hexes) {
            match hex {
                Some(h) => out.extend(hex_jacobians(h, q)),
                None => {
                    x.clear();
                    x.extend(el.nodes.iter().map(|&n| q[n]));
                    out.extend(
                        (el.quadrature.iter()).map(|qp| deformation_gradient(qp, &x).determinant()),
                    );
                }
            }
        }
    }
}

/// J at a hex's eight Gauss points from its trilinear map (module doc),
/// the points as lanes (the compiler vectorises the per-point sums).
#[inline(always)]
fn hex_jacobians(h: &Hex, q: &[Vector3<f64>]) -> [f64; 8] {
    // e₁, e₂, e₃, h₁ (ξ₂ξ₃), h₂ (ξ₁ξ₃), h₃ (ξ₁ξ₂), h₄ (ξ₁ξ₂ξ₃)
    let mut v = [Vector3::zeros(); 7];
    for (&n, [a, b, c]) in h.nodes.iter().zip(hex8::NODES) {
        let x = q[n as usize] * 0.125;
        for (vk, s) in v.iter_mut().zip([a, b, c, b * c, a * c, a * b, a * b * c]) {
            *vk += x * s;
        }
    }
    let [e1, e2, e3, h1, h2, h3, h4] = v;
    let rule = ElementKind::Hex8.quadrature_rule();
    let xi = |i: usize| -> [f64; 8] { std::array::from_fn(|p| rule[p].0[i]) };
    let (x1, x2, x3) = (xi(0), xi(1), xi(2));
    // column j of ∂x/∂ξ, component i, at every point
    let column = |e: &Vector3<f64>,
                  a: &Vector3<f64>,
                  s: &[f64; 8],
                  b: &Vector3<f64>,
                  t: &[f64; 8],
                  i: usize| {
        let mut c = [0.0; 8];
        for p in 0..8 {
            c[p] = e[i] + a[i] * s[p] + b[i] * t[p] + h4[i] * (s[p] * t[p]);
        }
        c
    };
    let d1: [[f64; 8]; 3] = std::array::from_fn(|i| column(&e1, &h2, &x3, &h3, &x2, i));
    let d2: [[f64; 8]; 3] = std::array::from_fn(|i| column(&e2, &h1, &x3, &h3, &x1, i));
    let d3: [[f64; 8]; 3] = std::array::from_fn(|i| column(&e3, &h1, &x2, &h2, &x1, i));
    let mut j = [0.0; 8];
    for p in 0..8 {
        let det = d1[0][p] * (d2[1][p] * d3[2][p] - d2[2][p] * d3[1][p])
            - d2[0][p] * (d1[1][p] * d3[2][p] - d1[2][p] * d3[1][p])
            + d3[0][p] * (d1[1][p] * d2[2][p] - d1[2][p] * d2[1][p]);
        j[p] = det * h.scale[p];
    }
    j
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tongue::checked_in_model as tongue;
    use crate::model::{tentacle, ExciterMode};

    #[test]
    fn only_laws_with_indefinite_tangents_are_checked() {
        assert!(checked(&tongue()));
        let tentacle = Model::build(&tentacle::tentacle(), ExciterMode::File).unwrap();
        assert!(!checked(&tentacle) && Compression::new(&tentacle).is_none());
    }

    /// The trilinear map's J at the Gauss points against the deformation
    /// gradients', on a deformed tongue; and the kept J of an accepted
    /// step serve as the next step's start.
    #[test]
    fn the_fast_jacobians_are_the_deformation_gradients() {
        let model = tongue();
        // a smooth non-affine map (a shear, a squeeze, a bend)
        let q: Vec<_> = (model.rest.iter())
            .map(|x| {
                Vector3::new(
                    x.x + 0.05 * x.y + 2.0 * x.x * x.x,
                    0.97 * x.y,
                    x.z + 0.04 * x.x,
                )
            })
            .collect();
        let mut check = Compression::new(&model).unwrap();
        let mut fast = Vec::new();
        check.jacobians_into(&model, &q, &mut fast);
        let mut k = 0;
        for el in &model.elements {
            let x: Vec<_> = el.nodes.iter().map(|&n| q[n]).collect();
            for qp in &el.quadrature {
                let j = deformation_gradient(qp, &x).determinant();
                assert!(
                    (fast[k] - j).abs() <= 1e-12 * j.abs(),
                    "{} against {j}",
                    fast[k]
                );
                k += 1;
            }
        }
        assert_eq!(check.crushed(&model, &model.rest, &q), None);
        assert_eq!(check.at, q);
        assert_eq!(check.jacobians, fast);
    }

    /// Regression (review, session 22): a check refused from other
    /// positions than the last accepted end left that end marked as the
    /// owner of the other start's J, so a step from it that moves nothing
    /// was refused (ratio 0.9 / 1.5³).
    #[test]
    fn a_refused_check_from_elsewhere_does_not_leave_its_start_jacobians_to_another() {
        let model = tongue();
        let c = model.rest.iter().sum::<Vector3<f64>>() / model.rest.len() as f64;
        let inflated: Vec<_> = model.rest.iter().map(|x| c + (x - c) * 1.5).collect();
        let squeezed: Vec<_> = (model.rest.iter())
            .map(|x| Vector3::new(x.x, 0.9 * x.y, x.z))
            .collect();
        let mut check = Compression::new(&model).unwrap();
        assert_eq!(check.crushed(&model, &model.rest, &squeezed), None);
        assert!(check.crushed(&model, &inflated, &model.rest).is_some());
        assert_eq!(check.crushed(&model, &squeezed, &squeezed), None);
    }

    /// A rigid motion and a mild squeeze pass; one node pushed far into
    /// its element is found, with the element it belongs to.
    #[test]
    fn the_most_compressed_point_is_found() {
        let model = tongue();
        let crushed = |q0: &[Vector3<f64>], q1: &[Vector3<f64>]| {
            Compression::new(&model).unwrap().crushed(&model, q0, q1)
        };
        let q0 = model.rest.clone();
        let moved: Vec<_> = q0
            .iter()
            .map(|x| Vector3::new(-x.y, x.x, x.z + 0.01))
            .collect();
        assert_eq!(crushed(&q0, &moved), None);
        let squeezed: Vec<_> = q0
            .iter()
            .map(|x| Vector3::new(x.x, 0.9 * x.y, x.z))
            .collect();
        assert_eq!(crushed(&q0, &squeezed), None);
        let el = &model.elements[100];
        let (a, b) = (el.nodes[0], el.nodes[6]);
        let mut pushed = q0.clone();
        pushed[a] += 0.9 * (q0[b] - q0[a]);
        let (e, ratio) = crushed(&q0, &pushed).expect("a crushed point");
        assert!(ratio < MIN_JACOBIAN_RATIO, "{ratio}");
        assert!(model.elements[e].nodes.contains(&a));
        pushed[a].x = f64::NAN;
        assert!(crushed(&q0, &pushed).unwrap().1.is_nan());
    }

    /// The bound is 0.7 (module doc: 0.5 let steps through whose next
    /// matrix could not be factorised): a uniform squeeze to 0.69 is
    /// refused with its ratio, one to 0.71 passes.
    #[test]
    fn a_squeeze_is_refused_just_below_the_bound_and_passes_just_above() {
        let model = tongue();
        let squeezed = |s: f64| -> Vec<_> {
            (model.rest.iter())
                .map(|x| Vector3::new(x.x, s * x.y, x.z))
                .collect()
        };
        let crushed = |s: f64| {
            Compression::new(&model)
                .unwrap()
                .crushed(&model, &model.rest, &squeezed(s))
        };
        let below = 0.69;
        let (_, ratio) = crushed(below).expect("refused below the bound");
        assert!((ratio - below).abs() < 1e-12, "{ratio}");
        assert_eq!(crushed(0.71), None);
    }

    /// Of several points below the bound, the most compressed one is named.
    #[test]
    fn the_worst_of_several_crushed_points_is_named() {
        let model = tongue();
        let q0 = model.rest.clone();
        let mut pushed = q0.clone();
        for (e, depth) in [(100, 0.5), (200, 0.9), (300, 0.7)] {
            let el = &model.elements[e];
            let (a, b) = (el.nodes[0], el.nodes[6]);
            pushed[a] += depth * (q0[b] - q0[a]);
        }
        let mut check = Compression::new(&model).unwrap();
        let (mut j0, mut j1) = (Vec::new(), Vec::new());
        check.jacobians_into(&model, &q0, &mut j0);
        check.jacobians_into(&model, &pushed, &mut j1);
        let mut k = 0;
        let mut worst = (usize::MAX, f64::INFINITY);
        for (e, el) in model.elements.iter().enumerate() {
            for _ in 0..el.quadrature.len() {
                if j0[k] > 0.0 && j1[k] / j0[k] < worst.1 {
                    worst = (e, j1[k] / j0[k]);
                }
                k += 1;
            }
        }
        assert!(worst.1 < 0.5, "{worst:?}");
        assert_eq!(check.crushed(&model, &q0, &pushed), Some(worst));
    }
}
