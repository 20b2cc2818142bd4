//! `geso bound`: every bound of a design side by side, per axis and error component.
//!
//! | column | what it is |
//! |---|---|
//! | ellipsoid | invariant-ellipsoid ultimate bound, decay rate line-searched per component |
//! | exact | `kappa ||h_j||_1`: the worst case over all `|xi^(m)| <= kappa` (tight) |
//! | simulated | the bang-bang input aligned with the impulse response, simulated |
//!
//! plus bound (9) with `Q = I` (`r_P`, `r_alpha`, the proven radius) and the worst-case
//! tracking error of law (10) with this observer for the given `kp`, `kd`.

use crate::commands::design::{design_failure, spec_from_args, SpecArgs};
use crate::Failure;
use clap::{Args, ValueEnum};
use observer_design::bang_bang::aligned_bang_bang_all;
use observer_design::ellipsoid::axis_ellipsoid;
use observer_design::limits::num;
use observer_design::model::scaled_axis_error_matrix;
use observer_design::tracking::tracking_worst_case;
use observer_design::Design;
use serde::Serialize;
use std::fmt::Write as _;

/// Output formats of `geso bound`.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum BoundFormat {
    /// a table for people
    Table,
    /// JSON
    Json,
}

/// Arguments of `geso bound`.
#[derive(Args, Debug)]
pub struct BoundArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    /// Position gain kp of law (10) (1/s^2), in (0, 1e8]; default the paper's w0^2,
    /// w0 = 4 pi. Observer and controller poles together must spread at most 1e3
    /// (max|s| / min|Re s|).
    #[arg(long, allow_hyphen_values = true)]
    pub kp: Option<f64>,
    /// Velocity gain kd of law (10) (1/s), in (0, 1e4]; default the paper's 2 zeta w0,
    /// zeta = 0.7.
    #[arg(long, allow_hyphen_values = true)]
    pub kd: Option<f64>,
    /// Output format.
    #[arg(long, short = 'f', value_enum, default_value_t = BoundFormat::Table)]
    pub format: BoundFormat,
}

/// The bounds of one axis.
#[derive(Clone, Debug, Serialize)]
pub struct AxisBounds {
    /// axis index
    pub axis: usize,
    /// per component: invariant-ellipsoid bound
    pub ellipsoid: Vec<f64>,
    /// per component: exact worst case
    pub exact: Vec<f64>,
    /// per component: simulated aligned bang-bang
    pub simulated: Vec<f64>,
    /// worst-case tracking error of law (10)
    pub tracking_worst_case: f64,
    /// bound (9) in scaled units (`e_j = kappa w^(j-n) e_bar_j`): `Q = I` and the best
    /// certificates found by SDP; only with the `lmi` feature
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certificates: Option<Certificates>,
}

/// Bound (9) in scaled units, `Q = I` beside the SDP's best `P` (feature `lmi`).
#[derive(Clone, Debug, Serialize)]
pub struct Certificates {
    /// `r_P` with `Q = I`
    pub r_p_identity: f64,
    /// the SDP's `min r_P` (equal to `Q = I`: `P` is monotone in `Q`)
    pub r_p_min: f64,
    /// proven radius with `Q = I`
    pub proven_identity: f64,
    /// the smallest proven radius found
    pub proven_min: f64,
}

/// The largest order whose SDP certificates `geso bound` computes (feature `lmi`).
pub const CERTIFICATE_ORDER_MAX: usize = 5;

#[cfg(feature = "lmi")]
fn certificates(
    poles: &observer_design::PoleSet,
    gains: &[f64],
) -> Result<Option<Certificates>, String> {
    if gains.len() > CERTIFICATE_ORDER_MAX + 2 {
        // beyond the tested orders the SDPs are slow and clarabel stalls on them
        return Ok(None);
    }
    let c = observer_design::lmi::certificate::axis_certificates(poles, gains)
        .map_err(|e| e.to_string())?;
    Ok(Some(Certificates {
        r_p_identity: c.identity.r_p,
        r_p_min: c.min_r_p.r_p,
        proven_identity: c.identity.proven_radius,
        proven_min: c.min_proven.proven_radius,
    }))
}

#[cfg(not(feature = "lmi"))]
fn certificates(
    _poles: &observer_design::PoleSet,
    _gains: &[f64],
) -> Result<Option<Certificates>, String> {
    Ok(None)
}

/// Everything `geso bound` reports.
#[derive(Debug, Serialize)]
pub struct Bounds {
    /// `kappa_m`
    pub kappa: f64,
    /// `kp`, `kd` of the tracking bound
    pub kp: f64,
    /// see `kp`
    pub kd: f64,
    /// `r_P` with `Q = I` (`null` beyond `f64`)
    #[serde(serialize_with = "observer_design::overflow::serialize")]
    pub r_p: f64,
    /// `r_alpha`
    pub r_alpha: f64,
    /// the proven radius `r_P sqrt(lmax / lmin)` (`null` beyond `f64`)
    #[serde(serialize_with = "observer_design::overflow::serialize")]
    pub proven_radius: f64,
    /// `log10` of the proven radius
    pub proven_radius_log10: f64,
    /// per axis
    pub axes: Vec<AxisBounds>,
}

/// Computes the bounds of `design` (see module docs).
pub fn bounds(design: &Design, kp: f64, kd: f64) -> Result<Bounds, String> {
    let kappa = design.bound.kappa;
    let mut axes: Vec<AxisBounds> = Vec::with_capacity(design.axes);
    for a in 0..design.axes {
        let (poles, gains) = (&design.poles[a], &design.gains[a]);
        // axes with the same poles have the same gains and bounds: computed once
        if let Some(prev) = (0..a).find(|&p| design.poles[p] == *poles) {
            let same = AxisBounds {
                axis: a,
                ..axes[prev].clone()
            };
            axes.push(same);
            continue;
        }
        let n = gains.len();
        let ellipsoid = axis_ellipsoid(poles, gains, kappa)
            .map_err(|e| e.to_string())?
            .component;
        // simulated in the scaled coordinates (w = max |s|), horizon 60 slowest time constants
        let (a_bar, w) = scaled_axis_error_matrix(poles, gains);
        let mut b = vec![0.0; n];
        b[n - 1] = 1.0;
        let horizon = 60.0 * w / poles.alpha();
        let simulated = aligned_bang_bang_all(a_bar.as_ref(), &b, 1.0, horizon)
            .iter()
            .enumerate()
            .map(|(j, v)| kappa * v * w.powi(j as i32 - n as i32))
            .collect();
        let tracking =
            tracking_worst_case(poles, gains, kp, kd, kappa).map_err(|e| e.to_string())?;
        axes.push(AxisBounds {
            axis: a,
            ellipsoid,
            exact: design.bound.component_worst_case[a].clone(),
            simulated,
            tracking_worst_case: tracking,
            certificates: certificates(poles, gains)?,
        });
    }
    Ok(Bounds {
        kappa,
        kp,
        kd,
        r_p: design.bound.radius_lyapunov,
        r_alpha: design.bound.radius_alpha,
        proven_radius: design.bound.radius_ultimate,
        proven_radius_log10: design.bound.radius_ultimate_log10,
        axes,
    })
}

/// The tracking worst case integrates the cascade of observer and law (10): the spread of
/// all its poles, observer and `s^2 + kd s + kp`, must stay within
/// 1e3, the range the tracking bound and the simulated bang-bang check are tested over
/// (designs themselves take spreads up to `observer_design::limits::MAX_SPREAD`).
fn check_tracking_spread(design: &Design, kp: f64, kd: f64) -> Result<(), Failure> {
    const MAX_SPREAD: f64 = 1e3;
    let disc = kd * kd - 4.0 * kp;
    // the controller's poles: modulus sqrt(kp), slowest decay rate
    let (modulus, alpha) = if disc >= 0.0 {
        let r = disc.sqrt();
        ((kd + r) / 2.0, 2.0 * kp / (kd + r))
    } else {
        (kp.sqrt(), kd / 2.0)
    };
    for p in &design.poles {
        let spread = p.max_modulus().max(modulus) / p.alpha().min(alpha);
        if !(spread <= MAX_SPREAD) {
            return Err(Failure::usage(format!(
                "--kp {} --kd {}: the poles of observer and law (10) together spread max|s| / min|Re s| = {spread:.3e}, more than {MAX_SPREAD:e} (the range the tracking worst case is tested over)",
                num(kp),
                num(kd)
            )));
        }
    }
    Ok(())
}

/// The table for people.
pub fn table(b: &Bounds, order: usize) -> String {
    let mut names = vec!["q".to_string(), "q'".to_string(), "xi".to_string()];
    names.extend((1..order).map(|k| format!("xi^({k})")));
    let mut s = String::new();
    let _ = writeln!(
        s,
        "bounds for |xi^(m)| <= kappa_m = {}",
        observer_design::limits::num(b.kappa)
    );
    let _ = writeln!(
        s,
        "bound (9), Q = I (whole error vector): r_P = {:.4e}, r_alpha = {:.4e}, proven radius = {}",
        b.r_p,
        b.r_alpha,
        if b.proven_radius.is_finite() {
            format!("{:.4e}", b.proven_radius)
        } else {
            observer_design::overflow::format_radius(b.proven_radius, b.proven_radius_log10)
        }
    );
    for ax in &b.axes {
        let _ = writeln!(s, "\naxis {}:", ax.axis);
        let _ = writeln!(
            s,
            "  {:<8} {:>14} {:>14} {:>14} {:>12}",
            "error", "ellipsoid", "exact (L1)", "simulated", "ellip/exact"
        );
        for (j, name) in names.iter().enumerate() {
            let _ = writeln!(
                s,
                "  {:<8} {:>14.4e} {:>14.4e} {:>14.4e} {:>12.3}",
                name,
                ax.ellipsoid[j],
                ax.exact[j],
                ax.simulated[j],
                ax.ellipsoid[j] / ax.exact[j]
            );
        }
        let _ = writeln!(
            s,
            "  tracking error of law (10), kp = {:.4}, kd = {:.4}: worst case {:.4e}",
            b.kp, b.kd, ax.tracking_worst_case
        );
        match &ax.certificates {
            Some(c) => {
                let _ = writeln!(
                    s,
                    "  bound (9) in scaled units (|e_bar_j| <= radius): r_P {:.4e} with Q = I, {:.4e} by SDP;\n  proven radius {:.4e} with Q = I, {:.4e} with the best P found",
                    c.r_p_identity, c.r_p_min, c.proven_identity, c.proven_min
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "  (the SDP-optimal certificates of bound (9) need `--features lmi` and m <= {CERTIFICATE_ORDER_MAX})"
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "\nexact >= simulated always; ellipsoid >= exact always; r_P and the proven radius bound\nthe Euclidean norm of the whole (unscaled) error vector."
    );
    s
}

/// `geso bound`.
pub fn run(args: &BoundArgs) -> Result<(), Failure> {
    let w0 = 4.0 * std::f64::consts::PI;
    let kp = args.kp.unwrap_or(w0 * w0);
    let kd = args.kd.unwrap_or(1.4 * w0);
    for (name, v, hi) in [("--kp", kp, 1e8), ("--kd", kd, 1e4)] {
        if !(v > 0.0 && v <= hi) {
            return Err(Failure::usage(format!(
                "{name} {}: must be in (0, {hi:e}]",
                num(v)
            )));
        }
    }
    let spec = spec_from_args(&args.spec)?;
    let design = Design::new(&spec).map_err(design_failure)?;
    check_tracking_spread(&design, kp, kd)?;
    let b = bounds(&design, kp, kd).map_err(|message| Failure { code: 1, message })?;
    let value = serde_json::to_value(&b).map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    crate::honest::check_json(&value, "the bounds", &["r_p", "proven_radius"])?;
    match args.format {
        BoundFormat::Table => crate::print_out(&table(&b, design.order))?,
        BoundFormat::Json => crate::print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&b).map_err(|e| Failure {
                code: 1,
                message: e.to_string(),
            })?
        ))?,
    }
    Ok(())
}
