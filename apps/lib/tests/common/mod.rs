pub mod axis_sim;
// each test file uses what it needs of the shared helpers
#[allow(dead_code)]
pub mod loops;
