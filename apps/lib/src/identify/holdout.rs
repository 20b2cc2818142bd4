//! The fit checked on data it did not see: the model fitted to the first 70 % of the record
//! predicts the equation's force over the last 30 %, and the fit in percent is
//! `100 (1 - |f - f_model| / |f - mean f|)` there (the normalized root-mean-square measure
//! the system-identification tools print), both forces averaged over +- 10 samples first
//! (the sensor noise enters the equation twice differenced, at the top of the band), beside
//! the same measure on the fitted part. A model that holds predicts the unseen part about
//! as well as the seen one; one that misses a force, or an axis that changed during the
//! record, predicts it worse.

use super::equation::{self, Structure};
use super::fit;
use super::record::{Record, MIN_SAMPLES};

/// The share of the record the model is fitted to.
pub const FITTED_SHARE: f64 = 0.7;
/// The half-width of the average both forces are compared after (samples).
pub const SMOOTH: usize = 10;

/// The centred mean over `+- SMOOTH` used rows.
fn smooth(v: &[f64], used: &[bool]) -> Vec<f64> {
    let n = v.len();
    let (mut sum, mut count) = (vec![0.0; n + 1], vec![0usize; n + 1]);
    for i in 0..n {
        sum[i + 1] = sum[i] + if used[i] { v[i] } else { 0.0 };
        count[i + 1] = count[i] + usize::from(used[i]);
    }
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(SMOOTH), (i + SMOOTH + 1).min(n));
            (sum[b] - sum[a]) / (count[b] - count[a]).max(1) as f64
        })
        .collect()
}

/// The fit in percent on the held-out part and on the fitted part, `None` when the record
/// is too short to split (each part needs [`MIN_SAMPLES`]) or the first part cannot be
/// fitted.
pub fn holdout(rec: &Record, s: &Structure, confidence: f64) -> Option<(f64, f64)> {
    let n = rec.len();
    let split = (FITTED_SHARE * n as f64) as usize;
    if split < MIN_SAMPLES || n - split < MIN_SAMPLES {
        return None;
    }
    let first = Record {
        sample_time: rec.sample_time,
        u: rec.u[..split].to_vec(),
        y: rec.y[..split].to_vec(),
        r: rec.r.as_ref().map(|r| r[..split].to_vec()),
        saturated: rec.saturated[..split].to_vec(),
        axis: rec.axis.clone(),
    };
    let f = fit::fit_without_checks(&first, s, confidence).ok()?;
    // the whole record's equation at the first part's delay and lag, its parameters
    let force = equation::mean_force(&rec.u, rec.sample_time, f.lag.value);
    let rows = equation::rows(n, s);
    let phi = equation::regressors(rec, s, f.delay, (s.gain_ripple > 0).then_some(&force[..]));
    let used = equation::used_rows(rec, s);
    let theta: Vec<f64> = f.parameters.iter().map(|(_, e)| e.value).collect();
    // the force and the model's, both averaged over +- SMOOTH samples: the sensor noise
    // enters the equation twice differenced, at the top of the band, and would hide the
    // rest
    let rows_f: Vec<f64> = rows.clone().map(|j| force[j]).collect();
    let model: Vec<f64> = (0..rows_f.len())
        .map(|i| phi.cols.iter().zip(&theta).map(|(c, t)| c[i] * t).sum())
        .collect();
    let (fs, ms) = (smooth(&rows_f, &used), smooth(&model, &used));
    let measure = |from: usize, to: usize| {
        let (mut err, mut values) = (0.0, Vec::new());
        for (i, j) in rows.clone().enumerate() {
            if j < from + SMOOTH || j + SMOOTH >= to || !used[i] {
                continue;
            }
            err += (fs[i] - ms[i]).powi(2);
            values.push(fs[i]);
        }
        let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
        let spread: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
        (spread > 0.0).then(|| 100.0 * (1.0 - (err / spread).sqrt()))
    };
    Some((measure(split, n)?, measure(0, split)?))
}
