//! probe
use observer_design::{Design, DesignSpec};
fn main() {
    for st in [None, Some(1e-4), Some(1e-3)] {
        let spec = DesignSpec {
            order: 5,
            axes: 3,
            bandwidth: Some(10.0),
            input_gain: vec![1.0 / 8.0],
            sample_time: st,
            ..DesignSpec::default()
        };
        match Design::new(&spec) {
            Ok(d) => println!(
                "{st:?} ok lmin {:e} lmax {:e}",
                d.bound.lambda_min_p, d.bound.lambda_max_p
            ),
            Err(e) => println!("{st:?} {e}"),
        }
    }
    for order in 1..=8 {
        let spec = DesignSpec {
            order,
            axes: 1,
            bandwidth: Some(10.0),
            input_gain: vec![1.0 / 8.0],
            sample_time: Some(1e-4),
            ..DesignSpec::default()
        };
        match Design::new(&spec) {
            Ok(d) => println!(
                "m={order} ok dlmin {:e} dlmax {:e} res {:e}",
                d.discrete.as_ref().unwrap().bound.lambda_min_p,
                d.discrete.as_ref().unwrap().bound.lambda_max_p,
                d.discrete.as_ref().unwrap().bound.stein.residual
            ),
            Err(e) => println!("m={order} {e}"),
        }
    }
}
