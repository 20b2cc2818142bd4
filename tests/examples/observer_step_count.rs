//! Runs `STEPS` observer steps of one implementation, for instruction counts with callgrind
//! (`scripts/callgrind-observer.sh` runs two step counts and takes the difference, which
//! removes start-up and the design):
//!
//! `observer_step_count generated|generated-fma|smatrix|dmatrix|dmatrix-alloc|faer STEPS`

use observer_design::Design;
use std::hint::black_box;
use tests::observer_step::{
    inputs, paper_spec, DenseAllocating, DenseDynamic, DenseFaer, Generated, GeneratedFma,
    GenericFixed, Step,
};

fn run(o: &mut impl Step, steps: usize) -> f64 {
    for k in 0..steps {
        let (y, u) = inputs(k);
        o.step(black_box(y), black_box(u));
    }
    o.state()[1][2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage =
        "usage: observer_step_count generated|generated-fma|smatrix|dmatrix|dmatrix-alloc|faer STEPS";
    let (Some(which), Some(steps)) = (args.get(1), args.get(2).and_then(|s| s.parse().ok())) else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let design = Design::new(&paper_spec()).expect("the paper design");
    let out = match which.as_str() {
        "generated" => run(&mut Generated::new([[0.0; 7]; 3]), steps),
        "generated-fma" => run(&mut GeneratedFma::new([[0.0; 7]; 3]), steps),
        "smatrix" => run(&mut GenericFixed::<7, 3>::new(&design), steps),
        "dmatrix" => run(&mut DenseDynamic::new(&design), steps),
        "dmatrix-alloc" => run(&mut DenseAllocating::new(&design), steps),
        "faer" => run(&mut DenseFaer::new(&design), steps),
        other => {
            eprintln!("unknown implementation {other:?}; {usage}");
            std::process::exit(2);
        }
    };
    println!("{out:e}");
}
