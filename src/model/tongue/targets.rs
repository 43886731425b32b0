//! Target sets of the tongue.
//!
//! - `tip14`: the 14 tongue-tip nodes of `upbend_final.txt`, in the file's
//!   column order. The converter finds, for each column, the mesh node whose
//!   rest position equals the column's t = 0 value (to [`MATCH_TOLERANCE`]),
//!   and checks that these are exactly the published tip rule's nodes: the
//!   free surface nodes with x ≤ 0.06 m and z ≥ 0.089313537 m (ArtiSynth
//!   `TongueInvDemo.isTipNode`), ids [`TIP14_IDS`].
//! - `tip40`: the 40 most anterior free surface nodes — surface nodes (on a
//!   boundary face, see [`super::mesh`]) not attached to a frame, sorted by
//!   x ascending (x points backward, so the smallest x is the most
//!   anterior), ties by node index, the first 40. It holds the 14 tip
//!   nodes (they are the 14 most anterior) and the anterior dorsum and
//!   sides behind them, x ≤ 0.0768 m. Attached nodes are left out: the
//!   jaw-attached genioglossus insertion (x ≥ 0.0757 m) would otherwise be
//!   among the 40. The cut falls between the mirror twins 152 (kept) and 565
//!   (0-based, equal x), so the set is symmetric but for that one node.

#![forbid(unsafe_code)]

use super::trajectory::KnotTrajectory;
use std::collections::BTreeSet;

/// The published 1-based `tongue.node` ids of the 14 tip nodes, in the
/// column order of `upbend_final.txt`.
pub const TIP14_IDS: [usize; 14] = [
    339, 340, 341, 342, 920, 360, 927, 362, 752, 753, 754, 755, 773, 775,
];
/// m: the tip rule's bound x ≤ 0.06 m.
pub const TIP_MAX_X: f64 = 0.06;
/// m: the tip rule's bound z ≥ 0.089313537 m (the value of the published demo).
pub const TIP_MIN_Z: f64 = 0.089313537;
/// m: a trajectory column matches a node when their positions differ by at
/// most this (1e-12 m, far below the 1e-8 m printing precision of the files).
pub const MATCH_TOLERANCE: f64 = 1e-12;
/// Number of nodes of `tip40`.
pub const TIP40_COUNT: usize = 40;

/// The `tip14` node indices in trajectory column order (see the module docs).
pub fn tip14(
    nodes: &[[f64; 3]],
    trajectory: &KnotTrajectory,
    surface: &BTreeSet<usize>,
    attached: &BTreeSet<usize>,
) -> Result<Vec<usize>, String> {
    let mut out = Vec::new();
    for (i, p) in trajectory.knots[0].iter().enumerate() {
        let matches: Vec<usize> = (0..nodes.len())
            .filter(|&n| (0..3).all(|c| (nodes[n][c] - p[c]).abs() <= MATCH_TOLERANCE))
            .collect();
        match matches[..] {
            [n] => out.push(n),
            _ => {
                return Err(format!(
                    "upbend_final.txt point {i}: {} nodes at its t = 0 position {p:?}",
                    matches.len()
                ))
            }
        }
    }
    let rule: BTreeSet<usize> = surface
        .iter()
        .copied()
        .filter(|n| !attached.contains(n) && nodes[*n][0] <= TIP_MAX_X && nodes[*n][2] >= TIP_MIN_Z)
        .collect();
    if out.iter().copied().collect::<BTreeSet<_>>() != rule || out.len() != rule.len() {
        return Err(format!(
            "the trajectory's nodes {out:?} are not the tip rule's nodes {rule:?}"
        ));
    }
    Ok(out)
}

/// The `tip40` node indices (see the module docs), in selection order.
pub fn tip40(
    nodes: &[[f64; 3]],
    surface: &BTreeSet<usize>,
    attached: &BTreeSet<usize>,
) -> Vec<usize> {
    let mut free: Vec<usize> = surface
        .iter()
        .copied()
        .filter(|n| !attached.contains(n))
        .collect();
    free.sort_by(|&a, &b| nodes[a][0].total_cmp(&nodes[b][0]).then(a.cmp(&b)));
    free.truncate(TIP40_COUNT);
    free
}
