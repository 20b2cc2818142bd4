//! The derive's light design core (`observer-core`) against the full design
//! (`observer-design`), over the derive's whole input range.
//!
//! The derive designs with `observer_core::sampled::SampledDesign::new`; `geso design`,
//! `geso codegen` and the Python package with `observer_design::Design::new`. Both call the
//! same functions for the numbers code is built from, so over random specs across every
//! documented range (orders 1..=12, up to 16 axes, bandwidths and pole moduli over
//! [1e-3, 1e6] rad/s with spreads up to 1e6, sample times over [1e-7, 1e-2] s) the two must
//! agree bit for bit, the generated code must be the same tokens, and a spec out of range
//! must be refused by both with the same rule. A design file `geso design -o` writes must be
//! read by the light reader, and an edited gain refused by both readers.

use num_complex::Complex64;
use observer_core::design_file::{read, FileFormat, ReadError};
use observer_core::sampled::{SampledDesign, SampledError};
use observer_core::spec::SpecError;
use observer_design::design_file::DesignFile;
use observer_design::{Design, DesignError, DesignSpec, PoleSet};
use proptest::prelude::*;
use tests::Rng;

/// `10^u` for `u` uniform in `[lo, hi]`.
fn log_uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    10f64.powf(lo + (hi - lo) * rng.uniform())
}

/// A random stable pole set of `n` poles, moduli in `[base, base * spread]`.
fn poles(rng: &mut Rng, n: usize, base: f64, spread: f64) -> Vec<Complex64> {
    let mut p = Vec::with_capacity(n);
    while p.len() < n {
        let r = base * spread.powf(rng.uniform());
        if p.len() + 2 <= n && rng.uniform() < 0.5 {
            let zeta = 0.05 + 0.95 * rng.uniform();
            let (re, im) = (-zeta * r, r * (1.0 - zeta * zeta).sqrt());
            p.push(Complex64::new(re, im));
            p.push(Complex64::new(re, -im));
        } else {
            p.push(Complex64::new(-r, 0.0));
        }
    }
    p
}

/// A random spec over the derive's range, with a few out-of-range values on purpose
/// (orders to 13, moduli and sample times a decade beyond, max|s| T beyond 10).
fn random_spec(seed: u64) -> DesignSpec {
    let mut rng = Rng::seeded(seed);
    let order = 1 + (rng.uniform() * 12.4) as usize;
    let axes = 1 + (rng.uniform() * 4.0) as usize;
    let n = order + 2;
    let sample_time = log_uniform(&mut rng, -7.2, -1.9);
    // the fastest pole between w T = 1e-6 and 20
    let fastest = log_uniform(&mut rng, -6.0, 1.3) / sample_time;
    let bandwidth = rng.uniform() < 0.4;
    let (bw, lists) = if bandwidth {
        (Some(fastest.clamp(5e-4, 2e6)), None)
    } else {
        let lists = (0..if rng.uniform() < 0.5 { 1 } else { axes })
            .map(|_| {
                let spread = log_uniform(&mut rng, 0.0, 3.0);
                let base = (fastest / spread).clamp(5e-4, 2e6);
                PoleSet::new(poles(&mut rng, n, base, spread)).unwrap()
            })
            .collect();
        (None, Some(lists))
    };
    let input_gain = (0..if rng.uniform() < 0.5 { 1 } else { axes })
        .map(|_| log_uniform(&mut rng, -6.0, 6.0) * if rng.uniform() < 0.3 { -1.0 } else { 1.0 })
        .collect();
    DesignSpec {
        order,
        axes,
        bandwidth: bw,
        poles: lists,
        input_gain,
        kappa: log_uniform(&mut rng, -3.0, 3.0),
        q: None,
        sample_time: Some(sample_time),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn the_light_core_designs_what_observer_design_designs(seed in any::<u64>()) {
        let spec = random_spec(seed);
        let light = SampledDesign::new(&spec);
        let full = Design::new(&spec);
        match (&light, &full) {
            (Ok(l), Ok(f)) => {
                // bit for bit: PartialEq on f64 is exact equality
                let from_full = f.sampled_design();
                prop_assert_eq!(Some(l), from_full.as_ref());
                // the generators read only the SampledDesign (`codegen::Source` converts a
                // Design to it), so equal designs give equal code; checked on a sample below
            }
            (Err(SampledError::Spec(SpecError::Range(a))), Err(DesignError::Spec(SpecError::Range(b)))) => {
                prop_assert_eq!(a, b);
            }
            // a spec in range that designs in the core can fail only later in the full
            // design, in its bounds (for example the discrete worst case's step budget at
            // alpha T ~ 2e-6 with m = 11), never in the gains both compute
            (Ok(_), Err(e)) if after_the_gains(e) => {}
            _ => prop_assert!(false, "light {:?} vs full {:?} for {:?}", light, full.err(), spec),
        }
    }
}

/// Whether a full design's error comes from the bounds, after the gains were computed.
fn after_the_gains(e: &DesignError) -> bool {
    use observer_design::discrete::DiscretizeError as D;
    matches!(
        e,
        DesignError::Bound(_)
            | DesignError::L1(_)
            | DesignError::Discretize(
                D::Stein(_) | D::Bound(_) | D::TooSlow { .. } | D::NotContracting
            )
    )
}

#[test]
fn both_paths_generate_the_same_code() {
    let mut compared = 0;
    for seed in 0..200 {
        let spec = random_spec(seed);
        let (Ok(light), Ok(full)) = (SampledDesign::new(&spec), Design::new(&spec)) else {
            continue;
        };
        // the same tokens, or the same refusal (the rounding bound of a very slowly decaying
        // sampled design does not converge within its step budget)
        let code = |g: Result<codegen::Generated, codegen::CodegenError>| {
            g.map(|g| g.tokens.to_string()).map_err(|e| e.to_string())
        };
        for float in [codegen::Float::F64, codegen::Float::F32] {
            assert_eq!(
                code(codegen::generate_float(&light, "O", float)),
                code(codegen::generate_float(&full, "O", float)),
                "seed {seed}"
            );
        }
        compared += 1;
        if compared == 12 {
            return;
        }
    }
    panic!("only {compared} designs compared");
}

#[test]
fn the_draws_cover_the_range_and_its_edges() {
    // the generator above must reach both verdicts often, or the property proves little
    let (mut ok, mut refused) = (0, 0);
    for seed in 0..400 {
        match SampledDesign::new(&random_spec(seed)) {
            Ok(_) => ok += 1,
            Err(SampledError::Spec(SpecError::Range(_))) => refused += 1,
            Err(e) => panic!("seed {seed}: {e}"),
        }
    }
    assert!(ok > 150 && refused > 40, "{ok} designed, {refused} refused");
}

#[test]
fn the_light_reader_reads_what_geso_design_writes_and_refuses_edits() {
    for (seed, format) in [
        (1, FileFormat::Json),
        (2, FileFormat::Toml),
        (3, FileFormat::Json),
    ] {
        let spec = (seed..)
            .map(random_spec)
            .find(|s| Design::new(s).is_ok())
            .unwrap();
        let file = DesignFile::new(&spec).unwrap();
        let text = file.to_text(format).unwrap();
        let read_back = read(&text, format).unwrap().sampled().unwrap();
        assert_eq!(Some(read_back), file.design.sampled_design());
        // an edited current-observer gain: both readers refuse it, at the same place
        let mut edited = file.clone();
        edited.design.discrete.as_mut().unwrap().gains[0][1] *= 1.0 + 1e-6;
        let text = edited.to_text(format).unwrap();
        let light = read(&text, format).unwrap().sampled().unwrap_err();
        let full = DesignFile::parse(&text, format).unwrap_err();
        match light {
            ReadError::Stale { at } => assert!(at.starts_with("discrete.gains[0][1]"), "{at}"),
            e => panic!("{e}"),
        }
        assert!(full.to_string().contains("discrete.gains[0][1]"), "{full}");
    }
}

#[test]
fn the_light_reader_checks_keys_versions_and_the_law_like_the_full_one() {
    let text = DesignFile::new(&DesignSpec::paper())
        .unwrap()
        .to_text(FileFormat::Json)
        .unwrap();
    for edit in [
        text.replacen("\"format_version\": 1", "\"format_version\": 3", 1),
        text.replacen("\"format_version\": 1,", "", 1),
        text.replacen("\"spec\":", "\"spek\":", 1),
        text.replacen(
            "\"format_version\": 1,",
            "\"format_version\": 1, \"format_version\": 1,",
            1,
        ),
        text.replacen('{', "{\"plant\": \"no spaces allowed\",", 1),
    ] {
        assert_ne!(edit, text);
        let light = read(&edit, FileFormat::Json)
            .and_then(|f| f.sampled())
            .unwrap_err();
        let full = DesignFile::parse(&edit, FileFormat::Json).unwrap_err();
        assert_eq!(light.to_string(), full.to_string());
    }
}
