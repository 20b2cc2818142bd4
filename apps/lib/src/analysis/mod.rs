//! Linear analysis of the closed loop, per axis: the exact sampled-data model of plant, hold,
//! current lag, discrete GESO and law (10) ([`loop_model`]), and the range of input-gain
//! errors `eps` it tolerates ([`eps_range`], checked by a second method, [`eps_scan`]), its frequency responses and stability margins
//! ([`response`]), the RMS response to white sensor noise ([`noise`]), and the search for the
//! order and bandwidth that minimize the predicted error under robustness requirements
//! ([`tune`]).

pub mod eps_range;
pub mod eps_scan;
pub mod forcing;
pub mod hessenberg;
pub mod level_set;
pub mod loop_model;
pub mod noise;
pub mod report;
pub mod response;
pub mod tracking;
pub mod tune;
