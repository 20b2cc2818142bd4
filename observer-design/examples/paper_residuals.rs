//! Lyapunov accuracy on the paper's structure (m = 5, 3 axes, all poles at -w_o):
//! normwise relative residual of the dense solver and of the block solver, and the
//! relative error of P_11 against the closed form obtained by time scaling
//! (`P(w) = S^-1 P_z S^-1 / w` with `P_z` from a Kronecker solve at w = 1).
//!
//! Run: `cargo run --release -p observer-design --example paper_residuals`

use faer::linalg::solvers::Solve;
use faer::Mat;
use observer_design::lyapunov::{solve_continuous, solve_continuous_blocks};
use observer_design::model::{axis_error_matrix, ExtendedModel};
use observer_design::placement::chain_gains;
use observer_design::PoleSet;

fn kron_p11(a: &Mat<f64>, q: &Mat<f64>) -> f64 {
    let n = a.nrows();
    let nn = n * n;
    let k = Mat::from_fn(nn, nn, |r, c| {
        let (i, j, k, l) = (r % n, r / n, c % n, c / n);
        (if l == j { a[(k, i)] } else { 0.0 }) + if k == i { a[(l, j)] } else { 0.0 }
    });
    let rhs = Mat::from_fn(nn, 1, |r, _| -q[(r % n, r / n)]);
    k.partial_piv_lu().solve(&rhs)[(0, 0)]
}

fn main() {
    let model = ExtendedModel::new(3, 5, vec![0.125; 3]).expect("valid model");
    let q = Mat::<f64>::identity(21, 21);
    let a1 = axis_error_matrix(&chain_gains(&PoleSet::bandwidth(7, 1.0).expect("poles")));
    println!("| w_o (rad/s) | ||R||/||Q|| (block) | dense residual | block residual | P_11 rel. error (block) | lambda_max(P) | lambda_min(P) |");
    println!("|---|---|---|---|---|---|---|");
    for &w in &[10.0, 100.0, 1e3, 1e4, 1e5] {
        let l = chain_gains(&PoleSet::bandwidth(7, w).expect("poles"));
        let a = model.error_matrix(&vec![l.clone(); 3]);
        let dense = solve_continuous(a.as_ref(), q.as_ref()).expect("dense solve");
        let blk = axis_error_matrix(&l);
        let blocks = solve_continuous_blocks(&[blk.as_ref(); 3], q.as_ref()).expect("block solve");
        let s2 = Mat::from_fn(7, 7, |i, j| if i == j { w.powi(2 * i as i32) } else { 0.0 });
        let p11 = kron_p11(&a1, &s2) / w;
        let (lmin, lmax) =
            observer_design::bound::extreme_eigenvalues(blocks.p.as_ref()).expect("eig");
        let pp = &blocks.p;
        let pb = observer_design::model::block_diag(&[blk.as_ref(); 3]);
        let r = pb.transpose() * pp + pp * &pb + &q;
        println!(
            "| {w:e} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {lmax:.4e} | {lmin:.4e} |",
            r.norm_l2() / q.norm_l2(),
            dense.residual,
            blocks.residual,
            (blocks.p[(0, 0)] - p11).abs() / p11
        );
    }
}
