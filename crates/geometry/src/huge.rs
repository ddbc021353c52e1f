//! Large arrays on transparent huge pages where the OS offers them.
//!
//! Random reads of a BVH far larger than the caches (incoherent rays on a
//! mesh of a million triangles) miss the TLB as well as the caches with 4 KiB
//! pages: on this project's Linux VMs a dependent read into a 64 MiB buffer
//! took ~360 ns with 4 KiB pages and ~210 ns with 2 MiB ones. Linux's default
//! policy (`transparent_hugepage=madvise`) gives huge pages only to ranges
//! marked `MADV_HUGEPAGE`, so the traversal's arrays are marked before they
//! are first written (the kernel then backs them with huge pages when it
//! faults them in). Elsewhere this is a plain `Vec::with_capacity`.

/// A `Vec` with room for `n` elements whose buffer is marked for huge pages
/// (the whole 2 MiB pages inside it; small buffers are left alone).
pub(crate) fn vec_with_capacity<T>(n: usize) -> Vec<T> {
    let v = Vec::with_capacity(n);
    advise(v.as_ptr() as usize, v.capacity() * std::mem::size_of::<T>());
    v
}

#[cfg(target_os = "linux")]
fn advise(start: usize, bytes: usize) {
    const HUGE: usize = 2 << 20;
    let lo = start.next_multiple_of(HUGE);
    let hi = (start + bytes) / HUGE * HUGE;
    if hi > lo {
        // SAFETY: `[lo, hi)` lies inside one live allocation; MADV_HUGEPAGE
        // only changes how the kernel backs it, never its contents. The
        // advice may be refused (old kernels, THP off): that is harmless.
        unsafe {
            libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_start: usize, _bytes: usize) {}

/// Hands the memory freed by the BVH build (obvhs's transient trees, boxes
/// and sort buffers: several times the final structure) back to the OS.
/// glibc keeps freed blocks below its mmap threshold in its heap, where they
/// stayed resident after loading; `malloc_trim` returns them. Elsewhere a
/// no-op.
pub(crate) fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `malloc_trim` only releases free memory; it is thread-safe.
    unsafe {
        libc::malloc_trim(0);
    }
}
