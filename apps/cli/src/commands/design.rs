//! `geso design`: prints a complete observer design.

use crate::Failure;
use clap::{Args, ValueEnum};
use observer_design::design::DesignError;
use observer_design::poles::{format_pole, PoleError};
use observer_design::{Design, DesignSpec, PoleSet};
use std::fmt::Write as _;

/// Largest `--disk / --alpha-min` of the LMI synthesis region (the range the synthesis is
/// tested over; the pole placement itself takes spreads up to `limits::MAX_SPREAD`).
const MAX_REGION_SPREAD: f64 = 1e3;

/// Default observer bandwidth in rad/s. The paper gives no observer poles. The tracking loop
/// runs at `w0 = 4 pi = 12.6 rad/s`; the dominant force ripple of a 32 mm magnet pitch at
/// 0.1-0.5 m/s lies at 20-100 rad/s (1st to 4th harmonic at 0.1 m/s). A Taylor model of
/// order m tracks a harmonic of frequency `w` with an error that falls like `(w / w_o)^m`, so
/// `w_o = 300 rad/s` (25x the loop, 3x the 4th harmonic, `w_o T = 0.03` at 10 kHz) is the
/// default.
pub const DEFAULT_BANDWIDTH: f64 = 300.0;

/// Output formats.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Format {
    /// JSON (the complete design).
    Json,
    /// TOML (the complete design).
    Toml,
    /// A table for people.
    Table,
}

/// The observer specification, shared by `geso design` and `geso codegen`.
#[derive(Args, Debug)]
pub struct SpecArgs {
    /// Disturbance model order m, in 1..=12: the observer estimates xi, xi', ..., xi^(m-1).
    #[arg(long, short = 'm', default_value_t = 5, allow_hyphen_values = true)]
    pub order: usize,
    /// Number of axes, in 1..=16; the stage has 3 (x, y, phi).
    #[arg(long, short = 'n', default_value_t = 3, allow_hyphen_values = true)]
    pub axes: usize,
    /// Observer bandwidth w_o in rad/s, in [1e-3, 1e6]: all m + 2 poles of every axis at
    /// -w_o. Default 300 rad/s when --poles is not given.
    #[arg(
        long,
        short = 'w',
        conflicts_with = "poles",
        allow_hyphen_values = true
    )]
    pub bandwidth: Option<f64>,
    /// Explicit observer poles in rad/s, the same list for every axis, comma separated,
    /// m + 2 of them, complex ones as conjugate pairs: "-300,-300,-400+100i,-400-100i,...";
    /// every |s| in [1e-3, 1e6] rad/s, spread max|s| / min|Re s| <= 1e6.
    #[arg(long, short = 'p', allow_hyphen_values = true)]
    pub poles: Option<String>,
    /// Input gains beta per axis (1/kg for translation, 1/(kg m^2) for yaw), comma
    /// separated; one value applies to every axis. Default: the nominal stage, 1/8 kg^-1 for
    /// x and y and 10 (kg m^2)^-1 for the yaw axis (8 kg mover, 0.1 kg m^2); 1/8 for every
    /// axis when --axes is not 3. Each |beta| in [1e-6, 1e6].
    #[arg(long, short = 'b', value_delimiter = ',', allow_hyphen_values = true)]
    pub input_gain: Option<Vec<f64>>,
    /// kappa_m: bound on |xi^(m)| (units of xi per s^m, xi in m/s^2 or rad/s^2), in
    /// (0, 1e12].
    #[arg(long, short = 'k', default_value_t = 1.0, allow_hyphen_values = true)]
    pub kappa: f64,
    /// Sample time T in seconds for the exact ZOH (current-observer) design, in
    /// [1e-7, 1e-2], with max|s| T <= 10 and alpha T >= 1e-9 (alpha = min|Re s|: the
    /// discrete worst cases then span about 1/(alpha T) samples, summed in doubling blocks).
    #[arg(long, short = 't', allow_hyphen_values = true)]
    pub sample_time: Option<f64>,
    /// A design file written by `geso design -o FILE` (JSON, or TOML when FILE ends in
    /// `.toml`): its spec replaces every flag above, and its stored gains must be the spec's.
    #[arg(
        long,
        conflicts_with_all = ["order", "axes", "bandwidth", "poles", "input_gain", "kappa", "sample_time"]
    )]
    pub design: Option<std::path::PathBuf>,
}

/// Reads a design file for `flag` (see `observer_design::design_file`): bad input (exit 2)
/// when it cannot be read, is not a design file, has another format version or numbers
/// that are not its spec's design.
pub fn read_design_file(
    path: &std::path::Path,
    flag: &str,
) -> Result<observer_design::design_file::DesignFile, Failure> {
    use observer_design::design_file::{DesignFile, FileFormat};
    crate::output::check_input(path, flag)?;
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::usage(format!("{flag} {}: {e}", path.display())))?;
    DesignFile::parse(&text, FileFormat::of_path(path)).map_err(|e| {
        use observer_design::design_file::DesignFileError;
        // a spec inside its ranges whose numerics fail is a valid request that cannot be
        // carried out (exit 1, as `geso design` with the same flags); all else is bad input
        let code = match &e {
            DesignFileError::Spec(d) => design_failure(d.clone()).code,
            _ => 2,
        };
        Failure {
            code,
            message: format!("{flag} {}: {e}", path.display()),
        }
    })
}

/// Gain synthesis methods of `geso design --synthesize`.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Synthesizer {
    /// LMIs in (P, Y = P L) solved by clarabel: minimize the invariant-ellipsoid bound of
    /// one error component inside the pole region (needs the `lmi` feature).
    Lmi,
}

/// The optional gain synthesis, shared by `geso design` and `geso codegen`.
#[derive(Args, Debug)]
pub struct SynthesisArgs {
    /// Synthesize the poles instead of placing them at -w_o: `lmi` minimizes the certified
    /// invariant-ellipsoid bound of --component subject to Re s <= -alpha_min and
    /// |s| <= --disk (needs `--features lmi`).
    #[arg(long, value_enum, conflicts_with_all = ["poles", "design"])]
    pub synthesize: Option<Synthesizer>,
    /// With --synthesize: the half-plane Re s <= -alpha_min of the pole region, in rad/s,
    /// in [--disk / 1e3, --disk) (default: a third of --disk).
    #[arg(long, requires = "synthesize", allow_hyphen_values = true)]
    pub alpha_min: Option<f64>,
    /// With --synthesize: the disk |s| <= radius of the pole region, in rad/s, which limits
    /// noise gain and peaking, in [1e-3, 1e6] (default: --bandwidth, else 300 rad/s).
    #[arg(long, requires = "synthesize", allow_hyphen_values = true)]
    pub disk: Option<f64>,
    /// With --synthesize: the error component whose bound is minimized
    /// (0 = q, 1 = q', 2 = xi, 3 = xi', ...), in 0..=m+1. The synthesis takes m in 1..=5.
    #[arg(
        long,
        requires = "synthesize",
        default_value_t = 2,
        allow_hyphen_values = true
    )]
    pub component: usize,
}

impl SynthesisArgs {
    /// Runs the synthesis when asked for and puts its poles into `spec` (for every axis).
    pub fn apply(
        &self,
        spec: &mut DesignSpec,
        bandwidth: Option<f64>,
    ) -> Result<Option<crate::synthesis::Synthesized>, Failure> {
        let Some(Synthesizer::Lmi) = self.synthesize else {
            return Ok(None);
        };
        let disk = self.disk.or(bandwidth).unwrap_or(DEFAULT_BANDWIDTH);
        let alpha_min = self.alpha_min.unwrap_or(disk / 3.0);
        check_synthesis(spec, alpha_min, disk, self.component)?;
        let s =
            crate::synthesis::synthesize(spec.order, alpha_min, disk, self.component, spec.kappa)?;
        spec.bandwidth = None;
        spec.poles = Some(vec![s.poles.clone()]);
        Ok(Some(s))
    }
}

/// The orders the LMI synthesis takes (its SDPs are tested for these; beyond, clarabel's
/// interior point method loses the ill-conditioned LMIs of the high-order chains).
pub const SYNTHESIS_ORDER: std::ops::RangeInclusive<usize> = 1..=5;

/// The ranges of the synthesis inputs, checked before any SDP: the order in
/// [`SYNTHESIS_ORDER`], `--disk` in the pole-modulus range, `0 < --alpha-min < --disk` with
/// `--disk / --alpha-min` within the spread limit, `--component` an error component.
fn check_synthesis(
    spec: &DesignSpec,
    alpha_min: f64,
    disk: f64,
    component: usize,
) -> Result<(), Failure> {
    use observer_design::limits::{self, num};
    let range = |e: observer_design::limits::RangeError, flag: &str| {
        Failure::usage(format!("{flag} {}: {}", e.value, e.rule))
    };
    limits::check_kappa(spec.kappa).map_err(|e| range(e, "--kappa"))?;
    if !SYNTHESIS_ORDER.contains(&spec.order) {
        return Err(Failure::usage(format!(
            "--order {}: --synthesize lmi takes orders {}..={}",
            spec.order,
            SYNTHESIS_ORDER.start(),
            SYNTHESIS_ORDER.end()
        )));
    }
    limits::check_bandwidth(disk).map_err(|e| range(e, "--disk"))?;
    if !(alpha_min > 0.0
        && alpha_min < disk
        && disk / alpha_min <= MAX_REGION_SPREAD * (1.0 + 1e-12))
    {
        return Err(Failure::usage(format!(
            "--alpha-min {}: must be in [--disk / {:e}, --disk) = [{}, {}) rad/s",
            num(alpha_min),
            MAX_REGION_SPREAD,
            num(disk / MAX_REGION_SPREAD),
            num(disk)
        )));
    }
    if component >= spec.order + 2 {
        return Err(Failure::usage(format!(
            "--component {component}: must be in 0..={} (q, q', xi, ..., xi^(m-1))",
            spec.order + 1
        )));
    }
    Ok(())
}

/// Arguments of `geso design`.
#[derive(Args, Debug)]
pub struct DesignArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    /// Output format: a table, or the versioned design file in JSON or TOML (what every
    /// `--design FILE` reads). With --out the default is the file, JSON unless FILE ends in
    /// `.toml`.
    #[arg(long, short = 'f', value_enum)]
    pub format: Option<Format>,
    #[command(flatten)]
    pub synthesis: SynthesisArgs,
    /// Write the design file to FILE (through a temporary file and a rename; only a regular
    /// file is replaced) instead of standard output.
    #[arg(long, short = 'o')]
    pub out: Option<std::path::PathBuf>,
}

/// Builds the spec from the arguments, or takes it from `--design FILE` (errors name the
/// flag).
pub fn spec_from_args(args: &SpecArgs) -> Result<DesignSpec, Failure> {
    if let Some(path) = &args.design {
        return Ok(read_design_file(path, "--design")?.spec);
    }
    let poles = match &args.poles {
        Some(text) if text.len() > 4096 => {
            return Err(Failure::usage(format!(
                "--poles: the list is {} characters long; at most 4096 (14 poles)",
                text.len()
            )))
        }
        None => None,
        Some(text) => Some(vec![PoleSet::parse_list(text)
            .map_err(|e| Failure::usage(format!("--poles {text:?}: {e}")))?]),
    };
    let bandwidth = match (&poles, args.bandwidth) {
        (None, None) => Some(DEFAULT_BANDWIDTH),
        (_, b) => b,
    };
    let input_gain = match &args.input_gain {
        Some(v) => v.clone(),
        None if args.axes == 3 => vec![0.125, 0.125, 10.0],
        None => vec![0.125],
    };
    Ok(DesignSpec {
        order: args.order,
        axes: args.axes,
        bandwidth,
        poles,
        input_gain,
        kappa: args.kappa,
        q: None,
        sample_time: args.sample_time,
    })
}

/// Maps a design error to the flag it comes from. Errors of the inputs (a value outside its
/// documented range, a malformed pole list) are bad input, exit 2; everything the numerics
/// report for inputs inside the ranges is a valid request that cannot be carried out, exit 1.
pub fn design_failure(e: DesignError) -> Failure {
    use observer_design::bound::BoundError;
    use observer_design::design::SpecError;
    use observer_design::discrete::DiscretizeError;
    use observer_design::discrete::GainsError;
    use observer_design::model::ModelError;
    let flag: String = match &e {
        DesignError::Spec(SpecError::Range(r)) => format!("--{}", r.name.replace('_', "-")),
        DesignError::Model(ModelError::Order { .. }) => "--order".into(),
        DesignError::Model(ModelError::Axes { .. }) => "--axes".into(),
        DesignError::Model(ModelError::InputGain { .. } | ModelError::InputGainCount { .. }) => {
            "--input-gain".into()
        }
        DesignError::Spec(SpecError::Poles(PoleError::Bandwidth { .. })) => "--bandwidth".into(),
        DesignError::Spec(_) => "--poles".into(),
        DesignError::Bound(BoundError::Kappa { .. }) => "--kappa".into(),
        DesignError::Discretize(DiscretizeError::Gains(GainsError::SampleTime { .. })) => {
            "--sample-time".into()
        }
        _ => String::new(),
    };
    let message = if let DesignError::Spec(SpecError::Range(r)) = &e {
        format!("{flag} {}: {}", r.value, r.rule)
    } else if flag.is_empty() {
        format!("the design cannot be computed: {e}")
    } else {
        format!("{flag}: {e}")
    };
    Failure {
        code: if flag.is_empty() { 1 } else { 2 },
        message,
    }
}

/// `geso design`.
pub fn run(args: &DesignArgs) -> Result<(), Failure> {
    use observer_design::design_file::{DesignFile, FileFormat};
    let format = match (args.format, &args.out) {
        (Some(Format::Table), Some(_)) => {
            return Err(Failure::usage(
                "--format table: --out writes a design file; use --format json or toml",
            ))
        }
        (Some(f), _) => f,
        (None, Some(out)) => match FileFormat::of_path(out) {
            FileFormat::Toml => Format::Toml,
            FileFormat::Json => Format::Json,
        },
        (None, None) => Format::Table,
    };
    if let Some(out) = &args.out {
        crate::output::check_file(out, "--out")?;
    }
    let mut spec = spec_from_args(&args.spec)?;
    let synthesis = args.synthesis.apply(&mut spec, args.spec.bandwidth)?;
    let design = Design::new(&spec).map_err(design_failure)?;
    check_design(&design)?;
    if let Some(s) = &synthesis {
        let summary = s.report(&design, args.synthesis.component);
        if format == Format::Table {
            crate::print_out(&format!("{}\n{summary}", table(&design)))?;
            return Ok(());
        }
        // stdout stays a design file; the summary goes to stderr
        eprint!("{summary}");
    }
    let file = DesignFile {
        format_version: observer_design::design_file::FORMAT_VERSION,
        spec,
        law: None,
        plant: None,
        design,
    };
    let failure = |e: observer_design::design_file::DesignFileError| Failure {
        code: 1,
        message: e.to_string(),
    };
    let text = match format {
        Format::Json => file.to_text(FileFormat::Json).map_err(failure)?,
        Format::Toml => file.to_text(FileFormat::Toml).map_err(failure)?,
        Format::Table => table(&file.design),
    };
    match &args.out {
        Some(out) => {
            crate::output::Output::reserve(out, "--out")?.write(format!("{text}\n").as_bytes())?;
            crate::print_out(&format!("wrote {}\n", out.display()))?;
        }
        None => crate::print_out(&format!("{text}\n"))?,
    }
    Ok(())
}

/// The radii that may exceed `f64` (`null` in files, `observer_design::overflow`).
pub const RADII: [&str; 2] = ["radius_lyapunov", "radius_ultimate"];

/// Every number of the design is finite, but for bound (9)'s radii, which may exceed `f64`
/// at the edges of the ranges (documented `null`, with their `log10` beside them):
/// otherwise exit 1, before anything is printed.
pub fn check_design(design: &Design) -> Result<(), Failure> {
    let value = serde_json::to_value(design).map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    crate::honest::check_json(&value, "the design", &RADII)
}

/// A radius in the table: its value, or its decimal logarithm when it exceeds `f64`.
fn radius(v: f64, log10: f64) -> String {
    if v.is_finite() {
        format!("{v:.6e}")
    } else if log10.is_finite() {
        observer_design::overflow::format_radius(v, log10)
    } else {
        "beyond f64".into()
    }
}

fn state_names(m: usize) -> Vec<String> {
    let mut v = vec!["q".to_string(), "q'".to_string(), "xi".to_string()];
    for k in 1..m {
        v.push(format!("xi^({k})"));
    }
    v
}

/// Human-readable report.
pub fn table(d: &Design) -> String {
    let mut s = String::new();
    let names = state_names(d.order);
    let _ = writeln!(
        s,
        "GESO design: order m = {}, {}, extended state per axis: {}",
        d.order,
        observer_design::limits::count(d.axes, "axis", "axes"),
        names.join(", ")
    );
    for a in 0..d.axes {
        let _ = writeln!(s, "\naxis {a}: beta = {}", d.input_gain[a]);
        let poles: Vec<String> = d.poles[a]
            .as_slice()
            .iter()
            .map(|p| format_pole(*p))
            .collect();
        let _ = writeln!(s, "  poles (rad/s): {}", poles.join(", "));
        let ellipsoid =
            observer_design::ellipsoid::axis_ellipsoid(&d.poles[a], &d.gains[a], d.bound.kappa)
                .ok();
        let _ = writeln!(
            s,
            "  {:<8} {:>24} {:>20} {:>20}",
            "state", "gain l (continuous)", "worst case |error|", "ellipsoid bound"
        );
        for (k, name) in names.iter().enumerate() {
            let e = ellipsoid
                .as_ref()
                .map_or_else(|| "n/a".to_string(), |e| format!("{:.6e}", e.component[k]));
            let _ = writeln!(
                s,
                "  {:<8} {:>24.12e} {:>20.6e} {:>20}",
                name, d.gains[a][k], d.bound.component_worst_case[a][k], e
            );
        }
    }
    let b = &d.bound;
    let _ = writeln!(
        s,
        "\nbound (9) with Q = I, kappa_m = {}:",
        observer_design::limits::num(b.kappa)
    );
    let _ = writeln!(
        s,
        "  lambda_max(P) = {:.6e}   lambda_min(P) = {:.6e}   lambda_min(Q) = {:.6e}",
        b.lambda_max_p, b.lambda_min_p, b.lambda_min_q
    );
    let _ = writeln!(
        s,
        "  |B_xi| = {}   alpha = {:.6e} rad/s",
        b.b_xi_norm, b.alpha
    );
    let _ = writeln!(
        s,
        "  r_P     = 2 lmax(P) |B_xi| kappa / lmin(Q) = {}",
        radius(b.radius_lyapunov, f64::NAN)
    );
    let _ = writeln!(
        s,
        "  r_alpha = |B_xi| kappa / alpha             = {:.6e}",
        b.radius_alpha
    );
    let _ = writeln!(
        s,
        "  r_P >= r_alpha: {}",
        if b.holds { "holds" } else { "VIOLATED" }
    );
    let _ = writeln!(
        s,
        "  proven ultimate radius r_P sqrt(lmax/lmin) = {}",
        radius(b.radius_ultimate, b.radius_ultimate_log10)
    );
    let _ = writeln!(
        s,
        "  worst cases: exact (kappa * L1 norm), relative accuracy {:.1e}; ellipsoid bounds:",
        b.component_worst_case_accuracy
    );
    let _ = writeln!(
        s,
        "  invariant ellipsoids with the best decay rate per component (observer_design::ellipsoid)"
    );
    let _ = writeln!(
        s,
        "  Lyapunov residual {:.2e} (balanced {:.2e}), separation estimate {:.3e}",
        b.lyapunov.residual, b.lyapunov.balanced_residual, b.lyapunov.sep_estimate
    );
    if let Some(dd) = &d.discrete {
        let _ = writeln!(
            s,
            "\ndiscrete (exact ZOH, current observer), T = {} s:",
            dd.sample_time
        );
        for a in 0..d.axes {
            let z = &dd.poles_z[a];
            let _ = writeln!(
                s,
                "  axis {a}: |z| max = {:.9}",
                z.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max)
            );
            let _ = writeln!(
                s,
                "  {:<8} {:>24} {:>24}",
                "state", "gain L_c", "worst case at samples"
            );
            for (k, name) in names.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "  {:<8} {:>24.12e} {:>24.6e}",
                    name, dd.gains[a][k], dd.bound.component_worst_case[a][k]
                );
            }
        }
        let db = &dd.bound;
        let _ = writeln!(
            s,
            "  Stein: lambda_max(P) = {:.6e}, lambda_min(P) = {:.6e}, residual {:.2e} (balanced {:.2e})",
            db.lambda_max_p, db.lambda_min_p, db.stein.residual, db.stein.balanced_residual
        );
        let _ = writeln!(
            s,
            "  v_max = {:.6e}, r_d = {}, proven ultimate radius = {}",
            db.v_max,
            radius(db.radius_lyapunov, f64::NAN),
            radius(db.radius_ultimate, db.radius_ultimate_log10)
        );
    }
    s
}
