//! The application layer: the observer-based tracking controller (10) of the paper, the
//! PD + acceleration feed-forward baseline, and the sampled-data closed-loop simulator that
//! runs them on the stage model. The `geso` command line (the package `geso` in `apps/cli`)
//! is a thin shell over this library, which has no command-line dependencies; the figures
//! are behind the feature `figures`.
//!
//! | module | concept |
//! |---|---|
//! | [`analysis`] | the exact linear loop per axis (sampled and continuous): stable range of `eps`, margins, responses, noise, tuning |
//! | [`control`] | the tracking law (10), PD+FF, saturation, smooth clutching |
//! | [`identify`] | an axis from a recorded experiment: the plant file's numbers with intervals (instrumental variables, closed loop) |
//! | [`closed_loop`] | the planar stage's loop: controller at `T_s`, plant by RK4 substeps, sensor |
//! | [`loop_config`] | what a run is asked ([`loop_config::ClosedLoopConfig`]), its errors and range check |
//! | [`loop_record`] | what a run records: samples, per-axis summaries, the run's status |
//! | [`observers`] | discrete ZOH GESO, GPI+ (integral injection), continuous-time (7) |
//! | [`plant`] | what the loop drives: the planar stage, or a user's own axis from a plant file |
//! | [`sampled_loop`] | the sampled loop around any plant and any reference |
//! | `plots` (feature `figures`) | PNG figures |
//! | [`request`] | the axis an analysis is about, from explicit values or a plant file, each value with its source |
//! | [`trajectory_file`] | a reference from a CSV file |
//! | [`scenario`] | the reference scenarios (the paper's y-axis move, a scan, a circle) |
//! | [`sci_format`] | fast exponent-form numbers for the trace CSV |

#![cfg_attr(docsrs, feature(doc_cfg))]
pub mod analysis;
pub mod closed_loop;
pub mod control;
pub mod identify;
pub mod loop_config;
pub mod loop_record;
pub mod observers;
pub mod plant;
#[cfg(feature = "figures")]
#[cfg_attr(docsrs, doc(cfg(feature = "figures")))]
pub mod plots;
pub mod request;
pub mod sampled_loop;
pub mod scenario;
pub mod sci_format;
pub mod trajectory_file;
