//! Processor-in-the-loop: the paper's observer, derived with `#[derive(Geso)]` in `f64` and
//! `f32` and generated as C, runs on an emulated Cortex-M4F (QEMU `mps2-an386`) and Cortex-M7
//! (`mps2-an500`) over the measurements and forces of the closed-loop paper run, and every
//! state it computes is compared with the host:
//!
//! * the Rust firmware's output equals the same loop compiled for the host byte for byte
//!   (both FPUs and the M4's software `f64` are IEEE 754 with round-to-nearest, the generated
//!   code has a fixed evaluation order, and rustc fuses no multiply-add: any difference is a
//!   bug, not rounding), on both boards and at two `target-cpu` settings;
//! * the generated C (`arm-none-eabi-gcc -std=c99`, which contracts nothing either) equals
//!   the Rust generated code byte for byte on both boards;
//! * the host's generated `f64` observer agrees with the runtime observer of
//!   `observer-design` to 1e-12 of each component's magnitude, and the `f32` observer stays
//!   within the first-order rounding bound that `codegen::rounding` states.
//!
//! It needs `qemu-system-arm`, `gcc-arm-none-eabi`, `libnewlib-arm-none-eabi` and the Rust
//! target `thumbv7em-none-eabihf` (`.ci/run` installs them); without them it fails.

use pil::host::compare::{against_runtime, first_difference, C_RECORD_BYTES};
use pil::host::record::{self, closed_loop_samples, paper_design};
use pil::host::{build_firmware, c_harness, qemu, require_all, work_dir, Board};
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(600);

#[test]
fn the_observer_on_cortex_m_equals_the_host_bit_for_bit() {
    require_all().unwrap_or_else(|e| panic!("{e}"));
    let design = paper_design().unwrap();
    let samples = closed_loop_samples(None).unwrap();
    assert_eq!(samples.len(), 15_000, "the paper run is 1.5 s at 10 kHz");
    let input = record::input_bytes(&design, &samples).unwrap();
    let expected = record::host_output(&input).unwrap();
    let records = record::parse(&expected).unwrap();
    let agreement = against_runtime(&design, &samples, &records).unwrap();
    println!("host vs runtime observer: {agreement:?}");
    assert!(agreement.f64_relative <= 1e-12, "{agreement:?}");
    assert!(agreement.smatrix_f64_relative <= 1e-12, "{agreement:?}");
    assert!(agreement.f32_bound_ratio <= 1.0, "{agreement:?}");
    // not vacuous: the f32 error is a visible fraction of its bound
    assert!(agreement.f32_bound_ratio > 1e-4, "{agreement:?}");

    let dir = work_dir().join("run");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("pil-input.bin"), &input).unwrap();
    let read_output = |name: &str| {
        let path = dir.join(name);
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        std::fs::remove_file(&path).unwrap();
        bytes
    };
    // the Rust firmware: the default ARMv7E-M code and the code tuned for each core
    let builds = [
        (Board::M4f, None, "armv7em"),
        (Board::M4f, Some("cortex-m4"), "cortex-m4"),
        (Board::M7, Some("cortex-m7"), "cortex-m7"),
    ];
    for (board, cpu, tag) in builds {
        let elf = build_firmware(cpu, tag).unwrap_or_else(|e| panic!("{e}"));
        let run = qemu::run(board, &elf, &dir, &[], LIMIT).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            run.stdout
                .contains(&format!("pil: {} samples", samples.len())),
            "{}",
            run.stdout
        );
        let got = read_output("pil-output.bin");
        if let Some(diff) = first_difference(
            &expected,
            pil::harness::RECORD_BYTES,
            &got,
            pil::harness::RECORD_BYTES,
        ) {
            panic!("Rust firmware ({tag}) on {}: {diff}", board.label());
        }
        println!(
            "Rust ({tag}) on {}: {} samples equal to the host bit for bit ({:.1} s)",
            board.label(),
            samples.len(),
            run.seconds
        );
    }
    // the generated C, cross-compiled for each board
    for board in Board::ALL {
        let elf = c_harness::build(&design, board).unwrap_or_else(|e| panic!("{e}"));
        let run = qemu::run(board, &elf, &dir, &[], LIMIT).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            run.stdout
                .contains(&format!("pil-c: {} samples", samples.len())),
            "{}",
            run.stdout
        );
        let got = read_output("pil-output-c.bin");
        if let Some(diff) =
            first_difference(&expected, pil::harness::RECORD_BYTES, &got, C_RECORD_BYTES)
        {
            panic!("generated C on {}: {diff}", board.label());
        }
        println!(
            "C on {}: {} samples equal to the Rust generated code bit for bit ({:.1} s)",
            board.label(),
            samples.len(),
            run.seconds
        );
    }
}
