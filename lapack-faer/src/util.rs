//! Shared plumbing: the scalar trait, Fortran argument decoding, and faer views over
//! column-major storage with a leading dimension.

use core::ptr::NonNull;
use faer::{MatMut, MatRef};

/// The two real types LAPACK's `s*`/`d*` routines work in.
pub(crate) trait Real: faer::traits::RealField + Copy + core::fmt::Debug {
    const ZERO: Self;
    const ONE: Self;
    fn from_usize(n: usize) -> Self;
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn from_usize(n: usize) -> Self {
        n as f64
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn from_usize(n: usize) -> Self {
        n as f32
    }
}

/// Reads a Fortran `CHARACTER*1` argument, upper-cased (LAPACK's `LSAME` is case-blind).
pub(crate) unsafe fn flag(p: *const c_char) -> u8 {
    (*p as u8).to_ascii_uppercase()
}

pub(crate) use core::ffi::{c_char, c_int};

/// `max(1, n)`, the smallest legal leading dimension for `n` rows.
pub(crate) fn ld_min(n: c_int) -> c_int {
    n.max(1)
}

/// Reports an illegal BLAS argument the way OpenBLAS's `xerbla` does (BLAS routines have
/// no `info` argument); the routine then returns without touching its outputs.
pub(crate) fn blas_xerbla(name: &str, position: i32) {
    eprintln!(" ** On entry to {name} parameter number {position} had an illegal value");
}

/// A column-major `nrows × ncols` view with leading dimension `ld` (elements between the
/// starts of consecutive columns). Empty views never dereference `ptr`, which may be null.
pub(crate) unsafe fn view<'a, T>(ptr: *const T, nrows: usize, ncols: usize, ld: usize) -> MatRef<'a, T> {
    let ptr = if nrows == 0 || ncols == 0 || ptr.is_null() { NonNull::<T>::dangling().as_ptr() as *const T } else { ptr };
    MatRef::from_raw_parts(ptr, nrows, ncols, 1, ld as isize)
}

/// Mutable counterpart of [`view`].
pub(crate) unsafe fn view_mut<'a, T>(ptr: *mut T, nrows: usize, ncols: usize, ld: usize) -> MatMut<'a, T> {
    let ptr = if nrows == 0 || ncols == 0 || ptr.is_null() { NonNull::<T>::dangling().as_ptr() } else { ptr };
    MatMut::from_raw_parts_mut(ptr, nrows, ncols, 1, ld as isize)
}

/// A BLAS vector of `len` elements with increment `inc` (nonzero), as a `len × 1` view.
/// For a negative increment BLAS starts at the far end: element `i` lives at
/// `x[(len - 1 - i) * |inc|]`, which is a view with a negative row stride.
pub(crate) unsafe fn vec_view<'a, T>(ptr: *const T, len: usize, inc: c_int) -> MatRef<'a, T> {
    if len == 0 || ptr.is_null() {
        return MatRef::from_raw_parts(NonNull::<T>::dangling().as_ptr() as *const T, len, 1, 1, 1);
    }
    let start = if inc < 0 { ptr.offset((len as isize - 1) * (-inc) as isize) } else { ptr };
    MatRef::from_raw_parts(start, len, 1, inc as isize, len as isize)
}

/// Mutable counterpart of [`vec_view`].
pub(crate) unsafe fn vec_view_mut<'a, T>(ptr: *mut T, len: usize, inc: c_int) -> MatMut<'a, T> {
    if len == 0 || ptr.is_null() {
        return MatMut::from_raw_parts_mut(NonNull::<T>::dangling().as_ptr(), len, 1, 1, 1);
    }
    let start = if inc < 0 { ptr.offset((len as isize - 1) * (-inc) as isize) } else { ptr };
    MatMut::from_raw_parts_mut(start, len, 1, inc as isize, len as isize)
}

/// `y ← β y` with BLAS semantics: `β = 0` overwrites with zeros without reading `y`
/// (which may hold NaN), `β = 1` leaves `y` alone.
pub(crate) fn scale_in_place<T: Real>(mut y: MatMut<'_, T>, beta: T) {
    if beta == T::ONE {
        return;
    }
    for j in 0..y.ncols() {
        for i in 0..y.nrows() {
            y[(i, j)] = if beta == T::ZERO { T::ZERO } else { beta * y[(i, j)] };
        }
    }
}

/// `C ← β C` on the triangle `uplo` (b'U' or b'L', diagonal included) of the square `c`.
pub(crate) fn scale_triangle<T: Real>(mut c: MatMut<'_, T>, uplo: u8, beta: T) {
    if beta == T::ONE {
        return;
    }
    let n = c.nrows();
    for j in 0..n {
        let (lo, hi) = if uplo == b'U' { (0, j + 1) } else { (j, n) };
        for i in lo..hi {
            c[(i, j)] = if beta == T::ZERO { T::ZERO } else { beta * c[(i, j)] };
        }
    }
}
