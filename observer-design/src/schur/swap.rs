//! Reordering a real Schur form: swapping two adjacent diagonal blocks (1x1 or 2x2) by an
//! orthogonal similarity (LAPACK `dlaexc`, the direct swapping of Bai and Demmel), and
//! moving a block up the diagonal by repeated swaps (`dtrexc`).
//!
//! The swap of blocks `A11` (`n1 x n1`) and `A22` (`n2 x n2`) solves the small Sylvester
//! equation `A11 X - X A22 = A12`; the orthogonal factor of `[-X; I]` carries the invariant
//! subspace of `A22` to the front. A swap is refused (the matrix left unchanged) when the
//! swapped block would carry an error above `10 eps |D|`, `D` the `(n1 + n2)`-square block.
//!
//! Storage is column-major: `t` is `m x m`, `q` is `m x m` and is post-multiplied.

use super::francis::{reflector, rotate, standardize_2x2, two};

/// Column-major index.
#[inline(always)]
fn at(m: usize, i: usize, j: usize) -> usize {
    i + j * m
}

/// The size (1 or 2) of the diagonal block starting at `j`.
pub(super) fn block_size(t: &[f64], m: usize, j: usize) -> usize {
    if j + 1 < m && t[at(m, j + 1, j)] != 0.0 {
        2
    } else {
        1
    }
}

/// Moves the block starting at `from` up to start at `to` or, when a swap is refused or a
/// 2x2 block would land across `to`, as close below it as possible.
pub(super) fn move_up(t: &mut [f64], q: &mut [f64], m: usize, from: usize, to: usize) {
    let mut here = from;
    while here > to {
        let size = block_size(t, m, here);
        // the block above: 2x2 if its last row has a subdiagonal entry
        let above = if here >= 2 && t[at(m, here - 1, here - 2)] != 0.0 {
            2
        } else {
            1
        };
        if here < to + above || !swap(t, q, m, here - above, above, size) {
            return;
        }
        // a 2x2 block may come out of the swap split into two real eigenvalues: the next
        // round measures the block at its new place again and moves on with its first
        here -= above;
    }
}

/// A 3-element reflector `I - tau u u^T` mapping `x` onto a multiple of `e_pivot`
/// (LAPACK `dlarfg` with the pivot anywhere): returns `(u, tau)`, `u[pivot] = 1`.
fn reflector3(x: [f64; 3], pivot: usize) -> ([f64; 3], f64) {
    let others = [[1, 2], [0, 2], [0, 1]][pivot];
    let mut tail = [x[others[0]], x[others[1]]];
    let (_, tau) = reflector(x[pivot], &mut tail);
    let mut u = [0.0; 3];
    u[pivot] = 1.0;
    u[others[0]] = tail[0];
    u[others[1]] = tail[1];
    (u, tau)
}

/// `t[r..r+3, c0..c1] <- (I - tau u u^T) t[r..r+3, c0..c1]` (`t` column-major, `m` rows).
fn left3(t: &mut [f64], m: usize, r: usize, c0: usize, c1: usize, u: [f64; 3], tau: f64) {
    for j in c0..c1 {
        let col = &mut t[at(m, r, j)..at(m, r, j) + 3];
        let s = tau * (u[0] * col[0] + u[1] * col[1] + u[2] * col[2]);
        for (x, ui) in col.iter_mut().zip(u) {
            *x -= s * ui;
        }
    }
}

/// `t[r0..r1, c..c+3] <- t[r0..r1, c..c+3] (I - tau u u^T)` (`t` column-major, `m` rows).
#[allow(clippy::too_many_arguments)]
fn right3(t: &mut [f64], m: usize, r0: usize, r1: usize, c: usize, u: [f64; 3], tau: f64) {
    for i in r0..r1 {
        let s =
            tau * (u[0] * t[at(m, i, c)] + u[1] * t[at(m, i, c + 1)] + u[2] * t[at(m, i, c + 2)]);
        for (d, ui) in u.iter().enumerate() {
            t[at(m, i, c + d)] -= s * ui;
        }
    }
}

/// Swaps the adjacent blocks at `j` (size `n1`) and `j + n1` (size `n2`); returns false and
/// leaves `t`, `q` unchanged when the swap is refused.
pub(super) fn swap(t: &mut [f64], q: &mut [f64], m: usize, j: usize, n1: usize, n2: usize) -> bool {
    if n1 == 1 && n2 == 1 {
        let (t11, t22) = (t[at(m, j, j)], t[at(m, j + 1, j + 1)]);
        let (cs, sn) = givens(t[at(m, j, j + 1)], t22 - t11);
        rotate_rows(t, m, j, j + 2, cs, sn);
        rotate_columns(t, m, j, j, cs, sn);
        t[at(m, j, j)] = t22;
        t[at(m, j + 1, j + 1)] = t11;
        rotate_columns(q, m, j, m, cs, sn);
        return true;
    }
    let nd = n1 + n2;
    let mut d = [[0.0_f64; 4]; 4];
    let mut dm = vec![0.0; nd * nd];
    let mut dnorm = 0.0_f64;
    for i in 0..nd {
        for c in 0..nd {
            d[i][c] = t[at(m, j + i, j + c)];
            dm[at(nd, i, c)] = d[i][c];
            dnorm = dnorm.max(d[i][c].abs());
        }
    }
    let eps = f64::EPSILON;
    let thresh = (10.0 * eps * dnorm).max(f64::MIN_POSITIVE / eps);
    let Some(x) = sylvester(&d, n1, n2) else {
        return false;
    };
    let dv = |dm: &[f64], i: usize, c: usize| dm[at(nd, i, c)].abs();
    match (n1, n2) {
        (1, 2) => {
            let (u, tau) = reflector3([1.0, x[0][0], x[0][1]], 2);
            let t11 = d[0][0];
            left3(&mut dm, nd, 0, 0, 3, u, tau);
            right3(&mut dm, nd, 0, 3, 0, u, tau);
            if dv(&dm, 2, 0)
                .max(dv(&dm, 2, 1))
                .max((dm[at(nd, 2, 2)] - t11).abs())
                > thresh
            {
                return false;
            }
            left3(t, m, j, j, m, u, tau);
            right3(t, m, 0, j + 2, j, u, tau);
            t[at(m, j + 2, j)] = 0.0;
            t[at(m, j + 2, j + 1)] = 0.0;
            t[at(m, j + 2, j + 2)] = t11;
            right3(q, m, 0, m, j, u, tau);
        }
        (2, 1) => {
            let (u, tau) = reflector3([-x[0][0], -x[1][0], 1.0], 0);
            let t33 = d[2][2];
            left3(&mut dm, nd, 0, 0, 3, u, tau);
            right3(&mut dm, nd, 0, 3, 0, u, tau);
            if dv(&dm, 1, 0)
                .max(dv(&dm, 2, 0))
                .max((dm[at(nd, 0, 0)] - t33).abs())
                > thresh
            {
                return false;
            }
            right3(t, m, 0, j + 3, j, u, tau);
            left3(t, m, j, j + 1, m, u, tau);
            t[at(m, j, j)] = t33;
            t[at(m, j + 1, j)] = 0.0;
            t[at(m, j + 2, j)] = 0.0;
            right3(q, m, 0, m, j, u, tau);
        }
        _ => {
            let (u1, tau1) = reflector3([-x[0][0], -x[1][0], 1.0], 0);
            let temp = -tau1 * (x[0][1] + u1[1] * x[1][1]);
            let (u2, tau2) = reflector3([-temp * u1[1] - x[1][1], -temp * u1[2], 1.0], 0);
            left3(&mut dm, nd, 0, 0, 4, u1, tau1);
            right3(&mut dm, nd, 0, 4, 0, u1, tau1);
            left3(&mut dm, nd, 1, 0, 4, u2, tau2);
            right3(&mut dm, nd, 0, 4, 1, u2, tau2);
            if dv(&dm, 2, 0)
                .max(dv(&dm, 2, 1))
                .max(dv(&dm, 3, 0))
                .max(dv(&dm, 3, 1))
                > thresh
            {
                return false;
            }
            left3(t, m, j, j, m, u1, tau1);
            right3(t, m, 0, j + 4, j, u1, tau1);
            left3(t, m, j + 1, j, m, u2, tau2);
            right3(t, m, 0, j + 4, j + 1, u2, tau2);
            for (r, c) in [(2, 0), (2, 1), (3, 0), (3, 1)] {
                t[at(m, j + r, j + c)] = 0.0;
            }
            right3(q, m, 0, m, j, u1, tau1);
            right3(q, m, 0, m, j + 1, u2, tau2);
        }
    }
    if n2 == 2 {
        standardize(t, q, m, j);
    }
    if n1 == 2 {
        standardize(t, q, m, j + n2);
    }
    true
}

/// Puts the 2x2 block at `j` into standard form (`dlanv2`), rotating `t` and `q`.
pub(super) fn standardize(t: &mut [f64], q: &mut [f64], m: usize, j: usize) {
    let (a, b, c, d, cs, sn) = standardize_2x2(
        t[at(m, j, j)],
        t[at(m, j, j + 1)],
        t[at(m, j + 1, j)],
        t[at(m, j + 1, j + 1)],
    );
    t[at(m, j, j)] = a;
    t[at(m, j, j + 1)] = b;
    t[at(m, j + 1, j)] = c;
    t[at(m, j + 1, j + 1)] = d;
    rotate_rows(t, m, j, j + 2, cs, sn);
    rotate_columns(t, m, j, j, cs, sn);
    rotate_columns(q, m, j, m, cs, sn);
}

/// Rows `j, j + 1` of `t`, columns `c0..m`, rotated.
fn rotate_rows(t: &mut [f64], m: usize, j: usize, c0: usize, cs: f64, sn: f64) {
    for c in c0..m {
        let (x, y) = two(t, at(m, j, c), at(m, j + 1, c));
        rotate(x, y, cs, sn);
    }
}

/// Columns `j, j + 1` of `t`, rows `0..rows`, rotated.
fn rotate_columns(t: &mut [f64], m: usize, j: usize, rows: usize, cs: f64, sn: f64) {
    for r in 0..rows {
        let (x, y) = two(t, at(m, r, j), at(m, r, j + 1));
        rotate(x, y, cs, sn);
    }
}

/// Rotation `(cs, sn)` with `[cs sn; -sn cs] [f; g] = [r; 0]` (LAPACK `dlartg`).
fn givens(f: f64, g: f64) -> (f64, f64) {
    if g == 0.0 {
        return (1.0, 0.0);
    }
    if f == 0.0 {
        return (0.0, g.signum());
    }
    let r = f.hypot(g).copysign(f);
    (f / r, g / r)
}

/// Solves `A11 X - X A22 = A12` for the blocks of `d` (sizes `n1`, `n2`) by Gaussian
/// elimination with complete pivoting on the Kronecker form; a pivot below
/// `eps |K|` is raised to it (LAPACK `dlasy2`'s perturbation), `None` when `X` is not
/// finite.
fn sylvester(d: &[[f64; 4]; 4], n1: usize, n2: usize) -> Option<[[f64; 2]; 2]> {
    let k = n1 * n2;
    // unknown x[i][c] at index i + c n1
    let mut a = [[0.0_f64; 5]; 4];
    for c in 0..n2 {
        for i in 0..n1 {
            let row = i + c * n1;
            for l in 0..n1 {
                a[row][l + c * n1] += d[i][l];
            }
            for l in 0..n2 {
                a[row][i + l * n1] -= d[n1 + l][n1 + c];
            }
            a[row][4] = d[i][n1 + c];
        }
    }
    let mut amax = 0.0_f64;
    for row in a.iter().take(k) {
        for x in row.iter().take(k) {
            amax = amax.max(x.abs());
        }
    }
    let smin = (f64::EPSILON * amax).max(f64::MIN_POSITIVE);
    let mut perm: [usize; 4] = [0, 1, 2, 3];
    for col in 0..k {
        // complete pivoting
        let (mut pr, mut pc, mut best) = (col, col, -1.0);
        for (r, row) in a.iter().enumerate().take(k).skip(col) {
            for (c, x) in row.iter().enumerate().take(k).skip(col) {
                if x.abs() > best {
                    best = x.abs();
                    pr = r;
                    pc = c;
                }
            }
        }
        a.swap(col, pr);
        if pc != col {
            for row in a.iter_mut() {
                row.swap(col, pc);
            }
            perm.swap(col, pc);
        }
        if a[col][col].abs() < smin {
            a[col][col] = smin;
        }
        for r in col + 1..k {
            let f = a[r][col] / a[col][col];
            if f != 0.0 {
                for c in col..5 {
                    if c < k || c == 4 {
                        a[r][c] -= f * a[col][c];
                    }
                }
            }
        }
    }
    let mut y = [0.0_f64; 4];
    for r in (0..k).rev() {
        let mut s = a[r][4];
        for c in r + 1..k {
            s -= a[r][c] * y[c];
        }
        y[r] = s / a[r][r];
    }
    let mut x = [[0.0_f64; 2]; 2];
    for (idx, &var) in perm.iter().enumerate().take(k) {
        let (i, c) = (var % n1, var / n1);
        x[i][c] = y[idx];
    }
    x.iter().flatten().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eigenvalues of the block at `j` (sorted by imaginary part).
    fn block_eigenvalues(t: &[f64], m: usize, j: usize) -> Vec<(f64, f64)> {
        if block_size(t, m, j) == 1 {
            vec![(t[at(m, j, j)], 0.0)]
        } else {
            let a = t[at(m, j, j)];
            let im = t[at(m, j, j + 1)].abs().sqrt() * t[at(m, j + 1, j)].abs().sqrt();
            vec![(a, -im), (a, im)]
        }
    }

    /// A 6x6 quasi-triangular matrix with blocks of the given sizes (2x2 blocks standard,
    /// complex) starting at row 1, a random upper part.
    fn quasi_triangular(n1: usize, n2: usize, seed: u64) -> Vec<f64> {
        let m = 6;
        let mut rng = crate::placement::Random::seeded(seed);
        let mut t = vec![0.0; m * m];
        for j in 0..m {
            for i in 0..=j {
                t[at(m, i, j)] = rng.normal();
            }
        }
        let mut put = |j: usize, size: usize, re: f64, im: f64| {
            t[at(m, j, j)] = re;
            if size == 2 {
                t[at(m, j + 1, j + 1)] = re;
                t[at(m, j, j + 1)] = 2.0 * im;
                t[at(m, j + 1, j)] = -0.5 * im;
            }
        };
        put(1, n1, -1.0, 1.5);
        put(1 + n1, n2, 2.0, 0.75);
        t
    }

    #[test]
    fn every_swap_is_a_similarity_that_exchanges_the_blocks() {
        let m = 6;
        for (n1, n2) in [(1, 1), (1, 2), (2, 1), (2, 2)] {
            for seed in 0..5 {
                let t0 = quasi_triangular(n1, n2, seed);
                let mut t = t0.clone();
                let mut q = vec![0.0; m * m];
                for i in 0..m {
                    q[at(m, i, i)] = 1.0;
                }
                let before = (
                    block_eigenvalues(&t, m, 1),
                    block_eigenvalues(&t, m, 1 + n1),
                );
                assert!(swap(&mut t, &mut q, m, 1, n1, n2), "({n1}, {n2}) refused");
                // the blocks exchanged, their eigenvalues kept
                let after = (
                    block_eigenvalues(&t, m, 1),
                    block_eigenvalues(&t, m, 1 + n2),
                );
                for (x, y) in before
                    .1
                    .iter()
                    .zip(&after.0)
                    .chain(before.0.iter().zip(&after.1))
                {
                    assert!((x.0 - y.0).abs() < 1e-13 && (x.1 - y.1).abs() < 1e-13);
                }
                // quasi-triangular, and Q T Q^T is the original matrix
                for j in 0..m {
                    for i in j + 1..m {
                        let in_block = i == j + 1 && block_size(&t, m, j) == 2;
                        if !in_block {
                            assert_eq!(t[at(m, i, j)], 0.0, "({n1}, {n2}): T[{i}, {j}]");
                        }
                    }
                }
                let qm = faer::MatRef::from_column_major_slice(&q, m, m);
                let tm = faer::MatRef::from_column_major_slice(&t, m, m);
                let back = qm * tm * qm.transpose();
                let orig = faer::MatRef::from_column_major_slice(&t0, m, m);
                assert!((&back - orig).norm_max() < 1e-13, "({n1}, {n2}) similarity");
                let ortho = qm.transpose() * qm - faer::Mat::<f64>::identity(m, m);
                assert!(ortho.norm_max() < 1e-15);
            }
        }
    }

    #[test]
    fn a_swap_of_equal_eigenvalues_is_refused_or_exact() {
        // two copies of one complex pair: the Sylvester equation is singular; the swap
        // either is refused (t unchanged) or keeps the similarity
        let m = 6;
        let mut t = quasi_triangular(2, 2, 3);
        for j in [3usize, 4] {
            t[at(m, j, j)] = -1.0;
        }
        t[at(m, 3, 4)] = 3.0;
        t[at(m, 4, 3)] = -0.75;
        let t0 = t.clone();
        let mut q = vec![0.0; m * m];
        for i in 0..m {
            q[at(m, i, i)] = 1.0;
        }
        if swap(&mut t, &mut q, m, 1, 2, 2) {
            let qm = faer::MatRef::from_column_major_slice(&q, m, m);
            let tm = faer::MatRef::from_column_major_slice(&t, m, m);
            let orig = faer::MatRef::from_column_major_slice(&t0, m, m);
            assert!((qm * tm * qm.transpose() - orig).norm_max() < 1e-12);
        } else {
            assert_eq!(t, t0);
        }
    }
}
