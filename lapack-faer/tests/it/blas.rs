//! BLAS routines against naive reference loops on random matrices, with padded leading
//! dimensions, every trans/uplo combination, the α/β special cases (β = 0 must not read
//! `C`, which holds NaN), and illegal arguments (outputs untouched).

use crate::common::*;
use lapack_faer::*;

/// Round-off bound for a length-k dot product of entries in [-1, 1] (with β C added):
/// k ε times the sum of magnitudes, generously.
fn tol64(k: usize) -> f64 {
    1e-14 * (k as f64 + 2.0)
}
fn tol32(k: usize) -> f64 {
    1e-5 * (k as f64 + 2.0)
}

fn opget(a: &Padded, trans: u8, i: usize, j: usize) -> f64 {
    if trans == b'N' {
        a.get(i, j)
    } else {
        a.get(j, i)
    }
}

#[test]
fn gemm_all_transposes_matches_naive() {
    let mut rng = Rng::new(1);
    for &(m, n, k) in &[(1, 1, 1), (3, 4, 5), (7, 2, 9), (17, 13, 11), (40, 33, 65), (0, 3, 2), (3, 0, 2), (4, 3, 0)] {
        for ta in [b'N', b'T', b'C', b'n', b't'] {
            for tb in [b'N', b'T'] {
                for &(alpha, beta) in &[(1.0, 0.0), (0.7, 1.0), (-1.3, 0.25), (0.0, 2.0), (0.0, 0.0), (2.0, -1.0)] {
                    let up = ta.to_ascii_uppercase();
                    let a = if up == b'N' { Padded::random(&mut rng, m, k, 3) } else { Padded::random(&mut rng, k, m, 2) };
                    let b = if tb == b'N' { Padded::random(&mut rng, k, n, 1) } else { Padded::random(&mut rng, n, k, 4) };
                    let mut cm = Padded::random(&mut rng, m, n, 2);
                    if beta == 0.0 {
                        for j in 0..n {
                            for i in 0..m {
                                cm.set(i, j, f64::NAN);
                            }
                        }
                    }
                    let want: Vec<Vec<f64>> = (0..m)
                        .map(|i| {
                            (0..n)
                                .map(|j| {
                                    let ab: f64 = (0..k).map(|l| opget(&a, up, i, l) * opget(&b, tb, l, j)).sum();
                                    alpha * ab + if beta == 0.0 { 0.0 } else { beta * cm.get(i, j) }
                                })
                                .collect()
                        })
                        .collect();
                    let (mi, ni, ki) = (m as i32, n as i32, k as i32);
                    let mut c32 = cm.to_f32();
                    unsafe {
                        dgemm_(
                            &c(ta),
                            &c(tb),
                            &mi,
                            &ni,
                            &ki,
                            &alpha,
                            a.data.as_ptr(),
                            &a.ld_i32(),
                            b.data.as_ptr(),
                            &b.ld_i32(),
                            &beta,
                            cm.data.as_mut_ptr(),
                            &cm.ld_i32(),
                        );
                        let (al, be) = (alpha as f32, beta as f32);
                        sgemm_(
                            &c(ta),
                            &c(tb),
                            &mi,
                            &ni,
                            &ki,
                            &al,
                            a.to_f32().as_ptr(),
                            &a.ld_i32(),
                            b.to_f32().as_ptr(),
                            &b.ld_i32(),
                            &be,
                            c32.as_mut_ptr(),
                            &cm.ld_i32(),
                        );
                    }
                    for i in 0..m {
                        for j in 0..n {
                            assert_close(cm.get(i, j), want[i][j], tol64(k), "dgemm");
                            assert_close(c32[i + j * cm.ld] as f64, want[i][j], tol32(k), "sgemm");
                        }
                    }
                    assert!(cm.padding_intact(), "dgemm wrote outside C");
                }
            }
        }
    }
}

#[test]
#[allow(clippy::needless_range_loop, reason = "entry-wise comparison of two matrices reads clearer with (i, j)")]
fn gemm_large_uses_fast_path_correctly() {
    let mut rng = Rng::new(2);
    let (m, n, k) = (150, 120, 130);
    let a = Padded::random(&mut rng, m, k, 5);
    let b = Padded::random(&mut rng, n, k, 0);
    let mut cm = Padded::random(&mut rng, m, n, 1);
    let c0 = cm.clone();
    let want = naive_mul(m, n, k, |i, l| a.get(i, l), |l, j| b.get(j, l));
    unsafe {
        dgemm_(
            &c(b'N'),
            &c(b'T'),
            &(m as i32),
            &(n as i32),
            &(k as i32),
            &1.5,
            a.data.as_ptr(),
            &a.ld_i32(),
            b.data.as_ptr(),
            &b.ld_i32(),
            &-0.5,
            cm.data.as_mut_ptr(),
            &cm.ld_i32(),
        );
    }
    for i in 0..m {
        for j in 0..n {
            assert_close(cm.get(i, j), 1.5 * want[i][j] - 0.5 * c0.get(i, j), tol64(k), "dgemm large");
        }
    }
}

#[test]
fn gemm_illegal_arguments_leave_c_untouched() {
    let a = [1.0; 16];
    let mut cm = vec![3.0; 16];
    // (transa, transb, m, n, k, lda, ldb, ldc)
    type Case = (u8, u8, i32, i32, i32, i32, i32, i32);
    let cases: [Case; 6] = [
        (b'X', b'N', 2, 2, 2, 2, 2, 2),  // transa
        (b'N', b'Q', 2, 2, 2, 2, 2, 2),  // transb
        (b'N', b'N', -1, 2, 2, 2, 2, 2), // m
        (b'N', b'N', 3, 2, 2, 2, 2, 3),  // lda < m
        (b'N', b'N', 2, 2, 3, 2, 2, 2),  // ldb < k
        (b'N', b'N', 3, 2, 2, 3, 2, 2),  // ldc < m
    ];
    for (ta, tb, m, n, k, lda, ldb, ldc) in cases {
        unsafe { dgemm_(&c(ta), &c(tb), &m, &n, &k, &1.0, a.as_ptr(), &lda, a.as_ptr(), &ldb, &0.0, cm.as_mut_ptr(), &ldc) };
        assert!(cm.iter().all(|&x| x == 3.0));
    }
}

/// Checks a symmetric update: only the `uplo` triangle of C changes, and it matches `want`.
#[allow(clippy::needless_range_loop, reason = "entry-wise triangle test reads clearer with (i, j)")]
fn check_triangle(cm: &Padded, c0: &Padded, uplo: u8, want: &[Vec<f64>], tol: f64, what: &str) {
    let n = cm.rows;
    for j in 0..n {
        for i in 0..n {
            let in_tri = if uplo == b'U' { i <= j } else { i >= j };
            if in_tri {
                assert_close(cm.get(i, j), want[i][j], tol, what);
            } else {
                assert_eq!(cm.get(i, j).to_bits(), c0.get(i, j).to_bits(), "{what} touched the other triangle at ({i},{j})");
            }
        }
    }
    assert!(cm.padding_intact(), "{what} wrote outside C");
}

#[test]
fn syrk_and_syr2k_match_naive_on_their_triangle_only() {
    let mut rng = Rng::new(3);
    for &(n, k) in &[(1, 1), (4, 3), (9, 12), (30, 7), (0, 3), (5, 0)] {
        for uplo in [b'U', b'L'] {
            for trans in [b'N', b'T'] {
                for &(alpha, beta) in &[(1.0, 0.0), (0.5, 1.0), (-2.0, 0.3), (0.0, -1.0)] {
                    let (ar, ac) = if trans == b'N' { (n, k) } else { (k, n) };
                    let a = Padded::random(&mut rng, ar, ac, 2);
                    let b = Padded::random(&mut rng, ar, ac, 1);
                    // x = op(A) as the n × k factor.
                    let x = |i: usize, l: usize| if trans == b'N' { a.get(i, l) } else { a.get(l, i) };
                    let y = |i: usize, l: usize| if trans == b'N' { b.get(i, l) } else { b.get(l, i) };
                    let mut c0 = Padded::random(&mut rng, n, n, 3);
                    if beta == 0.0 {
                        // The referenced triangle may hold NaN when β = 0.
                        for j in 0..n {
                            for i in 0..n {
                                if (uplo == b'U') == (i <= j) {
                                    c0.set(i, j, f64::NAN);
                                }
                            }
                        }
                    }
                    let base = |i: usize, j: usize| if beta == 0.0 { 0.0 } else { beta * c0.get(i, j) };
                    let want_rk: Vec<Vec<f64>> = (0..n)
                        .map(|i| (0..n).map(|j| alpha * (0..k).map(|l| x(i, l) * x(j, l)).sum::<f64>() + base(i, j)).collect())
                        .collect();
                    let want_r2k: Vec<Vec<f64>> = (0..n)
                        .map(|i| {
                            (0..n)
                                .map(|j| alpha * (0..k).map(|l| x(i, l) * y(j, l) + y(i, l) * x(j, l)).sum::<f64>() + base(i, j))
                                .collect()
                        })
                        .collect();
                    let (ni, ki) = (n as i32, k as i32);
                    let mut c1 = c0.clone();
                    let mut c2 = c0.clone();
                    let mut s1 = c0.to_f32();
                    let mut s2 = c0.to_f32();
                    unsafe {
                        dsyrk_(
                            &c(uplo),
                            &c(trans),
                            &ni,
                            &ki,
                            &alpha,
                            a.data.as_ptr(),
                            &a.ld_i32(),
                            &beta,
                            c1.data.as_mut_ptr(),
                            &c1.ld_i32(),
                        );
                        dsyr2k_(
                            &c(uplo),
                            &c(trans),
                            &ni,
                            &ki,
                            &alpha,
                            a.data.as_ptr(),
                            &a.ld_i32(),
                            b.data.as_ptr(),
                            &b.ld_i32(),
                            &beta,
                            c2.data.as_mut_ptr(),
                            &c2.ld_i32(),
                        );
                        let (al, be) = (alpha as f32, beta as f32);
                        ssyrk_(&c(uplo), &c(trans), &ni, &ki, &al, a.to_f32().as_ptr(), &a.ld_i32(), &be, s1.as_mut_ptr(), &c0.ld_i32());
                        ssyr2k_(
                            &c(uplo),
                            &c(trans),
                            &ni,
                            &ki,
                            &al,
                            a.to_f32().as_ptr(),
                            &a.ld_i32(),
                            b.to_f32().as_ptr(),
                            &b.ld_i32(),
                            &be,
                            s2.as_mut_ptr(),
                            &c0.ld_i32(),
                        );
                    }
                    check_triangle(&c1, &c0, uplo, &want_rk, tol64(k), "dsyrk");
                    check_triangle(&c2, &c0, uplo, &want_r2k, tol64(2 * k), "dsyr2k");
                    let back = |v: &[f32]| Padded { data: v.iter().map(|&x| x as f64).collect(), ..c0.clone() };
                    let c0_32 = Padded { data: c0.to_f32().iter().map(|&x| x as f64).collect(), ..c0.clone() };
                    check_triangle(&back(&s1), &c0_32, uplo, &want_rk, tol32(k), "ssyrk");
                    check_triangle(&back(&s2), &c0_32, uplo, &want_r2k, tol32(2 * k), "ssyr2k");
                }
            }
        }
    }
}

/// Places a logical vector of `len` values into a BLAS array with increment `inc`.
fn strided(v: &[f64], inc: i32) -> Vec<f64> {
    let step = inc.unsigned_abs() as usize;
    let mut out = vec![SENTINEL; (v.len().max(1) - 1) * step + 1];
    for (i, &x) in v.iter().enumerate() {
        let at = if inc > 0 { i * step } else { (v.len() - 1 - i) * step };
        out[at] = x;
    }
    out
}
fn unstrided(buf: &[f64], len: usize, inc: i32) -> Vec<f64> {
    let step = inc.unsigned_abs() as usize;
    (0..len).map(|i| buf[if inc > 0 { i * step } else { (len - 1 - i) * step }]).collect()
}

#[test]
fn gemv_and_symv_match_naive_with_strides() {
    let mut rng = Rng::new(4);
    for &(m, n) in &[(1, 1), (5, 3), (3, 8), (20, 20), (0, 4), (4, 0)] {
        for trans in [b'N', b'T'] {
            for &(incx, incy) in &[(1, 1), (2, 3), (-1, 1), (3, -2)] {
                for &(alpha, beta) in &[(1.0, 0.0), (0.3, 1.0), (-1.5, 2.0), (0.0, 0.5)] {
                    let a = Padded::random(&mut rng, m, n, 2);
                    let (lx, ly) = if trans == b'N' { (n, m) } else { (m, n) };
                    let x: Vec<f64> = (0..lx).map(|_| rng.next()).collect();
                    let y0: Vec<f64> = (0..ly).map(|_| if beta == 0.0 { f64::NAN } else { rng.next() }).collect();
                    let want: Vec<f64> = (0..ly)
                        .map(|i| {
                            alpha * (0..lx).map(|l| opget(&a, trans, i, l) * x[l]).sum::<f64>()
                                + if beta == 0.0 { 0.0 } else { beta * y0[i] }
                        })
                        .collect();
                    let xs = strided(&x, incx);
                    let mut ys = strided(&y0, incy);
                    let sentinel_slots: Vec<usize> = (0..ys.len()).filter(|&k| ys[k] == SENTINEL).collect();
                    unsafe {
                        dgemv_(
                            &c(trans),
                            &(m as i32),
                            &(n as i32),
                            &alpha,
                            a.data.as_ptr(),
                            &a.ld_i32(),
                            xs.as_ptr(),
                            &incx,
                            &beta,
                            ys.as_mut_ptr(),
                            &incy,
                        );
                    }
                    let got = unstrided(&ys, ly, incy);
                    if m == 0 || n == 0 {
                        // Reference BLAS returns at once: y is not even scaled by β.
                        assert!(got.iter().zip(&y0).all(|(g, y)| g.to_bits() == y.to_bits()));
                        continue;
                    }
                    for i in 0..ly {
                        assert_close(got[i], want[i], tol64(lx), "dgemv");
                    }
                    assert!(sentinel_slots.iter().all(|&k| ys[k] == SENTINEL), "dgemv wrote between strides");
                    let mut y32: Vec<f32> = strided(&y0, incy).iter().map(|&v| v as f32).collect();
                    let xs32: Vec<f32> = xs.iter().map(|&v| v as f32).collect();
                    unsafe {
                        sgemv_(
                            &c(trans),
                            &(m as i32),
                            &(n as i32),
                            &(alpha as f32),
                            a.to_f32().as_ptr(),
                            &a.ld_i32(),
                            xs32.as_ptr(),
                            &incx,
                            &(beta as f32),
                            y32.as_mut_ptr(),
                            &incy,
                        );
                    }
                    let got32 = unstrided(&y32.iter().map(|&v| v as f64).collect::<Vec<_>>(), ly, incy);
                    for i in 0..ly {
                        assert_close(got32[i], want[i], tol32(lx), "sgemv");
                    }
                }
            }
        }
    }
    // symv: the unreferenced triangle holds NaN, so reading it would poison y.
    for n in [1usize, 4, 9, 25, 0] {
        for uplo in [b'U', b'L'] {
            for &(incx, incy) in &[(1, 1), (2, -1)] {
                for &(alpha, beta) in &[(1.0, 0.0), (-0.5, 1.5)] {
                    let s = random_sym(&mut rng, n, 2);
                    let mut a = s.clone();
                    for j in 0..n {
                        for i in 0..n {
                            if (uplo == b'U' && i > j) || (uplo == b'L' && i < j) {
                                a.set(i, j, f64::NAN);
                            }
                        }
                    }
                    let x: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                    let y0: Vec<f64> = (0..n).map(|_| if beta == 0.0 { f64::NAN } else { rng.next() }).collect();
                    let want: Vec<f64> = (0..n)
                        .map(|i| alpha * (0..n).map(|l| s.get(i, l) * x[l]).sum::<f64>() + if beta == 0.0 { 0.0 } else { beta * y0[i] })
                        .collect();
                    let xs = strided(&x, incx);
                    let mut ys = strided(&y0, incy);
                    let mut y32: Vec<f32> = ys.iter().map(|&v| v as f32).collect();
                    let xs32: Vec<f32> = xs.iter().map(|&v| v as f32).collect();
                    unsafe {
                        dsymv_(
                            &c(uplo),
                            &(n as i32),
                            &alpha,
                            a.data.as_ptr(),
                            &a.ld_i32(),
                            xs.as_ptr(),
                            &incx,
                            &beta,
                            ys.as_mut_ptr(),
                            &incy,
                        );
                        ssymv_(
                            &c(uplo),
                            &(n as i32),
                            &(alpha as f32),
                            a.to_f32().as_ptr(),
                            &a.ld_i32(),
                            xs32.as_ptr(),
                            &incx,
                            &(beta as f32),
                            y32.as_mut_ptr(),
                            &incy,
                        );
                    }
                    let got = unstrided(&ys, n, incy);
                    let got32 = unstrided(&y32.iter().map(|&v| v as f64).collect::<Vec<_>>(), n, incy);
                    for i in 0..n {
                        assert_close(got[i], want[i], tol64(n), "dsymv");
                        assert_close(got32[i], want[i], tol32(n), "ssymv");
                    }
                }
            }
        }
    }
}

#[test]
fn level2_illegal_arguments_leave_y_untouched() {
    let a = [1.0; 9];
    let x = [1.0; 3];
    let mut y = vec![5.0; 3];
    unsafe {
        dgemv_(&c(b'Z'), &3, &3, &1.0, a.as_ptr(), &3, x.as_ptr(), &1, &0.0, y.as_mut_ptr(), &1);
        dgemv_(&c(b'N'), &3, &3, &1.0, a.as_ptr(), &2, x.as_ptr(), &1, &0.0, y.as_mut_ptr(), &1);
        dgemv_(&c(b'N'), &3, &3, &1.0, a.as_ptr(), &3, x.as_ptr(), &0, &0.0, y.as_mut_ptr(), &1);
        dsymv_(&c(b'X'), &3, &1.0, a.as_ptr(), &3, x.as_ptr(), &1, &0.0, y.as_mut_ptr(), &1);
        dsymv_(&c(b'U'), &3, &1.0, a.as_ptr(), &3, x.as_ptr(), &1, &0.0, y.as_mut_ptr(), &0);
        let mut cm = vec![5.0; 9];
        dsyrk_(&c(b'U'), &c(b'N'), &3, &2, &1.0, a.as_ptr(), &2, &0.0, cm.as_mut_ptr(), &3);
        dsyr2k_(&c(b'L'), &c(b'T'), &3, &2, &1.0, a.as_ptr(), &2, a.as_ptr(), &1, &0.0, cm.as_mut_ptr(), &3);
        assert!(cm.iter().all(|&v| v == 5.0));
    }
    assert!(y.iter().all(|&v| v == 5.0));
}
