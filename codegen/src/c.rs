//! The same observer as C99: a header with the type and four functions, and a source file
//! with `correct` and `predict` unrolled over the non-zero terms. `double` in natural
//! coordinates, or `float` with the scaled state of [`crate::coefficients`]; no dependency
//! beyond the header, no allocation.

use crate::coefficients::{coefficients, Float};
use crate::rounding::rounding_bound;
use crate::{CodegenError, OpCount};
use observer_design::Design;
use std::fmt::Write as _;

/// C header and source of the observer.
#[derive(Clone, Debug)]
pub struct CCode {
    /// contents of `<name>.h`
    pub header: String,
    /// contents of `<name>.c`
    pub source: String,
    /// the C identifier prefix (snake case of the type name)
    pub prefix: String,
    /// operations per step
    pub ops: OpCount,
}

/// `StageObserver` -> `stage_observer`.
pub fn snake_case(name: &str) -> String {
    let mut out = String::new();
    for (i, ch) in name.chars().enumerate() {
        if ch.is_ascii_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.push(ch.to_ascii_lowercase());
        } else {
            out.push(ch);
        }
    }
    out
}

fn num(float: Float, v: f64) -> String {
    // shortest round-trip representation of the value in the target type; always a valid C
    // literal of that type
    let s = match float {
        Float::F64 => format!("{v:?}"),
        Float::F32 => format!("{:?}", v as f32),
    };
    let s = if s.contains(['.', 'e', 'E']) {
        s
    } else {
        format!("{s}.0")
    };
    match float {
        Float::F64 => s,
        Float::F32 => format!("{s}f"),
    }
}

/// Generates the C99 `f64` (`double`) observer for `design` with type name `name`.
pub fn generate_c(design: &Design, name: &str) -> Result<CCode, CodegenError> {
    generate_c_float(design, name, Float::F64)
}

/// Generates the C99 observer in `double` or, with [`Float::F32`], in `float` with the
/// scaled state of [`crate::coefficients`] (see module docs).
pub fn generate_c_float(design: &Design, name: &str, float: Float) -> Result<CCode, CodegenError> {
    generate_c_files(design, name, float, &format!("{}.h", snake_case(name)))
}

/// [`generate_c_float`] for a header written as `header_file` (the name the source's
/// `#include` uses, for example `x.h` when the files are `x.h` and `x.c`).
pub fn generate_c_files(
    design: &Design,
    name: &str,
    float: Float,
    header_file: &str,
) -> Result<CCode, CodegenError> {
    let d = design.discrete.as_ref().ok_or(CodegenError::NoSampleTime)?;
    let valid = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !valid {
        return Err(CodegenError::BadName(name.to_string()));
    }
    let co = coefficients(design, float)?;
    let rounding = rounding_bound(&co)?;
    let ct = match float {
        Float::F64 => "double",
        Float::F32 => "float",
    };
    let p = snake_case(name);
    let up = p.to_ascii_uppercase();
    let (axes, n) = (design.axes, co.n);
    let ops = co.ops();
    let mut correct = String::new();
    let mut predict = String::new();
    for (a, ax) in co.axes.iter().enumerate() {
        let load: Vec<String> = (0..n).map(|i| format!("x{i} = o->x[{a}][{i}]")).collect();
        let _ = writeln!(correct, "    {{\n        const {ct} {};", load.join(", "));
        let _ = writeln!(correct, "        const {ct} e = y[{a}] - x0;");
        for i in 0..n {
            let _ = writeln!(
                correct,
                "        o->x[{a}][{i}] = x{i} + {} * e;",
                num(float, ax.gains[i])
            );
        }
        correct.push_str("    }\n");
        let _ = writeln!(predict, "    {{\n        const {ct} {};", load.join(", "));
        for i in 0..n {
            let mut terms = vec![format!("x{i}")];
            for j in i + 1..n {
                terms.push(if ax.phi[j - i] == 1.0 {
                    format!("x{j}")
                } else {
                    format!("{} * x{j}", num(float, ax.phi[j - i]))
                });
            }
            if ax.gamma[i] != 0.0 {
                terms.push(format!("{} * u[{a}]", num(float, ax.gamma[i])));
            }
            let row = terms.join(" + ");
            let _ = writeln!(predict, "        o->x[{a}][{i}] = {row};");
        }
        predict.push_str("    }\n");
    }
    let scale_table = |parts: &[[f64; 2]]| -> String {
        parts
            .iter()
            .map(|[x, y]| format!("{{{}, {}}}", num(float, *x), num(float, *y)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let plural = if axes == 1 { "axis" } else { "axes" };
    let scaled_note = match float {
        Float::F64 => String::new(),
        Float::F32 => format!(
            "\n * The state is stored scaled, x[a][i] = T^i x_i; {p}_init and {p}_estimate use natural\n * units. Rounding (first order in u = 2^-24): |dz_i| <= u (c_i max|y| + ...), see codegen::rounding;\n * c = [{}].",
            rounding
                .measurement_gain()
                .iter()
                .map(|v| format!("{v:.2e}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let banner = format!(
        "/* GESO of order m = {} for {axes} {plural}, sample time {} s, {ct}, generated by `codegen`.\n * Operations per step (correct + predict): {} multiplications, {} additions.\n * Update order: {p}_correct(y[k]), compute u[k], {p}_predict(u[k]) with the applied input.{scaled_note} */\n",
        design.order, d.sample_time, ops.multiplications, ops.additions
    );
    let header = format!(
        "{banner}#ifndef {up}_H\n#define {up}_H\n\n#define {up}_AXES {axes}\n#define {up}_ORDER {}\n#define {up}_DIM {n}\n\n/* Extended state per axis: q, q', xi, ..., xi^(m-1){}. */\ntypedef struct {{\n    {ct} x[{up}_AXES][{up}_DIM];\n}} {p}_t;\n\n/* Starts at `initial` (natural units). */\nvoid {p}_init({p}_t *o, const {ct} initial[{up}_AXES][{up}_DIM]);\nvoid {p}_correct({p}_t *o, const {ct} y[{up}_AXES]);\nvoid {p}_predict({p}_t *o, const {ct} u[{up}_AXES]);\n/* The estimate of `axis` (natural units) into `out`; axis wraps around. */\nvoid {p}_estimate(const {p}_t *o, int axis, {ct} out[{up}_DIM]);\n\n#endif\n",
        design.order,
        if float == Float::F32 { ", stored as T^i x_i" } else { "" }
    );
    let source = format!(
        "{banner}#include \"{header_file}\"\n\nstatic const {ct} scale[{up}_DIM][2] = {{{}}};\nstatic const {ct} inv_scale[{up}_DIM][2] = {{{}}};\n\nvoid {p}_init({p}_t *o, const {ct} initial[{up}_AXES][{up}_DIM]) {{\n    int a, i;\n    for (a = 0; a < {up}_AXES; ++a) {{\n        for (i = 0; i < {up}_DIM; ++i) {{\n            o->x[a][i] = initial[a][i] * scale[i][0] * scale[i][1];\n        }}\n    }}\n}}\n\nvoid {p}_correct({p}_t *o, const {ct} y[{up}_AXES]) {{\n{correct}}}\n\nvoid {p}_predict({p}_t *o, const {ct} u[{up}_AXES]) {{\n{predict}}}\n\nvoid {p}_estimate(const {p}_t *o, int axis, {ct} out[{up}_DIM]) {{\n    int i;\n    const int a = ((axis % {up}_AXES) + {up}_AXES) % {up}_AXES;\n    for (i = 0; i < {up}_DIM; ++i) {{\n        out[i] = o->x[a][i] * inv_scale[i][0] * inv_scale[i][1];\n    }}\n}}\n",
        scale_table(&co.scale_parts),
        scale_table(&co.inv_scale_parts)
    );
    Ok(CCode {
        header,
        source,
        prefix: p,
        ops,
    })
}
