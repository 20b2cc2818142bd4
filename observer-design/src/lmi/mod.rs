//! Linear matrix inequalities on clarabel's SDP cones (cargo feature `lmi`, which links the
//! system OpenBLAS: `apt-get install libopenblas-dev libgfortran-12-dev`).
//!
//! * [`sdp`]: a small builder for `min c^T x` subject to `F_0 + sum_k x_k F_k >= 0`
//!   (symmetric, dense), its solution by clarabel, and an independent check of every LMI's
//!   eigenvalues with faer;
//! * the invariant-ellipsoid LMI of [`crate::ellipsoid`] (whose optimum at a fixed decay
//!   rate is a Lyapunov solution; `tests/lmi.rs` checks the SDP against it);
//! * [`certificate`]: the optimal Lyapunov certificate of bound (9) (`min r_P`), beside
//!   `Q = I`, in scaled coordinates;
//! * [`synthesis`]: observer gains minimizing the ellipsoid bound of one error component
//!   subject to a pole region, as LMIs in `(P, Y = P L)`;
//! * [`min_trace_lyapunov`]: the minimum-trace `P` of `A^T P + P A + Q <= 0`, which is the
//!   Lyapunov solution (a check of the SDP path against the Bartels-Stewart solver).

pub mod certificate;
pub mod sdp;
pub mod synthesis;

use faer::{Mat, MatRef};
use sdp::{Sdp, SdpError, SymAffine};

// the BLAS/LAPACK that clarabel's SDP cones call
use openblas_src as _;

/// `argmin trace(P)` subject to `A^T P + P A + Q <= 0` (so `P >= 0` for a Hurwitz `A`).
pub fn min_trace_lyapunov(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<Mat<f64>, SdpError> {
    let n = a.nrows();
    let basis = sdp::sym_basis(n);
    // -(A^T E + E A) for each basis matrix E, constant -Q
    let lmi = SymAffine {
        constant: -q.to_owned(),
        terms: basis.iter().map(|e| -(a.transpose() * e + e * a)).collect(),
    };
    let cost: Vec<f64> = basis
        .iter()
        .map(|e| (0..n).map(|i| e[(i, i)]).sum())
        .collect();
    let sol = Sdp {
        cost,
        lmis: vec![lmi],
    }
    .solve()?;
    Ok(sdp::sym_from(&sol.x, n))
}
