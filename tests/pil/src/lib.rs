//! Processor-in-the-loop (PIL) firmware for the paper's observer.
//!
//! This crate is what a user's firmware crate looks like: it derives the paper's GESO
//! (m = 5, axes x, y, phi, 10 kHz, `w_o = 300` rad/s) with `#[derive(Geso)]` in `f64`
//! (natural coordinates, for the Cortex-M7's double-precision FPU) and in `f32` (the scaled
//! state, for the Cortex-M4F's single-precision FPU). The binary (`src/main.rs`) runs both,
//! and a nalgebra `SMatrix` implementation of the same observer ([`smatrix`]), over a
//! sequence of measurements and applied forces recorded on the host from a closed-loop run
//! of the paper scenario, and writes every state it computes back to the host
//! ([`harness`]). Built for `thumbv7em-none-eabihf` it runs under QEMU on the MPS2 boards
//! AN386 (Cortex-M4) and AN500 (Cortex-M7) and talks to the host through semihosting; built
//! for the host it is an ordinary program reading and writing files.
//!
//! The test `tests/pil.rs` builds the firmware for both boards, runs it under QEMU and
//! compares every state with the host ([`host`], compiled for the host only: the firmware
//! build is `no_std`); `cargo run -p pil --example pil_cost` counts the instructions of the
//! step functions below in the firmware.

#![cfg_attr(target_os = "none", no_std)]

pub mod harness;
#[cfg(not(target_os = "none"))]
pub mod host;
pub mod smatrix;

use gpio_macros::Geso;

/// The paper's observer in `f64`, natural coordinates `q, q', xi, ..., xi^(4)` per axis.
#[derive(Clone, Copy, Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
pub struct PaperF64 {
    /// the state, per axis
    pub x: [[f64; 7]; 3],
}

/// The paper's observer in `f32`, stored scaled: `T^i x_i` per axis.
#[derive(Clone, Copy, Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
pub struct PaperF32 {
    /// the scaled state, per axis
    pub x: [[f32; 7]; 3],
}

/// [`PaperF64`] again, stepped only through [`generated_f64_step`]: with a type per call
/// site each method has one caller and is inlined into it, as in a firmware's control loop
/// that calls `correct` and `predict` once each.
#[derive(Clone, Copy, Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
pub struct PaperF64Step {
    /// the state, per axis
    pub x: [[f64; 7]; 3],
}

/// [`PaperF32`] again, stepped only through [`generated_f32_step`] (see [`PaperF64Step`]).
#[derive(Clone, Copy, Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
pub struct PaperF32Step {
    /// the scaled state, per axis
    pub x: [[f32; 7]; 3],
}

// The steps the cost table measures, one function each and never inlined, so that each is
// one block in the disassembly (`pil::host::cost` finds them by name): `correct` and
// `predict` out of line, and the step a control loop inlines, `correct(y)` then
// `predict(u)` in one function (the state stays in registers between them, as it does when
// the control law between them is inlined too).

/// One step of the generated `f64` observer: `correct(y)`, then `predict(u)`.
#[inline(never)]
pub fn generated_f64_step(o: &mut PaperF64Step, y: &[f64; 3], u: &[f64; 3]) {
    o.correct(*y);
    o.predict(*u);
}

/// One step of the generated `f32` observer: `correct(y)`, then `predict(u)`.
#[inline(never)]
pub fn generated_f32_step(o: &mut PaperF32Step, y: &[f32; 3], u: &[f32; 3]) {
    o.correct(*y);
    o.predict(*u);
}

/// One step of the `SMatrix` observer in `f64`: `correct(y)`, then `predict(u)`.
#[inline(never)]
pub fn smatrix_f64_step(o: &mut smatrix::SMatrixF64Step, y: &[f64; 3], u: &[f64; 3]) {
    o.correct(y);
    o.predict(u);
}

/// One step of the `SMatrix` observer in `f32`: `correct(y)`, then `predict(u)`.
#[inline(never)]
pub fn smatrix_f32_step(o: &mut smatrix::SMatrixF32Step, y: &[f32; 3], u: &[f32; 3]) {
    o.correct(y);
    o.predict(u);
}

/// `correct(y)` of the generated `f64` observer.
#[inline(never)]
pub fn generated_f64_correct(o: &mut PaperF64, y: &[f64; 3]) {
    o.correct(*y);
}

/// `predict(u)` of the generated `f64` observer.
#[inline(never)]
pub fn generated_f64_predict(o: &mut PaperF64, u: &[f64; 3]) {
    o.predict(*u);
}

/// `correct(y)` of the generated `f32` observer.
#[inline(never)]
pub fn generated_f32_correct(o: &mut PaperF32, y: &[f32; 3]) {
    o.correct(*y);
}

/// `predict(u)` of the generated `f32` observer.
#[inline(never)]
pub fn generated_f32_predict(o: &mut PaperF32, u: &[f32; 3]) {
    o.predict(*u);
}

/// `correct(y)` of the `SMatrix` observer in `f64`.
#[inline(never)]
pub fn smatrix_f64_correct(o: &mut smatrix::SMatrixF64, y: &[f64; 3]) {
    o.correct(y);
}

/// `predict(u)` of the `SMatrix` observer in `f64`.
#[inline(never)]
pub fn smatrix_f64_predict(o: &mut smatrix::SMatrixF64, u: &[f64; 3]) {
    o.predict(u);
}

/// `correct(y)` of the `SMatrix` observer in `f32`.
#[inline(never)]
pub fn smatrix_f32_correct(o: &mut smatrix::SMatrixF32, y: &[f32; 3]) {
    o.correct(y);
}

/// `predict(u)` of the `SMatrix` observer in `f32`.
#[inline(never)]
pub fn smatrix_f32_predict(o: &mut smatrix::SMatrixF32, u: &[f32; 3]) {
    o.predict(u);
}
