//! The data of the pictures of a fit, so that an engineer sees a misfit before reading a
//! number: the force the equation holds against the model's, the residual's mean over
//! position and over velocity (cogging and friction show there), the spectra of the
//! residual and of the force (a resonance shows as a peak of the residual's), and the
//! plant's frequency response from the record (the indirect method through the
//! reference) beside the identified model's with its band over the intervals.

use super::record::Record;
use super::Identification;

/// The bins of the residual over position and over velocity.
pub const BINS: usize = 100;
/// The length of the spectra's segments (samples; Welch's method with a Hann window, half
/// overlapping).
pub const SEGMENT: usize = 1024;
/// The most points of the time series kept for a picture.
pub const MAX_POINTS: usize = 4000;

/// What the pictures of an identification show.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FitPicture {
    /// time (s), the equation's force (N), the model's (N): every k-th row
    pub time: Vec<[f64; 3]>,
    /// position (m) and the residual's mean in its bin (N), for bins that hold rows
    pub by_position: Vec<[f64; 2]>,
    /// velocity (m/s) and the residual's mean in its bin (N)
    pub by_velocity: Vec<[f64; 2]>,
    /// frequency (Hz), the residual's and the force's power spectral density (N^2/Hz)
    pub spectrum: Vec<[f64; 3]>,
    /// the plant's frequency response from the command to the measured position (m/N):
    /// frequency (Hz), the record's magnitude and phase (deg) by the indirect method
    /// ([`indirect_response`]), the identified model's magnitude and phase, and the
    /// model's magnitude over the corners of the mass and damping intervals (lowest,
    /// highest); at the frequencies the reference excites (empty without a reference)
    pub response: Vec<[f64; 7]>,
}

/// The plant's frequency response from the command `u` to the measurement `y` of a
/// closed-loop record, by the indirect method: the cross-spectra with the reference's
/// acceleration `a_r`, `G = S_(y'' a_r) / (S_(u a_r) D(w))` with `y''` the measurement's
/// second difference and `D(w) = -(2 sin(w T / 2) / T)^2` its gain (Welch, Hann,
/// half-overlapping segments of [`SEGMENT`]), which the
/// feedback of the noise does not bias as `S_yu / S_uu` would; at the frequencies where the
/// reference's acceleration spectrum is within 1e-3 of its largest and below 0.45 of the
/// sample rate.
/// `(Hz, G)` with `G` as `(re, im)`.
pub fn indirect_response(u: &[f64], y: &[f64], r: &[f64], t: f64) -> Vec<(f64, (f64, f64))> {
    let n = SEGMENT;
    if u.len() < 2 * n + 2 {
        return Vec::new();
    }
    // the accelerations (central second differences), which a slow move does not swamp: the
    // position's response is the acceleration's over the difference's own -(2 sin(wT/2)/T)^2
    let second = |v: &[f64]| -> Vec<f64> {
        v.windows(3)
            .map(|w| (w[2] - 2.0 * w[1] + w[0]) / (t * t))
            .collect()
    };
    let (y, r) = (second(y), second(r));
    let u = &u[1..u.len() - 1];
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos())
        .collect();
    let spectrum = |x: &[f64]| {
        let mean = x.iter().sum::<f64>() / n as f64;
        let mut re: Vec<f64> = x.iter().zip(&window).map(|(v, w)| (v - mean) * w).collect();
        let mut im = vec![0.0; n];
        fft(&mut re, &mut im);
        (re, im)
    };
    let bins = n / 2;
    let (mut yr, mut ur, mut rr) = (
        vec![(0.0, 0.0); bins],
        vec![(0.0, 0.0); bins],
        vec![0.0; bins],
    );
    let mut start = 0;
    while start + n <= u.len() {
        let (ya, yb) = spectrum(&y[start..start + n]);
        let (ua, ub) = spectrum(&u[start..start + n]);
        let (ra, rb) = spectrum(&r[start..start + n]);
        for k in 1..bins {
            // a conj(b) = (ar br + ai bi, ai br - ar bi)
            yr[k].0 += ya[k] * ra[k] + yb[k] * rb[k];
            yr[k].1 += yb[k] * ra[k] - ya[k] * rb[k];
            ur[k].0 += ua[k] * ra[k] + ub[k] * rb[k];
            ur[k].1 += ub[k] * ra[k] - ua[k] * rb[k];
            rr[k] += ra[k] * ra[k] + rb[k] * rb[k];
        }
        start += n / 2;
    }
    // the lines the reference's acceleration excites
    let top = rr.iter().fold(0.0f64, |m, v| m.max(*v));
    (1..bins)
        .filter(|&k| rr[k] > 1e-3 * top && (k as f64) < 0.45 * n as f64)
        .filter_map(|k| {
            let (a, b) = yr[k];
            let (c, d) = ur[k];
            let hz = k as f64 / (n as f64 * t);
            let diff = -(2.0 * (std::f64::consts::PI * hz * t).sin() / t).powi(2);
            let den = (c * c + d * d) * diff;
            (den != 0.0).then(|| (hz, ((a * c + b * d) / den, (b * c - a * d) / den)))
        })
        .collect()
}

/// The identified model's response from the held command to the measurement at `hz`:
/// `e^(-i w (d T + T / 2)) / ((1 + i w lag) (stiffness - M w^2 + i w D))` (the hold as
/// half a sample's delay), as `(re, im)`.
fn model_response(hz: f64, t: f64, delay: usize, lag: f64, m: f64, d: f64, k: f64) -> (f64, f64) {
    let w = std::f64::consts::TAU * hz;
    // 1 / ((1 + i w lag)(k - m w^2 + i w d)) = 1 / (a + i b)
    let (p, q) = (k - m * w * w, w * d);
    let (a, b) = (p - w * lag * q, q + w * lag * p);
    let den = a * a + b * b;
    let (gr, gi) = (a / den, -b / den);
    let phase = -w * (delay as f64 * t + 0.5 * t);
    let (s, c) = phase.sin_cos();
    (gr * c - gi * s, gr * s + gi * c)
}

/// The binned mean of `y` over `x` (rows where `used`).
fn binned(x: &[f64], y: &[f64], used: &[bool]) -> Vec<[f64; 2]> {
    let (lo, hi) = x
        .iter()
        .zip(used)
        .filter(|(_, &u)| u)
        .fold((f64::MAX, f64::MIN), |(a, b), (&v, _)| (a.min(v), b.max(v)));
    if !(hi > lo) {
        return Vec::new();
    }
    let width = (hi - lo) / BINS as f64;
    let mut sum = vec![(0.0, 0usize); BINS];
    for ((&xv, &yv), _) in x.iter().zip(y).zip(used).filter(|(_, &u)| u) {
        let b = (((xv - lo) / width) as usize).min(BINS - 1);
        sum[b].0 += yv;
        sum[b].1 += 1;
    }
    sum.iter()
        .enumerate()
        .filter(|(_, s)| s.1 > 0)
        .map(|(b, s)| [lo + (b as f64 + 0.5) * width, s.0 / s.1 as f64])
        .collect()
}

/// An in-place radix-2 FFT of `(re, im)` (the length a power of two).
fn fft(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let angle = -std::f64::consts::TAU / len as f64;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                let (s, c) = (angle * k as f64).sin_cos();
                let (a, b) = (start + k, start + k + len / 2);
                let tr = re[b] * c - im[b] * s;
                let ti = re[b] * s + im[b] * c;
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
            }
        }
        len <<= 1;
    }
}

/// Welch's power spectral density of `x` sampled at `t` (Hann window, half-overlapping
/// segments of [`SEGMENT`] samples, or the largest power of two the series holds): the
/// frequencies (Hz) and the one-sided density.
pub fn welch(x: &[f64], t: f64) -> Vec<(f64, f64)> {
    let mut n = SEGMENT;
    while n > x.len() && n > 16 {
        n /= 2;
    }
    if x.len() < n {
        return Vec::new();
    }
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos())
        .collect();
    let power: f64 = window.iter().map(|w| w * w).sum();
    let mut psd = vec![0.0; n / 2 + 1];
    let mut segments = 0;
    let mut start = 0;
    while start + n <= x.len() {
        let seg = &x[start..start + n];
        let mean = seg.iter().sum::<f64>() / n as f64;
        let mut re: Vec<f64> = seg
            .iter()
            .zip(&window)
            .map(|(v, w)| (v - mean) * w)
            .collect();
        let mut im = vec![0.0; n];
        fft(&mut re, &mut im);
        for (k, p) in psd.iter_mut().enumerate() {
            let one_sided = if k == 0 || k == n / 2 { 1.0 } else { 2.0 };
            *p += one_sided * (re[k] * re[k] + im[k] * im[k]) * t / power;
        }
        segments += 1;
        start += n / 2;
    }
    psd.iter()
        .enumerate()
        .skip(1)
        .map(|(k, p)| (k as f64 / (n as f64 * t), p / segments as f64))
        .collect()
}

impl Identification {
    /// The data of the fit's pictures on the record it was made from.
    pub fn picture(&self, rec: &Record) -> FitPicture {
        let f = &self.fit;
        let t = rec.sample_time;
        let first = super::equation::rows(rec.len(), &self.structure()).start;
        let rows = f.residual.len();
        // the position and velocity the equation's row sees (the sensor `delay` late)
        let q: Vec<f64> = (0..rows).map(|j| rec.y[j + first + f.delay]).collect();
        let v: Vec<f64> = (0..rows)
            .map(|j| {
                let k = j + first + f.delay;
                (rec.y[k + 1] - rec.y[k - 1]) / (2.0 * t)
            })
            .collect();
        let step = rows.div_ceil(MAX_POINTS).max(1);
        let time = (0..rows)
            .step_by(step)
            .filter(|&j| f.used[j])
            .map(|j| {
                [
                    (j + first) as f64 * t,
                    f.force[j],
                    f.force[j] - f.residual[j],
                ]
            })
            .collect();
        let residual_psd = welch(&f.residual, t);
        let force_psd = welch(&f.force, t);
        let get = |n: &str| {
            self.estimate(n)
                .map_or((0.0, 0.0, 0.0), |e| (e.value, e.low, e.high))
        };
        let (mass, damping, stiffness) = (get("mass"), get("damping"), get("stiffness"));
        let response = rec
            .r
            .as_ref()
            .map(|r| indirect_response(&rec.u, &rec.y, r, t))
            .unwrap_or_default()
            .into_iter()
            .map(|(hz, (re, im))| {
                let at =
                    |m: f64, d: f64| model_response(hz, t, f.delay, f.lag.value, m, d, stiffness.0);
                let (mr, mi) = at(mass.0, damping.0);
                let corners: Vec<f64> = [mass.1, mass.2]
                    .iter()
                    .flat_map(|&m| [damping.1, damping.2].map(|d| at(m, d)))
                    .map(|(a, b)| a.hypot(b))
                    .collect();
                [
                    hz,
                    re.hypot(im),
                    im.atan2(re).to_degrees(),
                    mr.hypot(mi),
                    mi.atan2(mr).to_degrees(),
                    corners.iter().fold(f64::MAX, |a, &b| a.min(b)),
                    corners.iter().fold(0.0f64, |a, &b| a.max(b)),
                ]
            })
            .collect();
        FitPicture {
            time,
            by_position: binned(&q, &f.residual, &f.used),
            by_velocity: binned(&v, &f.residual, &f.used),
            spectrum: residual_psd
                .iter()
                .zip(&force_psd)
                .map(|(&(hz, e), &(_, force))| [hz, e, force])
                .collect(),
            response,
        }
    }

    /// The model's structure the fit was made with.
    pub fn structure(&self) -> super::equation::Structure {
        super::equation::Structure {
            coulomb_velocity: self.options.coulomb_velocity,
            ripple: self.options.ripple,
            gain_ripple: self.options.gain_harmonics,
            max_delay: self.options.max_delay,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welch_finds_a_tone_and_the_white_floor() {
        // 3 N at 150 Hz on white noise of variance 0.25 N^2 at 4 kHz: the density's peak at
        // the tone's bin, the floor 2 sigma^2 T = 1.25e-4 N^2/Hz (one-sided)
        let t = 2.5e-4;
        let mut state = 12345u64;
        let mut noise = || {
            // uniform on [-sqrt(3) s, sqrt(3) s]: variance s^2
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state as f64 / u64::MAX as f64 - 0.5) * 2.0 * 3f64.sqrt() * 0.5
        };
        let x: Vec<f64> = (0..65536)
            .map(|k| 3.0 * (std::f64::consts::TAU * 150.0 * k as f64 * t).sin() + noise())
            .collect();
        let psd = welch(&x, t);
        let peak = psd
            .iter()
            .fold((0.0, 0.0), |m, &p| if p.1 > m.1 { p } else { m });
        assert!((peak.0 - 150.0).abs() < 4.0, "{peak:?}");
        let floor: Vec<f64> = psd.iter().filter(|p| p.0 > 400.0).map(|p| p.1).collect();
        let mean = floor.iter().sum::<f64>() / floor.len() as f64;
        assert!((mean / 1.25e-4 - 1.0).abs() < 0.05, "{mean}");
    }
}
