//! Grid-sized work memory. A cold 1024² solve touches about 60 MB of fresh memory. In
//! 4 KiB pages that is ~15 000 page faults, each zeroing one page, which measured about a
//! sixth of the solve, and the streaming passes then miss the TLB every 4 KiB. So the
//! solver's large buffers are backed by transparent huge pages (2 MiB, Linux): [`Buf`]
//! maps them on their own, 2 MiB-aligned and advised with `madvise(MADV_HUGEPAGE)`
//! before anything touches them, so each 2 MiB costs one fault (a cold 1024² solve
//! went from ~15 000 faults to ~2 500, and 10–15 % faster). It changes no value:
//! contents and arithmetic are the same with 4 KiB pages (on other systems, for small
//! buffers, when a mapping fails, or when the kernel's THP mode is `never`).
//!
//! [`zeroed`] is the same advice for a plain `Vec` whose storage the caller hands on
//! (it covers only the whole huge pages inside the allocation, so it helps less).
#![allow(unsafe_code)]

use bytemuck::Zeroable;
use std::alloc::Layout;
use std::marker::PhantomData;
use std::ops::{Deref, DerefMut};
use std::ptr::NonNull;

/// The huge page size the advice is for (x86-64 and aarch64 with 4 KiB base pages).
const HUGE: usize = 2 << 20;

/// A fixed-length, zero-initialised buffer; huge-page backed from half a huge page
/// (1 MiB) up. The half: a first coarse level's arrays at 1024² are just over 1 MiB, and
/// one huge page for each (at most twice its bytes, zeroed by one fault) measured faster
/// than 260 small faults. Smaller buffers come from the global allocator. The slice is a
/// pointer and a length whatever backs it, so indexing costs what a `Vec`'s does.
pub(crate) struct Buf<T> {
    data: NonNull<T>,
    len: usize,
    owner: Owner,
    _own: PhantomData<T>,
}

/// Who frees the memory.
enum Owner {
    /// Nothing to free (length 0, or a zero-sized `T`).
    None,
    /// The global allocator, with this layout.
    Heap(Layout),
    /// An anonymous mapping of `size` bytes at `base`.
    #[cfg(target_os = "linux")]
    Map { base: usize, size: usize },
}

// SAFETY: a `Buf` owns its memory exclusively, like a `Vec<T>`.
unsafe impl<T: Send> Send for Buf<T> {}
// SAFETY: shared access only reads, like `&[T]`.
unsafe impl<T: Sync> Sync for Buf<T> {}

impl<T: Zeroable + Copy> Buf<T> {
    /// `len` zeros (all-zero bytes, which `Zeroable` makes a valid `T`; `Copy`, so
    /// nothing to drop).
    pub fn zeroed(len: usize) -> Self {
        let layout = Layout::array::<T>(len).expect("buffer size overflows");
        #[cfg(target_os = "linux")]
        if layout.size() >= HUGE / 2
            && let Some((data, base, size)) = map_zeroed(layout.size())
        {
            return Self::own(data.cast(), len, Owner::Map { base, size });
        }
        if layout.size() == 0 {
            return Self::own(NonNull::dangling(), len, Owner::None);
        }
        // SAFETY: the layout has a non-zero size.
        let p = unsafe { std::alloc::alloc_zeroed(layout) };
        let Some(data) = NonNull::new(p.cast::<T>()) else {
            std::alloc::handle_alloc_error(layout)
        };
        Self::own(data, len, Owner::Heap(layout))
    }
}

impl<T> Buf<T> {
    fn own(data: NonNull<T>, len: usize, owner: Owner) -> Self {
        Self {
            data,
            len,
            owner,
            _own: PhantomData,
        }
    }
}

impl<T> Deref for Buf<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        // SAFETY: `data` points to `len` initialised values this `Buf` owns (zeroed
        // at creation, a valid `T` by `Zeroable`, or written by `clone`), aligned for
        // `T` (allocator layout, or a 2 MiB boundary); only `&mut self` writes them.
        unsafe { std::slice::from_raw_parts(self.data.as_ptr(), self.len) }
    }
}

impl<T> DerefMut for Buf<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        // SAFETY: as in `deref`, and `&mut self` makes the access exclusive.
        unsafe { std::slice::from_raw_parts_mut(self.data.as_ptr(), self.len) }
    }
}

impl<T> Drop for Buf<T> {
    fn drop(&mut self) {
        // The values need no drop: a `Buf` is only ever made of `Copy` values (by
        // `zeroed`, and clones of those).
        match self.owner {
            Owner::None => {}
            // SAFETY: allocated in `zeroed` or `clone` with exactly this layout, freed once.
            Owner::Heap(layout) => unsafe {
                std::alloc::dealloc(self.data.as_ptr().cast(), layout)
            },
            #[cfg(target_os = "linux")]
            // SAFETY: the mapping made in `map_zeroed`, unmapped once; no slice into it
            // outlives `self`.
            Owner::Map { base, size } => unsafe {
                libc::munmap(base as *mut libc::c_void, size);
            },
        }
    }
}

/// A copy on the global allocator (solvers are cloned rarely; huge pages do not matter
/// there).
impl<T: Clone> Clone for Buf<T> {
    fn clone(&self) -> Self {
        let layout = Layout::array::<T>(self.len).expect("a live buffer's layout");
        if layout.size() == 0 {
            return Self::own(NonNull::dangling(), self.len, Owner::None);
        }
        // SAFETY: non-zero size.
        let p = unsafe { std::alloc::alloc(layout) }.cast::<T>();
        let Some(data) = NonNull::new(p) else {
            std::alloc::handle_alloc_error(layout)
        };
        for (i, x) in self.iter().enumerate() {
            // SAFETY: `i < len`, inside the new allocation; each slot written once.
            unsafe { data.as_ptr().add(i).write(x.clone()) };
        }
        Self::own(data, self.len, Owner::Heap(layout))
    }
}

/// Equal values, whatever backs them.
impl<T: PartialEq> PartialEq for Buf<T> {
    fn eq(&self, other: &Self) -> bool {
        **self == **other
    }
}

impl<T: std::fmt::Debug> std::fmt::Debug for Buf<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

/// `len` default (zero) values in a `Vec`, the whole huge pages inside it advised.
/// `vec!` of a zero value comes from `calloc`, which for large sizes maps fresh
/// untouched pages, so the advice usually precedes the first fault.
pub(crate) fn zeroed<T: Clone + Default>(len: usize) -> Vec<T> {
    let v = vec![T::default(); len];
    let start = v.as_ptr() as usize;
    let end = start + std::mem::size_of_val(v.as_slice());
    let (a, b) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
    if b > a {
        advise_huge(a, b - a);
    }
    v
}

/// `f(0), …, f(len − 1)` in a [`zeroed`] (huge-page advised) `Vec`.
pub(crate) fn from_fn<T: Clone + Default>(len: usize, mut f: impl FnMut(usize) -> T) -> Vec<T> {
    let mut v = zeroed(len);
    for (c, x) in v.iter_mut().enumerate() {
        *x = f(c);
    }
    v
}

/// Advises `[addr, addr + len)`, whole huge pages inside memory the caller owns, for
/// transparent huge pages. A failure (EINVAL when THP is compiled out) is ignored: the
/// advice is optional.
#[cfg(target_os = "linux")]
fn advise_huge(addr: usize, len: usize) {
    // SAFETY: the range lies inside a live allocation or mapping of the caller's, and
    // MADV_HUGEPAGE changes only how the kernel backs those pages, never their contents.
    unsafe {
        libc::madvise(addr as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge(_addr: usize, _len: usize) {}

/// A fresh anonymous mapping with `bytes` bytes at a 2 MiB-aligned address, advised for
/// huge pages: (data, mapping base, mapping size); `None` when the mapping fails (the
/// caller falls back to the allocator).
#[cfg(target_os = "linux")]
fn map_zeroed(bytes: usize) -> Option<(NonNull<u8>, usize, usize)> {
    let used = bytes.checked_next_multiple_of(HUGE)?;
    // One huge page of slack so an aligned start always fits.
    let size = used.checked_add(HUGE)?;
    // SAFETY: a fresh anonymous mapping; no existing memory is affected.
    let base = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            size,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
            -1,
            0,
        )
    };
    if base == libc::MAP_FAILED {
        return None;
    }
    // [aligned, aligned + used) lies inside the mapping; anonymous mappings read as zeros.
    let aligned = (base as usize).next_multiple_of(HUGE);
    advise_huge(aligned, used);
    Some((NonNull::new(aligned as *mut u8)?, base as usize, size))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_are_zero_and_writable_at_every_size() {
        for len in [0, 1, 1000, HUGE / 8 - 1, HUGE / 8, (HUGE / 8) * 3 + 5] {
            let mut b: Buf<f64> = Buf::zeroed(len);
            assert_eq!(b.len(), len);
            assert!(b.iter().all(|&x| x == 0.0));
            for (i, x) in b.iter_mut().enumerate() {
                *x = i as f64;
            }
            let c = b.clone();
            assert!(c.iter().enumerate().all(|(i, &x)| x == i as f64));
            drop(b);
            assert_eq!(c.len(), len);
            let f: Buf<bool> = Buf::zeroed(len);
            assert!(f.iter().all(|&x| !x));
            let v: Vec<f32> = zeroed(len);
            assert!(v.len() == len && v.iter().all(|&x| x == 0.0));
            let g: Vec<usize> = from_fn(len, |c| 3 * c);
            assert!(g.len() == len && g.iter().enumerate().all(|(c, &x)| x == 3 * c));
        }
    }

    #[test]
    fn large_buffers_start_on_a_huge_page() {
        let b: Buf<f32> = Buf::zeroed(HUGE);
        #[cfg(target_os = "linux")]
        assert_eq!(b.as_ptr() as usize % HUGE, 0);
        assert_eq!(b.len(), HUGE);
    }
}
