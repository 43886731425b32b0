//! The tongue mesh: node numbering, the styloid points, element rest
//! volumes, boundary faces and surface nodes.
//!
//! Model node indices: 0..946 are the nodes of `tongue.node` (index = id − 1),
//! 946 is the left styloid point (`Fibers.mac` node 4037, STY_L, y < 0) and
//! 947 the right one (node 4042, STY_R, y > 0). The styloid points belong to
//! no element; they are attached to the frame `styloid`, so they need no mass.
//!
//! Element rest volume (m³): V_e = Σ_q w_q with the 2×2×2 Gauss weights
//! w_q = w_Gauss det J0 of [`crate::element::rest_quadrature`], exact for
//! the trilinear hexahedron.
//!
//! A boundary face is a hexahedron face (4 nodes, as a set) used by exactly
//! one element; a surface node is a node of a boundary face. The faces of
//! the two voids (see `models/tongue/README.md`) are boundary faces too.

#![forbid(unsafe_code)]

use super::source::AnsysNode;
use crate::element::{self, ElementKind};
use nalgebra::Vector3;
use std::collections::{BTreeMap, BTreeSet};

/// Number of nodes of `tongue.node`.
pub const MESH_NODES: usize = 946;

/// A styloid point: the fixed origin of the styloglossus fibres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Styloid {
    /// The node id `Fibers.mac` uses for it.
    pub ansys: AnsysNode,
    /// The muscle whose fibres end there.
    pub muscle: &'static str,
    /// Rest position, m: (0.144246, ±0.041761, 0.130712), the values of the
    /// published model's data README; the sign of y is the side of the
    /// muscle (left = −y).
    pub position: [f64; 3],
}

/// The two styloid points, in model node order (946, 947).
pub const STYLOIDS: [Styloid; 2] = [
    Styloid {
        ansys: 4037,
        muscle: "STY_L",
        position: [0.144246, -0.041761, 0.130712],
    },
    Styloid {
        ansys: 4042,
        muscle: "STY_R",
        position: [0.144246, 0.041761, 0.130712],
    },
];

/// The model node index of an ANSYS node id of `Fibers.mac`.
pub fn model_node(ansys: AnsysNode) -> Option<usize> {
    match ansys {
        1..=MESH_NODES => Some(ansys - 1),
        _ => STYLOIDS
            .iter()
            .position(|s| s.ansys == ansys)
            .map(|k| MESH_NODES + k),
    }
}

/// Hexahedron faces as local node indices (standard trilinear order).
pub const HEX_FACES: [[usize; 4]; 6] = [
    [0, 1, 2, 3],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [1, 2, 6, 5],
    [2, 3, 7, 6],
    [3, 0, 4, 7],
];

/// Rest volume of every hexahedron, m³; an error names an element with a
/// non-positive Jacobian at a Gauss point.
pub fn element_volumes(nodes: &[[f64; 3]], hexes: &[[usize; 8]]) -> Result<Vec<f64>, String> {
    hexes
        .iter()
        .enumerate()
        .map(|(e, hex)| {
            let x: Vec<Vector3<f64>> = hex.iter().map(|&n| Vector3::from(nodes[n])).collect();
            let q = element::rest_quadrature(ElementKind::Hex8, &x)
                .map_err(|g| format!("element {e} (tongue.elem id {}): {g}", e + 1))?;
            Ok(element::volume(&q, &x))
        })
        .collect()
}

/// For each node, the elements that contain it (ascending).
pub fn node_elements(hexes: &[[usize; 8]], n_nodes: usize) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new(); n_nodes];
    for (e, hex) in hexes.iter().enumerate() {
        for &n in hex {
            out[n].push(e);
        }
    }
    out
}

/// The boundary faces (sorted node sets) and, for each face, how many
/// elements use it.
fn face_counts(hexes: &[[usize; 8]]) -> BTreeMap<[usize; 4], usize> {
    let mut count = BTreeMap::new();
    for hex in hexes {
        for f in HEX_FACES {
            let mut key = f.map(|a| hex[a]);
            key.sort_unstable();
            *count.entry(key).or_insert(0) += 1;
        }
    }
    count
}

/// The faces used by exactly one element, as sorted node sets.
pub fn boundary_faces(hexes: &[[usize; 8]]) -> Vec<[usize; 4]> {
    face_counts(hexes)
        .into_iter()
        .filter(|&(_, c)| c == 1)
        .map(|(f, _)| f)
        .collect()
}

/// The nodes of the boundary faces.
pub fn surface_nodes(hexes: &[[usize; 8]]) -> BTreeSet<usize> {
    boundary_faces(hexes).into_iter().flatten().collect()
}

/// The largest number of elements sharing one face (2 in a conforming mesh).
pub fn max_face_sharing(hexes: &[[usize; 8]]) -> usize {
    face_counts(hexes).into_values().max().unwrap_or(0)
}
