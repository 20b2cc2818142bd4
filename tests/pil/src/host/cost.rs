//! The embedded cost of a step: the instructions of `correct` + `predict` in the built
//! firmware, counted two ways.
//!
//! * **Static**, from the disassembly (`arm-none-eabi-objdump -d`): the instructions of each
//!   step function of `src/lib.rs` (literal-pool data and its alignment `nop` excluded).
//! * **Dynamic**, from QEMU: the firmware runs a few samples with one instruction per
//!   translation block and every executed block logged (`-singlestep -d exec,nochain`);
//!   the instructions executed inside each function, divided by its calls. For the generated
//!   code, which is straight-line, both counts must agree ([`Step::straight_line`]); the
//!   `SMatrix` code loops over the axes, so only its dynamic count is its cost.
//!
//! The cycle estimate of the Cortex-M4 charges each executed instruction its issue cycles
//! from the Cortex-M4 Technical Reference Manual (ARM DDI 0439, tables 3-1 and 7-1: `VADD`,
//! `VSUB`, `VMUL`, `VMOV` 1; `VMLA`, `VMLS`, `VFMA` 3; `VLDR`, `VSTR` 2; `VPUSH`, `VPOP`,
//! `VLDM`, `VSTM`, `PUSH`, `POP` 1 + the 32-bit registers moved; `LDR`, `STR` 2; other
//! integer instructions 1; a taken branch or return 3), without the pipelining of neighbouring loads and stores, so
//! it errs high. The Cortex-M7 can issue two instructions per cycle and its timing is not
//! published at that level: its estimate is one cycle per instruction. QEMU models no
//! timing; these are estimates, the instruction counts are exact.

use super::{qemu, Board};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// One instruction of the disassembly.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Instruction {
    /// its address
    pub address: u64,
    /// the mnemonic with its suffixes (`vmla.f32`)
    pub mnemonic: String,
    /// the operands as objdump prints them
    pub operands: String,
}

/// A function of the disassembly.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Function {
    /// demangled name without the hash (`pil::generated_f32_predict`)
    pub name: String,
    /// address of the first byte
    pub start: u64,
    /// address after the last byte (the next symbol)
    pub end: u64,
    /// its instructions, literal-pool data excluded
    pub instructions: Vec<Instruction>,
}

/// The functions of `elf` (`arm-none-eabi-objdump -d -C --no-show-raw-insn`).
pub fn disassemble(elf: &Path) -> Result<Vec<Function>, String> {
    let out = Command::new("arm-none-eabi-objdump")
        .args(["-d", "-C", "--no-show-raw-insn"])
        .arg(elf)
        .output()
        .map_err(|e| format!("arm-none-eabi-objdump: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "arm-none-eabi-objdump {}: {}",
            elf.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    Ok(parse_disassembly(&String::from_utf8_lossy(&out.stdout)))
}

/// The functions of objdump's output `text` (see [`disassemble`]).
pub fn parse_disassembly(text: &str) -> Vec<Function> {
    let mut functions: Vec<Function> = Vec::new();
    for line in text.lines() {
        // `00002a60 <pil::generated_f32_predict>:`
        if let Some((addr, rest)) = line.split_once(" <") {
            if let (Ok(start), Some(name)) = (
                u64::from_str_radix(addr.trim(), 16),
                rest.strip_suffix(">:"),
            ) {
                if let Some(prev) = functions.last_mut() {
                    prev.end = prev.end.max(start);
                }
                functions.push(Function {
                    name: name.to_string(),
                    start,
                    end: start,
                    instructions: Vec::new(),
                });
                continue;
            }
        }
        // `    2a64:	vldr	s0, [r0]`
        let mut fields = line.splitn(3, '\t');
        let (Some(addr), Some(mnemonic)) = (fields.next(), fields.next()) else {
            continue;
        };
        let Some(addr) = addr.trim().strip_suffix(':') else {
            continue;
        };
        let (Ok(address), Some(f)) = (u64::from_str_radix(addr, 16), functions.last_mut()) else {
            continue;
        };
        f.end = f.end.max(address + 2);
        let mnemonic = mnemonic.trim().to_string();
        if mnemonic.starts_with('.') {
            continue; // literal pool (`.word`, `.short`)
        }
        f.instructions.push(Instruction {
            address,
            mnemonic,
            operands: fields.next().unwrap_or("").trim().to_string(),
        });
    }
    // a `nop` after the last instruction aligns the literal pool: padding, never executed
    for f in &mut functions {
        while f.instructions.last().is_some_and(|i| i.mnemonic == "nop") {
            f.instructions.pop();
        }
    }
    functions
}

/// What an instruction is, for the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    /// FPU arithmetic (`vadd`, `vsub`, `vmul`, `vmla`, `vfma`, ...)
    FpuArithmetic,
    /// FPU loads and stores (`vldr`, `vstr`, `vpush`, `vpop`, `vldm`, `vstm`)
    FpuMemory,
    /// FPU moves and conversions (`vmov`, `vcvt`)
    FpuMove,
    /// branches and returns
    Branch,
    /// everything else (integer)
    Integer,
}

/// The kind of `mnemonic`.
pub fn kind(i: &Instruction) -> Kind {
    let m = i.mnemonic.as_str();
    let base = m.split('.').next().unwrap_or(m);
    let arithmetic = [
        "vadd", "vsub", "vmul", "vnmul", "vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma",
        "vfnms", "vdiv", "vsqrt", "vneg", "vabs",
    ];
    if arithmetic.contains(&base) {
        Kind::FpuArithmetic
    } else if base.starts_with("vldr")
        || base.starts_with("vstr")
        || base.starts_with("vldm")
        || base.starts_with("vstm")
        || base == "vpush"
        || base == "vpop"
    {
        Kind::FpuMemory
    } else if base.starts_with('v') {
        Kind::FpuMove
    } else if is_branch(base, &i.operands) {
        Kind::Branch
    } else {
        Kind::Integer
    }
}

/// Thumb-2 branches: `b`, `bl`, `blx`, `bx`, `b<cond>`, `cbz`, `cbnz`, `tbb`, `tbh`, and a
/// `pop` or `ldr` into `pc`.
fn is_branch(base: &str, operands: &str) -> bool {
    const CONDITIONS: [&str; 15] = [
        "eq", "ne", "cs", "cc", "hs", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt",
    ];
    let conditional = base.len() == 3
        && base.starts_with('b')
        && (CONDITIONS.contains(&&base[1..]) || &base[1..] == "le" || &base[1..] == "al");
    matches!(
        base,
        "b" | "bl" | "blx" | "bx" | "cbz" | "cbnz" | "tbb" | "tbh"
    ) || conditional
        || ((base == "pop" || base.starts_with("ldr")) && operands.contains("pc"))
}

/// The 32-bit registers of a register list: `{r4, r5, r7, lr}` is 4, `{d8-d15}` 16 (a double
/// register is two words, and the load/store multiples take a cycle per word).
fn registers(operands: &str) -> u32 {
    let Some(list) = operands.split('{').nth(1).and_then(|s| s.split('}').next()) else {
        return 1;
    };
    list.split(',')
        .map(|r| match r.trim().split_once('-') {
            Some((a, b)) => {
                let n = |s: &str| {
                    s.trim_start_matches(|c: char| c.is_alphabetic())
                        .parse::<u32>()
                };
                match (n(a), n(b)) {
                    (Ok(a), Ok(b)) if b >= a => b - a + 1,
                    _ => 1,
                }
            }
            None => 1,
        })
        .sum::<u32>()
        * if list.trim_start().starts_with('d') {
            2
        } else {
            1
        }
}

/// Issue cycles of one execution of `i` on the Cortex-M4 (see the module docs).
pub fn m4_cycles(i: &Instruction) -> u32 {
    let base = i.mnemonic.split('.').next().unwrap_or(&i.mnemonic);
    match kind(i) {
        Kind::FpuArithmetic => match base {
            "vmla" | "vmls" | "vnmla" | "vnmls" | "vfma" | "vfms" | "vfnma" | "vfnms" => 3,
            "vdiv" | "vsqrt" => 14,
            _ => 1,
        },
        Kind::FpuMemory => match base {
            "vldr" | "vstr" => 2,
            _ => 1 + registers(&i.operands),
        },
        Kind::FpuMove => 1,
        Kind::Branch if base == "pop" => 1 + registers(&i.operands) + 2,
        Kind::Branch => 3,
        Kind::Integer => match base {
            "push" | "pop" | "ldm" | "ldmia" | "stm" | "stmia" | "stmdb" => {
                1 + registers(&i.operands)
            }
            b if b.starts_with("ldr") || b.starts_with("str") => 2,
            _ => 1,
        },
    }
}

/// The cost of one step function.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// the function
    pub name: String,
    /// the functions it runs: itself and every function it calls or tail-calls, transitively
    pub functions: Vec<String>,
    /// instructions of those functions in the disassembly
    pub static_instructions: usize,
    /// instructions executed per call (QEMU), in the function and its callees
    pub dynamic_instructions: f64,
    /// executed instructions per call by kind
    pub by_kind: BTreeMap<Kind, f64>,
    /// estimated Cortex-M4 cycles per call
    pub m4_cycles: f64,
    /// every function it runs is straight-line: its only branches are calls of, or a final
    /// return or tail call to, the functions it runs
    pub straight_line: bool,
}

/// The target address of a branch (`bl 3138 <pil::PaperF32::predict>`).
fn branch_target(i: &Instruction) -> Option<u64> {
    let addr = i.operands.split_whitespace().next()?;
    u64::from_str_radix(addr, 16).ok()
}

/// The functions `root` runs (see [`Step::functions`]) and whether all are straight-line.
fn closure(functions: &[Function], root: usize) -> (Vec<usize>, bool) {
    let (mut set, mut next, mut straight) = (vec![root], 0, true);
    while next < set.len() {
        let f = &functions[set[next]];
        next += 1;
        let last = f.instructions.last().map_or(0, |i| i.address);
        for i in f.instructions.iter().filter(|i| kind(i) == Kind::Branch) {
            let callee = branch_target(i)
                .and_then(|t| functions.iter().position(|g| g.start == t && t != f.start));
            match callee {
                Some(c) => {
                    let base = i.mnemonic.split('.').next().unwrap_or("");
                    // a call, or a tail call as the last instruction
                    straight &= base == "bl" || i.address == last;
                    if !set.contains(&c) {
                        set.push(c);
                    }
                }
                // a return (`bx lr`, `pop {.., pc}`) ends the function; anything else loops
                None => straight &= i.address == last && branch_target(i).is_none(),
            }
        }
    }
    (set, straight)
}

/// Runs `elf` on `board` in `dir` (which holds a short `pil-input.bin`) with every executed
/// instruction logged, and returns the cost of each function named in `names`: the
/// instructions executed from its entry until control leaves it and its callees.
pub fn measure(board: Board, elf: &Path, dir: &Path, names: &[&str]) -> Result<Vec<Step>, String> {
    let functions = disassemble(elf)?;
    let mut roots = Vec::new();
    for name in names {
        let idx = functions
            .iter()
            .position(|f| f.name == *name)
            .ok_or_else(|| format!("{name} is not in the disassembly of {}", elf.display()))?;
        let (set, straight) = closure(&functions, idx);
        roots.push((idx, set, straight));
    }
    let log = dir.join("qemu-exec.log");
    let log_arg = log.to_string_lossy().to_string();
    qemu::run(
        board,
        elf,
        dir,
        &["-singlestep", "-d", "exec,nochain", "-D", &log_arg],
        Duration::from_secs(300),
    )?;
    let text = std::fs::read_to_string(&log).map_err(|e| format!("{}: {e}", log.display()))?;
    let _ = std::fs::remove_file(&log);
    let inside = |pc: u64, set: &[usize]| {
        set.iter()
            .any(|&f| functions[f].start <= pc && pc < functions[f].end)
    };
    let mut counts: Vec<BTreeMap<u64, u64>> = vec![BTreeMap::new(); roots.len()];
    let mut calls = vec![0u64; roots.len()];
    let mut active: Option<usize> = None;
    // `Trace 0: 0x7fe3... [00800408/00001660/00000110/ff000201] name`: the pc is the second field
    for line in text.lines() {
        let Some(pc) = line
            .split('[')
            .nth(1)
            .and_then(|f| f.split('/').nth(1))
            .and_then(|p| u64::from_str_radix(p, 16).ok())
        else {
            continue;
        };
        if let Some(k) = active {
            if inside(pc, &roots[k].1) && pc != functions[roots[k].0].start {
                *counts[k].entry(pc).or_default() += 1;
                continue;
            }
            active = None;
        }
        if let Some(k) = roots.iter().position(|r| functions[r.0].start == pc) {
            active = Some(k);
            calls[k] += 1;
            *counts[k].entry(pc).or_default() += 1;
        }
    }
    let mut steps = Vec::new();
    for (k, (idx, set, straight)) in roots.iter().enumerate() {
        if calls[k] == 0 {
            return Err(format!("{} never ran in {}", names[k], elf.display()));
        }
        let mut by_kind: BTreeMap<Kind, f64> = BTreeMap::new();
        let (mut total, mut cycles) = (0.0, 0.0);
        for i in set.iter().flat_map(|&f| &functions[f].instructions) {
            let n = counts[k].get(&i.address).copied().unwrap_or(0) as f64 / calls[k] as f64;
            *by_kind.entry(kind(i)).or_default() += n;
            total += n;
            cycles += n * m4_cycles(i) as f64;
        }
        steps.push(Step {
            name: functions[*idx].name.clone(),
            functions: set.iter().map(|&f| functions[f].name.clone()).collect(),
            static_instructions: set.iter().map(|&f| functions[f].instructions.len()).sum(),
            dynamic_instructions: total,
            by_kind,
            m4_cycles: cycles,
            straight_line: *straight,
        });
    }
    Ok(steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "\
00001f34 <pil::generated_f32_predict>:
    1f34:\tpush\t{r7, lr}
    1f36:\tmov\tr7, sp
    1f38:\tvpush\t{d8-d9}
    1f3c:\tvldr\ts0, [pc, #8]\t@ 1f48 <pil::generated_f32_predict+0x14>
    1f40:\tvmla.f32\ts1, s0, s2
    1f44:\tb.w\t3138 <pil::PaperF32::predict>
    1f48:\tnop
    1f4a:\t.word\t0x3e2aaaab

00003138 <pil::PaperF32::predict>:
    3138:\tvadd.f32\ts1, s1, s2
    313c:\tbne.n\t3138 <pil::PaperF32::predict>
    313e:\tpop\t{r7, pc}
";

    #[test]
    fn the_disassembly_is_read_by_function_and_kind() {
        let f = parse_disassembly(TEXT);
        assert_eq!(f.len(), 2);
        assert_eq!(
            (f[0].name.as_str(), f[0].start, f[0].end),
            ("pil::generated_f32_predict", 0x1f34, 0x3138)
        );
        // literal-pool data and its alignment nop are not instructions
        let m: Vec<&str> = f[0]
            .instructions
            .iter()
            .map(|i| i.mnemonic.as_str())
            .collect();
        assert_eq!(m, ["push", "mov", "vpush", "vldr", "vmla.f32", "b.w"]);
        let kinds: Vec<Kind> = f[0].instructions.iter().map(kind).collect();
        use Kind::*;
        assert_eq!(
            kinds,
            [
                Integer,
                Integer,
                FpuMemory,
                FpuMemory,
                FpuArithmetic,
                Branch
            ]
        );
        let cycles: Vec<u32> = f[0].instructions.iter().map(m4_cycles).collect();
        assert_eq!(cycles, [3, 1, 5, 2, 3, 3]);
        assert_eq!(kind(&f[1].instructions[1]), Branch);
        assert_eq!(m4_cycles(&f[1].instructions[2]), 1 + 2 + 2);
        // the tail call is allowed, the loop in the callee is not
        let (set, straight) = closure(&f, 0);
        assert_eq!(set, [0, 1]);
        assert!(!straight);
    }
}
