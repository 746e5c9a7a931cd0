//! Fallible allocation of the arrays whose size grows with the problem: the points and
//! the bond list, the tangent's pattern and values, the factor and its work space, the
//! Woodbury columns and the transport state.
//!
//! Stable Rust aborts the process when an allocation fails (`vec![x; n]`, a `push`
//! beyond the capacity, `collect`). An embedding process (Python, a Dask worker) would
//! die with all its state, so these arrays are reserved with `try_reserve_exact` and a
//! failure is [`PericemError::OutOfMemory`], naming the array and the bytes asked for.
//! Only the reservation is different: the values, and the order in which they are
//! written, are those of the infallible code they replace, so results are the same bits.
//! Small bookkeeping arrays (per constraint, per supernode, per stage) stay infallible:
//! when one of those fails the process has no memory left for anything.

use crate::error::{PericemError, Result};

/// The error for `len` elements of `T` for `what` (saturating: an impossible size is
/// reported as `usize::MAX` bytes).
#[cold]
fn out_of_memory<T>(what: &str, len: usize) -> PericemError {
    PericemError::OutOfMemory {
        what: what.to_string(),
        bytes: len.saturating_mul(std::mem::size_of::<T>()),
    }
}

/// An empty vector with room for exactly `cap` elements.
pub fn with_capacity<T>(what: &str, cap: usize) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(cap).map_err(|_| out_of_memory::<T>(what, cap))?;
    Ok(v)
}

/// `vec![value; len]`, fallibly.
pub fn filled<T: Clone>(what: &str, len: usize, value: T) -> Result<Vec<T>> {
    let mut v = with_capacity(what, len)?;
    v.resize(len, value);
    Ok(v)
}

/// `iter.collect::<Vec<_>>()` for an iterator of known length, fallibly (one
/// reservation of `iter.len()` elements, then the elements in iteration order).
pub fn collect<T, I: ExactSizeIterator<Item = T>>(what: &str, iter: I) -> Result<Vec<T>> {
    let mut v = with_capacity(what, iter.len())?;
    v.extend(iter);
    Ok(v)
}

/// `vec![0.0; len]` from zeroed memory, fallibly: the system maps the pages on first
/// touch, so a large work array that is only ever partly written (a checkpoint's copy
/// of scratch space) costs little until used.
pub fn zeroed(what: &str, len: usize) -> Result<Vec<f64>> {
    if len == 0 {
        return Ok(Vec::new());
    }
    let layout = std::alloc::Layout::array::<f64>(len).map_err(|_| out_of_memory::<f64>(what, len))?;
    // SAFETY: the layout has a non-zero size (len > 0); all-zero bits are the f64 0.0,
    // so the memory holds `len` initialized values, and it was allocated by the global
    // allocator with f64's layout and capacity `len`, as `Vec::from_raw_parts` requires
    let ptr = unsafe { std::alloc::alloc_zeroed(layout) } as *mut f64;
    if ptr.is_null() {
        return Err(out_of_memory::<f64>(what, len));
    }
    Ok(unsafe { Vec::from_raw_parts(ptr, len, len) })
}

/// `v.to_vec()`, fallibly (a checkpoint's copy of a large array).
pub fn copy<T: Clone>(what: &str, v: &[T]) -> Result<Vec<T>> {
    let mut out = with_capacity(what, v.len())?;
    out.extend_from_slice(v);
    Ok(out)
}

/// Room for `extra` more elements in `v` (amortized growth, at least doubling, as
/// `push` does), fallibly; call it before pushes whose number is not known in advance.
pub fn reserve<T>(v: &mut Vec<T>, what: &str, extra: usize) -> Result<()> {
    if v.capacity() - v.len() >= extra {
        return Ok(());
    }
    let want = extra.max(v.len()).max(16);
    v.try_reserve_exact(want)
        .map_err(|_| out_of_memory::<T>(what, v.len().saturating_add(want)))
}

/// `v.push(x)` with fallible growth.
#[inline]
pub fn push<T>(v: &mut Vec<T>, what: &str, x: T) -> Result<()> {
    if v.len() == v.capacity() {
        reserve(v, what, 1)?;
    }
    v.push(x);
    Ok(())
}

/// `n * m` for a size computation, or `OutOfMemory` for `what` when it overflows.
pub fn checked_len(what: &str, n: usize, m: usize) -> Result<usize> {
    n.checked_mul(m).ok_or_else(|| PericemError::OutOfMemory {
        what: what.to_string(),
        bytes: usize::MAX,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_impossible_reservation_is_an_error_not_an_abort() {
        // more bytes than any address space: refused by the allocator (or the capacity
        // check), which `try_reserve_exact` reports instead of aborting
        let e = filled::<f64>("the test array", usize::MAX / 16, 0.0).unwrap_err();
        match e {
            PericemError::OutOfMemory { what, bytes } => {
                assert_eq!(what, "the test array");
                assert_eq!(bytes, (usize::MAX / 16) * 8);
            }
            other => panic!("{other}"),
        }
        assert!(with_capacity::<u64>("x", usize::MAX).is_err());
        assert!(checked_len("x", usize::MAX, 2).is_err());
    }

    #[test]
    fn the_fallible_helpers_build_the_same_vectors() {
        assert_eq!(filled("a", 5, 1.5).unwrap(), vec![1.5; 5]);
        assert_eq!(
            collect("b", (0..7).map(|i| i * i)).unwrap(),
            (0..7).map(|i| i * i).collect::<Vec<_>>()
        );
        let mut v: Vec<u32> = Vec::new();
        for i in 0..1000 {
            push(&mut v, "c", i).unwrap();
        }
        assert_eq!(v, (0..1000).collect::<Vec<_>>());
        reserve(&mut v, "c", 5000).unwrap();
        assert!(v.capacity() >= 6000);
    }
}
