//! The Projective Dynamics system's sparse Cholesky factor, kept as plain compressed columns so
//! that one forward and one backward sweep solve all three coordinates at once (`Vec3`
//! right-hand sides): faer computes the fill-reducing ordering and the numeric factor, this
//! module owns the per-iteration solve, which on cloth-sized systems (thousands of rows, small
//! supernodes) faer's supernodal solve spent most of its time dispatching tiny dense kernels in.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, simplicial::SimplicialLltRef, supernodal::SupernodalLltRef,
    CholeskySymbolicParams, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::SparseColMatRef;
use faer::{Par, Side};
use glam::{Vec3, Vec4};

/// `P A Pᵀ = L Lᵀ` for a symmetric positive definite `A`, with `L` in compressed columns.
#[derive(Debug, Clone)]
pub struct Factor {
    /// `perm[k]`: the original row of permuted row `k`.
    perm: Vec<u32>,
    /// `1 / L[k][k]`.
    inv_diag: Vec<f32>,
    /// Strictly-lower entries of column `k`: `rows/vals[col_ptr[k]..col_ptr[k + 1]]`.
    col_ptr: Vec<u32>,
    rows: Vec<u32>,
    vals: Vec<f32>,
    /// Scratch: the permuted right-hand side, one 16-byte lane per row (a probe program on a
    /// 13,924-row cloth system: 1.0-1.4 ms a forward and backward sweep against 1.7-1.9 ms with
    /// 12-byte `Vec3` rows, means of 200 sweeps in three runs).
    work: Vec<Vec4>,
}

impl Factor {
    /// Factors `a` (both triangles stored; read from its lower one), AMD-ordered. Fails when
    /// `a` is not positive definite or memory runs out.
    pub fn new(a: SparseColMatRef<'_, u32, f32>) -> Result<Factor, String> {
        let n = a.nrows();
        let symbolic = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                // the numeric factor is supernodal (dense blocks: several times faster to
                // compute); the solve below reads it column by column either way
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            },
        )
        .map_err(|e| format!("projective dynamics ordering: {e:?}"))?;
        let mut vals = vec![0.0f32; symbolic.len_val()];
        let mut mem = MemBuffer::try_new(
            symbolic.factorize_numeric_llt_scratch::<f32>(Par::Seq, Default::default()),
        )
        .map_err(|e| format!("projective dynamics factorisation: {e:?}"))?;
        symbolic
            .factorize_numeric_llt(
                &mut vals,
                a,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|e| format!("projective dynamics factorisation: {e:?}"))?;
        let perm: Vec<u32> = match symbolic.perm() {
            Some(p) => p.arrays().0.to_vec(),
            None => (0..n as u32).collect(),
        };
        let mut f = Factor {
            perm,
            inv_diag: vec![0.0; n],
            col_ptr: Vec::with_capacity(n + 1),
            rows: Vec::new(),
            vals: Vec::new(),
            work: vec![Vec4::ZERO; n],
        };
        f.col_ptr.push(0);
        match symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                let l = SimplicialLltRef::new(s, &vals);
                let (cp, ri, v) = (s.col_ptr(), s.row_idx(), l.values());
                for k in 0..n {
                    for e in cp[k] as usize..cp[k + 1] as usize {
                        f.push(k, ri[e] as usize, v[e]);
                    }
                    f.col_ptr.push(f.rows.len() as u32);
                }
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                let l = SupernodalLltRef::new(s, &vals);
                for sn in 0..s.n_supernodes() {
                    let node = l.supernode(sn);
                    let (start, pattern, m) = (node.start(), node.pattern(), node.val());
                    for jj in 0..m.ncols() {
                        for ii in jj..m.ncols() {
                            f.push(start + jj, start + ii, m[(ii, jj)]);
                        }
                        for (r, &row) in pattern.iter().enumerate() {
                            f.push(start + jj, row as usize, m[(m.ncols() + r, jj)]);
                        }
                        f.col_ptr.push(f.rows.len() as u32);
                    }
                }
            }
        }
        if f.col_ptr.len() != n + 1 || f.inv_diag.iter().any(|d| !d.is_finite() || *d <= 0.0) {
            return Err(
                "projective dynamics factorisation: the matrix is not positive definite".into(),
            );
        }
        Ok(f)
    }

    fn push(&mut self, col: usize, row: usize, v: f32) {
        if row == col {
            self.inv_diag[col] = 1.0 / v;
        } else if row > col {
            self.rows.push(row as u32);
            self.vals.push(v);
        }
    }

    /// Rows (and columns) of the factored matrix.
    pub fn len(&self) -> usize {
        self.inv_diag.len()
    }

    /// True for the factor of an empty matrix.
    pub fn is_empty(&self) -> bool {
        self.inv_diag.is_empty()
    }

    /// Stored entries of `L`, the diagonal included.
    pub fn nnz(&self) -> usize {
        self.vals.len() + self.inv_diag.len()
    }

    /// Solves `A x = b` in place for the three coordinates at once (`b.len()` = rows).
    pub fn solve_in_place(&mut self, b: &mut [Vec3]) {
        let n = self.len();
        assert_eq!(b.len(), n, "right-hand side length");
        let t = &mut self.work;
        for (k, &p) in self.perm.iter().enumerate() {
            t[k] = b[p as usize].extend(0.0);
        }
        // L y = P b
        for k in 0..n {
            let yk = t[k] * self.inv_diag[k];
            t[k] = yk;
            let (a, z) = (self.col_ptr[k] as usize, self.col_ptr[k + 1] as usize);
            for (&r, &v) in self.rows[a..z].iter().zip(&self.vals[a..z]) {
                t[r as usize] -= v * yk;
            }
        }
        // Lᵀ (P x) = y
        for k in (0..n).rev() {
            let (a, z) = (self.col_ptr[k] as usize, self.col_ptr[k + 1] as usize);
            let mut s = t[k];
            for (&r, &v) in self.rows[a..z].iter().zip(&self.vals[a..z]) {
                s -= v * t[r as usize];
            }
            t[k] = s * self.inv_diag[k];
        }
        for (k, &p) in self.perm.iter().enumerate() {
            b[p as usize] = t[k].truncate();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::{SparseColMat, Triplet};

    /// A path-graph Laplacian plus a mass diagonal, with a few long-range couplings so that the
    /// ordering and fill matter; returns the matrix and its dense copy.
    fn system(n: usize) -> (SparseColMat<u32, f32>, Vec<Vec<f64>>) {
        let mut dense = vec![vec![0.0f64; n]; n];
        for (i, row) in dense.iter_mut().enumerate() {
            row[i] += 0.5 + (i % 7) as f64 * 0.1;
        }
        let mut couple = |i: usize, j: usize, w: f64| {
            dense[i][i] += w;
            dense[j][j] += w;
            dense[i][j] -= w;
            dense[j][i] -= w;
        };
        for i in 0..n - 1 {
            couple(i, i + 1, 60.0);
        }
        for i in (0..n.saturating_sub(13)).step_by(5) {
            couple(i, i + 13, 20.0);
        }
        let mut t = Vec::new();
        for (i, row) in dense.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                if v != 0.0 {
                    t.push(Triplet::new(i as u32, j as u32, v as f32));
                }
            }
        }
        let a = SparseColMat::try_new_from_triplets(n, n, &t).expect("matrix");
        (a, dense)
    }

    #[test]
    fn the_solve_inverts_the_matrix_for_all_three_coordinates() {
        for n in [1usize, 2, 40, 900] {
            let (a, dense) = system(n);
            let mut f = Factor::new(a.as_ref()).expect("factor");
            assert_eq!(f.len(), n);
            let x: Vec<Vec3> = (0..n)
                .map(|i| Vec3::new((i as f32 * 0.37).sin(), (i as f32 * 0.11).cos(), 1.0))
                .collect();
            // b = A x from the dense copy
            let mut b: Vec<Vec3> = (0..n)
                .map(|i| {
                    let mut s = [0.0f64; 3];
                    for (j, &v) in dense[i].iter().enumerate() {
                        for (c, sc) in s.iter_mut().enumerate() {
                            *sc += v * x[j][c] as f64;
                        }
                    }
                    Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32)
                })
                .collect();
            f.solve_in_place(&mut b);
            let err = b
                .iter()
                .zip(&x)
                .map(|(a, b)| (*a - *b).abs().max_element())
                .fold(0.0f32, f32::max);
            assert!(err < 2e-3, "n = {n}: max error {err}");
        }
    }

    #[test]
    fn an_indefinite_matrix_is_an_error_not_a_panic() {
        let t = [
            Triplet::new(0u32, 0u32, 1.0f32),
            Triplet::new(1, 1, -1.0),
            Triplet::new(0, 1, 0.5),
            Triplet::new(1, 0, 0.5),
        ];
        let a = SparseColMat::try_new_from_triplets(2, 2, &t).expect("matrix");
        assert!(Factor::new(a.as_ref()).is_err());
    }
}
