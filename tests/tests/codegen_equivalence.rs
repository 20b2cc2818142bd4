//! The derived (generated) observers against the runtime observer of observer-design, over
//! 1e5 random steps: `f64` to 1e-12 relative, `f32` within the stated rounding bound of
//! `codegen::rounding` (evaluated with the run's magnitudes).

use codegen::coefficients::{coefficients, Float};
use codegen::rounding::{rounding_bound, Magnitudes};
use gpio_macros::Geso;
use observer_design::{Design, DesignSpec};
use tests::{snapshot_designs, Rng};

// The two snapshot designs of `tests::snapshot_designs`, derived in both float types.
#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
struct Paper {
    x: [[f64; 7]; 3],
}

#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
struct Paper32 {
    x: [[f32; 7]; 3],
}

// ... and with fused multiply-adds (`fma = true`)
#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0], fma = true)]
struct PaperFma {
    x: [[f64; 7]; 3],
}

#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0], fma = true)]
struct Paper32Fma {
    x: [[f32; 7]; 3],
}

#[derive(Geso)]
#[geso(order = 1, bandwidth = 100.0, sample_time = 1e-3, input_gain = 1.0)]
struct Eso([[f64; 3]; 1]);

#[derive(Geso)]
#[geso(order = 1, bandwidth = 100.0, sample_time = 1e-3, input_gain = 1.0)]
struct Eso32([[f32; 3]; 1]);

const STEPS: usize = 100_000;

/// A stage-like run: 10 mm sine moves at 1 Hz, 10 nm noise, forces of a few N.
fn signals(axes: usize, t_s: f64, seed: u64) -> impl FnMut(usize) -> (Vec<f64>, Vec<f64>) {
    let mut rng = Rng::seeded(seed);
    move |k| {
        let t = k as f64 * t_s;
        let y = (0..axes)
            .map(|a| {
                1e-2 * (std::f64::consts::TAU * t * (a + 1) as f64).sin() + 1e-8 * rng.normal()
            })
            .collect();
        let u = (0..axes).map(|_| 3.0 * rng.normal()).collect();
        (y, u)
    }
}

#[test]
fn derived_f64_equals_the_runtime_observer() {
    let spec = &snapshot_designs()[0].2;
    let design = Design::new(spec).unwrap();
    let mut runtime = design.observer().unwrap();
    let mut generated = Paper::new([[0.0; 7]; 3]);
    assert_eq!(
        (Paper::AXES, Paper::ORDER, Paper::SAMPLE_TIME),
        (3, 5, 1e-4)
    );
    let mut next = signals(3, 1e-4, 99);
    let mut scale = [[0.0_f64; 7]; 3];
    let mut diff = [[0.0_f64; 7]; 3];
    for k in 0..STEPS {
        let (y, u) = next(k);
        runtime.correct(&y).unwrap();
        generated.correct([y[0], y[1], y[2]]);
        runtime.predict(&u).unwrap();
        generated.predict([u[0], u[1], u[2]]);
        for a in 0..3 {
            let est = generated.estimate(a).unwrap();
            for i in 0..7 {
                let r = runtime.state()[a * 7 + i];
                scale[a][i] = scale[a][i].max(r.abs());
                diff[a][i] = diff[a][i].max((r - est[i]).abs());
            }
        }
    }
    let worst = (0..3)
        .flat_map(|a| (0..7).map(move |i| (a, i)))
        .map(|(a, i)| diff[a][i] / scale[a][i])
        .fold(0.0, f64::max);
    println!("derived f64 vs runtime, largest relative difference over 1e5 steps: {worst:e}");
    assert!(worst <= 1e-12, "largest relative difference {worst:e}");
    let r = runtime.disturbance(2, 4).unwrap();
    assert!((generated.disturbance(2, 4).unwrap() - r).abs() <= 1e-12 * scale[2][6]);
    // indices out of range are refused, not wrapped
    assert_eq!(generated.position(3), None);
    assert_eq!(generated.disturbance(0, 5), None);
    assert_eq!(generated.estimate(7), None);
    assert_eq!(runtime.disturbance(0, 5), None);
    assert_eq!(runtime.velocity(3), None);
    assert_eq!(generated.positions()[2], generated.position(2).unwrap());
    assert_eq!(
        generated.disturbances()[1],
        generated.disturbance(1, 0).unwrap()
    );

    // the small design, a tuple struct
    let design = Design::new(&snapshot_designs()[1].2).unwrap();
    let mut runtime = design.observer().unwrap();
    let mut small = Eso::new([[0.0; 3]; 1]);
    let mut next = signals(1, 1e-3, 5);
    let (mut diff, mut scale) = ([0.0_f64; 3], [0.0_f64; 3]);
    for k in 0..STEPS {
        let (y, u) = next(k);
        runtime.correct(&y).unwrap();
        small.correct([y[0]]);
        runtime.predict(&u).unwrap();
        small.predict([u[0]]);
        for i in 0..3 {
            let r = runtime.state()[i];
            scale[i] = scale[i].max(r.abs());
            diff[i] = diff[i].max((r - small.estimate(0).unwrap()[i]).abs());
        }
    }
    let worst = (0..3).map(|i| diff[i] / scale[i]).fold(0.0, f64::max);
    assert!(worst <= 1e-12, "Eso: {worst:e}");
}

/// Runs the f32 code beside the f64 runtime observer; returns the largest ratio of the
/// observed error to the stated bound, and the largest error relative to each component's
/// magnitude.
fn f32_against_bound<const N: usize, const A: usize>(
    spec: &DesignSpec,
    mut step: impl FnMut(&[f64], &[f64]) -> [[f32; N]; A],
    seed: u64,
) -> (f64, f64) {
    let design = Design::new(spec).unwrap();
    let t_s = design.discrete.as_ref().unwrap().sample_time;
    let c = coefficients(&design, Float::F32).unwrap();
    let bound = rounding_bound(&c).unwrap();
    let mut runtime = design.observer().unwrap();
    let mut next = signals(A, t_s, seed);
    let mut mags: Vec<Magnitudes> = (0..A)
        .map(|_| Magnitudes {
            y: 0.0,
            e: 0.0,
            z: vec![0.0; N],
            u: 0.0,
        })
        .collect();
    let mut err = [[0.0_f64; N]; A];
    let mut size = [[0.0_f64; N]; A];
    for k in 0..STEPS {
        let (y, u) = next(k);
        for a in 0..A {
            let m = &mut mags[a];
            m.y = m.y.max(y[a].abs());
            m.e = m.e.max((y[a] - runtime.state()[a * N]).abs());
            m.u = m.u.max(u[a].abs());
            for j in 0..N {
                m.z[j] = m.z[j].max((c.scale(j) * runtime.state()[a * N + j]).abs());
            }
        }
        runtime.correct(&y).unwrap();
        runtime.predict(&u).unwrap();
        let z32 = step(&y, &u);
        for a in 0..A {
            for i in 0..N {
                let z = c.scale(i) * runtime.state()[a * N + i];
                err[a][i] = err[a][i].max((z32[a][i] as f64 - z).abs());
                size[a][i] = size[a][i].max(z.abs());
            }
        }
    }
    let mut ratio = 0.0_f64;
    let mut relative = 0.0_f64;
    for a in 0..A {
        // the f64 reference's own rounding is ~1e-9 of the f32 bound and not counted
        let b = bound.bound(a, &mags[a]);
        for i in 0..N {
            assert!(
                err[a][i] <= b[i],
                "axis {a}, component {i}: error {:e} exceeds the stated bound {:e}",
                err[a][i],
                b[i]
            );
            ratio = ratio.max(err[a][i] / b[i]);
            relative = relative.max(err[a][i] / size[a][i]);
        }
    }
    (ratio, relative)
}

#[test]
fn derived_f32_stays_within_its_stated_rounding_bound() {
    let mut paper = Paper32::new([[0.0; 7]; 3]);
    let (ratio, relative) = f32_against_bound::<7, 3>(
        &snapshot_designs()[0].2,
        |y, u| {
            paper.correct([y[0] as f32, y[1] as f32, y[2] as f32]);
            paper.predict([u[0] as f32, u[1] as f32, u[2] as f32]);
            paper.x
        },
        11,
    );
    println!(
        "paper f32: error / bound <= {ratio:.3}, error / component magnitude <= {relative:.2e}"
    );
    assert!(
        ratio > 1e-4,
        "the bound should not be vacuous: ratio {ratio:e}"
    );
    let mut eso = Eso32::new([[0.0; 3]; 1]);
    let (ratio, relative) = f32_against_bound::<3, 1>(
        &snapshot_designs()[1].2,
        |y, u| {
            eso.correct([y[0] as f32]);
            eso.predict([u[0] as f32]);
            eso.0
        },
        12,
    );
    println!("eso f32: error / bound <= {ratio:.3}, error / component magnitude <= {relative:.2e}");
    // natural-unit accessors read the scaled state back
    let x = eso.estimate(0).unwrap();
    assert_eq!(x[1], eso.velocity(0).unwrap());
    assert_eq!([x[1]], eso.velocities());
    assert_eq!(eso.disturbance(0, 1), None);
    assert!((x[2] - eso.0[0][2] / 1e-6).abs() <= 1e-6 * x[2].abs());
}

/// `fma = true`: each multiply-add rounds once, so the `f64` code still equals the runtime
/// observer to 1e-12 and the `f32` code stays within the bound stated for two roundings; and
/// it is a different computation (the states differ from the unfused code's in the last bits).
#[test]
fn fused_multiply_adds_stay_within_the_bounds() {
    let design = Design::new(&snapshot_designs()[0].2).unwrap();
    let mut runtime = design.observer().unwrap();
    let (mut fused, mut plain) = (PaperFma::new([[0.0; 7]; 3]), Paper::new([[0.0; 7]; 3]));
    let mut next = signals(3, 1e-4, 21);
    let (mut scale, mut diff) = ([[0.0_f64; 7]; 3], [[0.0_f64; 7]; 3]);
    let mut differs = false;
    for k in 0..STEPS {
        let (y, u) = next(k);
        runtime.correct(&y).unwrap();
        runtime.predict(&u).unwrap();
        fused.correct([y[0], y[1], y[2]]);
        fused.predict([u[0], u[1], u[2]]);
        plain.correct([y[0], y[1], y[2]]);
        plain.predict([u[0], u[1], u[2]]);
        differs |= fused.x != plain.x;
        for a in 0..3 {
            for i in 0..7 {
                let r = runtime.state()[a * 7 + i];
                scale[a][i] = scale[a][i].max(r.abs());
                diff[a][i] = diff[a][i].max((r - fused.x[a][i]).abs());
            }
        }
    }
    let worst = (0..21)
        .map(|j| diff[j / 7][j % 7] / scale[j / 7][j % 7])
        .fold(0.0, f64::max);
    println!("fused f64 vs runtime, largest relative difference: {worst:e}");
    assert!(worst <= 1e-12, "{worst:e}");
    assert!(
        differs,
        "fma = true computed exactly what the unfused code computes"
    );
    let mut fused32 = Paper32Fma::new([[0.0; 7]; 3]);
    let (ratio, _) = f32_against_bound::<7, 3>(
        &snapshot_designs()[0].2,
        |y, u| {
            fused32.correct([y[0] as f32, y[1] as f32, y[2] as f32]);
            fused32.predict([u[0] as f32, u[1] as f32, u[2] as f32]);
            fused32.x
        },
        11,
    );
    println!("fused f32: error / bound <= {ratio:.3}");
}

#[derive(Geso)]
#[geso(order = 8, bandwidth = 1e4, sample_time = 1e-5, input_gain = 0.125)]
struct HighBandwidth32 {
    x: [[f32; 10]; 1],
}

fn high_bandwidth_spec() -> DesignSpec {
    DesignSpec {
        order: 8,
        axes: 1,
        bandwidth: Some(1e4),
        input_gain: vec![0.125],
        sample_time: Some(1e-5),
        ..DesignSpec::default()
    }
}

/// At high bandwidth and order the natural-coordinate constants leave the f32 range (the
/// gains grow like w_o^(m+2)); the scaled ones stay O(1), and the code stays within its bound.
#[test]
fn scaled_f32_works_where_plain_f32_overflows() {
    let design = Design::new(&high_bandwidth_spec()).unwrap();
    let d = design.discrete.as_ref().unwrap();
    let range = |v: &mut dyn Iterator<Item = f64>| {
        v.filter(|x| *x != 0.0)
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), x| {
                (lo.min(x.abs()), hi.max(x.abs()))
            })
    };
    let plain = range(&mut d.phi[0].iter().chain(&d.gains[0]).copied());
    assert!(
        plain.0 < f32::MIN_POSITIVE as f64,
        "plain constants {plain:?} would all be normal f32"
    );
    let c = coefficients(&design, Float::F32).unwrap();
    let scaled = range(&mut c.axes[0].phi.iter().chain(&c.axes[0].gains).copied());
    assert!(scaled.0 >= f32::MIN_POSITIVE as f64 && scaled.1 <= f32::MAX as f64);
    println!(
        "constants of Phi and L_c: natural {:.2e}..{:.2e} (leave f32), scaled {:.2e}..{:.2e}",
        plain.0, plain.1, scaled.0, scaled.1
    );
    let mut o = HighBandwidth32::new([[0.0; 10]; 1]);
    let (ratio, relative) = f32_against_bound::<10, 1>(
        &high_bandwidth_spec(),
        |y, u| {
            o.correct([y[0] as f32]);
            o.predict([u[0] as f32]);
            o.x
        },
        14,
    );
    println!("m = 8, w_o = 1e4, T = 1e-5, f32: error / bound <= {ratio:.3}, error / magnitude <= {relative:.2e}");
}

#[test]
fn bumpless_reinit_keeps_the_compensation() {
    let mut o = Paper::new([[0.0; 7]; 3]);
    for k in 0..1000 {
        let t = k as f64 * 1e-4;
        o.correct([0.0, 0.3 * t * t, 0.0]);
        o.predict([0.0; 3]);
    }
    let before = o.estimate(1).unwrap();
    o.reinit_bumpless([0.0, 0.25, 0.0]);
    let after = o.estimate(1).unwrap();
    assert_eq!(after[0], 0.25);
    assert_eq!(&after[1..], &before[1..]);
    // the next innovation is zero: a correct with the same measurement changes nothing
    o.correct([0.0, 0.25, 0.0]);
    assert_eq!(o.estimate(1), Some(after));
}

/// The three benchmarked implementations compute the same observer.
#[test]
fn benchmarked_implementations_agree() {
    use tests::observer_step::{
        inputs, paper_spec, DenseAllocating, DenseDynamic, DenseFaer, Generated, GeneratedFma,
        GenericFixed, Step,
    };
    let design = Design::new(&paper_spec()).unwrap();
    let mut g = Generated::new([[0.0; 7]; 3]);
    let mut gf = GeneratedFma::new([[0.0; 7]; 3]);
    let mut s = GenericFixed::<7, 3>::new(&design);
    let mut d = DenseDynamic::new(&design);
    let mut n = DenseAllocating::new(&design);
    let mut f = DenseFaer::new(&design);
    // differences relative to each component's largest magnitude over the run
    let mut scale = [[0.0_f64; 7]; 3];
    let mut diff = [[[0.0_f64; 7]; 3]; 5];
    for k in 0..5000 {
        let (y, u) = inputs(k);
        g.step(y, u);
        gf.step(y, u);
        s.step(y, u);
        d.step(y, u);
        n.step(y, u);
        f.step(y, u);
        let (gs, ss, ds, ns, fs) = (g.state(), s.state(), d.state(), n.state(), f.state());
        for a in 0..3 {
            for i in 0..7 {
                scale[a][i] = scale[a][i].max(gs[a][i].abs());
                diff[0][a][i] = diff[0][a][i].max((gs[a][i] - ss[a][i]).abs());
                diff[1][a][i] = diff[1][a][i].max((gs[a][i] - ds[a][i]).abs());
                diff[2][a][i] = diff[2][a][i].max((gs[a][i] - ns[a][i]).abs());
                diff[3][a][i] = diff[3][a][i].max((gs[a][i] - fs[a][i]).abs());
                diff[4][a][i] = diff[4][a][i].max((gs[a][i] - gf.state()[a][i]).abs());
            }
        }
    }
    for (name, diff) in [
        "smatrix",
        "dmatrix",
        "dmatrix-alloc",
        "faer",
        "generated-fma",
    ]
    .iter()
    .zip(&diff)
    {
        for a in 0..3 {
            for i in 0..7 {
                let rel = diff[a][i] / scale[a][i];
                assert!(rel <= 1e-12, "{name} axis {a} state {i}: {rel:e}");
            }
        }
    }
}
