//! Helpers shared by the routine tests: a deterministic generator, column-major matrices
//! with padding (non-trivial leading dimensions), and naive reference products.

/// xorshift64*: reproducible pseudo-random numbers without a dependency.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in [-1, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        (bits as f64) / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// A column-major `rows × cols` matrix stored with leading dimension `ld ≥ rows`; the
/// padding rows are filled with a sentinel so that reads or writes outside the matrix
/// show up in the tests.
#[derive(Clone, Debug)]
pub struct Padded {
    pub rows: usize,
    pub cols: usize,
    pub ld: usize,
    pub data: Vec<f64>,
}

pub const SENTINEL: f64 = -7777.0;

impl Padded {
    pub fn random(rng: &mut Rng, rows: usize, cols: usize, pad: usize) -> Self {
        let ld = rows.max(1) + pad;
        let mut data = vec![SENTINEL; ld * cols.max(1)];
        for j in 0..cols {
            for i in 0..rows {
                data[i + j * ld] = rng.next();
            }
        }
        Padded { rows, cols, ld, data }
    }
    pub fn from_fn(rows: usize, cols: usize, pad: usize, f: impl Fn(usize, usize) -> f64) -> Self {
        let ld = rows.max(1) + pad;
        let mut data = vec![SENTINEL; ld * cols.max(1)];
        for j in 0..cols {
            for i in 0..rows {
                data[i + j * ld] = f(i, j);
            }
        }
        Padded { rows, cols, ld, data }
    }
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i + j * self.ld]
    }
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[i + j * self.ld] = v;
    }
    pub fn ld_i32(&self) -> i32 {
        self.ld as i32
    }
    /// True if every padding entry still holds the sentinel.
    pub fn padding_intact(&self) -> bool {
        (0..self.data.len()).all(|k| k % self.ld < self.rows || self.data[k] == SENTINEL)
    }
    pub fn to_f32(&self) -> Vec<f32> {
        self.data.iter().map(|&x| x as f32).collect()
    }
}

/// Naive `A B` of dense row-major-free closures: `(m × k) (k × n)`.
pub fn naive_mul(m: usize, n: usize, k: usize, a: impl Fn(usize, usize) -> f64, b: impl Fn(usize, usize) -> f64) -> Vec<Vec<f64>> {
    (0..m).map(|i| (0..n).map(|j| (0..k).map(|l| a(i, l) * b(l, j)).sum()).collect()).collect()
}

/// A random symmetric positive definite `n × n` matrix `G Gᵀ + n I` (full storage, padded).
pub fn random_spd(rng: &mut Rng, n: usize, pad: usize) -> Padded {
    let g = Padded::random(rng, n, n, 0);
    let p = naive_mul(n, n, n, |i, l| g.get(i, l), |l, j| g.get(j, l));
    Padded::from_fn(n, n, pad, |i, j| p[i][j] + if i == j { n as f64 } else { 0.0 })
}

/// A random symmetric `n × n` matrix (full storage, padded).
pub fn random_sym(rng: &mut Rng, n: usize, pad: usize) -> Padded {
    let g = Padded::random(rng, n, n, 0);
    Padded::from_fn(n, n, pad, |i, j| g.get(i.min(j), i.max(j)))
}

pub fn assert_close(got: f64, want: f64, tol: f64, what: &str) {
    assert!((got - want).abs() <= tol * (1.0 + want.abs()), "{what}: got {got}, want {want} (tol {tol})");
}

pub fn c(ch: u8) -> core::ffi::c_char {
    ch as core::ffi::c_char
}
