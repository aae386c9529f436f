//! Building the wide BVH: obvhs' binary BVH (PLOC, Meister & Bittner 2018, with
//! reinsertion optimisation and SAH leaf collapsing — the same tree obvhs' CWBVH is made
//! from) collapsed top-down into 8-wide nodes.
//!
//! The collapse is Embree's (`BVHNBuilder`, and Wald et al. 2008 §3): a node starts with
//! its binary children and repeatedly opens the inner child of largest surface area into
//! its two children until it has eight or only leaves remain. Opening the largest box
//! first minimises the expected number of node visits under the SAH's uniform-ray model.
//! Leaves keep obvhs' SAH-collapsed triangle runs (at most [`MAX_LEAF_TRIS`]); a leaf
//! word numbers the leaf, whose triangles become one [`super::triangle::Tri4`] packet.

use super::node::{LEAF_BIT, MAX_FIRST, MAX_LEAF, Node8, WIDTH, leaf};
use obvhs::{BvhBuildParams, bvh2::Bvh2, triangle::Triangle};
use std::time::Duration;

/// Leaf size cap handed to obvhs' SAH leaf collapser: one leaf is one four-lane
/// triangle packet ([`super::triangle::Tri4`]).
pub const MAX_LEAF_TRIS: u32 = 4;

/// The collapsed tree: nodes (root at 0), the leaves their leaf words number (each a run
/// `first .. first + count` of `order`), and `order`: for position `i`, the input index
/// of the triangle there.
pub struct Collapsed {
    pub nodes: Vec<Node8>,
    pub leaves: Vec<(u32, u32)>,
    pub order: Vec<u32>,
    /// Levels of nodes on the longest root-to-leaf path (1 for a root holding leaves only).
    pub depth: u32,
}

/// Builds over non-empty `tris`; `Err` names the limit a scene exceeds.
pub fn build(tris: &[Triangle]) -> Result<Collapsed, String> {
    if tris.len() > MAX_FIRST as usize + 1 {
        return Err(format!(
            "{} triangles: the wide BVH addresses at most {}",
            tris.len(),
            MAX_FIRST as u64 + 1
        ));
    }
    let params = BvhBuildParams {
        max_prims_per_leaf: MAX_LEAF_TRIS,
        ..BvhBuildParams::medium_build()
    };
    let bvh2 = obvhs::bvh2::builder::build_bvh2_from_tris(tris, params, &mut Duration::default());
    Ok(collapse(&bvh2))
}

fn half_area(b: &Bvh2, i: u32) -> f32 {
    b.nodes[i as usize].aabb().half_area()
}

fn is_leaf(b: &Bvh2, i: u32) -> bool {
    b.nodes[i as usize].is_leaf()
}

/// A binary node to turn into a wide node: its index, the parent wide node and lane to
/// link it from (none for the root), and the depth of the wide node.
type Work = (u32, Option<(u32, usize)>, u32);

/// Collapses a binary tree (root at 0) into 8-wide nodes, iteratively (no recursion, so a
/// degenerate deep tree cannot overflow the thread stack).
pub fn collapse(b: &Bvh2) -> Collapsed {
    let mut nodes: Vec<Node8> = Vec::with_capacity(b.nodes.len() / 4 + 1);
    let mut work: Vec<Work> = vec![(0, None, 1)];
    let mut leaves: Vec<(u32, u32)> = Vec::new();
    let mut depth = 0;
    while let Some((bi, parent, level)) = work.pop() {
        let wi = nodes.len() as u32;
        nodes.push(Node8::EMPTY);
        if let Some((p, lane)) = parent {
            nodes[p as usize].child[lane] = wi;
        }
        depth = depth.max(level);
        let mut kids = [0u32; WIDTH];
        let mut n = if is_leaf(b, bi) {
            kids[0] = bi;
            1
        } else {
            let f = b.nodes[bi as usize].first_index;
            kids[..2].copy_from_slice(&[f, f + 1]);
            2
        };
        while n < WIDTH {
            let mut pick: Option<usize> = None;
            for (k, &c) in kids[..n].iter().enumerate() {
                if !is_leaf(b, c) && pick.is_none_or(|p| half_area(b, c) > half_area(b, kids[p])) {
                    pick = Some(k);
                }
            }
            let Some(k) = pick else { break };
            let f = b.nodes[kids[k] as usize].first_index;
            kids[k] = f;
            kids[n] = f + 1;
            n += 1;
        }
        for (lane, &c) in kids[..n].iter().enumerate() {
            let node = &b.nodes[c as usize];
            let bb = node.aabb();
            nodes[wi as usize].set_box(lane, bb.min.into(), bb.max.into());
            if node.is_leaf() {
                assert!(
                    node.prim_count <= MAX_LEAF,
                    "obvhs leaf of {} triangles (capped at {MAX_LEAF_TRIS})",
                    node.prim_count
                );
                nodes[wi as usize].child[lane] = leaf(leaves.len() as u32, node.prim_count);
                leaves.push((node.first_index, node.prim_count));
            } else {
                work.push((c, Some((wi, lane)), level + 1));
            }
        }
    }
    debug_assert!(nodes.iter().all(|n| {
        n.child
            .iter()
            .all(|&c| c & LEAF_BIT != 0 || (c as usize) < b.nodes.len())
    }));
    Collapsed {
        nodes,
        leaves,
        order: b.primitive_indices.clone(),
        depth,
    }
}
