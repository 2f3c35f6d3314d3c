//! LAPACK routines against direct faer computations and independent identities
//! (reconstruction, residuals, trace and Frobenius-norm invariants), with padded leading
//! dimensions, both `uplo` variants (the unreferenced triangle holds NaN or must come back
//! bit-for-bit), workspace queries and `info` codes.

use crate::common::*;
use faer::{Mat, Side};
use lapack_faer::*;

/// Round-off tolerance for O(n) accumulations on well-conditioned matrices of size n.
fn tol(n: usize) -> f64 {
    1e-13 * (n as f64 + 1.0)
}

fn to_faer(a: &Padded) -> Mat<f64> {
    Mat::from_fn(a.rows, a.cols, |i, j| a.get(i, j))
}

fn in_triangle(uplo: u8, i: usize, j: usize) -> bool {
    if uplo == b'U' {
        i <= j
    } else {
        i >= j
    }
}

// ---------------------------------------------------------------- potrf / potrs

#[test]
fn potrf_factor_reconstructs_and_keeps_other_triangle() {
    let mut rng = Rng::new(10);
    for n in [1usize, 2, 4, 7, 16, 33, 70] {
        for uplo in [b'L', b'U', b'l', b'u'] {
            let ul = uplo.to_ascii_uppercase();
            let spd = random_spd(&mut rng, n, 3);
            // The unreferenced triangle holds junk that must survive untouched.
            let mut a = spd.clone();
            for j in 0..n {
                for i in 0..n {
                    if !in_triangle(ul, i, j) {
                        a.set(i, j, 1000.0 + (i * n + j) as f64);
                    }
                }
            }
            let before = a.clone();
            let mut info = 99;
            unsafe { dpotrf_(&c(uplo), &(n as i32), a.data.as_mut_ptr(), &a.ld_i32(), &mut info) };
            assert_eq!(info, 0);
            assert!(a.padding_intact());
            for j in 0..n {
                for i in 0..n {
                    if !in_triangle(ul, i, j) {
                        assert_eq!(a.get(i, j).to_bits(), before.get(i, j).to_bits(), "potrf touched ({i},{j})");
                    }
                }
            }
            // Factor G (lower) with A = G Gᵀ: G = L, or G = Uᵀ.
            let g = |i: usize, j: usize| {
                let (r, s) = if ul == b'L' { (i, j) } else { (j, i) };
                if in_triangle(ul, r, s) {
                    a.get(r, s)
                } else {
                    0.0
                }
            };
            if ul == b'L' {
                // Lower case: compare to faer's own Cholesky factor directly.
                let llt = to_faer(&spd).llt(Side::Lower).unwrap();
                let l = llt.L();
                for j in 0..n {
                    for i in j..n {
                        assert_close(a.get(i, j), l[(i, j)], tol(n), "dpotrf vs faer llt");
                    }
                }
            }
            for i in 0..n {
                for j in 0..n {
                    let r: f64 = (0..n).map(|k| g(i, k) * g(j, k)).sum();
                    assert_close(r, spd.get(i, j), tol(n) * n as f64, "G Gᵀ = A");
                }
                assert!(g(i, i) > 0.0, "positive diagonal");
            }
        }
    }
}

#[test]
fn potrf_reports_first_non_positive_minor_one_based() {
    // Leading 2 × 2 minor positive definite, leading 3 × 3 not: info = 3.
    let a0 = [4.0, 2.0, 0.0, 0.0, 2.0, 5.0, 9.0, 0.0, 0.0, 9.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    for uplo in [b'L', b'U'] {
        let mut a = a0;
        let mut info = 0;
        unsafe { dpotrf_(&c(uplo), &4, a.as_mut_ptr(), &4, &mut info) };
        assert_eq!(info, 3, "uplo {}", uplo as char);
        let mut s: Vec<f32> = a0.iter().map(|&x| x as f32).collect();
        unsafe { spotrf_(&c(uplo), &4, s.as_mut_ptr(), &4, &mut info) };
        assert_eq!(info, 3);
    }
    let mut neg = [-1.0, 0.0, 0.0, 1.0];
    let mut info = 0;
    unsafe { dpotrf_(&c(b'L'), &2, neg.as_mut_ptr(), &2, &mut info) };
    assert_eq!(info, 1);
    let mut nan = [1.0, 0.0, 0.0, f64::NAN];
    unsafe { dpotrf_(&c(b'L'), &2, nan.as_mut_ptr(), &2, &mut info) };
    assert_eq!(info, 2, "NaN pivot is not positive");
    let mut semidef = [1.0, 1.0, 1.0, 1.0];
    unsafe { dpotrf_(&c(b'U'), &2, semidef.as_mut_ptr(), &2, &mut info) };
    assert_eq!(info, 2, "singular PSD is not PD");
}

#[test]
fn potrf_potrs_argument_errors() {
    let mut a = [1.0; 9];
    let mut b = [1.0; 9];
    let mut info = 0;
    unsafe {
        dpotrf_(&c(b'X'), &3, a.as_mut_ptr(), &3, &mut info);
        assert_eq!(info, -1);
        dpotrf_(&c(b'L'), &-1, a.as_mut_ptr(), &3, &mut info);
        assert_eq!(info, -2);
        dpotrf_(&c(b'L'), &3, a.as_mut_ptr(), &2, &mut info);
        assert_eq!(info, -4);
        dpotrf_(&c(b'L'), &0, a.as_mut_ptr(), &1, &mut info);
        assert_eq!(info, 0);
        dpotrs_(&c(b'Q'), &3, &1, a.as_ptr(), &3, b.as_mut_ptr(), &3, &mut info);
        assert_eq!(info, -1);
        dpotrs_(&c(b'L'), &3, &-1, a.as_ptr(), &3, b.as_mut_ptr(), &3, &mut info);
        assert_eq!(info, -3);
        dpotrs_(&c(b'L'), &3, &1, a.as_ptr(), &2, b.as_mut_ptr(), &3, &mut info);
        assert_eq!(info, -5);
        dpotrs_(&c(b'L'), &3, &1, a.as_ptr(), &3, b.as_mut_ptr(), &2, &mut info);
        assert_eq!(info, -7);
    }
    assert!(a.iter().all(|&x| x == 1.0) && b.iter().all(|&x| x == 1.0));
}

#[test]
fn potrs_solves_with_both_factor_layouts() {
    let mut rng = Rng::new(11);
    for n in [1usize, 3, 8, 25] {
        for uplo in [b'L', b'U'] {
            for nrhs in [1usize, 4] {
                let spd = random_spd(&mut rng, n, 2);
                let mut f = spd.clone();
                // potrs must not read the other triangle either.
                for j in 0..n {
                    for i in 0..n {
                        if !in_triangle(uplo, i, j) {
                            f.set(i, j, f64::NAN);
                        }
                    }
                }
                let mut info = 0;
                unsafe { dpotrf_(&c(uplo), &(n as i32), f.data.as_mut_ptr(), &f.ld_i32(), &mut info) };
                assert_eq!(info, 0);
                let b = Padded::random(&mut rng, n, nrhs, 3);
                let mut x = b.clone();
                unsafe {
                    dpotrs_(
                        &c(uplo),
                        &(n as i32),
                        &(nrhs as i32),
                        f.data.as_ptr(),
                        &f.ld_i32(),
                        x.data.as_mut_ptr(),
                        &x.ld_i32(),
                        &mut info,
                    )
                };
                assert_eq!(info, 0);
                assert!(x.padding_intact());
                for r in 0..nrhs {
                    for i in 0..n {
                        let ax: f64 = (0..n).map(|k| spd.get(i, k) * x.get(k, r)).sum();
                        assert_close(ax, b.get(i, r), tol(n) * n as f64, "A x = b");
                    }
                }
                // f32 path.
                let mut f32s = spd.to_f32();
                let mut x32 = b.to_f32();
                unsafe {
                    spotrf_(&c(uplo), &(n as i32), f32s.as_mut_ptr(), &spd.ld_i32(), &mut info);
                    assert_eq!(info, 0);
                    spotrs_(&c(uplo), &(n as i32), &(nrhs as i32), f32s.as_ptr(), &spd.ld_i32(), x32.as_mut_ptr(), &b.ld_i32(), &mut info);
                }
                for (i, &xi) in x32.iter().take(n).enumerate() {
                    assert_close(xi as f64, x.get(i, 0), 1e-4, "spotrs");
                }
            }
        }
    }
}

// ---------------------------------------------------------------- syevr

/// Calls dsyevr the way clarabel does: a size query with lwork = liwork = -1 on one-element
/// arrays, then the real call with arrays of the returned sizes.
#[allow(clippy::too_many_arguments)]
fn syevr(jobz: u8, range: u8, uplo: u8, a: &mut Padded, vl: f64, vu: f64, il: i32, iu: i32) -> (i32, Vec<f64>, Padded, Vec<i32>, i32) {
    let n = a.rows;
    let mut w = vec![0.0; n.max(1)];
    let mut z = Padded::from_fn(n, n, 2, |_, _| 0.0);
    let mut isuppz = vec![0; 2 * n.max(1)];
    let (mut m, mut info) = (0, 0);
    let mut work = vec![0.0; 1];
    let mut iwork = vec![0; 1];
    unsafe {
        dsyevr_(
            &c(jobz),
            &c(range),
            &c(uplo),
            &(n as i32),
            a.data.as_mut_ptr(),
            &a.ld_i32(),
            &vl,
            &vu,
            &il,
            &iu,
            &-1.0,
            &mut m,
            w.as_mut_ptr(),
            z.data.as_mut_ptr(),
            &z.ld_i32(),
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &-1,
            iwork.as_mut_ptr(),
            &-1,
            &mut info,
        );
    }
    assert_eq!(info, 0, "query");
    assert_eq!(work[0], (26 * n).max(1) as f64);
    assert_eq!(iwork[0], (10 * n).max(1) as i32);
    let (lwork, liwork) = (work[0] as i32, iwork[0]);
    work.resize(lwork as usize, 0.0);
    iwork.resize(liwork as usize, 0);
    unsafe {
        dsyevr_(
            &c(jobz),
            &c(range),
            &c(uplo),
            &(n as i32),
            a.data.as_mut_ptr(),
            &a.ld_i32(),
            &vl,
            &vu,
            &il,
            &iu,
            &-1.0,
            &mut m,
            w.as_mut_ptr(),
            z.data.as_mut_ptr(),
            &z.ld_i32(),
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &lwork,
            iwork.as_mut_ptr(),
            &liwork,
            &mut info,
        );
    }
    (m, w, z, isuppz, info)
}

#[test]
fn syevr_all_eigenvalues_match_faer_and_invariants() {
    let mut rng = Rng::new(12);
    for n in [1usize, 4, 5, 10, 31, 64] {
        for uplo in [b'U', b'L'] {
            let s = random_sym(&mut rng, n, 3);
            let mut a = s.clone();
            for j in 0..n {
                for i in 0..n {
                    if !in_triangle(uplo, i, j) {
                        a.set(i, j, f64::NAN);
                    }
                }
            }
            for jobz in [b'N', b'V'] {
                let (m, w, z, isuppz, info) = syevr(jobz, b'A', uplo, &mut a, 0.0, 0.0, 0, 0);
                assert_eq!((info, m), (0, n as i32));
                let want = to_faer(&s).self_adjoint_eigenvalues(Side::Lower).unwrap();
                for i in 0..n {
                    assert_close(w[i], want[i], tol(n), "dsyevr vs faer");
                    if i > 0 {
                        assert!(w[i] >= w[i - 1], "ascending");
                    }
                }
                // Σλ = tr A and Σλ² = ‖A‖_F², independent of any eigen-solver.
                let trace: f64 = (0..n).map(|i| s.get(i, i)).sum();
                let frob: f64 = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| s.get(i, j).powi(2)).sum();
                assert_close(w[..n].iter().sum(), trace, tol(n) * n as f64, "trace");
                assert_close(w[..n].iter().map(|x| x * x).sum(), frob, tol(n) * n as f64, "frobenius");
                if jobz == b'V' {
                    assert!(z.padding_intact());
                    for k in 0..n {
                        for i in 0..n {
                            let av: f64 = (0..n).map(|l| s.get(i, l) * z.get(l, k)).sum();
                            assert_close(av, w[k] * z.get(i, k), tol(n) * 10.0, "A v = λ v");
                        }
                        for l in 0..n {
                            let d: f64 = (0..n).map(|i| z.get(i, k) * z.get(i, l)).sum();
                            assert_close(d, if k == l { 1.0 } else { 0.0 }, tol(n) * 10.0, "ZᵀZ = I");
                        }
                        let (first, last) = (isuppz[2 * k] as usize, isuppz[2 * k + 1] as usize);
                        assert!(1 <= first && first <= last && last <= n);
                        assert!(z.get(first - 1, k) != 0.0 && z.get(last - 1, k) != 0.0);
                    }
                }
            }
        }
    }
}

#[test]
fn syevr_index_and_value_ranges() {
    let mut rng = Rng::new(13);
    let n = 9;
    let s = random_sym(&mut rng, n, 1);
    let all = to_faer(&s).self_adjoint_eigenvalues(Side::Lower).unwrap();
    let mut a = s.clone();
    let (m, w, z, _, info) = syevr(b'V', b'I', b'L', &mut a, 0.0, 0.0, 3, 6);
    assert_eq!((info, m), (0, 4));
    for k in 0..4 {
        assert_close(w[k], all[k + 2], tol(n), "range I");
        for i in 0..n {
            let av: f64 = (0..n).map(|l| s.get(i, l) * z.get(l, k)).sum();
            assert_close(av, w[k] * z.get(i, k), tol(n) * 10.0, "range I vectors");
        }
    }
    // Half-open interval (vl, vu] around the 2nd..5th eigenvalues.
    let vl = 0.5 * (all[0] + all[1]);
    let vu = all[4];
    let (m, w, _, _, info) = syevr(b'N', b'V', b'U', &mut a, vl, vu, 0, 0);
    assert_eq!((info, m), (0, 4));
    for k in 0..4 {
        assert_close(w[k], all[k + 1], tol(n), "range V");
    }
}

#[test]
fn syevr_argument_errors_and_small_workspace() {
    let n = 4;
    let mut a = vec![1.0; 16];
    let mut w = vec![0.0; 4];
    let mut z = vec![0.0; 16];
    let mut isuppz = vec![0; 8];
    let mut work = vec![0.0; 26 * n];
    let mut iwork = vec![0; 10 * n];
    let run = |jobz: u8,
               range: u8,
               uplo: u8,
               nn: i32,
               lda: i32,
               vl: f64,
               vu: f64,
               il: i32,
               iu: i32,
               ldz: i32,
               lwork: i32,
               liwork: i32,
               a: &mut [f64],
               w: &mut [f64],
               z: &mut [f64],
               isuppz: &mut [i32],
               work: &mut [f64],
               iwork: &mut [i32]| {
        let (mut m, mut info) = (0, 0);
        unsafe {
            dsyevr_(
                &c(jobz),
                &c(range),
                &c(uplo),
                &nn,
                a.as_mut_ptr(),
                &lda,
                &vl,
                &vu,
                &il,
                &iu,
                &0.0,
                &mut m,
                w.as_mut_ptr(),
                z.as_mut_ptr(),
                &ldz,
                isuppz.as_mut_ptr(),
                work.as_mut_ptr(),
                &lwork,
                iwork.as_mut_ptr(),
                &liwork,
                &mut info,
            );
        }
        info
    };
    let lw = (26 * n) as i32;
    let liw = (10 * n) as i32;
    // (jobz, range, uplo, n, lda, vl, vu, il, iu, ldz, lwork, liwork, expected info)
    type Case = (u8, u8, u8, i32, i32, f64, f64, i32, i32, i32, i32, i32, i32);
    let cases: [Case; 10] = [
        (b'X', b'A', b'U', 4, 4, 0., 0., 0, 0, 4, lw, liw, -1),
        (b'N', b'X', b'U', 4, 4, 0., 0., 0, 0, 4, lw, liw, -2),
        (b'N', b'A', b'X', 4, 4, 0., 0., 0, 0, 4, lw, liw, -3),
        (b'N', b'A', b'U', -1, 4, 0., 0., 0, 0, 4, lw, liw, -4),
        (b'N', b'A', b'U', 4, 3, 0., 0., 0, 0, 4, lw, liw, -6),
        (b'N', b'V', b'U', 4, 4, 1., 1., 0, 0, 4, lw, liw, -8),
        (b'N', b'I', b'U', 4, 4, 0., 0., 0, 2, 4, lw, liw, -9),
        (b'N', b'I', b'U', 4, 4, 0., 0., 2, 5, 4, lw, liw, -10),
        (b'V', b'A', b'U', 4, 4, 0., 0., 0, 0, 3, lw, liw, -15),
        (b'N', b'A', b'U', 4, 4, 0., 0., 0, 0, 4, lw - 1, liw, -18),
    ];
    for (jobz, range, uplo, nn, lda, vl, vu, il, iu, ldz, lwork, liwork, want) in cases {
        let info =
            run(jobz, range, uplo, nn, lda, vl, vu, il, iu, ldz, lwork, liwork, &mut a, &mut w, &mut z, &mut isuppz, &mut work, &mut iwork);
        assert_eq!(info, want, "case jobz={} range={} uplo={}", jobz as char, range as char, uplo as char);
    }
    let info = run(b'N', b'A', b'U', 4, 4, 0., 0., 0, 0, 4, lw, liw - 1, &mut a, &mut w, &mut z, &mut isuppz, &mut work, &mut iwork);
    assert_eq!(info, -20);
    // n = 0: nothing to compute, m = 0.
    let info = run(b'V', b'A', b'U', 0, 1, 0., 0., 0, 0, 1, 1, 1, &mut a, &mut w, &mut z, &mut isuppz, &mut work, &mut iwork);
    assert_eq!(info, 0);
}

#[test]
fn ssyevr_matches_dsyevr() {
    let mut rng = Rng::new(14);
    let n = 12;
    let s = random_sym(&mut rng, n, 0);
    let mut a = s.clone();
    let (_, w64, _, _, _) = syevr(b'N', b'A', b'U', &mut a, 0.0, 0.0, 0, 0);
    let mut a32 = s.to_f32();
    let mut w = vec![0f32; n];
    let mut z = vec![0f32; 1];
    let mut isuppz = vec![0; 2 * n];
    let mut work = vec![0f32; 1];
    let mut iwork = vec![0; 1];
    let (mut m, mut info) = (0, 0);
    let ni = n as i32;
    unsafe {
        ssyevr_(
            &c(b'N'),
            &c(b'A'),
            &c(b'U'),
            &ni,
            a32.as_mut_ptr(),
            &ni,
            &0.0,
            &0.0,
            &0,
            &0,
            &-1.0,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &ni,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &-1,
            iwork.as_mut_ptr(),
            &-1,
            &mut info,
        );
        assert_eq!(info, 0);
        let (lw, liw) = (work[0] as i32, iwork[0]);
        work.resize(lw as usize, 0.0);
        iwork.resize(liw as usize, 0);
        ssyevr_(
            &c(b'N'),
            &c(b'A'),
            &c(b'U'),
            &ni,
            a32.as_mut_ptr(),
            &ni,
            &0.0,
            &0.0,
            &0,
            &0,
            &-1.0,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &ni,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &lw,
            iwork.as_mut_ptr(),
            &liw,
            &mut info,
        );
    }
    assert_eq!((info, m), (0, ni));
    for i in 0..n {
        assert_close(w[i] as f64, w64[i], 1e-5, "ssyevr");
    }
}

// ---------------------------------------------------------------- gesdd / gesvd

/// Checks an SVD: descending nonnegative σ matching faer's singular values, orthonormal
/// columns of U and rows of Vᵀ, and A = U Σ Vᵀ over the first k = min(m, n) triplets.
fn check_svd(a: &Padded, s: &[f64], u: Option<&Padded>, vt: Option<&Padded>, what: &str) {
    let (m, n) = (a.rows, a.cols);
    let k = m.min(n);
    let want = to_faer(a).singular_values().unwrap();
    let t = tol(m.max(n)) * 10.0;
    for i in 0..k {
        assert_close(s[i], want[i], t, what);
        assert!(s[i] >= 0.0 && (i == 0 || s[i] <= s[i - 1]));
    }
    if let Some(u) = u {
        for p in 0..u.cols {
            for q in 0..u.cols {
                let d: f64 = (0..m).map(|i| u.get(i, p) * u.get(i, q)).sum();
                assert_close(d, if p == q { 1.0 } else { 0.0 }, t, "UᵀU = I");
            }
        }
    }
    if let Some(vt) = vt {
        for p in 0..vt.rows {
            for q in 0..vt.rows {
                let d: f64 = (0..n).map(|j| vt.get(p, j) * vt.get(q, j)).sum();
                assert_close(d, if p == q { 1.0 } else { 0.0 }, t, "VᵀV = I");
            }
        }
    }
    if let (Some(u), Some(vt)) = (u, vt) {
        for i in 0..m {
            for j in 0..n {
                let r: f64 = (0..k).map(|l| u.get(i, l) * s[l] * vt.get(l, j)).sum();
                assert_close(r, a.get(i, j), t, "U Σ Vᵀ = A");
            }
        }
    }
}

/// Shrinks a padded buffer's logical shape (the leading dimension stays).
fn shaped(p: &Padded, rows: usize, cols: usize) -> Padded {
    Padded { rows, cols, ..p.clone() }
}

#[test]
fn gesdd_all_jobs_and_shapes() {
    let mut rng = Rng::new(15);
    for &(m, n) in &[(4, 4), (6, 3), (3, 6), (20, 20), (33, 17), (1, 5)] {
        for jobz in [b'S', b'A', b'N', b'O'] {
            let a0 = Padded::random(&mut rng, m, n, 2);
            let mut a = a0.clone();
            let k = m.min(n);
            let (ucols, vtrows) = if jobz == b'A' { (m, n) } else { (k, k) };
            let mut u = Padded::from_fn(m, m, 1, |_, _| 0.0);
            let mut vt = Padded::from_fn(n, n, 3, |_, _| 0.0);
            let mut s = vec![0.0; k];
            let mut iwork = vec![0; 8 * k];
            let mut work = vec![0.0; 1];
            let mut info = 0;
            let (mi, ni) = (m as i32, n as i32);
            unsafe {
                dgesdd_(
                    &c(jobz),
                    &mi,
                    &ni,
                    a.data.as_mut_ptr(),
                    &a.ld_i32(),
                    s.as_mut_ptr(),
                    u.data.as_mut_ptr(),
                    &u.ld_i32(),
                    vt.data.as_mut_ptr(),
                    &vt.ld_i32(),
                    work.as_mut_ptr(),
                    &-1,
                    iwork.as_mut_ptr(),
                    &mut info,
                );
            }
            assert_eq!(info, 0);
            let lwork = work[0] as i32;
            let (mn, mx) = (k as i32, m.max(n) as i32);
            let documented = match jobz {
                b'N' => 3 * mn + mx.max(7 * mn),
                b'O' => 3 * mn + mx.max(5 * mn * mn + 4 * mn),
                b'S' => 4 * mn * mn + 7 * mn,
                _ => 4 * mn * mn + 6 * mn + mx,
            };
            assert_eq!(lwork, documented, "LAPACK's minimal lwork");
            work.resize(lwork as usize, 0.0);
            unsafe {
                dgesdd_(
                    &c(jobz),
                    &mi,
                    &ni,
                    a.data.as_mut_ptr(),
                    &a.ld_i32(),
                    s.as_mut_ptr(),
                    u.data.as_mut_ptr(),
                    &u.ld_i32(),
                    vt.data.as_mut_ptr(),
                    &vt.ld_i32(),
                    work.as_mut_ptr(),
                    &lwork,
                    iwork.as_mut_ptr(),
                    &mut info,
                );
            }
            assert_eq!(info, 0);
            assert!(u.padding_intact() && vt.padding_intact() && a.padding_intact());
            match jobz {
                b'N' => check_svd(&a0, &s, None, None, "gesdd N"),
                b'O' if m >= n => check_svd(&a0, &s, Some(&shaped(&a, m, n)), Some(&shaped(&vt, n, n)), "gesdd O tall"),
                b'O' => check_svd(&a0, &s, Some(&shaped(&u, m, m)), Some(&shaped(&a, m, n)), "gesdd O wide"),
                _ => check_svd(&a0, &s, Some(&shaped(&u, m, ucols)), Some(&shaped(&vt, vtrows, n)), "gesdd S/A"),
            }
            // One lwork short of the minimum is an argument error.
            let short = lwork - 1;
            unsafe {
                dgesdd_(
                    &c(jobz),
                    &mi,
                    &ni,
                    a.data.as_mut_ptr(),
                    &a.ld_i32(),
                    s.as_mut_ptr(),
                    u.data.as_mut_ptr(),
                    &u.ld_i32(),
                    vt.data.as_mut_ptr(),
                    &vt.ld_i32(),
                    work.as_mut_ptr(),
                    &short,
                    iwork.as_mut_ptr(),
                    &mut info,
                );
            }
            assert_eq!(info, -12);
        }
    }
}

#[test]
fn gesvd_job_combinations() {
    let mut rng = Rng::new(16);
    let jobs = [b'A', b'S', b'O', b'N'];
    for &(m, n) in &[(5, 5), (7, 4), (4, 7)] {
        for ju in jobs {
            for jv in jobs {
                let a0 = Padded::random(&mut rng, m, n, 1);
                let mut a = a0.clone();
                let k = m.min(n);
                let mut u = Padded::from_fn(m, m, 2, |_, _| 0.0);
                let mut vt = Padded::from_fn(n, n, 1, |_, _| 0.0);
                let mut s = vec![0.0; k];
                let mut work = vec![0.0; 1];
                let mut info = 0;
                let (mi, ni) = (m as i32, n as i32);
                unsafe {
                    dgesvd_(
                        &c(ju),
                        &c(jv),
                        &mi,
                        &ni,
                        a.data.as_mut_ptr(),
                        &a.ld_i32(),
                        s.as_mut_ptr(),
                        u.data.as_mut_ptr(),
                        &u.ld_i32(),
                        vt.data.as_mut_ptr(),
                        &vt.ld_i32(),
                        work.as_mut_ptr(),
                        &-1,
                        &mut info,
                    );
                }
                if ju == b'O' && jv == b'O' {
                    assert_eq!(info, -2);
                    continue;
                }
                assert_eq!(info, 0);
                let lwork = work[0] as i32;
                assert_eq!(lwork, (3 * k + m.max(n)).max(5 * k) as i32);
                work.resize(lwork as usize, 0.0);
                unsafe {
                    dgesvd_(
                        &c(ju),
                        &c(jv),
                        &mi,
                        &ni,
                        a.data.as_mut_ptr(),
                        &a.ld_i32(),
                        s.as_mut_ptr(),
                        u.data.as_mut_ptr(),
                        &u.ld_i32(),
                        vt.data.as_mut_ptr(),
                        &vt.ld_i32(),
                        work.as_mut_ptr(),
                        &lwork,
                        &mut info,
                    );
                }
                assert_eq!(info, 0);
                let uu = match ju {
                    b'A' => Some(shaped(&u, m, m)),
                    b'S' => Some(shaped(&u, m, k)),
                    b'O' => Some(shaped(&a, m, k)),
                    _ => None,
                };
                let vv = match jv {
                    b'A' => Some(shaped(&vt, n, n)),
                    b'S' => Some(shaped(&vt, k, n)),
                    b'O' => Some(shaped(&a, k, n)),
                    _ => None,
                };
                check_svd(&a0, &s, uu.as_ref(), vv.as_ref(), "gesvd");
            }
        }
    }
}

#[test]
fn svd_argument_errors_and_f32() {
    let mut a = vec![1.0; 12];
    let mut s = vec![0.0; 3];
    let mut u = vec![0.0; 16];
    let mut vt = vec![0.0; 9];
    let mut work = vec![0.0; 200];
    let mut iwork = vec![0; 24];
    let mut info = 0;
    unsafe {
        dgesdd_(
            &c(b'X'),
            &4,
            &3,
            a.as_mut_ptr(),
            &4,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &4,
            vt.as_mut_ptr(),
            &3,
            work.as_mut_ptr(),
            &200,
            iwork.as_mut_ptr(),
            &mut info,
        );
        assert_eq!(info, -1);
        dgesdd_(
            &c(b'S'),
            &4,
            &3,
            a.as_mut_ptr(),
            &3,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &4,
            vt.as_mut_ptr(),
            &3,
            work.as_mut_ptr(),
            &200,
            iwork.as_mut_ptr(),
            &mut info,
        );
        assert_eq!(info, -5);
        dgesdd_(
            &c(b'S'),
            &4,
            &3,
            a.as_mut_ptr(),
            &4,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &3,
            vt.as_mut_ptr(),
            &3,
            work.as_mut_ptr(),
            &200,
            iwork.as_mut_ptr(),
            &mut info,
        );
        assert_eq!(info, -8);
        dgesdd_(
            &c(b'S'),
            &4,
            &3,
            a.as_mut_ptr(),
            &4,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &4,
            vt.as_mut_ptr(),
            &2,
            work.as_mut_ptr(),
            &200,
            iwork.as_mut_ptr(),
            &mut info,
        );
        assert_eq!(info, -10);
        dgesvd_(
            &c(b'S'),
            &c(b'X'),
            &4,
            &3,
            a.as_mut_ptr(),
            &4,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &4,
            vt.as_mut_ptr(),
            &3,
            work.as_mut_ptr(),
            &200,
            &mut info,
        );
        assert_eq!(info, -2);
        dgesvd_(
            &c(b'A'),
            &c(b'A'),
            &4,
            &3,
            a.as_mut_ptr(),
            &4,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &4,
            vt.as_mut_ptr(),
            &2,
            work.as_mut_ptr(),
            &200,
            &mut info,
        );
        assert_eq!(info, -11);
        dgesvd_(
            &c(b'A'),
            &c(b'A'),
            &4,
            &3,
            a.as_mut_ptr(),
            &4,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &4,
            vt.as_mut_ptr(),
            &3,
            work.as_mut_ptr(),
            &2,
            &mut info,
        );
        assert_eq!(info, -13);
    }
    // f32: singular values of a known diagonal-times-permutation matrix.
    let mut a32 = vec![0f32, 3.0, 0.0, 0.0, 0.0, -5.0, 2.0, 0.0, 0.0];
    let mut s32 = vec![0f32; 3];
    let mut u32 = vec![0f32; 9];
    let mut vt32 = vec![0f32; 9];
    let mut w32 = vec![0f32; 200];
    unsafe {
        sgesdd_(
            &c(b'S'),
            &3,
            &3,
            a32.as_mut_ptr(),
            &3,
            s32.as_mut_ptr(),
            u32.as_mut_ptr(),
            &3,
            vt32.as_mut_ptr(),
            &3,
            w32.as_mut_ptr(),
            &200,
            iwork.as_mut_ptr(),
            &mut info,
        );
        assert_eq!(info, 0);
        assert!((s32[0] - 5.0).abs() < 1e-5 && (s32[1] - 3.0).abs() < 1e-5 && (s32[2] - 2.0).abs() < 1e-5);
        let mut a32 = vec![0f32, 3.0, 0.0, 0.0, 0.0, -5.0, 2.0, 0.0, 0.0];
        sgesvd_(
            &c(b'N'),
            &c(b'N'),
            &3,
            &3,
            a32.as_mut_ptr(),
            &3,
            s32.as_mut_ptr(),
            u32.as_mut_ptr(),
            &1,
            vt32.as_mut_ptr(),
            &1,
            w32.as_mut_ptr(),
            &200,
            &mut info,
        );
        assert_eq!(info, 0);
        assert!((s32[0] - 5.0).abs() < 1e-5 && (s32[2] - 2.0).abs() < 1e-5);
    }
}

// ---------------------------------------------------------------- gesv

#[test]
fn gesv_solves_and_ipiv_reproduces_p_l_u() {
    let mut rng = Rng::new(17);
    for n in [1usize, 2, 5, 12, 40] {
        for nrhs in [1usize, 3] {
            let a0 = Padded::random(&mut rng, n, n, 2);
            let b0 = Padded::random(&mut rng, n, nrhs, 1);
            let (mut a, mut b) = (a0.clone(), b0.clone());
            let mut ipiv = vec![0; n];
            let mut info = 0;
            unsafe {
                dgesv_(
                    &(n as i32),
                    &(nrhs as i32),
                    a.data.as_mut_ptr(),
                    &a.ld_i32(),
                    ipiv.as_mut_ptr(),
                    b.data.as_mut_ptr(),
                    &b.ld_i32(),
                    &mut info,
                )
            };
            assert_eq!(info, 0);
            assert!(a.padding_intact() && b.padding_intact());
            for r in 0..nrhs {
                for i in 0..n {
                    let ax: f64 = (0..n).map(|k| a0.get(i, k) * b.get(k, r)).sum();
                    assert_close(ax, b0.get(i, r), 1e-10 * n as f64, "A x = b");
                }
            }
            // Apply LAPACK's interchanges to A's rows in order: the result is L U.
            let mut pa = a0.clone();
            for (i, &pi) in ipiv.iter().enumerate() {
                let p = pi as usize - 1;
                assert!(p >= i && p < n, "ipiv is 1-based and ≥ i");
                for j in 0..n {
                    let t = pa.get(i, j);
                    pa.set(i, j, pa.get(p, j));
                    pa.set(p, j, t);
                }
            }
            for i in 0..n {
                for j in 0..n {
                    let lu: f64 = (0..=i.min(j)).map(|k| (if k == i { 1.0 } else { a.get(i, k) }) * a.get(k, j)).sum();
                    assert_close(lu, pa.get(i, j), tol(n) * 10.0, "P A = L U");
                }
            }
            // Partial pivoting keeps |L| ≤ 1.
            for j in 0..n {
                for i in j + 1..n {
                    assert!(a.get(i, j).abs() <= 1.0 + 1e-12);
                }
            }
        }
    }
}

#[test]
fn gesv_singular_and_argument_errors() {
    // Column 2 (1-based) is twice column 1 and the multipliers (1/2, 1/4) are exact, so
    // U(2,2) = 0 exactly (with or without FMA): info = 2 and B is not solved.
    let mut a = vec![2.0, 1.0, 4.0, 4.0, 2.0, 8.0, 1.0, 0.0, 3.0];
    let mut b = vec![1.0, 1.0, 1.0];
    let mut ipiv = vec![0; 3];
    let mut info = 0;
    unsafe { dgesv_(&3, &1, a.as_mut_ptr(), &3, ipiv.as_mut_ptr(), b.as_mut_ptr(), &3, &mut info) };
    assert_eq!(info, 2);
    assert_eq!(b, vec![1.0, 1.0, 1.0]);
    let mut zero = vec![0.0; 4];
    unsafe { dgesv_(&2, &1, zero.as_mut_ptr(), &2, ipiv.as_mut_ptr(), b.as_mut_ptr(), &2, &mut info) };
    assert_eq!(info, 1);
    unsafe {
        dgesv_(&-1, &1, a.as_mut_ptr(), &3, ipiv.as_mut_ptr(), b.as_mut_ptr(), &3, &mut info);
        assert_eq!(info, -1);
        dgesv_(&3, &-1, a.as_mut_ptr(), &3, ipiv.as_mut_ptr(), b.as_mut_ptr(), &3, &mut info);
        assert_eq!(info, -2);
        dgesv_(&3, &1, a.as_mut_ptr(), &2, ipiv.as_mut_ptr(), b.as_mut_ptr(), &3, &mut info);
        assert_eq!(info, -4);
        dgesv_(&3, &1, a.as_mut_ptr(), &3, ipiv.as_mut_ptr(), b.as_mut_ptr(), &2, &mut info);
        assert_eq!(info, -7);
    }
    // f32: clarabel's own LU test data (clarabel 0.11.1 src/algebra/dense/blas/lu.rs).
    let mut a32 = vec![3f32, 2.0, 4.0, 2.0, 0.0, 2.0, 4.0, 2.0, 3.0];
    let mut b32 = vec![-5f32, -2.0, -2.0, 13.0, 4.0, 9.0];
    unsafe { sgesv_(&3, &2, a32.as_mut_ptr(), &3, ipiv.as_mut_ptr(), b32.as_mut_ptr(), &3, &mut info) };
    assert_eq!(info, 0);
    let want = [1f32, 0.0, -2.0, -1.0, 2.0, 3.0];
    assert!(b32.iter().zip(want).all(|(x, w)| (x - w).abs() < 1e-5), "{b32:?}");
}
