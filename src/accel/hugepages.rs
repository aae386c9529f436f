//! Transparent huge pages for the large arrays that traversal reads at random (a wide BVH's
//! nodes and triangle packets).
//!
//! Why: a traversal step is one dependent load into an array of tens of MiB (66 MB of
//! nodes and packets for the million-triangle large-mesh). With 4 KiB pages almost every
//! step also misses the TLB (Zen 2's L2 TLB maps 2 048 pages, 8 MiB), and the page walk
//! adds to the latency the step already waits on. 2 MiB pages map the whole tree with a
//! few dozen entries. Linux backs a range with huge pages at fault time when it is
//! `madvise(MADV_HUGEPAGE)`d before first touch (`/sys/kernel/mm/transparent_hugepage/
//! enabled` = `madvise`, the common distribution default; `always` needs no advice, `never`
//! ignores it). Embree does the same for its BVH memory (`os_malloc` with `hugepages=1`,
//! `common/sys/alloc.cpp`).
//!
//! The array is mapped on its own (`mmap`) rather than taken from `malloc`: below glibc's
//! mmap threshold (which rises to 32 MiB after large frees) `malloc` hands back heap
//! memory that earlier allocations already touched, and touched 4 KiB pages stay 4 KiB
//! pages (measured: of large-mesh's 66 MB tree, only the 43 MB that `malloc` had mapped
//! fresh came back as huge pages).
//!
//! Only a hint: the contents, and so every image, are the same with and without huge
//! pages; where the mapping or the advice is refused (not Linux, THP compiled out) the
//! array lives in an ordinary `Vec`.

use std::ops::{Deref, DerefMut};

/// The huge page size advised for (x86-64 Linux, and AArch64 Linux with 4 KiB pages).
pub const HUGE_PAGE: usize = 2 << 20;

/// Arrays smaller than this live in a `Vec`: they would fill at most a few huge pages, and
/// trees that small are mostly covered by the TLB anyway.
pub const ADVISE_ABOVE: usize = 4 * HUGE_PAGE;

/// Arrays smaller than this are not collapsed by [`collapse`]: from two huge pages on,
/// at least one aligned huge page lies wholly inside any placement of the array.
pub const COLLAPSE_ABOVE: usize = 2 * HUGE_PAGE;

/// A fixed-length array of `Copy` elements, in huge-page-advised memory of its own when it
/// is at least [`ADVISE_ABOVE`] bytes.
pub struct HugeArray<T: Copy> {
    store: Store<T>,
}

enum Store<T> {
    Vec(Vec<T>),
    /// `len` elements at `ptr`, the start of a private anonymous mapping of `bytes`.
    #[cfg(target_os = "linux")]
    Mapped {
        ptr: std::ptr::NonNull<T>,
        len: usize,
        bytes: usize,
    },
}

// SAFETY: the mapping is owned by the array alone, as a `Vec`'s buffer is.
unsafe impl<T: Copy + Send> Send for HugeArray<T> {}
// SAFETY: shared access is read-only through `Deref`, as for a `Vec`.
unsafe impl<T: Copy + Sync> Sync for HugeArray<T> {}

impl<T: Copy> HugeArray<T> {
    /// `n` copies of `fill`.
    pub fn filled(n: usize, fill: T) -> HugeArray<T> {
        #[cfg(target_os = "linux")]
        if let Some((ptr, bytes)) = Self::map(n) {
            for i in 0..n {
                // SAFETY: the mapping holds `n` slots of `T`; written through the raw
                // pointer, so no slice over its not-yet-valid bytes is ever formed.
                unsafe { ptr.as_ptr().add(i).write(fill) };
            }
            return HugeArray {
                store: Store::Mapped { ptr, len: n, bytes },
            };
        }
        HugeArray {
            store: Store::Vec(vec![fill; n]),
        }
    }

    /// The elements of `src`, copied into a mapping of their own when they are large
    /// (peak: the array twice, for the moment of the copy); small ones keep `src`'s buffer.
    pub fn from_vec(src: Vec<T>) -> HugeArray<T> {
        #[cfg(target_os = "linux")]
        if let Some((ptr, bytes)) = Self::map(src.len()) {
            // SAFETY: the mapping holds `src.len()` slots of `T`, disjoint from `src`.
            unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), ptr.as_ptr(), src.len()) };
            return HugeArray {
                store: Store::Mapped {
                    ptr,
                    len: src.len(),
                    bytes,
                },
            };
        }
        HugeArray {
            store: Store::Vec(src),
        }
    }

    /// Whether the elements live in a huge-page-advised mapping (not whether the kernel
    /// backed it with huge pages: `AnonHugePages` in `/proc/self/smaps` says that).
    pub fn is_mapped(&self) -> bool {
        !matches!(self.store, Store::Vec(_))
    }

    /// An advised mapping with room for `n` elements (its start and its length in bytes),
    /// not yet valid as `T`s: both constructors write every slot before they wrap it (so
    /// `Deref` never forms a slice over unwritten slots). `None` when the array is small,
    /// `T` is over-aligned, or the kernel refuses. Linux only: elsewhere the constructors
    /// keep a `Vec`.
    #[cfg(target_os = "linux")]
    fn map(n: usize) -> Option<(std::ptr::NonNull<T>, usize)> {
        let bytes = n.checked_mul(size_of::<T>())?;
        if bytes < ADVISE_ABOVE || align_of::<T>() > 4096 {
            return None;
        }
        let bytes = bytes.next_multiple_of(HUGE_PAGE);
        // Over-map by one huge page so the array can start on a 2 MiB boundary (the
        // kernel backs only aligned 2 MiB ranges with huge pages), then unmap the slack
        // on both sides.
        let span = bytes + HUGE_PAGE;
        // SAFETY: a fresh private anonymous mapping; no existing memory is touched.
        let base = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                span,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                -1,
                0,
            )
        };
        if base == libc::MAP_FAILED {
            return None;
        }
        let start = (base as usize).next_multiple_of(HUGE_PAGE);
        let head = start - base as usize;
        let tail = span - head - bytes;
        // SAFETY: both ranges lie inside the mapping just made and outside the array; the
        // advice is given before any byte of the array is written. Results are ignored: a
        // failed unmap leaves slack mapped (harmless), a refused advice leaves 4 KiB pages.
        unsafe {
            if head > 0 {
                libc::munmap(base, head);
            }
            if tail > 0 {
                libc::munmap((start + bytes) as *mut libc::c_void, tail);
            }
            libc::madvise(start as *mut libc::c_void, bytes, libc::MADV_HUGEPAGE);
        }
        Some((std::ptr::NonNull::new(start as *mut T)?, bytes))
    }
}

/// `MADV_COLLAPSE` from Linux's `include/uapi/asm-generic/mman-common.h` (the same on every
/// architecture), spelled here because `libc` exports it for glibc targets only.
#[cfg(target_os = "linux")]
const MADV_COLLAPSE: libc::c_int = 25;

/// Asks Linux to back the already-written `data` with huge pages now (`MADV_COLLAPSE`,
/// Linux ≥ 6.1), for arrays another owner allocated and filled before their read pattern
/// was known: a scene's meshes, which hit reconstruction reads at random, one triangle's
/// indices, positions and normals a hit. Only the 2 MiB-aligned pages wholly inside `data`
/// can collapse; the kernel copies their contents into each huge page, so the bytes (and
/// every image) are unchanged. Returns the bytes covered (0 when `data` is below
/// [`COLLAPSE_ABOVE`], off Linux, or when the kernel refuses: an older kernel, THP off).
pub fn collapse<T>(data: &[T]) -> usize {
    let bytes = std::mem::size_of_val(data);
    if bytes < COLLAPSE_ABOVE {
        return 0;
    }
    #[cfg(target_os = "linux")]
    {
        let start = (data.as_ptr() as usize).next_multiple_of(HUGE_PAGE);
        let end = (data.as_ptr() as usize + bytes) / HUGE_PAGE * HUGE_PAGE;
        if end <= start {
            return 0;
        }
        // SAFETY: the range lies inside `data`'s allocation. Neither advice changes the
        // contents: MADV_HUGEPAGE marks the range, MADV_COLLAPSE replaces its pages by
        // huge pages holding the same bytes (readers on other threads see no change).
        let done = unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            libc::madvise(start as *mut libc::c_void, end - start, MADV_COLLAPSE)
        };
        if done == 0 { end - start } else { 0 }
    }
    #[cfg(not(target_os = "linux"))]
    0
}

impl<T: Copy> Deref for HugeArray<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        match &self.store {
            Store::Vec(v) => v,
            // SAFETY: the mapping holds `len` elements, every one written by the
            // constructor, and lives as long as `self`.
            #[cfg(target_os = "linux")]
            Store::Mapped { ptr, len, .. } => unsafe {
                std::slice::from_raw_parts(ptr.as_ptr(), *len)
            },
        }
    }
}

impl<T: Copy> DerefMut for HugeArray<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        match &mut self.store {
            Store::Vec(v) => v,
            // SAFETY: as in `deref`, and `&mut self` makes the access exclusive.
            #[cfg(target_os = "linux")]
            Store::Mapped { ptr, len, .. } => unsafe {
                std::slice::from_raw_parts_mut(ptr.as_ptr(), *len)
            },
        }
    }
}

impl<T: Copy> Drop for HugeArray<T> {
    fn drop(&mut self) {
        #[cfg(target_os = "linux")]
        if let Store::Mapped { ptr, bytes, .. } = self.store {
            // SAFETY: the mapping was made by `map` with this length and is not used after.
            unsafe { libc::munmap(ptr.as_ptr().cast(), bytes) };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both constructors keep the contents: small arrays in a `Vec`, large ones element for
    /// element in a mapping of their own, 2 MiB-aligned (where the kernel allows one).
    #[test]
    fn contents_are_kept() {
        let small: Vec<u64> = (0..1000).collect();
        let a = HugeArray::from_vec(small.clone());
        assert!(!a.is_mapped());
        assert_eq!(&a[..], &small[..]);
        let n = ADVISE_ABOVE / 8 + 12345;
        let big: Vec<u64> = (0..n as u64).map(|i| i.wrapping_mul(0x9e37_79b9)).collect();
        let b = HugeArray::from_vec(big.clone());
        assert_eq!(&b[..], &big[..]);
        let f = HugeArray::filled(n, 7u64);
        assert_eq!(f.len(), n);
        assert!(f.iter().all(|&x| x == 7));
        #[cfg(target_os = "linux")]
        {
            assert!(b.is_mapped() && f.is_mapped());
            assert_eq!(b.as_ptr() as usize % HUGE_PAGE, 0);
        }
    }

    /// `collapse` leaves the bytes as they were, and covers only whole 2 MiB pages inside
    /// the array: none for an array below [`COLLAPSE_ABOVE`], and at most the array's
    /// aligned interior (whether the kernel grants it depends on its version and THP
    /// setting, so only the bound is held).
    #[test]
    fn collapse_keeps_contents_and_stays_inside() {
        let small: Vec<u32> = (0..1000).collect();
        assert_eq!(collapse(&small), 0);
        for n in [
            COLLAPSE_ABOVE / 8,
            COLLAPSE_ABOVE / 8 + 4321,
            3 * HUGE_PAGE / 8 + 17,
        ] {
            let v: Vec<u64> = (0..n as u64)
                .map(|i| i.wrapping_mul(0x9e37_79b9_7f4a_7c15))
                .collect();
            let before = v.clone();
            let covered = collapse(&v);
            assert_eq!(covered % HUGE_PAGE, 0);
            let start = (v.as_ptr() as usize).next_multiple_of(HUGE_PAGE);
            let end = (v.as_ptr() as usize + n * 8) / HUGE_PAGE * HUGE_PAGE;
            assert!(
                covered <= end.saturating_sub(start),
                "{covered} bytes of {n} u64s"
            );
            assert_eq!(v, before);
        }
    }
}
