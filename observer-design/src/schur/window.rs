//! A similarity computed on a diagonal window of `H` and applied to the rest of the
//! matrix by matrix products: the level-3 half of the multishift QR.
//!
//! A transformation `U` that acts on rows and columns `p..q` changes three parts of the
//! full Schur computation besides the window itself: the rows right of it
//! (`H[p..q, q..n] <- U^T H[p..q, q..n]`), the columns above it
//! (`H[0..p, p..q] <- H[0..p, p..q] U`) and the Schur vectors (`Z[:, p..q] <- Z[:, p..q] U`).

use super::francis::{schur_range, NoConvergence};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Reduces the diagonal block `ktop..=kbot` of `h` to Schur form on a copy (the double-shift
/// iteration on memory that stays in cache) and applies the similarity to the rest.
pub(super) fn schur_block(
    h: &mut [f64],
    z: &mut [f64],
    n: usize,
    ktop: usize,
    kbot: usize,
) -> Result<(), NoConvergence> {
    let m = kbot + 1 - ktop;
    let (mut t, mut v) = copy_block(h, n, ktop, m);
    schur_range(&mut t, &mut v, m, 0, m - 1)?;
    write_block(h, n, ktop, &t, m);
    let mut tmp = Mat::zeros(0, 0);
    apply_far(
        h,
        z,
        n,
        ktop,
        kbot + 1,
        MatRef::from_column_major_slice(&v, m, m),
        &mut tmp,
    );
    Ok(())
}

/// A copy of the Hessenberg part of the `m x m` diagonal block of `h` at `k`, and the
/// `m x m` identity to accumulate its transformations in.
pub(super) fn copy_block(h: &[f64], n: usize, k: usize, m: usize) -> (Vec<f64>, Vec<f64>) {
    let mut t = vec![0.0; m * m];
    for j in 0..m {
        for i in 0..(j + 2).min(m) {
            t[i + j * m] = h[(k + i) + (k + j) * n];
        }
    }
    let mut v = vec![0.0; m * m];
    for i in 0..m {
        v[i + i * m] = 1.0;
    }
    (t, v)
}

/// Writes the Hessenberg part of `t` (`m x m`) into the diagonal block of `h` at `k`,
/// zeros below it.
pub(super) fn write_block(h: &mut [f64], n: usize, k: usize, t: &[f64], m: usize) {
    for j in 0..m {
        for i in 0..m {
            h[(k + i) + (k + j) * n] = if i <= j + 1 { t[i + j * m] } else { 0.0 };
        }
    }
}

/// The eigenvalues `(re, im)` of the leading `ns x ns` part of the quasi-triangular `t`
/// (`m x m`, standard 2x2 blocks), a conjugate pair as `(a, +im), (a, -im)`.
pub(super) fn eigenvalues(t: &[f64], m: usize, ns: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(ns);
    let mut j = 0;
    while j < ns {
        if j + 1 < ns && t[(j + 1) + j * m] != 0.0 {
            let a = t[j + j * m];
            let im = t[j + (j + 1) * m].abs().sqrt() * t[(j + 1) + j * m].abs().sqrt();
            out.push((a, im));
            out.push((a, -im));
            j += 2;
        } else {
            out.push((t[j + j * m], 0.0));
            j += 1;
        }
    }
    out
}

/// The window's transformation outside it: `H[p..q, q..n] <- U^T H[p..q, q..n]`,
/// `H[0..p, p..q] <- H[0..p, p..q] U`, `Z[:, p..q] <- Z[:, p..q] U`.
pub(super) fn apply_far(
    h: &mut [f64],
    z: &mut [f64],
    n: usize,
    p: usize,
    q: usize,
    u: MatRef<'_, f64>,
    tmp: &mut Mat<f64>,
) {
    let w = q - p;
    let mut hm = MatMut::from_column_major_slice_mut(h, n, n);
    if q < n {
        transform(
            hm.as_mut().submatrix_mut(p, q, w, n - q),
            u,
            Side::Left,
            tmp,
        );
    }
    if p > 0 {
        transform(hm.as_mut().submatrix_mut(0, p, p, w), u, Side::Right, tmp);
    }
    let mut zm = MatMut::from_column_major_slice_mut(z, n, n);
    transform(zm.as_mut().submatrix_mut(0, p, n, w), u, Side::Right, tmp);
}

/// Which side of a block [`transform`] multiplies.
#[derive(Clone, Copy)]
enum Side {
    /// `B <- U^T B`.
    Left,
    /// `B <- B U`.
    Right,
}

/// `block <- U^T block` or `block <- block U`, through the scratch `tmp`.
fn transform(mut block: MatMut<'_, f64>, u: MatRef<'_, f64>, side: Side, tmp: &mut Mat<f64>) {
    let (rows, cols) = (block.nrows(), block.ncols());
    resize(tmp, rows, cols);
    let mut t = tmp.as_mut().submatrix_mut(0, 0, rows, cols);
    match side {
        Side::Left => matmul(
            t.as_mut(),
            Accum::Replace,
            u.transpose(),
            block.as_ref(),
            1.0,
            Par::Seq,
        ),
        Side::Right => matmul(t.as_mut(), Accum::Replace, block.as_ref(), u, 1.0, Par::Seq),
    }
    block.copy_from(t.as_ref());
}

/// Grows the scratch matrix to at least `rows x cols`.
fn resize(m: &mut Mat<f64>, rows: usize, cols: usize) {
    if m.nrows() < rows || m.ncols() < cols {
        *m = Mat::zeros(rows.max(m.nrows()), cols.max(m.ncols()));
    }
}
