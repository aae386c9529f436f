//! The wide BVH's node: eight child boxes as f32 structure-of-arrays, so one 256-bit load
//! per slab plane feeds the ray–box test of all eight children (Wald et al. 2008,
//! "Getting Rid of Packets — Efficient SIMD Single-Ray Traversal using Multi-branching
//! BVHs"; Embree's `BVH8` node with uncompressed f32 bounds).
//!
//! 224 bytes per node (six planes × 8 lanes × 4 bytes + 8 child words), 32-byte aligned:
//! seven cache-line halves, read once per visited node. Quantizing the boxes to 8 bits
//! (Ylitie et al. 2017, what obvhs' CWBVH does) would halve that, but traversal here waits
//! on the latency of each dependent node fetch, not on bandwidth: padding the node to 256
//! bytes (14 % more bytes per visit) left the raw rate unchanged on large-mesh and
//! bunny_envmap (`docs/accel.md`, stop 31), so fewer bytes would buy little against the
//! decoding's extra instructions per plane.

/// Children per node.
pub const WIDTH: usize = 8;

/// A child word with this bit set is a leaf (a run of triangles), otherwise a node index.
pub const LEAF_BIT: u32 = 1 << 31;
const COUNT_SHIFT: u32 = 27;
/// Most triangles in one leaf (4 bits of the child word).
pub const MAX_LEAF: u32 = 15;
/// Largest first-triangle index a leaf can hold (27 bits).
pub const MAX_FIRST: u32 = (1 << COUNT_SHIFT) - 1;

/// Eight child boxes and what each child is.
///
/// `bounds[2·axis]` holds the lower and `bounds[2·axis + 1]` the upper slab plane of each
/// lane's box on that axis. An unused lane has an empty box (lower +∞, upper −∞) that no
/// ray can hit, so traversal needs no lane count.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct Node8 {
    pub bounds: [[f32; WIDTH]; 6],
    pub child: [u32; WIDTH],
}

impl Node8 {
    /// A node with all lanes empty.
    pub const EMPTY: Node8 = Node8 {
        bounds: [
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
        ],
        child: [LEAF_BIT; WIDTH],
    };

    /// Sets lane `lane` to the box `lo..hi`.
    pub fn set_box(&mut self, lane: usize, lo: [f32; 3], hi: [f32; 3]) {
        for a in 0..3 {
            self.bounds[2 * a][lane] = lo[a];
            self.bounds[2 * a + 1][lane] = hi[a];
        }
    }
}

/// The child word of a leaf holding triangles `first .. first + count` (leaf order).
#[inline]
pub fn leaf(first: u32, count: u32) -> u32 {
    debug_assert!(first <= MAX_FIRST && count <= MAX_LEAF);
    LEAF_BIT | (count << COUNT_SHIFT) | first
}

/// `(first, count)` of a leaf child word.
#[inline(always)]
pub fn leaf_range(child: u32) -> (u32, u32) {
    (child & MAX_FIRST, (child >> COUNT_SHIFT) & MAX_LEAF)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Leaf words round-trip at the field limits and are told apart from node indices.
    #[test]
    fn leaf_words_round_trip() {
        for (f, c) in [(0, 1), (MAX_FIRST, MAX_LEAF), (12345, 7)] {
            let w = leaf(f, c);
            assert!(w & LEAF_BIT != 0);
            assert_eq!(leaf_range(w), (f, c));
        }
        assert_eq!(std::mem::size_of::<Node8>(), 224);
    }
}
