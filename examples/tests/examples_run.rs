//! The examples run and give what their docs say: each example file is compiled here as a
//! module and its `run()` called.

#[allow(dead_code)]
#[path = "../design_to_codegen.rs"]
mod design_to_codegen;
#[allow(dead_code)]
#[path = "../firmware_loop.rs"]
mod firmware_loop;
#[allow(dead_code)]
#[path = "../user_axis_loop.rs"]
mod user_axis_loop;

#[test]
fn design_to_codegen_writes_reads_and_generates() {
    // m = 5, one axis: 7 states; the op count is pinned by the codegen snapshots too
    let (mul, add) = design_to_codegen::run().unwrap();
    assert!(mul > 0 && add > 0 && mul + add < 100, "{mul} {add}");
}

#[test]
fn the_user_axis_loop_beats_pd_ff_by_three_orders_of_magnitude() {
    // measured: GESO 6.282e-7 m, PD+FF 3.067e-3 m (4881x, over the whole run), as `geso simulate --plant
    // examples/user-axis/axis.toml --trajectory examples/user-axis/move.csv` prints
    let [geso, pdff] = user_axis_loop::run().unwrap();
    assert!(pdff / geso > 1000.0, "{geso} {pdff}");
}

#[test]
fn the_firmware_loop_tracks_with_the_f32_observer() {
    // measured 1.26e-5 m peak over a 10 mm move with the f32 observer (the f64 runtime
    // observer on the same axis tracks a 25 mm move to 1.7e-6 m: f32 costs resolution in
    // the disturbance estimate that grows with |y|; re-centre y where that matters)
    let worst = firmware_loop::run().unwrap();
    assert!(worst < 5e-5, "{worst}");
}
