//! Isoparametric finite elements: shape functions, rest-state quadrature,
//! deformation gradients, internal forces, stiffness and volumes.
//!
//! With rest nodal positions `X_a` (m), current positions `x_a` (m) and
//! shape functions `N_a(ξ)` of the natural coordinates `ξ`:
//!
//! ```text
//! X(ξ) = Σ_a N_a(ξ) X_a,     J0 = ∂X/∂ξ = Σ_a X_a ⊗ ∂N_a/∂ξ
//! ∂N_a/∂X = J0^(−T) ∂N_a/∂ξ  (1/m),  quadrature weight w = w_Gauss det J0 (m^3)
//! F = Σ_a x_a ⊗ ∂N_a/∂X      (dimensionless)
//! W_e = Σ_q w_q W(F_q)       (J)
//! f_a = −∂W_e/∂x_a = −Σ_q w_q P_q ∂N_a/∂X   (N)
//! K_ab = ∂²W_e/∂x_a∂x_b: K[(a,i),(b,k)] = Σ_q w_q Σ_jl (∂P_ij/∂F_kl) ∂N_a/∂X_j ∂N_b/∂X_l   (N/m)
//! V = Σ_q w_q det F_q (m^3),   ∂V/∂x_a = Σ_q w_q cof(F_q) ∂N_a/∂X   (m^2)
//! ```
//!
//! Element kinds (see [`hex8`], [`tet4`]): the trilinear 8-node hexahedron
//! (ANSYS/VTK node order, 2×2×2 Gauss points) and the linear 4-node
//! tetrahedron (1 point). Stiffness degrees of freedom are numbered
//! `3 * local_node + component`.

#![forbid(unsafe_code)]

mod embedding;
mod force;
pub mod hex8;
mod quadrature;
#[cfg(test)]
pub(crate) mod testing;
pub mod tet4;
mod volume;

pub use embedding::natural_coordinates;
pub(crate) use force::{element_matrices, upper_entries, Scatter, NOT_STORED};
pub use force::{internal_force, internal_force_and_volume};
pub use quadrature::{rest_quadrature, DEGENERATE_RELATIVE_VOLUME};
pub use volume::{
    exact_volume, exact_volume_and_gradient, min_det_f, volume, volume_and_gradient,
    volume_gradient,
};

use nalgebra::{Matrix3, Vector3};

/// Largest node count of any element kind.
pub const MAX_NODES: usize = 8;

/// The kind of an element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ElementKind {
    /// Trilinear hexahedron, natural coordinates `ξ ∈ [−1, 1]³`.
    Hex8,
    /// Linear tetrahedron, natural coordinates `ξ_i ≥ 0`, `Σ ξ_i ≤ 1`.
    Tet4,
}

impl ElementKind {
    /// Number of nodes.
    pub const fn n_nodes(self) -> usize {
        match self {
            ElementKind::Hex8 => 8,
            ElementKind::Tet4 => 4,
        }
    }

    /// Natural coordinates of the nodes, in node order.
    pub fn node_natural_coordinates(self) -> &'static [[f64; 3]] {
        match self {
            ElementKind::Hex8 => &hex8::NODES,
            ElementKind::Tet4 => &tet4::NODES,
        }
    }

    /// The natural coordinates of the element centre.
    pub const fn natural_center(self) -> [f64; 3] {
        match self {
            ElementKind::Hex8 => [0.0; 3],
            ElementKind::Tet4 => [0.25; 3],
        }
    }

    /// The quadrature rule `(ξ, Gauss weight)` used by [`rest_quadrature`]:
    /// 2×2×2 Gauss for Hex8 (point `q` nearest node `q`), centroid for Tet4.
    pub fn quadrature_rule(self) -> &'static [([f64; 3], f64)] {
        match self {
            ElementKind::Hex8 => &quadrature::HEX8_GAUSS_2X2X2,
            ElementKind::Tet4 => &quadrature::TET4_CENTROID,
        }
    }

    /// Shape function values `N_a(ξ)` written into `out[..n_nodes]`.
    pub fn shape_into(self, xi: [f64; 3], out: &mut [f64]) {
        match self {
            ElementKind::Hex8 => hex8::shape(xi, out),
            ElementKind::Tet4 => tet4::shape(xi, out),
        }
    }

    /// Shape function values `N_a(ξ)` (length `n_nodes`).
    pub fn shape(self, xi: [f64; 3]) -> Vec<f64> {
        let mut out = vec![0.0; self.n_nodes()];
        self.shape_into(xi, &mut out);
        out
    }

    /// Natural gradients `∂N_a/∂ξ` written into `out[..n_nodes]`.
    pub fn shape_grad_natural_into(self, xi: [f64; 3], out: &mut [Vector3<f64>]) {
        match self {
            ElementKind::Hex8 => hex8::shape_grad(xi, out),
            ElementKind::Tet4 => tet4::shape_grad(out),
        }
    }

    /// Natural gradients `∂N_a/∂ξ` (length `n_nodes`).
    pub fn shape_grad_natural(self, xi: [f64; 3]) -> Vec<Vector3<f64>> {
        let mut out = vec![Vector3::zeros(); self.n_nodes()];
        self.shape_grad_natural_into(xi, &mut out);
        out
    }

    /// Whether `ξ` lies in the reference element, allowing `tol` (in
    /// natural units) outside it.
    pub fn contains_natural(self, xi: [f64; 3], tol: f64) -> bool {
        match self {
            ElementKind::Hex8 => xi.iter().all(|c| c.abs() <= 1.0 + tol),
            ElementKind::Tet4 => {
                xi.iter().all(|&c| c >= -tol) && xi[0] + xi[1] + xi[2] <= 1.0 + tol
            }
        }
    }
}

/// One quadrature point at rest.
#[derive(Clone, Debug)]
pub struct QuadPoint {
    /// Gauss weight × `det J0`, m^3.
    pub weight: f64,
    /// `N_a` at the point.
    pub shape: Vec<f64>,
    /// `∂N_a/∂X` at the point, 1/m.
    pub grad: Vec<Vector3<f64>>,
}

/// Why a rest element cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub enum GeometryError {
    /// `det J0 <= 0` at quadrature point `point`.
    Inverted { point: usize, det: f64 },
    /// The volume (m^3) is ~0 relative to the bounding box, or not finite.
    Degenerate { volume: f64 },
    /// The node count does not match the element kind.
    WrongNodeCount {
        kind: ElementKind,
        expected: usize,
        got: usize,
    },
}

impl std::fmt::Display for GeometryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GeometryError::Inverted { point, det } => write!(
                f,
                "inverted element: det J0 = {det:e} <= 0 at quadrature point {point}"
            ),
            GeometryError::Degenerate { volume } => write!(
                f,
                "degenerate element: volume {volume:e} m^3 is ~0 relative to its bounding box"
            ),
            GeometryError::WrongNodeCount {
                kind,
                expected,
                got,
            } => write!(f, "{kind:?} element needs {expected} nodes, got {got}"),
        }
    }
}

impl std::error::Error for GeometryError {}

/// Deformation gradient `F = Σ_a x_a ⊗ ∂N_a/∂X` at a quadrature point.
#[inline(always)]
pub fn deformation_gradient(qp: &QuadPoint, x: &[Vector3<f64>]) -> Matrix3<f64> {
    debug_assert_eq!(qp.grad.len(), x.len());
    let mut f = Matrix3::zeros();
    for (xa, ga) in x.iter().zip(&qp.grad) {
        f += xa * ga.transpose();
    }
    f
}
