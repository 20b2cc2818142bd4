//! A recorded experiment: time, the commanded force, the measured position and, in closed
//! loop, the reference; read from CSV columns and checked before anything is fitted.

use super::IdentifyError;

/// The fewest samples a record needs (the fit skips [`BURN_IN`] of them and estimates up to
/// 40 numbers).
pub const MIN_SAMPLES: usize = 1000;
/// The most samples a record may hold (memory and time stay bounded: about 200 MB and a
/// minute at this size).
pub const MAX_SAMPLES: usize = 2_000_000;
/// Samples skipped at the start, where the force lag's state is not yet known.
pub const BURN_IN: usize = 200;
/// A run of this many equal extreme inputs counts as clipped.
pub const CLIP_RUN: usize = 5;
/// The samples after a saturated (or clipped) one whose rows are left out too: the current
/// loop's lag carries a force the record does not show for a few of its time constants.
pub const SATURATION_MARGIN: usize = 10;

/// The columns of a record, by their CSV names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Columns {
    /// the time (s)
    pub t: String,
    /// the commanded force (N), held over each sample
    pub u: String,
    /// the measured position (m)
    pub y: String,
    /// the reference position (m), `None` for open-loop data or a record without it
    pub r: Option<String>,
    /// a 0/1 column that marks saturated samples (a `geso simulate` trace's `saturated`)
    pub saturated: Option<String>,
}

impl Columns {
    /// The axis of a `geso simulate` trace these columns read (`tau_applied_A` is the
    /// force's column), `None` for other names.
    pub fn trace_axis(&self) -> Option<&str> {
        self.u.strip_prefix("tau_applied_")
    }

    /// `t,u,y` or `t,u,y,r`, as `--columns` takes them.
    pub fn parse(list: &str) -> Result<Self, IdentifyError> {
        let names: Vec<&str> = list.split(',').map(str::trim).collect();
        if !(3..=4).contains(&names.len()) || names.iter().any(|n| n.is_empty()) {
            return Err(IdentifyError::Columns(format!(
                "{list:?}: give 3 or 4 column names, t,u,y or t,u,y,r"
            )));
        }
        Ok(Self {
            t: names[0].into(),
            u: names[1].into(),
            y: names[2].into(),
            r: names.get(3).map(|s| s.to_string()),
            saturated: None,
        })
    }

    /// The columns of a header: a `geso simulate` trace of one axis (`t`, `tau_applied_<a>`,
    /// `y_<a>`, `q_ref_<a>`, `saturated`), otherwise `t`, `u`, `y` and `r` when present.
    pub fn detect(header: &[&str]) -> Result<Self, IdentifyError> {
        Self::detect_axis(header, None)
    }

    /// [`Columns::detect`], the trace's axis `axis` when given (a stage's trace holds x, y
    /// and phi).
    pub fn detect_axis(header: &[&str], axis: Option<&str>) -> Result<Self, IdentifyError> {
        let mut axes: Vec<&str> = header
            .iter()
            .filter_map(|h| h.strip_prefix("tau_applied_"))
            .collect();
        if let Some(a) = axis {
            if !axes.contains(&a) {
                return Err(IdentifyError::Columns(format!(
                    "axis {a:?}: the trace's axes are {}",
                    if axes.is_empty() {
                        "none (no tau_applied_A column)".to_string()
                    } else {
                        axes.join(", ")
                    }
                )));
            }
            axes = vec![a];
        }
        let has = |n: &str| header.contains(&n);
        match axes.as_slice() {
            [a] => Ok(Self {
                t: "t".into(),
                u: format!("tau_applied_{a}"),
                y: format!("y_{a}"),
                r: has(&format!("q_ref_{a}")).then(|| format!("q_ref_{a}")),
                saturated: has("saturated").then(|| "saturated".into()),
            }),
            [] if has("t") && has("u") && has("y") => Ok(Self {
                t: "t".into(),
                u: "u".into(),
                y: "y".into(),
                r: has("r").then(|| "r".into()),
                saturated: None,
            }),
            [] => Err(IdentifyError::Columns(format!(
                "the header {:?} has neither t,u,y nor a geso trace's columns: name them with --columns t,u,y[,r]",
                header.join(",")
            ))),
            many => Err(IdentifyError::Columns(format!(
                "the trace has {} axes ({}): choose one with --axis A (or name the columns with --columns t,tau_applied_A,y_A,q_ref_A)",
                many.len(),
                many.join(", ")
            ))),
        }
    }
}

/// Refuses a record whose 0/1 column `name` marks a sample saturated (any value but 0);
/// the error's row counts as the CSV's, the header row 1: sample `k` is row `k + 2`.
pub fn check_unsaturated(flags: &[f64], name: &str) -> Result<(), IdentifyError> {
    match flags.iter().position(|&f| f != 0.0) {
        Some(k) => Err(IdentifyError::Saturated {
            row: k + 2,
            why: format!("column {name:?} marks it saturated"),
        }),
        None => Ok(()),
    }
}

/// The header of a CSV's text (the first line that is not a `#` comment), its names trimmed.
pub fn csv_header(text: &str) -> Result<Vec<String>, IdentifyError> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    Ok(reader
        .headers()
        .map_err(|e| IdentifyError::Csv(e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect())
}

/// The columns a CSV's header names (`pick` chooses them from the header), every field a
/// finite number, at most [`MAX_SAMPLES`] rows; lines starting with `#` are comments.
/// Errors name the row (the header is row 1) and the column.
pub fn read_csv(
    text: &str,
    pick: impl FnOnce(&[&str]) -> Result<Vec<String>, IdentifyError>,
) -> Result<Vec<Vec<f64>>, IdentifyError> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| IdentifyError::Csv(e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect();
    let refs: Vec<&str> = header.iter().map(String::as_str).collect();
    let names = pick(&refs)?;
    // a name the header gives twice would be read as its first field: refused, as the
    // trajectory reader refuses it
    for name in &names {
        let fields: Vec<usize> = (0..refs.len()).filter(|&i| refs[i] == name).collect();
        if fields.len() > 1 {
            return Err(IdentifyError::Columns(format!(
                "the header names the column {name:?} {} times (fields {}): rename all but one",
                fields.len(),
                fields
                    .iter()
                    .map(|i| (i + 1).to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    }
    let index: Vec<usize> = names
        .iter()
        .map(|name| {
            refs.iter().position(|h| h == name).ok_or_else(|| {
                let near = crate::trajectory_file::suggest(name, refs.iter().copied());
                IdentifyError::Columns(format!(
                    "no column {name:?}{} in the header {:?}",
                    near.map(|s| format!(" (did you mean {s:?}?)"))
                        .unwrap_or_default(),
                    header.join(",")
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    let mut out: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for (row, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| IdentifyError::Csv(e.to_string()))?;
        if row == MAX_SAMPLES {
            return Err(IdentifyError::TooLong { max: MAX_SAMPLES });
        }
        for ((col, &i), name) in out.iter_mut().zip(&index).zip(&names) {
            let text = rec.get(i).unwrap_or("");
            let v = text
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| IdentifyError::NotANumber {
                    row: row + 2,
                    column: name.to_string(),
                    text: text.to_string(),
                })?;
            col.push(v);
        }
    }
    Ok(out)
}

/// The largest magnitude of a time (s), a force (N) and a position (m) in a record: beyond
/// them the moments overflow (forces of 1e150 gave a noise interval `[0, inf]`).
pub const MAX_TIME: f64 = 1e9;
/// See [`MAX_TIME`].
pub const MAX_FORCE: f64 = 1e9;
/// See [`MAX_TIME`].
pub const MAX_POSITION: f64 = 1e6;

/// The first value of `col` beyond `limit` in magnitude, as [`IdentifyError::OutOfRange`].
pub fn check_magnitude(
    col: &[f64],
    column: &str,
    limit: f64,
    unit: &'static str,
) -> Result<(), IdentifyError> {
    match col.iter().position(|v| v.abs() > limit) {
        Some(row) => Err(IdentifyError::OutOfRange {
            row: row + 2,
            column: column.to_string(),
            value: col[row],
            limit,
            unit,
        }),
        None => Ok(()),
    }
}

/// Checks the time column: at least [`MIN_SAMPLES`] and at most [`MAX_SAMPLES`], increasing
/// in equal steps (within 10 %, the rounding of a printed time), the step in [1e-7, 1] s;
/// returns the mean step.
pub fn check_time(t: &[f64]) -> Result<f64, IdentifyError> {
    let n = t.len();
    if n < MIN_SAMPLES {
        return Err(IdentifyError::TooShort {
            samples: n,
            min: MIN_SAMPLES,
        });
    }
    if n > MAX_SAMPLES {
        return Err(IdentifyError::TooLong { max: MAX_SAMPLES });
    }
    if let Some(row) = t.iter().position(|v| !v.is_finite()) {
        return Err(IdentifyError::NotANumber {
            row: row + 2,
            column: "t".into(),
            text: format!("{}", t[row]),
        });
    }
    check_magnitude(t, "t", MAX_TIME, "s")?;
    for k in 1..n {
        if t[k] <= t[k - 1] {
            return Err(IdentifyError::TimeNotIncreasing {
                row: k + 2,
                previous: t[k - 1],
                time: t[k],
            });
        }
    }
    let sample_time = (t[n - 1] - t[0]) / (n - 1) as f64;
    for k in 1..n {
        let step = t[k] - t[k - 1];
        if (step - sample_time).abs() > 0.1 * sample_time {
            return Err(IdentifyError::Unequal {
                row: k + 2,
                step,
                sample_time,
            });
        }
    }
    if !(1e-7..=1.0).contains(&sample_time) {
        return Err(IdentifyError::SampleTime(sample_time));
    }
    Ok(sample_time)
}

/// A checked record, uniformly sampled.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// the sample time (s)
    pub sample_time: f64,
    /// the commanded force per sample (N)
    pub u: Vec<f64>,
    /// the measured position per sample (m)
    pub y: Vec<f64>,
    /// the reference per sample (m)
    pub r: Option<Vec<f64>>,
    /// the samples marked saturated (a 0/1 column) or clipped (a run at the input's
    /// extreme): the fit leaves their rows out ([`Record::excluded`])
    pub saturated: Vec<bool>,
    /// the axis of the `geso simulate` trace it was read from ([`Columns::trace_axis`])
    pub axis: Option<String>,
}

impl Record {
    /// Reads a CSV (lines starting with `#` are comments) and checks it ([`Record::new`]).
    pub fn from_csv(text: &str, columns: Option<&Columns>) -> Result<Self, IdentifyError> {
        Self::from_csv_axis(text, columns, None)
    }

    /// [`Record::from_csv`] of a trace's axis `axis` (when `columns` is `None`).
    pub fn from_csv_axis(
        text: &str,
        columns: Option<&Columns>,
        axis: Option<&str>,
    ) -> Result<Self, IdentifyError> {
        let mut cols = None;
        let data = read_csv(text, |header| {
            let c = match columns {
                Some(c) => c.clone(),
                None => Columns::detect_axis(header, axis)?,
            };
            let mut names = vec![c.t.clone(), c.u.clone(), c.y.clone()];
            names.extend(c.r.clone());
            names.extend(c.saturated.clone());
            cols = Some(c);
            Ok(names)
        })?;
        let cols = cols.expect("read_csv picked the columns");
        let mut data = data.into_iter();
        let (t, u, y) = (
            data.next().unwrap_or_default(),
            data.next().unwrap_or_default(),
            data.next().unwrap_or_default(),
        );
        let r = cols.r.as_ref().map(|_| data.next().unwrap_or_default());
        let mut record = Self::new(&t, u, y, r)?;
        record.axis = cols.trace_axis().map(str::to_string);
        match &cols.saturated {
            Some(name) => record.with_saturated(&data.next().unwrap_or_default(), name),
            None => Ok(record),
        }
    }

    /// The record with the samples a 0/1 column `name` marks (any value but 0) saturated:
    /// their rows are left out of the fit ([`Record::saturated`]), refused only when fewer
    /// than [`MIN_SAMPLES`] usable samples remain.
    pub fn with_saturated(mut self, flags: &[f64], name: &str) -> Result<Self, IdentifyError> {
        if flags.len() != self.len() {
            return Err(IdentifyError::Columns(format!(
                "the column {name:?} has {} rows, the record {}",
                flags.len(),
                self.len()
            )));
        }
        if let Some(row) = flags.iter().position(|f| !f.is_finite()) {
            return Err(IdentifyError::NotANumber {
                row: row + 2,
                column: name.to_string(),
                text: format!("{}", flags[row]),
            });
        }
        for (s, &f) in self.saturated.iter_mut().zip(flags) {
            *s |= f != 0.0;
        }
        self.check_usable(&format!("column {name:?} marks them saturated"))?;
        Ok(self)
    }

    /// The samples whose rows the fit leaves out: a saturated sample (flagged, or clipped)
    /// and the [`SATURATION_MARGIN`] samples after it.
    pub fn excluded(&self) -> Vec<bool> {
        let mut out = vec![false; self.len()];
        let mut left = 0;
        for (o, &s) in out.iter_mut().zip(&self.saturated) {
            if s {
                left = SATURATION_MARGIN + 1;
            }
            if left > 0 {
                *o = true;
                left -= 1;
            }
        }
        out
    }

    /// The saturated samples (flagged or clipped).
    pub fn saturated_count(&self) -> usize {
        self.saturated.iter().filter(|&&s| s).count()
    }

    fn check_usable(&self, why: &str) -> Result<(), IdentifyError> {
        let excluded = self.excluded();
        let left = excluded.iter().filter(|&&x| !x).count();
        if left < MIN_SAMPLES {
            let first = self.saturated.iter().position(|&s| s).unwrap_or(0);
            return Err(IdentifyError::Saturated {
                row: first + 2,
                why: format!(
                    "{} of {} samples are saturated or clipped ({why}); without them and the {SATURATION_MARGIN} samples after each, {left} remain, fewer than the {MIN_SAMPLES} an identification needs: lower the experiment's amplitude or raise the force limit",
                    self.saturated_count(),
                    self.len()
                ),
            });
        }
        Ok(())
    }

    /// Checks the samples: at least [`MIN_SAMPLES`], time increasing in equal steps (within
    /// 10 %, the rounding of a printed time), an input that varies, a sensor that moves
    /// where the input does. A run of [`CLIP_RUN`] or more equal samples at the input's
    /// extreme counts as clipped: saturated, left out of the fit ([`Record::excluded`]),
    /// refused only when fewer than [`MIN_SAMPLES`] usable samples remain.
    pub fn new(
        t: &[f64],
        u: Vec<f64>,
        y: Vec<f64>,
        r: Option<Vec<f64>>,
    ) -> Result<Self, IdentifyError> {
        let n = t.len();
        if n < MIN_SAMPLES {
            return Err(IdentifyError::TooShort {
                samples: n,
                min: MIN_SAMPLES,
            });
        }
        let lengths = [u.len(), y.len(), r.as_ref().map_or(n, Vec::len)];
        if lengths.iter().any(|&l| l != n) {
            return Err(IdentifyError::Columns(format!(
                "the columns have different lengths: t {n}, u {}, y {}{}",
                lengths[0],
                lengths[1],
                r.as_ref()
                    .map(|r| format!(", r {}", r.len()))
                    .unwrap_or_default()
            )));
        }
        let all = [Some(&u[..]), Some(&y[..]), r.as_deref()];
        for (name, col) in ["u", "y", "r"].iter().zip(all) {
            if let Some(row) = col.and_then(|c| c.iter().position(|v| !v.is_finite())) {
                return Err(IdentifyError::NotANumber {
                    row: row + 2,
                    column: name.to_string(),
                    text: format!("{}", col.unwrap()[row]),
                });
            }
        }
        let sample_time = check_time(t)?;
        check_magnitude(&u, "u", MAX_FORCE, "N")?;
        check_magnitude(&y, "y", MAX_POSITION, "m")?;
        if let Some(r) = &r {
            check_magnitude(r, "r", MAX_POSITION, "m")?;
        }
        let (lo, hi) = range(&u);
        if hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
            return Err(IdentifyError::NoExcitation(format!(
                "the input is constant ({}): nothing moves the axis to identify it",
                observer_design::limits::num(lo)
            )));
        }
        let mut saturated = vec![false; n];
        for extreme in [hi, lo] {
            mark_runs(&u, extreme, CLIP_RUN, &mut saturated);
        }
        let (ylo, yhi) = range(&y);
        if yhi == ylo {
            return Err(IdentifyError::Stuck(format!(
                "the position is {} in every sample",
                observer_design::limits::num(ylo)
            )));
        }
        check_not_stuck(&u, &y, hi - lo)?;
        let record = Self {
            sample_time,
            u,
            y,
            r,
            saturated,
            axis: None,
        };
        record.check_usable(&format!(
            "the input stays at its extreme {} or {} for {CLIP_RUN} or more samples: clipped",
            observer_design::limits::num(hi),
            observer_design::limits::num(lo)
        ))?;
        Ok(record)
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// Never: a record has at least [`MIN_SAMPLES`].
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }
}

fn range(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)))
}

/// Marks every run of `run` or more consecutive samples equal to `value`.
fn mark_runs(v: &[f64], value: f64, run: usize, marks: &mut [bool]) {
    let mut start = 0;
    for k in 0..=v.len() {
        if k < v.len() && v[k] == value {
            continue;
        }
        if k - start >= run {
            marks[start..k].iter_mut().for_each(|m| *m = true);
        }
        start = k + 1;
    }
}

/// A sensor stuck at one value: a stretch of at least 50 samples and 5 % of the record in
/// which the position never changes while the input sweeps more than half its whole range.
fn check_not_stuck(u: &[f64], y: &[f64], u_range: f64) -> Result<(), IdentifyError> {
    let min_len = 50.max(y.len() / 20);
    let mut start = 0;
    while start < y.len() {
        let mut end = start + 1;
        let (mut lo, mut hi) = (u[start], u[start]);
        while end < y.len() && y[end] == y[start] {
            lo = lo.min(u[end]);
            hi = hi.max(u[end]);
            end += 1;
        }
        if end - start >= min_len && hi - lo > 0.5 * u_range {
            return Err(IdentifyError::Stuck(format!(
                "the position stays at {} over rows {}..={} while the input sweeps {} of its range {}",
                observer_design::limits::num(y[start]),
                start + 2,
                end + 1,
                observer_design::limits::num(hi - lo),
                observer_design::limits::num(u_range)
            )));
        }
        start = end;
    }
    Ok(())
}
