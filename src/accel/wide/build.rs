//! Building the wide BVH: obvhs' binary BVH (PLOC, Meister & Bittner 2018, with
//! reinsertion optimisation and SAH leaf collapsing — the same tree obvhs' CWBVH is made
//! from) collapsed top-down into 8-wide nodes.
//!
//! The collapse is Embree's (`BVHNBuilder`, and Wald et al. 2008 §3): a node starts with
//! its binary children and repeatedly opens the inner child of largest surface area into
//! its two children until it has eight or only leaves remain. Opening the largest box
//! first minimises the expected number of node visits under the SAH's uniform-ray model.
//! Leaves keep obvhs' SAH-collapsed triangle runs (at most [`MAX_LEAF_TRIS`]); a leaf
//! word holds the leaf's first [`super::triangle::Tri4`] packet and its triangle count
//! (its triangles fill `⌈count / 4⌉` consecutive packets). Inputs over [`CHUNK_TRIS`]
//! are split into parts first, which bounds the build's memory ([`build`]).

use super::node::{LEAF_BIT, MAX_FIRST, MAX_LEAF, Node8, WIDTH, leaf, leaf_range};
use obvhs::{BvhBuildParams, bvh2::Bvh2, triangle::Triangle};
use std::time::Duration;

/// Leaf size cap handed to obvhs' SAH leaf collapser: a leaf is one or two four-lane
/// triangle packets ([`super::triangle::Tri4`]), consecutive in memory.
pub const MAX_LEAF_TRIS: u32 = 8;

/// obvhs' `collapse_traversal_cost` (a node visit in units of one primitive test) for
/// its SAH leaf collapser: its `medium_build` value. Measured on each scene's captured
/// rays (CPU-s, alternated with cwbvh, loaded 2-core EPYC): with leaves of ≤ 8, cost 5
/// gave large-mesh ≈ 3 % more rays/s than 3 (within the noise) but cbox 15–25 % fewer
/// (two packets per leaf on a 38-triangle box), bunny_envmap the same; ≤ 8 at cost 3
/// against ≤ 4 at cost 3: large-mesh +6 %, cbox −2 %, BVH 66 MB instead of 76.
pub const COLLAPSE_TRAVERSAL_COST: f32 = 3.0;

/// The collapsed tree: nodes (root at 0), the leaves their leaf words number (each a run
/// `first .. first + count` of `order`), and `order`: for position `i`, the input index
/// of the triangle there.
pub struct Collapsed {
    pub nodes: Vec<Node8>,
    /// Per leaf, in packet order: its run `(first, count)` of `order`. Leaf `k` starts
    /// at packet `Σ_{j<k} ⌈count_j / 4⌉`, the index its leaf word holds.
    pub leaves: Vec<(u32, u32)>,
    /// Four-lane packets the leaves fill.
    pub packets: u32,
    pub order: Vec<u32>,
    /// Levels of nodes on the longest root-to-leaf path (1 for a root holding leaves only).
    pub depth: u32,
}

/// Largest triangle count built as one obvhs binary BVH. Larger inputs are cut into
/// eight parts first (see [`build`]), so the binary build's temporaries — 2n of obvhs'
/// 48-byte `Bvh2Node`s plus two n-node PLOC buffers, about 200 bytes per triangle, the
/// peak of the whole render on a large mesh — scale with a part, not with the scene.
pub const CHUNK_TRIS: usize = 1 << 18;

/// Builds over non-empty `tris`; `Err` names the limit a scene exceeds.
///
/// Up to [`CHUNK_TRIS`] triangles: obvhs' PLOC binary BVH collapsed into 8-wide nodes.
/// Beyond: the triangles are split into eight parts by three levels of object-median
/// splits along the longest axis of the centroids' bounds (the top of a median-split
/// BVH, pbrt-v4's `SplitMethod::Middle`/`EqualCounts` family; the parts are disjoint
/// sets of triangles, so the tree stays exact), each part is built recursively, and a
/// root node holds the eight part roots. This bounds the peak memory of the build by a
/// part's binary BVH (issue #15: ≤ 250 MiB per million triangles for the whole render)
/// at the cost of one median-split level at the top of the tree. The split key is the
/// centroid coordinate with the input index as tie-break, a total order, so the parts —
/// and the tree — are a function of the input alone.
pub fn build(tris: &[Triangle]) -> Result<Collapsed, String> {
    build_chunked(tris, CHUNK_TRIS)
}

/// [`build`] with parts of at most `chunk` triangles (tests use small ones).
pub fn build_chunked(tris: &[Triangle], chunk: usize) -> Result<Collapsed, String> {
    if tris.len() > MAX_FIRST as usize + 1 {
        return Err(format!(
            "{} triangles: the wide BVH addresses at most {}",
            tris.len(),
            MAX_FIRST as u64 + 1
        ));
    }
    if tris.len() <= chunk {
        return Ok(collapse(&build_bvh2(tris)));
    }
    let mut ids: Vec<u32> = (0..tris.len() as u32).collect();
    let mut out = Collapsed {
        nodes: Vec::new(),
        leaves: Vec::new(),
        packets: 0,
        order: Vec::with_capacity(tris.len()),
        depth: 0,
    };
    build_split(tris, &mut ids, chunk, &mut out);
    Ok(out)
}

/// obvhs' binary BVH over `tris` (PLOC, medium quality, leaves of at most
/// [`MAX_LEAF_TRIS`]).
fn build_bvh2(tris: &[Triangle]) -> Bvh2 {
    let params = BvhBuildParams {
        max_prims_per_leaf: MAX_LEAF_TRIS,
        collapse_traversal_cost: COLLAPSE_TRAVERSAL_COST,
        ..BvhBuildParams::medium_build()
    };
    obvhs::bvh2::builder::build_bvh2_from_tris(tris, params, &mut Duration::default())
}

/// Appends the wide tree over the triangles `ids` (input indices) to `out`; returns its
/// root node's index and its depth in node levels.
fn build_split(
    tris: &[Triangle],
    ids: &mut [u32],
    chunk: usize,
    out: &mut Collapsed,
) -> (u32, u32) {
    if ids.len() <= chunk {
        let part: Vec<Triangle> = ids.iter().map(|&i| tris[i as usize]).collect();
        let c = collapse(&build_bvh2(&part));
        drop(part);
        let (node_off, leaf_off, order_off) =
            (out.nodes.len() as u32, out.packets, out.order.len() as u32);
        out.nodes.extend(c.nodes.iter().map(|n| {
            let mut n = *n;
            for w in &mut n.child {
                *w = if *w & LEAF_BIT != 0 {
                    let (l, count) = leaf_range(*w);
                    if count == 0 {
                        *w
                    } else {
                        leaf(l + leaf_off, count)
                    }
                } else {
                    *w + node_off
                };
            }
            n
        }));
        out.leaves
            .extend(c.leaves.iter().map(|&(f, n)| (f + order_off, n)));
        out.packets += c.packets;
        out.order.extend(c.order.iter().map(|&i| ids[i as usize]));
        out.depth = out.depth.max(c.depth);
        return (node_off, c.depth);
    }
    let root = out.nodes.len() as u32;
    out.nodes.push(Node8::EMPTY);
    let mut parts: Vec<&mut [u32]> = vec![ids];
    for _ in 0..3 {
        parts = parts
            .into_iter()
            .flat_map(|p| {
                let (a, b) = median_split(tris, p);
                [a, b]
            })
            .collect();
    }
    let mut depth = 0;
    for (lane, p) in parts.into_iter().enumerate() {
        let (child, d) = build_split(tris, p, chunk, out);
        depth = depth.max(d + 1);
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        let c = &out.nodes[child as usize];
        for a in 0..3 {
            for k in 0..WIDTH {
                lo[a] = lo[a].min(c.bounds[2 * a][k]);
                hi[a] = hi[a].max(c.bounds[2 * a + 1][k]);
            }
        }
        let r = &mut out.nodes[root as usize];
        r.set_box(lane, lo, hi);
        r.child[lane] = child;
    }
    out.depth = out.depth.max(depth);
    (root, depth)
}

/// Splits `ids` at its median along the longest axis of its centroids' bounds (key:
/// the vertex sum on that axis, then the input index).
fn median_split<'a>(tris: &[Triangle], ids: &'a mut [u32]) -> (&'a mut [u32], &'a mut [u32]) {
    let key = |i: u32, a: usize| {
        let t = &tris[i as usize];
        t.v0[a] + t.v1[a] + t.v2[a]
    };
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for &i in ids.iter() {
        for a in 0..3 {
            let k = key(i, a);
            lo[a] = lo[a].min(k);
            hi[a] = hi[a].max(k);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])).then(b.cmp(&a)))
        .unwrap_or(0);
    let mid = ids.len() / 2;
    ids.select_nth_unstable_by(mid, |&x, &y| {
        key(x, axis).total_cmp(&key(y, axis)).then(x.cmp(&y))
    });
    ids.split_at_mut(mid)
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
    let mut packets = 0u32;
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
                    node.prim_count <= MAX_LEAF.min(MAX_LEAF_TRIS),
                    "obvhs leaf of {} triangles (capped at {MAX_LEAF_TRIS})",
                    node.prim_count
                );
                nodes[wi as usize].child[lane] = leaf(packets, node.prim_count);
                leaves.push((node.first_index, node.prim_count));
                packets += node.prim_count.div_ceil(4);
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
        packets,
        order: b.primitive_indices.clone(),
        depth,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    fn soup(n: usize) -> Vec<Triangle> {
        let mut rng = SmallRng::seed_from_u64(23);
        (0..n)
            .map(|_| {
                let c = [0; 3].map(|_| rng.random_range(0.0f32..1.0));
                let mut v = || {
                    glam::Vec3A::from([0, 1, 2].map(|a| c[a] + rng.random_range(-0.02f32..0.02)))
                };
                Triangle {
                    v0: v(),
                    v1: v(),
                    v2: v(),
                }
            })
            .collect()
    }

    /// Walks the tree from the root: every lane box contains what it points at (a child
    /// node's lane boxes, a leaf's triangles), every triangle is in exactly one leaf, the
    /// leaf words number the packets in order, and `depth` is the longest path.
    fn check(tris: &[Triangle], c: &Collapsed) {
        let mut seen = vec![0u32; tris.len()];
        let mut leaf_at = std::collections::HashMap::new();
        let mut p = 0;
        for &(first, count) in &c.leaves {
            leaf_at.insert(p, (first, count));
            p += count.div_ceil(4);
        }
        assert_eq!(p, c.packets);
        let inside = |n: &Node8, lane: usize, q: [f32; 3]| {
            (0..3).all(|a| n.bounds[2 * a][lane] <= q[a] && q[a] <= n.bounds[2 * a + 1][lane])
        };
        let mut stack = vec![(0u32, 1u32)];
        let mut depth = 0;
        while let Some((ni, level)) = stack.pop() {
            depth = depth.max(level);
            let n = &c.nodes[ni as usize];
            for lane in 0..WIDTH {
                let w = n.child[lane];
                if w & LEAF_BIT == 0 {
                    let k = &c.nodes[w as usize];
                    for kl in (0..WIDTH).filter(|&kl| k.bounds[0][kl] <= k.bounds[1][kl]) {
                        for corner in [0, 1] {
                            let q = [0, 1, 2].map(|a| k.bounds[2 * a + corner][kl]);
                            assert!(inside(n, lane, q), "node {ni} lane {lane}");
                        }
                    }
                    stack.push((w, level + 1));
                } else if leaf_range(w).1 > 0 {
                    let (packet, count) = leaf_range(w);
                    let (first, n_tris) = leaf_at[&packet];
                    assert_eq!(count, n_tris);
                    for &i in &c.order[first as usize..(first + count) as usize] {
                        seen[i as usize] += 1;
                        let t = &tris[i as usize];
                        for v in [t.v0, t.v1, t.v2] {
                            assert!(inside(n, lane, v.into()), "triangle {i} outside its leaf");
                        }
                    }
                }
            }
        }
        assert!(
            seen.iter().all(|&k| k == 1),
            "a triangle missing or repeated"
        );
        assert_eq!(depth, c.depth);
    }

    /// The split build (parts of 40 triangles over 3 000: two levels of eight-way
    /// median splits above the parts' own trees) and the direct one are both well-formed
    /// trees over every triangle once; the split one adds its levels on top.
    #[test]
    fn split_build_is_a_well_formed_tree_over_every_triangle() {
        let tris = soup(3000);
        let direct = build_chunked(&tris, tris.len()).unwrap();
        check(&tris, &direct);
        let split = build_chunked(&tris, 40).unwrap();
        check(&tris, &split);
        assert!(split.depth >= 3, "{} levels", split.depth);
        assert!(
            split.nodes[0].child.iter().all(|&w| w & LEAF_BIT == 0),
            "the root holds the eight parts"
        );
    }
}
