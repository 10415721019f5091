//! The one operating-system setting the viewer makes at start-up, on Linux with glibc: Mesa's
//! lavapipe (the software GPU of CI, screenshots and machines without a GPU) allocates and frees
//! several megabytes of vertex and bin data every frame, and glibc returns that memory to the
//! kernel after each free (`madvise`, `munmap`) and faults it back in, zeroed, on the next frame.
//! That was most of the driver thread's 25–30 ms a redraw at 1280x720 (BENCHMARKS.md, *Viewer on
//! lavapipe*). Raising the trim and mmap thresholds keeps the memory mapped between frames.
//! Elsewhere this is a no-op.

/// Keeps freed heap memory mapped (glibc: trim threshold 512 MiB, mmap threshold 64 MiB, top pad
/// 64 MiB), so per-frame driver allocations do not fault fresh pages in every frame.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[allow(unsafe_code)]
    // SAFETY: mallopt only sets allocator parameters; a value it refuses is reported by its
    // return value (0) and changes nothing.
    unsafe {
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
        libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}
