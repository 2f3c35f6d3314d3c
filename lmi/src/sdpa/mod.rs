//! The SDPA sparse format (`.dat-s`), the interchange format of SDP solvers and of SDPLIB.
//!
//! An SDPA problem is, in SDPA's own convention,
//!
//! ```text
//! (P)  minimize cᵀx  subject to  X(x) = Σᵢ xᵢ Fᵢ − F₀ ⪰ 0,
//! (D)  maximize tr(F₀ Y)  subject to  tr(Fᵢ Y) = cᵢ (i = 1…m),  Y ⪰ 0,
//! ```
//!
//! with block-diagonal symmetric `F₀ … F_m`; a block of negative size `−k` is diagonal, i.e. a
//! vector that must be nonnegative. `x` has `m` entries; the file lists the nonzero entries
//! `(matrix, block, i, j, value)`, 1-based, upper triangle only (`i ≤ j`; `(j, i)` is implied).
//!
//! * [`SdpaProblem::parse`] / [`SdpaProblem::to_sdpa_string`]: the file format (`parse`,
//!   [`write`]); parse errors name the line.
//! * [`SdpaProblem::to_problem`]: the same SDP as an [`crate::Problem`] (PSD blocks as LMIs
//!   with margin 0 — SDPA's `⪰ 0` is non-strict — and diagonal blocks as scalar bounds).
//! * [`SdpaProblem::from_canonical`]: any [`CanonicalForm`] as an SDPA problem, to export what
//!   this crate solves ([`SdpaExport`]).
//! * [`SdpaProblem::solve`]: solve and check optimality or infeasibility independently
//!   ([`solve`]).

mod dual_form;
pub mod enclosure;
pub(crate) mod export;
pub mod facial;
mod infeasibility;
pub mod numerical_face;
mod parse;
mod rigorous;
pub mod solve;
mod write;

pub use enclosure::{BoundSource, ConditionalLower, Enclosure, ProvedLower, ProvedUpper};
pub use export::{ExportScope, SdpaExport};
pub use facial::DataFace;
pub use numerical_face::{BlockReduction, FaceSearch, FaceStep};
pub use solve::{DualRay, FarkasCertificate, Formulation, OptimalityCheck, RouteCheck, SdpaOutcome, SdpaSolution, SdpaTolerances};

use crate::canon::{CanonicalForm, Cone};
use crate::error::{LmiError, Result};
use crate::expr::Expr;
use crate::problem::{Problem, Relation};
use crate::sparse::SparseMatrix;
use crate::svec;
use std::collections::BTreeMap;

/// Largest side of a PSD block accepted (its dense check needs `side²` numbers). Measured
/// (release, 2 cores, one block with one entry): side 1024 solves and checks in 5.3 s, 2048 in
/// about 70 s; the cost grows as `side³`.
pub const MAX_PSD_SIDE: usize = 2048;
/// Largest `Σ side²` over the PSD blocks: two blocks of the largest side.
pub const MAX_PSD_TOTAL: usize = 2 * MAX_PSD_SIDE * MAX_PSD_SIDE;
/// Largest total length of the diagonal blocks accepted.
pub const MAX_DIAGONAL_TOTAL: usize = 10_000_000;
/// Most unknowns `m` accepted: the verification's Gram matrices are `m × m` (72 MB at the
/// limit). Measured (release, 2 cores): a diagonal problem with m = 2000 solves and checks in
/// 10 s, m = 4000 takes over a minute; the cost grows as `m³`.
pub const MAX_UNKNOWNS: usize = 3000;
/// Most entry lines accepted (each is a 40-byte `Entry` in memory: 200 MB at the limit).
pub const MAX_ENTRY_LINES: usize = 5_000_000;

/// Entries `(row, col, value)` of one matrix in one block.
type Triplets = Vec<(usize, usize, f64)>;
/// One block's entries, keyed by matrix number.
type BlockTerms = BTreeMap<usize, Triplets>;

/// One block of the block-diagonal structure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Block {
    /// A symmetric `n × n` block that must be positive semidefinite (SDPA size `n`).
    Psd(usize),
    /// A diagonal block of `n` entries that must be nonnegative (SDPA size `−n`).
    Diagonal(usize),
}

impl Block {
    /// Side of the block (number of diagonal entries).
    pub fn side(self) -> usize {
        match self {
            Block::Psd(n) | Block::Diagonal(n) => n,
        }
    }
    /// The size as SDPA writes it (negative for diagonal blocks).
    pub fn sdpa_size(self) -> i64 {
        match self {
            Block::Psd(n) => n as i64,
            Block::Diagonal(n) => -(n as i64),
        }
    }
}

/// One nonzero entry of `F_matrix`, 0-based: block `block`, position `(row, col)`, `row ≤ col`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Entry {
    /// `0` for `F₀`, `i` for `Fᵢ`.
    pub matrix: usize,
    /// Index of the block (0-based).
    pub block: usize,
    /// Row within the block (0-based, `≤ col`).
    pub row: usize,
    /// Column within the block (0-based; `= row` in a diagonal block).
    pub col: usize,
    /// The entry (finite); `(col, row)` holds the same value.
    pub value: f64,
}

/// A validated SDPA problem: indices in range, upper triangle only, each position given at
/// most once, every number finite, block sizes within [`MAX_PSD_SIDE`] / [`MAX_DIAGONAL_TOTAL`].
#[derive(Clone, Debug, PartialEq)]
pub struct SdpaProblem {
    c: Vec<f64>,
    blocks: Vec<Block>,
    /// Sorted by `(matrix, block, col, row)`.
    entries: Vec<Entry>,
    comments: Vec<String>,
}

impl SdpaProblem {
    /// A problem from its parts, validated (the parser's checks, without line numbers).
    pub fn new(c: Vec<f64>, blocks: Vec<Block>, entries: Vec<Entry>) -> Result<SdpaProblem> {
        let invalid = |message: String| LmiError::SdpaInvalid { message };
        check_blocks(&blocks).map_err(invalid)?;
        if let Some(i) = c.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!("c[{}] = {} is not finite", i + 1, c[i])));
        }
        let m = c.len();
        for e in &entries {
            check_entry(e, m, &blocks).map_err(invalid)?;
        }
        let entries = sorted_unique(entries).map_err(|(e, _)| invalid(duplicate_message(&e)))?;
        Ok(SdpaProblem { c, blocks, entries, comments: Vec::new() })
    }

    /// The same problem with comment lines (written after a `"` at the top of the file).
    pub fn with_comments(mut self, comments: Vec<String>) -> Self {
        self.comments = comments.into_iter().map(|c| c.replace(['\n', '\r'], " ")).collect();
        self
    }

    /// Number of unknowns `m`.
    pub fn m(&self) -> usize {
        self.c.len()
    }
    /// The cost vector `c` (length `m`; `c[i-1]` belongs to `xᵢ`).
    pub fn c(&self) -> &[f64] {
        &self.c
    }
    /// The block structure, in order.
    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }
    /// The nonzero entries, sorted by `(matrix, block, col, row)`.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }
    /// The comment lines, without their `"` or `*` marker (written after a `"` at the top of the file).
    pub fn comments(&self) -> &[String] {
        &self.comments
    }

    /// The SDP as an [`Problem`]: unknowns `x₁ … x_m` (one matrix variable `x`, `m × 1`),
    /// each PSD block `b` the LMI `Σ xᵢ Fᵢ_b − F₀_b ⪰ 0` with margin 0 named `block b`, each
    /// diagonal entry `j` of a diagonal block the bound `Σ xᵢ (Fᵢ_b)_jj ≥ (F₀_b)_jj` named
    /// `block b[j]`, and the objective `min cᵀx`. Constraints come in block order.
    pub fn to_problem(&self) -> Result<Problem> {
        let mut pb = Problem::new();
        let x = pb.matrix("x", self.m(), 1);
        let owner = pb.id;
        let unknown = |i: usize| x.index(i - 1, 0);
        for (b, terms) in self.block_terms().into_iter().enumerate() {
            match self.blocks[b] {
                Block::Psd(n) => {
                    let expr = affine(owner, n, &terms, unknown, None);
                    pb.positive_definite(&format!("block {}", b + 1), expr, 0.0)?;
                }
                Block::Diagonal(n) => {
                    for j in 0..n {
                        let expr = affine(owner, 1, &terms, unknown, Some(j));
                        pb.bound(&format!("block {}[{}]", b + 1, j + 1), expr, Relation::Ge, 0.0)?;
                    }
                }
            }
        }
        let objective = (1..=self.m()).map(|i| (unknown(i), SparseMatrix::from_triplets(1, 1, [(0, 0, self.c[i - 1])])));
        pb.minimize(Expr::affine(owner, SparseMatrix::zeros(1, 1), objective.collect()))?;
        Ok(pb)
    }

    /// Per block, the entries of each matrix as triplets `(row, col, value)`, symmetric
    /// (both triangles), keyed by matrix number.
    fn block_terms(&self) -> Vec<BlockTerms> {
        let mut out = vec![BlockTerms::new(); self.blocks.len()];
        for e in &self.entries {
            let t = out[e.block].entry(e.matrix).or_default();
            t.push((e.row, e.col, e.value));
            if e.row != e.col {
                t.push((e.col, e.row, e.value));
            }
        }
        out
    }

    /// The standard form `min qᵀx, s = b − A x ∈ K` as an SDPA problem with the same `x`:
    /// a PSD cone's `smat(b) − Σ xₖ smat(Aₖ) ⪰ 0` is the block `F₀ = −smat(b)`,
    /// `Fₖ = −smat(Aₖ)`; a nonnegative cone the diagonal block with the same signs; a zero
    /// cone `b − A x = 0` the diagonal block of both `b − A x ≥ 0` and `A x − b ≥ 0`. The
    /// comments say so, and give the user's objective `sign · cᵀx + constant`.
    pub fn from_canonical(canon: &CanonicalForm) -> Result<SdpaProblem> {
        let mut blocks = Vec::new();
        let mut entries = Vec::new();
        let mut row0 = 0;
        let mut comments = vec![
            "exported by lmi: minimize c^T x s.t. sum_i x_i F_i - F_0 >= 0 (SDPA), from Clarabel's form s = b - A x in K".to_string(),
            format!("the modelled objective is {} * c^T x + {:e}", canon.objective_sign, canon.objective_constant),
        ];
        let rows_by_cone = rows_of_columns(&canon.a);
        for cone in &canon.cones {
            let b = blocks.len();
            let (block, rows) = match *cone {
                Cone::Zero(k) => {
                    comments.push(format!(
                        "block {}: an equality cone of {k} rows, written as both signs (entries 1..{k} and {}..{})",
                        b + 1,
                        k + 1,
                        2 * k
                    ));
                    push_signed_rows(&mut entries, canon, &rows_by_cone, b, row0..row0 + k, 0, -1.0);
                    push_signed_rows(&mut entries, canon, &rows_by_cone, b, row0..row0 + k, k, 1.0);
                    (Block::Diagonal(2 * k), k)
                }
                Cone::Nonnegative(k) => {
                    push_signed_rows(&mut entries, canon, &rows_by_cone, b, row0..row0 + k, 0, -1.0);
                    (Block::Diagonal(k), k)
                }
                Cone::PsdTriangle(n) => {
                    push_psd_rows(&mut entries, canon, &rows_by_cone, b, row0, n);
                    (Block::Psd(n), svec::len(n))
                }
            };
            blocks.push(block);
            row0 += rows;
        }
        Ok(SdpaProblem::new(canon.q.clone(), blocks, entries)?.with_comments(comments))
    }
}

/// `Σᵢ xᵢ Fᵢ − F₀` of one block as an expression (`diagonal = Some(j)`: its entry `(j, j)`).
fn affine(owner: u64, n: usize, terms: &BlockTerms, unknown: impl Fn(usize) -> usize, diagonal: Option<usize>) -> Expr {
    let select = |t: &[(usize, usize, f64)], sign: f64| {
        let kept = t.iter().filter_map(|&(i, j, v)| match diagonal {
            None => Some((i, j, sign * v)),
            Some(d) => (i == d && j == d).then_some((0, 0, sign * v)),
        });
        SparseMatrix::from_triplets(n, n, kept)
    };
    let constant = terms.get(&0).map_or_else(|| SparseMatrix::zeros(n, n), |t| select(t, -1.0));
    let coefficients = terms.iter().filter(|(&k, _)| k > 0).map(|(&k, t)| (unknown(k), select(t, 1.0)));
    Expr::affine(owner, constant, coefficients.filter(|(_, c)| c.nnz() > 0).collect())
}

/// For each row of `A`, its entries `(column, value)`.
fn rows_of_columns(a: &SparseMatrix) -> Vec<Vec<(usize, f64)>> {
    let mut rows = vec![Vec::new(); a.nrows()];
    for (i, j, v) in a.iter() {
        rows[i].push((j, v));
    }
    rows
}

/// Rows `r` of a linear cone as diagonal entries `offset + (r − start)` of block `block`:
/// `sign = −1` writes `b_r − a_rᵀx ≥ 0` (`F₀ = −b_r`, `F_{k+1} = −a_rk` for column `k`),
/// `sign = +1` the opposite row `a_rᵀx − b_r ≥ 0`.
fn push_signed_rows(
    entries: &mut Vec<Entry>,
    canon: &CanonicalForm,
    rows: &[Vec<(usize, f64)>],
    block: usize,
    range: std::ops::Range<usize>,
    offset: usize,
    sign: f64,
) {
    let start = range.start;
    for r in range {
        let d = offset + r - start;
        let mut push = |matrix: usize, value: f64| {
            if value != 0.0 {
                entries.push(Entry { matrix, block, row: d, col: d, value: sign * value });
            }
        };
        push(0, canon.b[r]);
        for &(k, v) in &rows[r] {
            push(k + 1, v);
        }
    }
}

/// A PSD cone of side `n` starting at row `row0`: `F₀ = −smat(b)`, `Fₖ = −smat(Aₖ)`.
fn push_psd_rows(entries: &mut Vec<Entry>, canon: &CanonicalForm, rows: &[Vec<(usize, f64)>], block: usize, row0: usize, n: usize) {
    for k in 0..svec::len(n) {
        let r = row0 + k;
        let mut push = |matrix: usize, v: f64| {
            let (row, col, value) = svec::unsvec_entry(k, v);
            if value != 0.0 {
                entries.push(Entry { matrix, block, row, col, value: -value });
            }
        };
        push(0, canon.b[r]);
        for &(col, v) in &rows[r] {
            push(col + 1, v);
        }
    }
}

/// Block sizes: at least one block, none empty, within the limits.
fn check_blocks(blocks: &[Block]) -> std::result::Result<(), String> {
    if blocks.is_empty() {
        return Err("the problem has no blocks".into());
    }
    let mut diagonal = 0usize;
    for (b, block) in blocks.iter().enumerate() {
        match *block {
            Block::Psd(0) | Block::Diagonal(0) => return Err(format!("block {} has size 0", b + 1)),
            Block::Psd(n) if n > MAX_PSD_SIDE => {
                return Err(format!("block {} has side {n} > {MAX_PSD_SIDE} (the largest accepted)", b + 1))
            }
            Block::Psd(_) => {}
            Block::Diagonal(n) => {
                diagonal = diagonal.saturating_add(n);
                if diagonal > MAX_DIAGONAL_TOTAL {
                    return Err(format!("the diagonal blocks exceed {MAX_DIAGONAL_TOTAL} entries in all (the largest accepted)"));
                }
            }
        }
    }
    Ok(())
}

/// An entry's indices are in range, in the upper triangle (on the diagonal for a diagonal
/// block), and its value is finite.
fn check_entry(e: &Entry, m: usize, blocks: &[Block]) -> std::result::Result<(), String> {
    if e.matrix > m {
        return Err(format!("matrix number {} is not in 0..={m}", e.matrix));
    }
    let Some(block) = blocks.get(e.block) else {
        return Err(format!("block number {} is not in 1..={}", e.block + 1, blocks.len()));
    };
    let n = block.side();
    if e.row >= n || e.col >= n {
        return Err(format!("position ({}, {}) is outside block {} of side {n}", e.row + 1, e.col + 1, e.block + 1));
    }
    if e.row > e.col {
        return Err(format!("position ({}, {}) is below the diagonal: give the upper triangle only", e.row + 1, e.col + 1));
    }
    if matches!(block, Block::Diagonal(_)) && e.row != e.col {
        return Err(format!("position ({}, {}) is off the diagonal of the diagonal block {}", e.row + 1, e.col + 1, e.block + 1));
    }
    if !e.value.is_finite() {
        return Err(format!("value {} is not finite", e.value));
    }
    Ok(())
}

fn duplicate_message(e: &Entry) -> String {
    format!("matrix {} block {} position ({}, {}) is given twice", e.matrix, e.block + 1, e.row + 1, e.col + 1)
}

/// The entries sorted by `(matrix, block, col, row)`; a repeated position is an error
/// carrying the entry and its index in the input.
fn sorted_unique(entries: Vec<Entry>) -> std::result::Result<Vec<Entry>, (Entry, usize)> {
    let mut indexed: Vec<(usize, Entry)> = entries.into_iter().enumerate().collect();
    indexed.sort_by_key(|(k, e)| (e.matrix, e.block, e.col, e.row, *k));
    for w in indexed.windows(2) {
        let (a, b) = (&w[0].1, &w[1].1);
        if (a.matrix, a.block, a.row, a.col) == (b.matrix, b.block, b.row, b.col) {
            return Err((*b, w[1].0));
        }
    }
    Ok(indexed.into_iter().map(|(_, e)| e).collect())
}
