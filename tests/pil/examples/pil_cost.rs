//! The embedded cost table of docs/guide/controller.md: builds the firmware
//! for the Cortex-M4F (the target's default ARMv7E-M code and `-C target-cpu=cortex-m4`) and
//! the Cortex-M7 (`-C target-cpu=cortex-m7`), runs eight samples of the paper run under QEMU
//! with every executed instruction logged, and prints per step (`correct` + `predict`) the
//! instructions, the FPU operations of the generated code, the instructions per FPU
//! operation, the estimated cycles and their share of a 10 kHz control cycle, for the
//! generated observer and the `SMatrix` one (see `pil::host::cost` for the method): first
//! the summary, then every function.
//!
//! `cargo run --release -p pil --example pil_cost` (or `scripts/pil-cost.sh`); it needs what
//! the PIL test needs (`scripts/install-test-deps.sh`).

use codegen::coefficients::{coefficients, Float};
use pil::host::cost::{measure, Kind, Step};
use pil::host::record::{closed_loop_samples, input_bytes, paper_design};
use pil::host::{build_firmware, require_all, work_dir, Board};

/// Multiplications and additions of a dense `SMatrix` step per axis: `e` (1), `L e` (7 + 7),
/// `Phi x` (49 + 42), `Gamma u` (7 + 7).
const SMATRIX_OPS_PER_AXIS: usize = 1 + 14 + 91 + 14;

fn main() {
    if let Err(e) = run() {
        eprintln!("pil_cost: {e}");
        std::process::exit(1);
    }
}

/// The totals of one implementation: instructions, estimated cycles, FPU arithmetic and
/// load-store instructions.
struct Totals {
    instructions: f64,
    cycles: f64,
    arithmetic: f64,
    memory: f64,
    counts: String,
}

fn totals(steps: &[Step], m7: bool) -> Totals {
    let instructions: f64 = steps.iter().map(|s| s.dynamic_instructions).sum();
    let kind = |k: Kind| -> f64 { steps.iter().filter_map(|s| s.by_kind.get(&k)).sum() };
    Totals {
        instructions,
        // the M7 estimate: one cycle per instruction (see pil::host::cost)
        cycles: if m7 {
            instructions
        } else {
            steps.iter().map(|s| s.m4_cycles).sum()
        },
        arithmetic: kind(Kind::FpuArithmetic),
        memory: kind(Kind::FpuMemory),
        counts: match steps {
            [one] => format!("{:.0}", one.dynamic_instructions),
            _ => format!(
                "{:.0} + {:.0} = {instructions:.0}",
                steps[0].dynamic_instructions, steps[1].dynamic_instructions
            ),
        },
    }
}

fn run() -> Result<(), String> {
    require_all()?;
    let design = paper_design()?;
    let mut samples = closed_loop_samples(Some(0.01))?;
    samples.truncate(8);
    let dir = work_dir().join("cost");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    std::fs::write(dir.join("pil-input.bin"), input_bytes(&design, &samples)?)
        .map_err(|e| e.to_string())?;
    let generated_ops = |f: Float| -> Result<usize, String> {
        let o = coefficients(&design, f).map_err(|e| e.to_string())?.ops();
        Ok(o.multiplications + o.additions)
    };
    let builds: [(Board, Option<&str>, &str, &[&str]); 3] = [
        (
            Board::M4f,
            None,
            "Cortex-M4F, default ARMv7E-M code",
            &["f32"],
        ),
        (
            Board::M4f,
            Some("cortex-m4"),
            "Cortex-M4F, `target-cpu=cortex-m4`",
            &["f32"],
        ),
        (
            Board::M7,
            Some("cortex-m7"),
            "Cortex-M7, `target-cpu=cortex-m7`",
            &["f64", "f32"],
        ),
    ];
    let mut summary = Vec::new();
    let mut details = Vec::new();
    for (board, cpu, label, floats) in builds {
        let tag = cpu.unwrap_or("armv7em");
        eprintln!("building and tracing {label} ...");
        let elf = build_firmware(cpu, tag)?;
        let (m7, budget) = (board == Board::M7, board.clock() / 1e4);
        for float in floats.iter().copied() {
            let names = |which: &str| {
                [
                    format!("pil::{which}_{float}_correct"),
                    format!("pil::{which}_{float}_predict"),
                    format!("pil::{which}_{float}_step"),
                ]
            };
            let [gc, gp, gs] = names("generated");
            let [sc, sp, ss] = names("smatrix");
            let steps = measure(board, &elf, &dir, &[&gc, &gp, &gs, &sc, &sp, &ss])?;
            for s in &steps[..3] {
                if !s.straight_line || s.static_instructions as f64 != s.dynamic_instructions {
                    return Err(format!(
                        "{} in {label} is not straight-line code ({} instructions in the disassembly, {} executed)",
                        s.name, s.static_instructions, s.dynamic_instructions
                    ));
                }
            }
            let f = if float == "f32" {
                Float::F32
            } else {
                Float::F64
            };
            let ops = generated_ops(f)?;
            let rows = [
                ("generated step", &steps[2..3], ops),
                ("generated, out of line", &steps[0..2], ops),
                ("`SMatrix` step", &steps[5..6], 3 * SMATRIX_OPS_PER_AXIS),
                (
                    "`SMatrix`, out of line",
                    &steps[3..5],
                    3 * SMATRIX_OPS_PER_AXIS,
                ),
            ];
            let t: Vec<Totals> = rows.iter().map(|(_, s, _)| totals(s, m7)).collect();
            for ((implementation, _, ops), t) in rows.iter().zip(&t) {
                details.push(format!(
                    "| {label} | {float} | {implementation} | {} | {ops} | {:.2} | {:.0} / {:.0} | {:.0} | {:.2} % |",
                    t.counts,
                    t.instructions / *ops as f64,
                    t.arithmetic,
                    t.memory,
                    t.cycles,
                    100.0 * t.cycles / budget
                ));
            }
            let (g, s) = (&t[0], &t[2]);
            summary.push(format!(
                "| {label} | {float} | {:.0} | {ops} | {:.2} | {:.0} | {:.2}x | {:.0} / {:.0} | {:.2} % / {:.2} % |",
                g.instructions,
                g.instructions / ops as f64,
                s.instructions,
                s.instructions / g.instructions,
                g.cycles,
                s.cycles,
                100.0 * g.cycles / budget,
                100.0 * s.cycles / budget,
            ));
        }
    }
    println!("One observer step (correct + predict, paper design, m = 5, 3 axes), executed instructions:");
    println!();
    println!("| core, build | float | generated: instructions | FPU operations | instructions per FPU operation | `SMatrix`: instructions | `SMatrix` / generated | cycles (estimate): generated / `SMatrix` | share of a 10 kHz cycle: generated / `SMatrix` |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for line in summary {
        println!("{line}");
    }
    println!();
    println!("Every function (out of line: `correct` and `predict` each in its own function):");
    println!();
    println!("| core, build | float | implementation | instructions | FPU operations | instructions per FPU operation | FPU arithmetic / load-store instructions | cycles (estimate) | share of a 10 kHz cycle |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for line in details {
        println!("{line}");
    }
    println!();
    println!(
        "Budget: 10 kHz at {:.0} MHz (M4F) and {:.0} MHz (M7). Cycles: the Cortex-M4 TRM's issue cycles without load/store pipelining (M4F), one per instruction (M7); QEMU models no timing.",
        Board::M4f.clock() / 1e6,
        Board::M7.clock() / 1e6
    );
    Ok(())
}
