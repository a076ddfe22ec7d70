//! Compressed-sparse-row matrices for the iterative solver and the multigrid hierarchy.
//!
//! Every operation that runs on the rayon pool splits its work by *rows* (or by fixed-size
//! chunks of a vector) and computes each row, or each chunk's partial sum, sequentially in a
//! fixed order; partial sums are then added in chunk order. The results are therefore
//! bit-identical whatever the number of threads.

use rayon::prelude::*;

/// Rows per parallel task in products (a fixed split: the result does not depend on it).
const ROW_CHUNK: usize = 1024;
/// Entries per partial sum in [`dot`] (fixed: the sum order does not depend on the threads).
const DOT_CHUNK: usize = 8192;

/// Column index type: 32 bits. Products and Gauss–Seidel sweeps are memory-bound, and a
/// 4-byte index with an 8-byte value moves 12 bytes per entry instead of 16 (the 1M-tet
/// systems have ~5·10⁵ columns, far below 2³²; [`CsrMatrix::new`] refuses more).
pub type Idx = u32;

/// A real sparse matrix in compressed sparse rows; column indices ascend within each row.
#[derive(Debug, Clone, PartialEq)]
pub struct CsrMatrix {
    nrows: usize,
    ncols: usize,
    ptr: Vec<usize>,
    col: Vec<Idx>,
    val: Vec<f64>,
}

impl CsrMatrix {
    /// Builds a matrix from its rows: `ptr` (length `nrows + 1`, non-decreasing, from 0 to
    /// `col.len()`), column indices `col` (ascending within a row, below `ncols`) and values.
    ///
    /// Errors: inconsistent arrays, or more than 2³² − 1 columns, with what is wrong.
    pub fn new(
        nrows: usize,
        ncols: usize,
        ptr: Vec<usize>,
        col: Vec<Idx>,
        val: Vec<f64>,
    ) -> Result<Self, String> {
        if ncols > Idx::MAX as usize {
            return Err(format!(
                "{ncols} columns: more than the 32-bit column index holds"
            ));
        }
        if ptr.len() != nrows + 1 || ptr[0] != 0 || ptr[nrows] != col.len() {
            return Err(format!(
                "row pointer of length {} does not describe {nrows} rows of {} entries",
                ptr.len(),
                col.len()
            ));
        }
        if val.len() != col.len() {
            return Err(format!(
                "{} values for {} column indices",
                val.len(),
                col.len()
            ));
        }
        for i in 0..nrows {
            if ptr[i] > ptr[i + 1] {
                return Err(format!("row pointer decreases at row {i}"));
            }
            let c = &col[ptr[i]..ptr[i + 1]];
            if c.windows(2).any(|w| w[0] >= w[1]) || c.last().is_some_and(|&j| j as usize >= ncols)
            {
                return Err(format!(
                    "row {i}: column indices not ascending or out of range"
                ));
            }
        }
        Ok(CsrMatrix {
            nrows,
            ncols,
            ptr,
            col,
            val,
        })
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.col.len()
    }

    /// Row pointer (length `nrows + 1`).
    pub fn row_ptr(&self) -> &[usize] {
        &self.ptr
    }

    /// Column indices of all rows, concatenated.
    pub fn col_idx(&self) -> &[Idx] {
        &self.col
    }

    /// Values of all rows, concatenated.
    pub fn values(&self) -> &[f64] {
        &self.val
    }

    /// Column indices and values of row `i`.
    ///
    /// # Panics
    /// When `i ≥ nrows()`, like slice indexing.
    pub fn row(&self, i: usize) -> (&[Idx], &[f64]) {
        let r = self.ptr[i]..self.ptr[i + 1];
        (&self.col[r.clone()], &self.val[r])
    }

    /// `y = A x`. Panics only on a length mismatch, which is a programming error inside this
    /// crate (public callers get the checked [`CsrMatrix::mul_vec`]).
    pub(crate) fn mul_vec_into(&self, x: &[f64], y: &mut [f64]) {
        assert!(x.len() == self.ncols && y.len() == self.nrows);
        y.par_chunks_mut(ROW_CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                let i0 = c * ROW_CHUNK;
                for (k, yi) in out.iter_mut().enumerate() {
                    let (cols, vals) = self.row(i0 + k);
                    let mut s = 0.0;
                    for (&j, &v) in cols.iter().zip(vals) {
                        s += v * x[j as usize];
                    }
                    *yi = s;
                }
            });
    }

    /// `y = |A| |x|` (entrywise absolute values), for rounding-error bounds.
    pub(crate) fn abs_mul_vec_into(&self, x: &[f64], y: &mut [f64]) {
        assert!(x.len() == self.ncols && y.len() == self.nrows);
        y.par_chunks_mut(ROW_CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                let i0 = c * ROW_CHUNK;
                for (k, yi) in out.iter_mut().enumerate() {
                    let (cols, vals) = self.row(i0 + k);
                    let mut s = 0.0;
                    for (&j, &v) in cols.iter().zip(vals) {
                        s += (v * x[j as usize]).abs();
                    }
                    *yi = s;
                }
            });
    }

    /// `A x`. Errors when `x` has not `ncols` entries.
    pub fn mul_vec(&self, x: &[f64]) -> Result<Vec<f64>, String> {
        if x.len() != self.ncols {
            return Err(format!(
                "vector of {} entries for a matrix with {} columns",
                x.len(),
                self.ncols
            ));
        }
        let mut y = vec![0.0; self.nrows];
        self.mul_vec_into(x, &mut y);
        Ok(y)
    }

    /// The diagonal (0 where no entry is stored).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.nrows)
            .map(|i| {
                let (c, v) = self.row(i);
                c.binary_search(&(i as Idx)).map(|p| v[p]).unwrap_or(0.0)
            })
            .collect()
    }

    /// The transpose (sequential counting sort: rows of the result ascend).
    pub fn transpose(&self) -> CsrMatrix {
        let mut ptr = vec![0usize; self.ncols + 1];
        for &j in &self.col {
            ptr[j as usize + 1] += 1;
        }
        for j in 0..self.ncols {
            ptr[j + 1] += ptr[j];
        }
        let mut fill = ptr.clone();
        let mut col: Vec<Idx> = vec![0; self.nnz()];
        let mut val = vec![0.0; self.nnz()];
        for i in 0..self.nrows {
            let (c, v) = self.row(i);
            for (&j, &x) in c.iter().zip(v) {
                let j = j as usize;
                col[fill[j]] = i as Idx;
                val[fill[j]] = x;
                fill[j] += 1;
            }
        }
        CsrMatrix {
            nrows: self.ncols,
            ncols: self.nrows,
            ptr,
            col,
            val,
        }
    }

    /// `A B` (Gustavson's row-by-row product). Each row of the result is accumulated in the
    /// order of A's row, then B's rows: deterministic. Structural zeros are kept, so the
    /// pattern depends on the patterns only.
    pub fn matmul(&self, b: &CsrMatrix) -> Result<CsrMatrix, String> {
        if self.ncols != b.nrows {
            return Err(format!(
                "product of a {}×{} and a {}×{} matrix",
                self.nrows, self.ncols, b.nrows, b.ncols
            ));
        }
        let n_chunks = self.nrows.div_ceil(ROW_CHUNK);
        let parts: Vec<(Vec<usize>, Vec<Idx>, Vec<f64>)> = (0..n_chunks)
            .into_par_iter()
            .map_init(
                || (vec![usize::MAX; b.ncols], vec![0.0f64; b.ncols]),
                |(mark, acc), c| {
                    let rows = c * ROW_CHUNK..((c + 1) * ROW_CHUNK).min(self.nrows);
                    let mut lens = Vec::with_capacity(rows.len());
                    let mut cols = Vec::new();
                    let mut vals = Vec::new();
                    let mut row_cols: Vec<Idx> = Vec::new();
                    for i in rows {
                        row_cols.clear();
                        let (ac, av) = self.row(i);
                        for (&k, &a) in ac.iter().zip(av) {
                            let (bc, bv) = b.row(k as usize);
                            for (&j, &x) in bc.iter().zip(bv) {
                                let ju = j as usize;
                                if mark[ju] != i {
                                    mark[ju] = i;
                                    acc[ju] = a * x;
                                    row_cols.push(j);
                                } else {
                                    acc[ju] += a * x;
                                }
                            }
                        }
                        row_cols.sort_unstable();
                        lens.push(row_cols.len());
                        cols.extend_from_slice(&row_cols);
                        vals.extend(row_cols.iter().map(|&j| acc[j as usize]));
                    }
                    (lens, cols, vals)
                },
            )
            .collect();
        let mut ptr = Vec::with_capacity(self.nrows + 1);
        ptr.push(0);
        let total: usize = parts.iter().map(|p| p.1.len()).sum();
        let mut col = Vec::with_capacity(total);
        let mut val = Vec::with_capacity(total);
        for (lens, c, v) in parts {
            for l in lens {
                ptr.push(ptr.last().copied().unwrap_or(0) + l);
            }
            col.extend(c);
            val.extend(v);
        }
        Ok(CsrMatrix {
            nrows: self.nrows,
            ncols: b.ncols,
            ptr,
            col,
            val,
        })
    }

    /// `(A + Aᵀ)/2` for a square matrix whose pattern is symmetric (a Galerkin product):
    /// removes the round-off asymmetry so that the smoother and the coarse Cholesky see one
    /// symmetric operator. Entries of Aᵀ outside A's pattern are dropped (none when the
    /// pattern is symmetric).
    pub(crate) fn symmetrized(&self) -> CsrMatrix {
        let t = self.transpose();
        let mut out = self.clone();
        for i in 0..self.nrows {
            let (tc, tv) = t.row(i);
            let r = self.ptr[i]..self.ptr[i + 1];
            let cols = &self.col[r.clone()];
            let vals = &mut out.val[r];
            for (&j, &x) in tc.iter().zip(tv) {
                if let Ok(p) = cols.binary_search(&j) {
                    vals[p] = 0.5 * (vals[p] + x);
                }
            }
        }
        out
    }
}

/// `xᵀ y` summed in fixed chunks, the chunk sums added in order (deterministic).
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    let parts: Vec<f64> = x
        .par_chunks(DOT_CHUNK)
        .zip(y.par_chunks(DOT_CHUNK))
        .map(|(a, b)| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>())
        .collect();
    parts.iter().sum()
}

/// Euclidean norm via [`dot`].
pub(crate) fn norm(x: &[f64]) -> f64 {
    dot(x, x).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> CsrMatrix {
        // [[2, 1, 0], [0, 3, 4]]
        CsrMatrix::new(2, 3, vec![0, 2, 4], vec![0, 1, 1, 2], vec![2., 1., 3., 4.]).unwrap()
    }

    #[test]
    fn product_transpose_and_checks() {
        let a = small();
        let at = a.transpose();
        assert_eq!(at.row(1), (&[0 as Idx, 1][..], &[1.0, 3.0][..]));
        let aat = a.matmul(&at).unwrap(); // [[5, 3], [3, 25]]
        assert_eq!(aat.values(), &[5.0, 3.0, 3.0, 25.0]);
        assert_eq!(a.mul_vec(&[1.0, 1.0, 1.0]).unwrap(), vec![3.0, 7.0]);
        assert!(a.mul_vec(&[1.0]).is_err());
        assert!(a.matmul(&a).is_err());
        assert!(CsrMatrix::new(1, 2, vec![0, 2], vec![1, 0], vec![1., 1.]).is_err());
        assert_eq!(aat.diagonal(), vec![5.0, 25.0]);
        assert_eq!(dot(&vec![1.0; 20_000], &vec![2.0; 20_000]), 40_000.0);
        let s = CsrMatrix::new(2, 2, vec![0, 2, 4], vec![0, 1, 0, 1], vec![1., 2., 4., 1.])
            .unwrap()
            .symmetrized();
        assert_eq!(s.values(), &[1.0, 3.0, 3.0, 1.0]);
    }
}
