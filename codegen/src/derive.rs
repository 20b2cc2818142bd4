//! The expansion of `#[derive(Geso)]` (the `gpio-macros` crate is a thin shell over
//! [`expand`]): parse the `#[geso(...)]` attributes, validate every key and the state field,
//! design the observer with `observer-core` at compile time (the gains of `observer-design`,
//! bit for bit, without its linear-algebra stack), and emit the `impl`.
//!
//! ```text
//! #[derive(Geso)]
//! #[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
//!        input_gain = [0.125, 0.125, 10.0])]
//! struct StageObserver {
//!     x: [[f64; 7]; 3],          // m + 2 states per axis; f32 selects the scaled f32 code
//! }
//! ```
//!
//! Keys: `design = "design.json"` (a file of `geso design -o`, relative to the crate's
//! `Cargo.toml`, JSON or TOML by extension; it replaces every other design key), or:
//! `order` (m >= 1), `axes` (default 1), exactly one of `bandwidth` (rad/s, all poles
//! at `-w_o`) or `poles` (strings like `"-300"`, `"-250+100i"`: one list for every axis, or a
//! list of lists, one per axis), `sample_time` (s, required), `input_gain` (one number for
//! every axis or one per axis), `kappa` (default 1), `fma` (default `false`: `true` fuses
//! every multiply-add with `mul_add`, see [`crate::rust::Arithmetic::Fused`]). The struct has
//! exactly one field, of type `[[f64; m + 2]; axes]` or `[[f32; m + 2]; axes]`.
//!
//! Every problem becomes a compile error at the offending token, naming the rule; all are
//! reported together. With errors, an `impl` with the same method signatures (from the field
//! type) is still emitted, so calls elsewhere in the crate do not add follow-on errors.

use crate::coefficients::{coefficients, Float};
use crate::rounding::rounding_bound;
use crate::rust::{doc_lines, expand_impl, Arithmetic, StateField};
use num_complex::Complex64;
use observer_core::design_file::FileFormat;
use observer_core::poles::{format_pole, parse_pole, PoleSet};
use observer_core::sampled::{SampledDesign, SampledError};
use observer_core::spec::{DesignSpec, SpecError};
use proc_macro2::TokenStream;
use quote::{quote, ToTokens};
use syn::punctuated::Punctuated;
use syn::{Expr, Lit, MetaNameValue, Token, UnOp};

const KEYS: &str = "order, axes, bandwidth, poles, sample_time, input_gain, kappa, fma, design";

/// Errors collected over the whole input.
#[derive(Default)]
struct Errors(Option<syn::Error>);

impl Errors {
    fn push(&mut self, e: syn::Error) {
        match &mut self.0 {
            Some(all) => all.combine(e),
            None => self.0 = Some(e),
        }
    }
    fn at(&mut self, tokens: impl ToTokens, msg: impl std::fmt::Display) {
        self.push(syn::Error::new_spanned(tokens, msg));
    }
}

/// A value with its tokens (for error spans).
struct Located<T> {
    value: T,
    tokens: TokenStream,
}

#[derive(Default)]
struct Attrs {
    order: Option<Located<usize>>,
    axes: Option<Located<usize>>,
    bandwidth: Option<Located<f64>>,
    poles: Option<Located<Vec<PoleSet>>>,
    sample_time: Option<Located<f64>>,
    input_gain: Option<Located<Vec<f64>>>,
    kappa: Option<Located<f64>>,
    fma: Option<Located<bool>>,
    design: Option<Located<String>>,
    /// `poles` was written (even if it had errors)
    poles_seen: bool,
    /// keys that an unknown key looks like, and keys given with a bad value (their absence
    /// is not reported again)
    misspelled: Vec<&'static str>,
    /// the first `#[geso]` attribute, for errors about missing keys
    first: Option<TokenStream>,
}

/// Type tokens as a user writes them (`Vec<f64>`, not `Vec < f64 >`).
fn type_text(ty: &syn::Type) -> String {
    ty.to_token_stream()
        .to_string()
        .replace(" < ", "<")
        .replace(" >", ">")
        .replace("< ", "<")
}

/// A number: a literal, or a constant expression of literals with `+ - * /`, unary minus
/// and parentheses (`1.0 / 8.0`, `2.0 * 150.0`). A path such as `TS` cannot be read by a
/// derive (it runs before constants are evaluated) and is refused with that reason.
fn number(e: &Expr) -> syn::Result<f64> {
    let bad = || {
        syn::Error::new_spanned(
            e,
            "expected a number: a literal like 300.0 or 1e-4, or an expression of literals like 1.0 / 8.0",
        )
    };
    let value = match e {
        Expr::Lit(l) => match &l.lit {
            Lit::Float(f) => f.base10_parse::<f64>()?,
            Lit::Int(i) => i.base10_parse::<f64>()?,
            _ => return Err(bad()),
        },
        Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => -number(&u.expr)?,
        Expr::Group(g) => number(&g.expr)?,
        Expr::Paren(p) => number(&p.expr)?,
        Expr::Binary(b) => {
            let (l, r) = (number(&b.left)?, number(&b.right)?);
            match b.op {
                syn::BinOp::Add(_) => l + r,
                syn::BinOp::Sub(_) => l - r,
                syn::BinOp::Mul(_) => l * r,
                syn::BinOp::Div(_) => l / r,
                _ => return Err(bad()),
            }
        }
        Expr::Path(p) => {
            return Err(syn::Error::new_spanned(
                e,
                format!(
                    "`{}` is a name: #[geso] needs the value itself (a derive runs before constants are evaluated); write the number, or an expression of literals like 1.0 / 8.0",
                    p.to_token_stream().to_string().replace(' ', "")
                ),
            ))
        }
        _ => return Err(bad()),
    };
    if value.is_finite() {
        Ok(value)
    } else {
        Err(syn::Error::new_spanned(
            e,
            format!("this expression is {value}, not a finite number"),
        ))
    }
}

fn integer(e: &Expr) -> syn::Result<usize> {
    match e {
        Expr::Lit(l) => match &l.lit {
            Lit::Int(i) => i.base10_parse::<usize>(),
            _ => Err(syn::Error::new_spanned(
                e,
                "expected a non-negative integer literal",
            )),
        },
        Expr::Group(g) => integer(&g.expr),
        _ => Err(syn::Error::new_spanned(
            e,
            "expected a non-negative integer literal",
        )),
    }
}

fn boolean(e: &Expr) -> syn::Result<bool> {
    match e {
        Expr::Lit(syn::ExprLit {
            lit: Lit::Bool(b), ..
        }) => Ok(b.value),
        Expr::Group(g) => boolean(&g.expr),
        _ => Err(syn::Error::new_spanned(e, "`fma` takes `true` or `false`")),
    }
}

fn string(e: &Expr) -> syn::Result<String> {
    match e {
        Expr::Lit(syn::ExprLit {
            lit: Lit::Str(s), ..
        }) => Ok(s.value()),
        Expr::Group(g) => string(&g.expr),
        _ => Err(syn::Error::new_spanned(
            e,
            "expected the design file's path as a string, like \"design.json\"",
        )),
    }
}

fn numbers(e: &Expr) -> syn::Result<Vec<f64>> {
    match e {
        Expr::Array(a) => a.elems.iter().map(number).collect(),
        _ => number(e).map(|v| vec![v]),
    }
}

/// One pole list: `["-300", "-250+100i", ...]`; every string checked where it stands.
fn pole_list(e: &Expr, errors: &mut Errors) -> Option<PoleSet> {
    let Expr::Array(a) = e else {
        errors.at(
            e,
            "expected a list of pole strings, like [\"-300\", \"-250+100i\"]",
        );
        return None;
    };
    let mut poles: Vec<Complex64> = Vec::new();
    let mut ok = true;
    for el in &a.elems {
        let text = match el {
            Expr::Lit(syn::ExprLit {
                lit: Lit::Str(s), ..
            }) => s.value(),
            _ => {
                errors.at(
                    el,
                    "expected a pole as a string, like \"-300\" or \"-250+100i\"",
                );
                ok = false;
                continue;
            }
        };
        match parse_pole(&text) {
            Ok(p) if !(p.re < 0.0) => {
                errors.at(
                    el,
                    format!(
                        "pole {} is not stable: every observer pole needs a real part < 0",
                        format_pole(p)
                    ),
                );
                ok = false;
            }
            Ok(p) => poles.push(p),
            Err(err) => {
                errors.at(el, err);
                ok = false;
            }
        }
    }
    if !ok {
        return None;
    }
    match PoleSet::new(poles) {
        Ok(p) => Some(p),
        Err(err) => {
            errors.at(e, err);
            None
        }
    }
}

fn poles(e: &Expr, errors: &mut Errors) -> Option<Vec<PoleSet>> {
    if let Expr::Array(a) = e {
        if a.elems.iter().all(|el| matches!(el, Expr::Array(_))) && !a.elems.is_empty() {
            let lists: Vec<Option<PoleSet>> =
                a.elems.iter().map(|el| pole_list(el, errors)).collect();
            return lists.into_iter().collect();
        }
    }
    pole_list(e, errors).map(|p| vec![p])
}

fn set<T>(
    slot: &mut Option<Located<T>>,
    nv: &MetaNameValue,
    value: syn::Result<T>,
    errors: &mut Errors,
) {
    let key = nv.path.to_token_stream().to_string();
    if slot.is_some() {
        errors.at(&nv.path, format!("`{key}` is given twice"));
        return;
    }
    match value {
        Ok(v) => {
            *slot = Some(Located {
                value: v,
                tokens: nv.value.to_token_stream(),
            })
        }
        Err(e) => errors.push(e),
    }
}

fn parse_attrs(input: &syn::DeriveInput, errors: &mut Errors) -> Attrs {
    let mut attrs = Attrs::default();
    for attr in input.attrs.iter().filter(|a| a.path().is_ident("geso")) {
        if attrs.first.is_none() {
            attrs.first = Some(attr.to_token_stream());
        }
        let list =
            match attr.parse_args_with(Punctuated::<MetaNameValue, Token![,]>::parse_terminated) {
                Ok(l) => l,
                Err(e) => {
                    errors.push(e);
                    continue;
                }
            };
        for nv in &list {
            let key = nv
                .path
                .get_ident()
                .map(|i| i.to_string())
                .unwrap_or_default();
            // a key given with a bad value is reported there, not again as missing
            if let Some(k) = KEYS.split(", ").find(|k| *k == key) {
                attrs.misspelled.push(k);
            }
            match key.as_str() {
                "order" => set(&mut attrs.order, nv, integer(&nv.value), errors),
                "axes" => set(&mut attrs.axes, nv, integer(&nv.value), errors),
                "bandwidth" => set(&mut attrs.bandwidth, nv, number(&nv.value), errors),
                "sample_time" => set(&mut attrs.sample_time, nv, number(&nv.value), errors),
                "kappa" => set(&mut attrs.kappa, nv, number(&nv.value), errors),
                "input_gain" => set(&mut attrs.input_gain, nv, numbers(&nv.value), errors),
                "fma" => set(&mut attrs.fma, nv, boolean(&nv.value), errors),
                "design" => set(&mut attrs.design, nv, string(&nv.value), errors),
                "poles" => {
                    attrs.poles_seen = true;
                    if let Some(p) = poles(&nv.value, errors) {
                        set(&mut attrs.poles, nv, Ok(p), errors);
                    }
                }
                _ => {
                    let near = KEYS
                        .split(", ")
                        .find(|k| strsim::levenshtein(k, &key) <= 2 && !key.is_empty());
                    let hint = match near {
                        Some(k) => {
                            attrs.misspelled.push(k);
                            format!("did you mean `{k}`? ")
                        }
                        None => String::new(),
                    };
                    errors.at(
                        &nv.path,
                        format!(
                            "unknown key `{}` in #[geso(...)]: {hint}expected one of {KEYS}",
                            nv.path.to_token_stream()
                        ),
                    )
                }
            }
        }
    }
    attrs
}

/// The state field: its access path and the type's float, `m + 2` and axes.
struct Field {
    access: StateField,
    ty: syn::Type,
    float: Float,
    n: usize,
    axes: usize,
}

fn array_of(ty: &syn::Type) -> Option<(&syn::Type, usize)> {
    let syn::Type::Array(a) = ty else {
        return None;
    };
    let Expr::Lit(l) = &a.len else {
        return None;
    };
    let Lit::Int(i) = &l.lit else {
        return None;
    };
    Some((&a.elem, i.base10_parse::<usize>().ok()?))
}

fn parse_field(input: &syn::DeriveInput, errors: &mut Errors) -> Option<Field> {
    let one_field = "`Geso` derives for a struct with exactly one field, the state `[[f64; m + 2]; axes]` (or f32)";
    let syn::Data::Struct(data) = &input.data else {
        errors.at(&input.ident, one_field);
        return None;
    };
    if !input.generics.params.is_empty() {
        errors.at(
            &input.generics,
            "`Geso` cannot be derived for a generic struct",
        );
    }
    let fields: Vec<&syn::Field> = data.fields.iter().collect();
    if fields.len() != 1 {
        errors.at(
            &input.ident,
            format!("{one_field}; this one has {}", fields.len()),
        );
        return None;
    }
    let field = fields[0];
    let access = match &field.ident {
        Some(i) => StateField::Named(i.clone()),
        None => StateField::Tuple,
    };
    let shape = array_of(&field.ty).and_then(|(inner, axes)| {
        let (elem, n) = array_of(inner)?;
        let float = match elem.to_token_stream().to_string().as_str() {
            "f64" => Float::F64,
            "f32" => Float::F32,
            _ => return None,
        };
        Some((float, n, axes))
    });
    match shape {
        Some((float, n, axes)) => Some(Field {
            access,
            ty: field.ty.clone(),
            float,
            n,
            axes,
        }),
        None => {
            errors.at(
                &field.ty,
                format!(
                    "the state field must have type `[[f64; N]; AXES]` or `[[f32; N]; AXES]` with integer literals, N = m + 2; found `{}`",
                    type_text(&field.ty)
                ),
            );
            None
        }
    }
}

/// Validates the keys; `Some(spec)` when everything needed for a design is there and sane.
/// The absolute path of a design file named relative to the crate's `Cargo.toml`.
fn design_path(name: &str) -> std::path::PathBuf {
    let path = std::path::Path::new(name);
    match std::env::var_os("CARGO_MANIFEST_DIR") {
        Some(dir) if path.is_relative() => std::path::Path::new(&dir).join(path),
        _ => path.to_path_buf(),
    }
}

/// The design of `design = "FILE"`: read, version-checked, designed again from its spec and
/// its numbers checked by `observer_core::design_file`; the other design keys must be
/// absent.
fn design_file_spec(
    d: &Located<String>,
    attrs: &Attrs,
    field: Option<&Field>,
    errors: &mut Errors,
) -> Option<Spec> {
    let given: Vec<&str> = [
        ("order", attrs.order.is_some()),
        ("axes", attrs.axes.is_some()),
        ("bandwidth", attrs.bandwidth.is_some()),
        ("poles", attrs.poles_seen),
        ("sample_time", attrs.sample_time.is_some()),
        ("input_gain", attrs.input_gain.is_some()),
        ("kappa", attrs.kappa.is_some()),
    ]
    .into_iter()
    .filter_map(|(k, g)| g.then_some(k))
    .collect();
    if !given.is_empty() {
        errors.at(
            &d.tokens,
            format!(
                "`design` gives the whole observer spec: remove `{}`",
                given.join("`, `")
            ),
        );
        return None;
    }
    let path = design_path(&d.value);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            errors.at(
                &d.tokens,
                format!(
                    "design = {:?}: cannot read it (relative to the crate's Cargo.toml): {e}",
                    d.value
                ),
            );
            return None;
        }
    };
    let file = match observer_core::design_file::read(&text, FileFormat::of_path(&path)) {
        Ok(f) => f,
        Err(e) => {
            errors.at(&d.tokens, format!("design = {:?}: {e}", d.value));
            return None;
        }
    };
    let spec = &file.spec;
    if spec.sample_time.is_none() {
        errors.at(
            &d.tokens,
            format!(
                "design = {:?}: the design has no sample time; the generated observer is discrete-time (geso design --sample-time T)",
                d.value
            ),
        );
        return None;
    }
    if let Some(f) = field {
        if f.n != spec.order + 2 || f.axes != spec.axes {
            errors.at(
                &f.ty,
                format!(
                    "the state field must have type `[[{ft}; {n}]; {axes}]` for the design in {:?} (order m = {m}, {axes} axes); found `{}`",
                    d.value,
                    type_text(&f.ty),
                    ft = f.float.rust_name(),
                    n = spec.order + 2,
                    m = spec.order,
                    axes = spec.axes
                ),
            );
            return None;
        }
    }
    if errors.0.is_some() || field.is_none() {
        return None;
    }
    match file.sampled() {
        Ok(design) => Some(Spec::File(design)),
        Err(e) => {
            errors.at(&d.tokens, format!("design = {:?}: {e}", d.value));
            None
        }
    }
}

/// A validated request: keys, or the design of a design file (its numbers checked).
enum Spec {
    Keys(DesignSpec),
    File(SampledDesign),
}

fn validate(
    input: &syn::DeriveInput,
    attrs: &Attrs,
    field: Option<&Field>,
    errors: &mut Errors,
) -> Option<Spec> {
    if let Some(d) = &attrs.design {
        return design_file_spec(d, attrs, field, errors);
    }
    if attrs.misspelled.contains(&"design") {
        return None; // `design` with a bad value: reported there, nothing is missing
    }
    let missing_at: TokenStream = attrs
        .first
        .clone()
        .unwrap_or_else(|| input.ident.to_token_stream());
    if attrs.first.is_none() {
        errors.at(
            &missing_at,
            "missing #[geso(order = .., sample_time = .., input_gain = .., bandwidth = ..)]: the derive needs the observer design",
        );
        return None;
    }
    let missed = |k: &str| attrs.misspelled.contains(&k);
    let order = match &attrs.order {
        None if missed("order") => None,
        None => {
            errors.at(&missing_at, "missing `order = m` (m >= 1)");
            None
        }
        Some(o) if o.value == 0 => {
            errors.at(&o.tokens, "order m = 0: the disturbance model needs m >= 1");
            None
        }
        Some(o) => Some(o.value),
    };
    let axes = match &attrs.axes {
        None => Some(1),
        Some(a) if a.value == 0 => {
            errors.at(&a.tokens, "axes = 0: an observer needs at least one axis");
            None
        }
        Some(a) => Some(a.value),
    };
    let positive = |v: &Located<f64>, what: &str, errors: &mut Errors| -> bool {
        if v.value.is_finite() && v.value > 0.0 {
            true
        } else {
            errors.at(
                &v.tokens,
                format!("{what} = {}: it must be a finite number > 0", v.value),
            );
            false
        }
    };
    let sample_time = match &attrs.sample_time {
        None if missed("sample_time") => None,
        None => {
            errors.at(
                &missing_at,
                "missing `sample_time = <seconds>`: the generated observer is discrete-time",
            );
            None
        }
        Some(t) => positive(t, "sample_time", errors).then_some(t.value),
    };
    match (&attrs.bandwidth, &attrs.poles) {
        (Some(_), Some(p)) => errors.at(
            &p.tokens,
            "give exactly one of `bandwidth` and `poles`, not both",
        ),
        (None, None) if !attrs.poles_seen && !missed("bandwidth") && !missed("poles") => errors.at(
            &missing_at,
            "missing `bandwidth = <rad/s>` or `poles = [...]`",
        ),
        (Some(b), None) => {
            positive(b, "bandwidth", errors);
        }
        _ => {}
    }
    if let (Some(p), Some(m), Some(axes)) = (&attrs.poles, order, axes) {
        if p.value.len() != 1 && p.value.len() != axes {
            errors.at(
                &p.tokens,
                format!(
                    "{} pole lists for {axes} axes: give one list, or one per axis",
                    p.value.len()
                ),
            );
        }
        for list in &p.value {
            if list.len() != m + 2 {
                errors.at(
                    &p.tokens,
                    format!(
                        "{} poles given: order m = {m} needs m + 2 = {} per axis",
                        list.len(),
                        m + 2
                    ),
                );
                break;
            }
        }
    }
    let input_gain = match &attrs.input_gain {
        None if missed("input_gain") => None,
        None => {
            errors.at(
                &missing_at,
                "missing `input_gain = beta` (1/kg per axis; one number or one per axis)",
            );
            None
        }
        Some(g) => {
            if let Some(bad) = g.value.iter().find(|v| !(v.is_finite() && **v != 0.0)) {
                errors.at(
                    &g.tokens,
                    format!("input gain {bad}: every input gain must be finite and non-zero"),
                );
            }
            if let Some(axes) = axes {
                if g.value.len() != 1 && g.value.len() != axes {
                    errors.at(
                        &g.tokens,
                        format!(
                            "{} input gains for {axes} axes: give one, or one per axis",
                            g.value.len()
                        ),
                    );
                }
            }
            Some(g.value.clone())
        }
    };
    if let Some(k) = &attrs.kappa {
        if !(k.value.is_finite() && k.value >= 0.0) {
            errors.at(
                &k.tokens,
                format!("kappa = {}: it must be a finite number >= 0", k.value),
            );
        }
    }
    if let (Some(f), Some(m), Some(axes)) = (field, order, axes) {
        if f.n != m + 2 || f.axes != axes {
            errors.at(
                &f.ty,
                format!(
                    "the state field must have type `[[{ft}; {n}]; {axes}]` (m + 2 = {n} states for order m = {m}, {axes} axes); found `{}`",
                    type_text(&f.ty),
                    ft = f.float.rust_name(),
                    n = m + 2
                ),
            );
        }
    }
    if errors.0.is_some() || field.is_none() {
        return None;
    }
    Some(Spec::Keys(DesignSpec {
        order: order?,
        axes: axes?,
        bandwidth: attrs.bandwidth.as_ref().map(|b| b.value),
        poles: attrs.poles.as_ref().map(|p| p.value.clone()),
        input_gain: input_gain?,
        kappa: attrs.kappa.as_ref().map_or(1.0, |k| k.value),
        q: None,
        sample_time,
    }))
}

/// Methods with the right signatures but no design, emitted next to the errors.
fn fallback(ident: &syn::Ident, f: &Field) -> TokenStream {
    let ft = match f.float {
        Float::F64 => quote! { f64 },
        Float::F32 => quote! { f32 },
    };
    let (n, axes) = (f.n, f.axes);
    quote! {
        #[allow(unused_variables, dead_code, missing_docs, clippy::all)]
        impl #ident {
            pub const AXES: usize = #axes;
            pub const ORDER: usize = #n - 2;
            pub const SAMPLE_TIME: #ft = 0.0;
            pub const GAINS: [[#ft; #n]; #axes] = [[0.0; #n]; #axes];
            pub const INPUT_GAIN: [#ft; #axes] = [0.0; #axes];
            pub const fn new(x: [[#ft; #n]; #axes]) -> Self { loop {} }
            pub fn correct(&mut self, y: [#ft; #axes]) {}
            pub fn predict(&mut self, u: [#ft; #axes]) {}
            pub fn reset(&mut self, x: [[#ft; #n]; #axes]) {}
            pub fn reinit_bumpless(&mut self, y: [#ft; #axes]) {}
            pub fn position(&self, axis: usize) -> Option<#ft> { None }
            pub fn velocity(&self, axis: usize) -> Option<#ft> { None }
            pub fn disturbance(&self, axis: usize, k: usize) -> Option<#ft> { None }
            pub fn estimate(&self, axis: usize) -> Option<[#ft; #n]> { None }
            pub fn positions(&self) -> [#ft; #axes] { [0.0; #axes] }
            pub fn velocities(&self) -> [#ft; #axes] { [0.0; #axes] }
            pub fn disturbances(&self) -> [#ft; #axes] { [0.0; #axes] }
        }
    }
}

/// Above this `max|s| T` the derive warns (up to the accepted limit, 10): the fastest pole
/// decays by `e^-1` or more per sample, a coarse sampled design (the paper's is 0.03).
pub const COARSE_MODULUS_T: f64 = 1.0;

/// A compile-time warning at `sample_time` when the design's `max|s| T` is above
/// [`COARSE_MODULUS_T`]: stable Rust has no warning API for derives, so the warning is the
/// use of a deprecated constant whose note says why (`#[allow(deprecated)]` silences it).
fn coarse_sampling_warning(design: &SampledDesign, at: Option<&Located<f64>>) -> TokenStream {
    let modulus = design.max_modulus();
    let wt = modulus * design.sample_time;
    if !(wt > COARSE_MODULUS_T) {
        return TokenStream::new();
    }
    let note = format!(
        "max|s| T = {wt:.3} (sample_time = {}, fastest pole |s| = {}): the fastest observer pole decays by e^-{wt:.2} = {:.2e} per sample, a coarse sampled design (typical is below {COARSE_MODULUS_T}; the paper's is 0.03); it is accepted up to 10. Sample faster or lower the bandwidth, or allow(deprecated) if intended",
        observer_core::limits::num(design.sample_time),
        observer_core::limits::num(modulus),
        (-wt).exp()
    );
    let span = at
        .and_then(|a| a.tokens.clone().into_iter().next())
        .map(|t| t.span())
        .unwrap_or_else(proc_macro2::Span::call_site);
    quote::quote_spanned! {span=>
        const _: () = {
            #[deprecated(note = #note)]
            const SAMPLE_TIME_IS_COARSE: () = ();
            SAMPLE_TIME_IS_COARSE
        };
    }
}

/// Expands `#[derive(Geso)]` on `input` (see module docs).
pub fn expand(input: TokenStream) -> TokenStream {
    let input: syn::DeriveInput = match syn::parse2(input) {
        Ok(i) => i,
        Err(e) => return e.to_compile_error(),
    };
    let mut errors = Errors::default();
    let attrs = parse_attrs(&input, &mut errors);
    let field = parse_field(&input, &mut errors);
    let spec = validate(&input, &attrs, field.as_ref(), &mut errors);
    let at: TokenStream = attrs
        .first
        .clone()
        .unwrap_or_else(|| input.ident.to_token_stream());
    if let (Some(spec), Some(f), None) = (spec, &field, &errors.0) {
        let designed = match spec {
            Spec::File(design) => Ok(design),
            Spec::Keys(keys) => SampledDesign::new(&keys),
        };
        // an input outside its documented range is reported at that key
        if let Err(SampledError::Spec(SpecError::Range(r))) = &designed {
            let tokens = match r.name {
                "order" => attrs.order.as_ref().map(|a| a.tokens.clone()),
                "axes" => attrs.axes.as_ref().map(|a| a.tokens.clone()),
                "bandwidth" => attrs.bandwidth.as_ref().map(|a| a.tokens.clone()),
                "poles" => attrs.poles.as_ref().map(|a| a.tokens.clone()),
                "sample_time" => attrs.sample_time.as_ref().map(|a| a.tokens.clone()),
                "input_gain" => attrs.input_gain.as_ref().map(|a| a.tokens.clone()),
                "kappa" => attrs.kappa.as_ref().map(|a| a.tokens.clone()),
                _ => None,
            };
            errors.at(tokens.unwrap_or_else(|| at.clone()), r.to_string());
            let errs = errors.0.map(|e| e.to_compile_error()).unwrap_or_default();
            let stub = fallback(&input.ident, f);
            return quote! { #errs #stub };
        }
        let generated = designed
            .map_err(|e| format!("observer design failed: {e}"))
            .and_then(|design| {
                let c = coefficients(&design, f.float).map_err(|e| e.to_string())?;
                let ops = c.ops();
                let rounding = rounding_bound(&c).map_err(|e| e.to_string())?;
                let mut docs = doc_lines(&design, &c, ops, &rounding);
                let arith = if attrs.fma.as_ref().is_some_and(|f| f.value) {
                    docs.extend([
                        String::new(),
                        " Multiply-adds are fused (`fma = true`): `mul_add` needs `std`, and is fast"
                            .to_string(),
                        " only with the target's FMA enabled (`-C target-feature=+fma` on x86-64)."
                            .to_string(),
                    ]);
                    Arithmetic::Fused
                } else {
                    Arithmetic::Separate
                };
                let body = expand_impl(&design, &c, &input.ident, &f.access, &docs, arith);
                let warning = coarse_sampling_warning(&design, attrs.sample_time.as_ref());
                Ok(quote! { #body #warning })
            });
        match generated {
            Ok(tokens) => {
                // a design file is read by the macro: include it, so that cargo rebuilds the
                // crate when the file changes
                let track = attrs.design.as_ref().map(|d| {
                    let path = design_path(&d.value).to_string_lossy().into_owned();
                    quote! { const _: &[u8] = include_bytes!(#path); }
                });
                return quote! { #tokens #track };
            }
            Err(msg) => errors.at(&at, msg),
        }
    }
    let errs = errors.0.map(|e| e.to_compile_error()).unwrap_or_default();
    let stub = field
        .as_ref()
        .map(|f| fallback(&input.ident, f))
        .unwrap_or_default();
    quote! { #errs #stub }
}

#[cfg(test)]
mod tests {
    use quote::quote;

    #[test]
    fn a_coarse_sample_time_warns_at_sample_time_and_a_fine_one_does_not() {
        let derive = |t: f64| {
            super::expand(quote! {
                #[geso(order = 2, axes = 1, bandwidth = 300.0, sample_time = #t, input_gain = 1.0)]
                struct O { x: [[f64; 4]; 1] }
            })
            .to_string()
        };
        // w_o T = 3: accepted, with the warning and its numbers
        let coarse = derive(1e-2);
        assert!(coarse.contains("deprecated"), "{coarse}");
        assert!(coarse.contains("max|s| T = 3.000"), "{coarse}");
        assert!(!coarse.contains("compile_error"), "{coarse}");
        // the paper's 0.03: no warning
        let fine = derive(1e-4);
        assert!(!fine.contains("deprecated"), "{fine}");
    }
}
