//! The same observer as C99, at parity with the Rust code: a header with the type, the
//! constants (`<P>_AXES`, `<P>_ORDER`, `<P>_DIM`, `<P>_SAMPLE_TIME`, the gains and input
//! gains) and the functions `init`, `reset`, `reinit_bumpless`, `correct`, `predict` and the
//! accessors `position`, `velocity`, `disturbance`, `estimate` (which return -1 for an axis
//! or derivative index out of range instead of wrapping), inside `extern "C"` guards for C++
//! callers; and a source file with `correct` and `predict` unrolled over the non-zero terms.
//! `double` in natural coordinates, or `float` with the scaled state of
//! [`crate::coefficients`]; no dependency beyond the header, no allocation.

use crate::coefficients::{coefficients, Float};
use crate::rounding::rounding_bound;
use crate::Source;
use crate::{CodegenError, OpCount};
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
pub fn generate_c(design: &(impl Source + ?Sized), name: &str) -> Result<CCode, CodegenError> {
    generate_c_float(design, name, Float::F64)
}

/// Generates the C99 observer in `double` or, with [`Float::F32`], in `float` with the
/// scaled state of [`crate::coefficients`] (see module docs).
pub fn generate_c_float(
    design: &(impl Source + ?Sized),
    name: &str,
    float: Float,
) -> Result<CCode, CodegenError> {
    generate_c_files(design, name, float, &format!("{}.h", snake_case(name)))
}

/// [`generate_c_float`] for a header written as `header_file` (the name the source's
/// `#include` uses, for example `x.h` when the files are `x.h` and `x.c`).
pub fn generate_c_files(
    design: &(impl Source + ?Sized),
    name: &str,
    float: Float,
    header_file: &str,
) -> Result<CCode, CodegenError> {
    let design = &*design.to_sampled()?;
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
            "\n * The state is stored scaled, x[a][i] = T^i x_i; {p}_init, {p}_reset and the accessors use\n * natural units. Rounding (first order in u = 2^-24): |dz_i| <= u (c_i max|y| + ...), see\n * codegen::rounding; c = [{}].\n * {}",
            rounding
                .measurement_gain()
                .iter()
                .map(|v| format!("{v:.2e}"))
                .collect::<Vec<_>>()
                .join(", "),
            crate::rounding::recentring_advice(&rounding, &co).replace('\n', "\n * ")
        ),
    };
    let banner = format!(
        "/* GESO of order m = {} for {axes} {plural}, sample time {} s, {ct}, generated by `codegen`.\n * Operations per step (correct + predict): {} multiplications, {} additions.\n * Update order: {p}_correct(y[k]), compute u[k], {p}_predict(u[k]) with the applied input.{scaled_note} */\n",
        design.order, design.sample_time, ops.multiplications, ops.additions
    );
    let m = design.order;
    let t_lit = num(Float::F64, design.sample_time);
    let stored = if float == Float::F32 {
        ", stored as T^i x_i"
    } else {
        ""
    };
    let header = format!(
        r#"{banner}#ifndef {up}_H
#define {up}_H

#ifdef __cplusplus
extern "C" {{
#endif

#define {up}_AXES {axes}
#define {up}_ORDER {m}
#define {up}_DIM {n}
/* Sample time (s). */
#define {up}_SAMPLE_TIME {t_lit}

/* Extended state per axis: q, q', xi, ..., xi^(m-1){stored}. */
typedef struct {{
    {ct} x[{up}_AXES][{up}_DIM];
}} {p}_t;

/* Current-observer gains L_c per axis, in the stored coordinates. */
extern const {ct} {p}_gains[{up}_AXES][{up}_DIM];
/* Input gains beta per axis. */
extern const {ct} {p}_input_gain[{up}_AXES];

/* Starts at `initial` (natural units, per axis q, q', xi, ..., xi^(m-1)). */
void {p}_init({p}_t *o, const {ct} initial[{up}_AXES][{up}_DIM]);
/* Re-initialization to `x` (natural units), the same as {p}_init. */
void {p}_reset({p}_t *o, const {ct} x[{up}_AXES][{up}_DIM]);
/* Bumpless re-initialization from a measurement: the position estimates jump to `y`, the
 * velocity and disturbance estimates (and so the compensation) are kept, and the next
 * innovation is zero. */
void {p}_reinit_bumpless({p}_t *o, const {ct} y[{up}_AXES]);
/* Measurement update with y[k]. */
void {p}_correct({p}_t *o, const {ct} y[{up}_AXES]);
/* Time update with the applied input u[k]. */
void {p}_predict({p}_t *o, const {ct} u[{up}_AXES]);
/* Estimates of `axis` in natural units. Each returns 0, or -1 and leaves `out` untouched
 * when axis is outside 0..{up}_AXES-1 (or k outside 0..{up}_ORDER-1). */
int {p}_position(const {p}_t *o, int axis, {ct} *out);
int {p}_velocity(const {p}_t *o, int axis, {ct} *out);
/* xi^(k), k = 0 the lumped disturbance itself. */
int {p}_disturbance(const {p}_t *o, int axis, int k, {ct} *out);
/* q, q', xi, ..., xi^(m-1) into out. */
int {p}_estimate(const {p}_t *o, int axis, {ct} out[{up}_DIM]);

#ifdef __cplusplus
}}
#endif

#endif
"#
    );
    let gains_table = co
        .axes
        .iter()
        .map(|ax| {
            let row: Vec<String> = ax.gains.iter().map(|v| num(float, *v)).collect();
            format!("{{{}}}", row.join(", "))
        })
        .collect::<Vec<_>>()
        .join(",\n    ");
    let input_gain = design
        .input_gain
        .iter()
        .map(|v| num(float, *v))
        .collect::<Vec<_>>()
        .join(", ");
    let reinit: String = (0..axes)
        .map(|a| format!("    o->x[{a}][0] = y[{a}];\n"))
        .collect();
    let scale = scale_table(&co.scale_parts);
    let inv_scale = scale_table(&co.inv_scale_parts);
    let source = format!(
        r#"{banner}#include "{header_file}"

static const {ct} scale[{up}_DIM][2] = {{{scale}}};
static const {ct} inv_scale[{up}_DIM][2] = {{{inv_scale}}};

const {ct} {p}_gains[{up}_AXES][{up}_DIM] = {{
    {gains_table}}};
const {ct} {p}_input_gain[{up}_AXES] = {{{input_gain}}};

void {p}_init({p}_t *o, const {ct} initial[{up}_AXES][{up}_DIM]) {{
    int a, i;
    for (a = 0; a < {up}_AXES; ++a) {{
        for (i = 0; i < {up}_DIM; ++i) {{
            o->x[a][i] = initial[a][i] * scale[i][0] * scale[i][1];
        }}
    }}
}}

void {p}_reset({p}_t *o, const {ct} x[{up}_AXES][{up}_DIM]) {{
    {p}_init(o, x);
}}

void {p}_reinit_bumpless({p}_t *o, const {ct} y[{up}_AXES]) {{
{reinit}}}

void {p}_correct({p}_t *o, const {ct} y[{up}_AXES]) {{
{correct}}}

void {p}_predict({p}_t *o, const {ct} u[{up}_AXES]) {{
{predict}}}

static {ct} natural(const {p}_t *o, int axis, int i) {{
    return o->x[axis][i] * inv_scale[i][0] * inv_scale[i][1];
}}

int {p}_position(const {p}_t *o, int axis, {ct} *out) {{
    if (axis < 0 || axis >= {up}_AXES) {{
        return -1;
    }}
    *out = natural(o, axis, 0);
    return 0;
}}

int {p}_velocity(const {p}_t *o, int axis, {ct} *out) {{
    if (axis < 0 || axis >= {up}_AXES) {{
        return -1;
    }}
    *out = natural(o, axis, 1);
    return 0;
}}

int {p}_disturbance(const {p}_t *o, int axis, int k, {ct} *out) {{
    if (axis < 0 || axis >= {up}_AXES || k < 0 || k >= {up}_ORDER) {{
        return -1;
    }}
    *out = natural(o, axis, 2 + k);
    return 0;
}}

int {p}_estimate(const {p}_t *o, int axis, {ct} out[{up}_DIM]) {{
    int i;
    if (axis < 0 || axis >= {up}_AXES) {{
        return -1;
    }}
    for (i = 0; i < {up}_DIM; ++i) {{
        out[i] = natural(o, axis, i);
    }}
    return 0;
}}
"#
    );
    Ok(CCode {
        header,
        source,
        prefix: p,
        ops,
    })
}
