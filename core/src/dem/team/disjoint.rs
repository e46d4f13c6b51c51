//! A mutable slice lent to every member of a team for one job, each member writing only its
//! own elements.

use std::marker::PhantomData;

/// A slice shared by the members of a team for one job, each member writing only its own
/// indices. It holds the exclusive borrow `'a` of the storage, so the storage can neither move
/// nor be touched through another path while any copy of it, or any part taken from it, lives;
/// what the borrow checker cannot see, the callers of the `unsafe` accessors promise: no two
/// live parts overlap, and nobody reads what another member is writing in the same phase.
#[derive(Clone, Copy)]
pub struct Disjoint<'a, T> {
    ptr: *mut T,
    len: usize,
    borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: members only touch disjoint parts (or only read), as the callers promise, and `T`
// may be sent to the member that touches it.
unsafe impl<T: Send> Sync for Disjoint<'_, T> {}
// SAFETY: as for `Sync`: the pointer is shared for one job, within which parts are disjoint.
unsafe impl<T: Send> Send for Disjoint<'_, T> {}

impl<'a, T> Disjoint<'a, T> {
    /// Share `v` for one job; `v` stays borrowed for as long as the result (or a part of it)
    /// is alive.
    pub fn new(v: &'a mut [T]) -> Self {
        Self {
            ptr: v.as_mut_ptr(),
            len: v.len(),
            borrow: PhantomData,
        }
    }

    /// The elements `r`, for writing.
    ///
    /// # Safety
    /// No other live reference (from any member) overlaps `r` while the result lives.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn part(&self, r: std::ops::Range<usize>) -> &'a mut [T] {
        assert!(r.start <= r.end && r.end <= self.len, "part out of range");
        // SAFETY: in bounds of storage borrowed for 'a; exclusivity is the caller's promise
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start) }
    }

    /// Copy element `k` out without forming a reference to the rest.
    ///
    /// # Safety
    /// Nobody writes element `k` at the same time.
    pub unsafe fn read(&self, k: usize) -> T
    where
        T: Copy,
    {
        assert!(k < self.len, "read out of range");
        // SAFETY: in bounds; no concurrent writer, the caller's promise
        unsafe { self.ptr.add(k).read() }
    }

    /// Store `v` as element `k` without forming a reference to the rest.
    ///
    /// # Safety
    /// Nobody reads or writes element `k` at the same time.
    pub unsafe fn write(&self, k: usize, v: T) {
        assert!(k < self.len, "write out of range");
        // SAFETY: in bounds; exclusive access to element k, the caller's promise
        unsafe { self.ptr.add(k).write(v) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_write_their_own_elements_only() {
        let mut v = vec![0u32; 10];
        let shared = Disjoint::new(&mut v);
        std::thread::scope(|s| {
            for (k, r) in [(1u32, 0..4), (2, 4..10)] {
                s.spawn(move || {
                    // SAFETY: the two ranges do not overlap
                    let part = unsafe { shared.part(r) };
                    part.fill(k);
                });
            }
        });
        // SAFETY: the writers have finished
        unsafe {
            shared.write(9, 7);
            assert_eq!(shared.read(0), 1);
        }
        assert_eq!(v, [1, 1, 1, 1, 2, 2, 2, 2, 2, 7]);
    }

    #[test]
    #[should_panic(expected = "part out of range")]
    fn a_part_past_the_end_is_refused() {
        let mut v = vec![0u8; 3];
        let shared = Disjoint::new(&mut v);
        // SAFETY: (refused before any access)
        let _ = unsafe { shared.part(2..4) };
    }
}
