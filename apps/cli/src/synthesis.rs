//! `geso design --synthesize lmi`: poles from the LMI synthesis of
//! `observer_design::lmi::synthesis` (feature `lmi`), reported beside the bandwidth design
//! at the disk's edge.

use crate::Failure;
use observer_design::ellipsoid::component_ellipsoid;
use observer_design::placement::chain_gains;
use observer_design::{Design, PoleSet};
use std::fmt::Write as _;

/// A synthesized pole set with its certificate.
#[derive(Clone, Debug)]
pub struct Synthesized {
    /// the poles of every axis (rad/s)
    pub poles: PoleSet,
    /// the certified ultimate bound of the component (invariant ellipsoid, Lyapunov solver)
    pub bound: f64,
    /// the SDP's own bound (a looser certificate from the LMIs' common `P`)
    pub sdp_bound: f64,
    /// clarabel's status of the chosen SDP
    pub sdp_status: String,
    /// SDPs solved
    pub sdp_solves: usize,
    /// the region's `alpha_min` (rad/s)
    pub alpha_min: f64,
    /// the region's disk radius (rad/s)
    pub disk: f64,
}

impl Synthesized {
    /// Human-readable summary: the certificate beside the bandwidth design at `-disk`.
    pub fn report(&self, design: &Design, component: usize) -> String {
        let n = design.order + 2;
        let reference = PoleSet::bandwidth(n, self.disk).ok().and_then(|p| {
            component_ellipsoid(&p, &chain_gains(&p), design.bound.kappa, component).ok()
        });
        let mut s = String::new();
        let _ = writeln!(
            s,
            "LMI synthesis (clarabel): region Re s <= -{} rad/s, |s| <= {} rad/s; minimized: \
             ellipsoid bound of component {component}",
            self.alpha_min, self.disk
        );
        let _ = writeln!(
            s,
            "  certified bound {:.6e} (invariant ellipsoid of the synthesized gains); SDP's own \
             certificate {:.6e} ({}, {} SDPs)",
            self.bound, self.sdp_bound, self.sdp_status, self.sdp_solves
        );
        if let Some(r) = reference {
            let _ = writeln!(
                s,
                "  bandwidth design with all poles at -{} rad/s: {:.6e} ({:.3}x the synthesized)",
                self.disk,
                r,
                r / self.bound
            );
        }
        s
    }
}

/// Runs the synthesis (feature `lmi`).
#[cfg(feature = "lmi")]
pub fn synthesize(
    order: usize,
    alpha_min: f64,
    disk: f64,
    component: usize,
    kappa: f64,
) -> Result<Synthesized, Failure> {
    use observer_design::lmi::synthesis::SynthesisError;
    let s = observer_design::lmi::synthesis::synthesize(order, alpha_min, disk, component, kappa)
        .map_err(|e| match e {
        SynthesisError::Region { .. } => Failure::usage(format!("--alpha-min/--disk: {e}")),
        SynthesisError::Component { .. } => Failure::usage(format!("--component: {e}")),
        SynthesisError::Kappa { .. } => Failure::usage(format!("--kappa: {e}")),
        other => Failure {
            code: 1,
            message: format!(
                "--synthesize lmi found no certified design: {other} (a smaller \
                     --alpha-min or a larger --disk widens the region)"
            ),
        },
    })?;
    Ok(Synthesized {
        poles: s.poles,
        bound: s.bound,
        sdp_bound: s.sdp_bound,
        sdp_status: s.sdp_status,
        sdp_solves: s.sdp_solves,
        alpha_min,
        disk,
    })
}

/// Without the `lmi` feature: an error that says how to get it.
#[cfg(not(feature = "lmi"))]
pub fn synthesize(
    _order: usize,
    _alpha_min: f64,
    _disk: f64,
    _component: usize,
    _kappa: f64,
) -> Result<Synthesized, Failure> {
    Err(Failure::usage(
        "--synthesize lmi needs the `lmi` feature (clarabel with OpenBLAS): \
         cargo run --release -p geso --features lmi --bin geso -- design --synthesize lmi ...",
    ))
}
