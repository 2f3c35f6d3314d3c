//! Reading `.dat-s` text.
//!
//! The layout, as SDPA and SDPLIB write it: comment lines starting with `"` or `*`; a line
//! whose first field is `m`; a line whose first field is the number of blocks; the block sizes
//! (negative: diagonal); the `m` entries of `c`; then one entry `matrix block i j value` per
//! line. The characters `{ } ( ) ,` separate fields like blanks; after the block sizes and
//! after `c`, the rest of the line is ignored (SDPA files write `= mDIM`-style labels there).
//! Nothing is allocated in proportion to a number read from the file before that number is
//! checked against the limits, so a hostile file cannot ask for absurd memory.

use super::{check_entry, duplicate_message, sorted_unique, Block, Entry, SdpaProblem, MAX_DIAGONAL_TOTAL, MAX_ENTRY_LINES, MAX_PSD_SIDE};
use super::{MAX_PSD_TOTAL, MAX_UNKNOWNS};
use crate::error::{LmiError, Result};

/// Where the reader is in the file.
enum Stage {
    M,
    Blocks,
    Sizes,
    Costs,
    Entries,
}

struct Reader {
    stage: Stage,
    m: usize,
    num_blocks: usize,
    blocks: Vec<Block>,
    diagonal_total: usize,
    /// `Σ side²` of the PSD blocks so far.
    psd_total: usize,
    c: Vec<f64>,
    entries: Vec<Entry>,
    entry_lines: Vec<usize>,
    comments: Vec<String>,
}

fn error(line: usize, message: impl Into<String>) -> LmiError {
    LmiError::SdpaParse { line, message: message.into() }
}

fn fields(line: &str) -> impl Iterator<Item = &str> {
    line.split(|ch: char| ch.is_whitespace() || matches!(ch, '{' | '}' | '(' | ')' | ',')).filter(|f| !f.is_empty())
}

fn integer(field: &str, line: usize, what: &str) -> Result<i64> {
    field.parse::<i64>().map_err(|_| error(line, format!("{what}: '{}' is not an integer", shorten(field))))
}

fn number(field: &str, line: usize, what: &str) -> Result<f64> {
    match field.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(error(line, format!("{what}: '{}' is not a finite number", shorten(field)))),
        Err(_) => Err(error(line, format!("{what}: '{}' is not a number", shorten(field)))),
    }
}

/// At most 40 characters of a field, for messages.
fn shorten(field: &str) -> String {
    field.chars().take(40).collect()
}

impl Reader {
    fn new() -> Self {
        Reader {
            stage: Stage::M,
            m: 0,
            num_blocks: 0,
            blocks: Vec::new(),
            diagonal_total: 0,
            psd_total: 0,
            c: Vec::new(),
            entries: Vec::new(),
            entry_lines: Vec::new(),
            comments: Vec::new(),
        }
    }

    fn line(&mut self, text: &str, line: usize) -> Result<()> {
        let trimmed = text.trim_start();
        if let Some(rest) = trimmed.strip_prefix(['"', '*']) {
            self.comments.push(rest.trim_end().trim_end_matches('"').to_string());
            return Ok(());
        }
        let mut f = fields(text).peekable();
        if f.peek().is_none() {
            return Ok(());
        }
        match self.stage {
            Stage::M => {
                let m = integer(f.next().expect("peeked"), line, "m (the number of unknowns)")?;
                if m < 1 {
                    return Err(error(line, format!("m = {m}: there must be at least one unknown")));
                }
                self.m = usize::try_from(m).ok().filter(|&m| m <= MAX_UNKNOWNS).ok_or_else(|| {
                    error(
                        line,
                        format!("m = {m} unknowns: at most {MAX_UNKNOWNS} are accepted (the verification's Gram matrices are m x m)"),
                    )
                })?;
                self.stage = Stage::Blocks;
            }
            Stage::Blocks => {
                let nb = integer(f.next().expect("peeked"), line, "the number of blocks")?;
                if nb < 1 {
                    return Err(error(line, format!("{nb} blocks: there must be at least one")));
                }
                self.num_blocks = usize::try_from(nb).map_err(|_| error(line, "the number of blocks is too large"))?;
                self.stage = Stage::Sizes;
            }
            Stage::Sizes => {
                for field in f {
                    self.block_size(integer(field, line, "a block size")?, line)?;
                    if self.blocks.len() == self.num_blocks {
                        self.stage = Stage::Costs;
                        break;
                    }
                }
            }
            Stage::Costs => {
                for field in f {
                    self.c.push(number(field, line, &format!("c[{}]", self.c.len() + 1))?);
                    if self.c.len() == self.m {
                        self.stage = Stage::Entries;
                        break;
                    }
                }
            }
            Stage::Entries => self.entry(f.collect(), line)?,
        }
        Ok(())
    }

    fn block_size(&mut self, size: i64, line: usize) -> Result<()> {
        let b = self.blocks.len() + 1;
        let side = usize::try_from(size.unsigned_abs()).unwrap_or(usize::MAX);
        let block = match size {
            0 => return Err(error(line, format!("block {b} has size 0"))),
            s if s > 0 && side > MAX_PSD_SIDE => {
                return Err(error(line, format!("block {b} has side {s} > {MAX_PSD_SIDE} (the largest accepted)")));
            }
            s if s > 0 => {
                self.psd_total = self.psd_total.saturating_add(side * side);
                if self.psd_total > MAX_PSD_TOTAL {
                    return Err(error(
                        line,
                        format!("the PSD blocks exceed {MAX_PSD_TOTAL} = 2 x {MAX_PSD_SIDE}^2 entries in all (the largest accepted)"),
                    ));
                }
                Block::Psd(side)
            }
            _ => {
                self.diagonal_total = self.diagonal_total.saturating_add(side);
                if self.diagonal_total > MAX_DIAGONAL_TOTAL {
                    return Err(error(
                        line,
                        format!("the diagonal blocks exceed {MAX_DIAGONAL_TOTAL} entries in all (the largest accepted)"),
                    ));
                }
                Block::Diagonal(side)
            }
        };
        self.blocks.push(block);
        Ok(())
    }

    fn entry(&mut self, f: Vec<&str>, line: usize) -> Result<()> {
        if self.entries.len() >= MAX_ENTRY_LINES {
            return Err(error(line, format!("more than {MAX_ENTRY_LINES} entry lines (the most accepted)")));
        }
        if f.len() != 5 {
            return Err(error(line, format!("an entry has 5 fields (matrix block i j value), found {}", f.len())));
        }
        let index = |k: usize, what: &str| -> Result<usize> {
            let v = integer(f[k], line, what)?;
            usize::try_from(v).map_err(|_| error(line, format!("{what} {v} is negative")))
        };
        let matrix = index(0, "the matrix number")?;
        let (block, i, j) = (index(1, "the block number")?, index(2, "the row")?, index(3, "the column")?);
        if block == 0 || i == 0 || j == 0 {
            return Err(error(line, "block, row and column numbers start at 1"));
        }
        let e = Entry { matrix, block: block - 1, row: i - 1, col: j - 1, value: number(f[4], line, "the value")? };
        check_entry(&e, self.m, &self.blocks).map_err(|message| error(line, message))?;
        self.entries.push(e);
        self.entry_lines.push(line);
        Ok(())
    }

    fn finish(self, last_line: usize) -> Result<SdpaProblem> {
        let missing = match self.stage {
            Stage::M => Some("m (the number of unknowns)".to_string()),
            Stage::Blocks => Some("the number of blocks".to_string()),
            Stage::Sizes => Some(format!("{} block sizes (found {})", self.num_blocks, self.blocks.len())),
            Stage::Costs => Some(format!("{} entries of c (found {})", self.m, self.c.len())),
            Stage::Entries => None,
        };
        if let Some(what) = missing {
            return Err(error(last_line + 1, format!("the file ends before {what}")));
        }
        let lines = self.entry_lines;
        let entries = sorted_unique(self.entries).map_err(|(e, k)| error(lines[k], duplicate_message(&e)))?;
        Ok(SdpaProblem { c: self.c, blocks: self.blocks, entries, comments: self.comments })
    }
}

impl SdpaProblem {
    /// Reads a `.dat-s` document (the format is in this module's docs); errors name the line.
    pub fn parse(text: &str) -> Result<SdpaProblem> {
        let mut reader = Reader::new();
        let mut last = 0;
        for (k, line) in text.lines().enumerate() {
            last = k + 1;
            reader.line(line, last)?;
        }
        reader.finish(last)
    }
}
