//! The BLAS/LAPACK routines Clarabel's PSD cone calls, as Fortran-ABI symbols
//! (`dsyevr_`, `dpotrf_`, …) implemented in pure Rust on [faer].
//!
//! clarabel with features `sdp`, `blas-src`, `lapack-src` and no backend feature declares
//! these symbols through `blas-sys`/`lapack-sys` and expects someone to define them; this
//! crate does, so no system BLAS/LAPACK is needed. Linking it requires that some crate in
//! every link names it (`use lapack_faer as _;`, done in `lmi`'s library).
//!
//! Provided, each in `s` (f32) and `d` (f64): `?gemm`, `?gemv`, `?symv`, `?syrk`, `?syr2k`
//! (BLAS), `?syevr`, `?potrf`, `?potrs`, `?gesdd`, `?gesvd`, `?gesv` (LAPACK). Storage is
//! column-major with the caller's leading dimensions; argument checks, `info` codes,
//! workspace queries (`lwork = -1`) and the triangles read/written follow the reference
//! implementations (see each routine). The Fortran hidden string-length arguments are
//! not declared by `blas-sys`/`lapack-sys` and are not read here.
//!
//! All computations run sequentially (`Par::Seq`): clarabel's blocks are small and the
//! machine is shared; threading belongs to the caller.

#![warn(missing_docs, unreachable_pub)]
#![allow(clippy::missing_safety_doc)]

mod blas;
mod cholesky;
mod eigen;
mod lu;
mod svd;
mod util;

use util::{c_char, c_int};

macro_rules! provide {
    ($t:ty, $gemm:ident, $gemv:ident, $symv:ident, $syrk:ident, $syr2k:ident, $syevr:ident,
     $potrf:ident, $potrs:ident, $gesdd:ident, $gesvd:ident, $gesv:ident) => {
        /// BLAS `?gemm`: `C ← α op(A) op(B) + β C`.
        #[no_mangle]
        pub unsafe extern "C" fn $gemm(
            transa: *const c_char,
            transb: *const c_char,
            m: *const c_int,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $t,
            a: *const $t,
            lda: *const c_int,
            b: *const $t,
            ldb: *const c_int,
            beta: *const $t,
            c: *mut $t,
            ldc: *const c_int,
        ) {
            blas::gemm(&stringify!($gemm)[..5].to_uppercase(), transa, transb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc)
        }

        /// BLAS `?gemv`: `y ← α op(A) x + β y`.
        #[no_mangle]
        pub unsafe extern "C" fn $gemv(
            trans: *const c_char,
            m: *const c_int,
            n: *const c_int,
            alpha: *const $t,
            a: *const $t,
            lda: *const c_int,
            x: *const $t,
            incx: *const c_int,
            beta: *const $t,
            y: *mut $t,
            incy: *const c_int,
        ) {
            blas::gemv(&stringify!($gemv)[..5].to_uppercase(), trans, m, n, alpha, a, lda, x, incx, beta, y, incy)
        }

        /// BLAS `?symv`: `y ← α A x + β y`, `A` symmetric, `uplo` triangle read.
        #[no_mangle]
        pub unsafe extern "C" fn $symv(
            uplo: *const c_char,
            n: *const c_int,
            alpha: *const $t,
            a: *const $t,
            lda: *const c_int,
            x: *const $t,
            incx: *const c_int,
            beta: *const $t,
            y: *mut $t,
            incy: *const c_int,
        ) {
            blas::symv(&stringify!($symv)[..5].to_uppercase(), uplo, n, alpha, a, lda, x, incx, beta, y, incy)
        }

        /// BLAS `?syrk`: `C ← α A Aᵀ + β C` or `α Aᵀ A + β C`, `uplo` triangle only.
        #[no_mangle]
        pub unsafe extern "C" fn $syrk(
            uplo: *const c_char,
            trans: *const c_char,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $t,
            a: *const $t,
            lda: *const c_int,
            beta: *const $t,
            c: *mut $t,
            ldc: *const c_int,
        ) {
            blas::syrk(&stringify!($syrk)[..5].to_uppercase(), uplo, trans, n, k, alpha, a, lda, beta, c, ldc)
        }

        /// BLAS `?syr2k`: `C ← α (A Bᵀ + B Aᵀ) + β C` or the transposed form, `uplo` triangle only.
        #[no_mangle]
        pub unsafe extern "C" fn $syr2k(
            uplo: *const c_char,
            trans: *const c_char,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $t,
            a: *const $t,
            lda: *const c_int,
            b: *const $t,
            ldb: *const c_int,
            beta: *const $t,
            c: *mut $t,
            ldc: *const c_int,
        ) {
            blas::syr2k(&stringify!($syr2k)[..6].to_uppercase(), uplo, trans, n, k, alpha, a, lda, b, ldb, beta, c, ldc)
        }

        /// LAPACK `?syevr`: symmetric eigenvalues and, optionally, eigenvectors.
        #[no_mangle]
        pub unsafe extern "C" fn $syevr(
            jobz: *const c_char,
            range: *const c_char,
            uplo: *const c_char,
            n: *const c_int,
            a: *mut $t,
            lda: *const c_int,
            vl: *const $t,
            vu: *const $t,
            il: *const c_int,
            iu: *const c_int,
            abstol: *const $t,
            m: *mut c_int,
            w: *mut $t,
            z: *mut $t,
            ldz: *const c_int,
            isuppz: *mut c_int,
            work: *mut $t,
            lwork: *const c_int,
            iwork: *mut c_int,
            liwork: *const c_int,
            info: *mut c_int,
        ) {
            eigen::syevr(jobz, range, uplo, n, a, lda, vl, vu, il, iu, abstol, m, w, z, ldz, isuppz, work, lwork, iwork, liwork, info)
        }

        /// LAPACK `?potrf`: Cholesky factorization.
        #[no_mangle]
        pub unsafe extern "C" fn $potrf(uplo: *const c_char, n: *const c_int, a: *mut $t, lda: *const c_int, info: *mut c_int) {
            cholesky::potrf(uplo, n, a, lda, info)
        }

        /// LAPACK `?potrs`: solve with a Cholesky factor.
        #[no_mangle]
        pub unsafe extern "C" fn $potrs(
            uplo: *const c_char,
            n: *const c_int,
            nrhs: *const c_int,
            a: *const $t,
            lda: *const c_int,
            b: *mut $t,
            ldb: *const c_int,
            info: *mut c_int,
        ) {
            cholesky::potrs(uplo, n, nrhs, a, lda, b, ldb, info)
        }

        /// LAPACK `?gesdd`: SVD (divide-and-conquer driver interface).
        #[no_mangle]
        pub unsafe extern "C" fn $gesdd(
            jobz: *const c_char,
            m: *const c_int,
            n: *const c_int,
            a: *mut $t,
            lda: *const c_int,
            s: *mut $t,
            u: *mut $t,
            ldu: *const c_int,
            vt: *mut $t,
            ldvt: *const c_int,
            work: *mut $t,
            lwork: *const c_int,
            iwork: *mut c_int,
            info: *mut c_int,
        ) {
            svd::gesdd(jobz, m, n, a, lda, s, u, ldu, vt, ldvt, work, lwork, iwork, info)
        }

        /// LAPACK `?gesvd`: SVD (QR driver interface).
        #[no_mangle]
        pub unsafe extern "C" fn $gesvd(
            jobu: *const c_char,
            jobvt: *const c_char,
            m: *const c_int,
            n: *const c_int,
            a: *mut $t,
            lda: *const c_int,
            s: *mut $t,
            u: *mut $t,
            ldu: *const c_int,
            vt: *mut $t,
            ldvt: *const c_int,
            work: *mut $t,
            lwork: *const c_int,
            info: *mut c_int,
        ) {
            svd::gesvd(jobu, jobvt, m, n, a, lda, s, u, ldu, vt, ldvt, work, lwork, info)
        }

        /// LAPACK `?gesv`: LU solve with partial pivoting.
        #[no_mangle]
        pub unsafe extern "C" fn $gesv(
            n: *const c_int,
            nrhs: *const c_int,
            a: *mut $t,
            lda: *const c_int,
            ipiv: *mut c_int,
            b: *mut $t,
            ldb: *const c_int,
            info: *mut c_int,
        ) {
            lu::gesv(n, nrhs, a, lda, ipiv, b, ldb, info)
        }
    };
}

provide!(f64, dgemm_, dgemv_, dsymv_, dsyrk_, dsyr2k_, dsyevr_, dpotrf_, dpotrs_, dgesdd_, dgesvd_, dgesv_);
provide!(f32, sgemm_, sgemv_, ssymv_, ssyrk_, ssyr2k_, ssyevr_, spotrf_, spotrs_, sgesdd_, sgesvd_, sgesv_);
