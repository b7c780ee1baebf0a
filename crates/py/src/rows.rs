//! Recording buffers of `Network.simulate`: reused between calls.
//!
//! A long recording is fresh memory from the kernel (100,000 steps of 60
//! neurons are 48 MB), and on first touch every page is faulted in and
//! zeroed: measured here (100,000 steps of the 60-neuron network) that
//! cost 0.9x the stepping itself, while writing into memory already mapped
//! cost 0.3x. So the buffer of a recording whose
//! arrays Python has freed is kept (up to [`POOL_BYTES`] in all) and handed
//! to the next `simulate` that fits in it; a new buffer of at least
//! [`HUGE_MIN_BYTES`] asks the kernel for 2 MiB pages (fewer faults), a hint
//! it may ignore.

use std::sync::Mutex;

/// Most bytes of freed recordings kept for reuse.
pub const POOL_BYTES: usize = 256 << 20;
/// Smallest new buffer given the huge-page hint.
pub const HUGE_MIN_BYTES: usize = 4 << 20;

static POOL: Mutex<Vec<Vec<f64>>> = Mutex::new(Vec::new());

/// An empty buffer with room for `len` values: the smallest kept one that
/// fits, else a new one; `None` if the allocator refuses it.
pub fn take(len: usize) -> Option<Vec<f64>> {
    if let Ok(mut pool) = POOL.lock() {
        let best = (0..pool.len())
            .filter(|&i| pool[i].capacity() >= len)
            .min_by_key(|&i| pool[i].capacity());
        if let Some(i) = best {
            return Some(pool.swap_remove(i));
        }
    }
    let mut v = Vec::new();
    v.try_reserve_exact(len).ok()?;
    huge_page_hint(&mut v);
    Some(v)
}

/// Keeps `v` for a later [`take`] if the pool has room, else frees it.
pub fn give(mut v: Vec<f64>) {
    let bytes = v.capacity() * 8;
    if bytes < HUGE_MIN_BYTES {
        return; // small buffers are cheap to get afresh
    }
    if let Ok(mut pool) = POOL.lock() {
        let held: usize = pool.iter().map(|b| b.capacity() * 8).sum();
        if held + bytes <= POOL_BYTES {
            v.clear();
            pool.push(v);
        }
    }
}

/// `MADV_HUGEPAGE` over the whole pages of `v`'s spare capacity (Linux).
fn huge_page_hint(v: &mut Vec<f64>) {
    #[cfg(target_os = "linux")]
    {
        let spare = v.spare_capacity_mut();
        let bytes = std::mem::size_of_val(spare);
        if bytes < HUGE_MIN_BYTES {
            return;
        }
        const PAGE: usize = 4096;
        let start = spare.as_mut_ptr() as usize;
        let first = start.div_ceil(PAGE) * PAGE;
        let end = (start + bytes) / PAGE * PAGE;
        // SAFETY: [first, end) is whole pages inside the allocation `v`
        // owns; MADV_HUGEPAGE only changes how the kernel backs them (it
        // neither reads nor moves the memory). An error leaves them as
        // they were: it is a hint.
        unsafe {
            libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}
