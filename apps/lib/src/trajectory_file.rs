//! A reference trajectory from a CSV file, for [`crate::sampled_loop::run_plant`] and
//! `geso simulate --trajectory`.
//!
//! The first line names the columns; every other line is one row of numbers. Column `t` is
//! the time (s, from 0, increasing); for each axis of the plant (named by
//! [`crate::plant::Plant::axis_name`]: `x`, `y`, `phi` for the stage) column `<axis>` is the
//! position (m or rad, in [-1, 1]), `<axis>_vel` the velocity and `<axis>_acc` the
//! acceleration, both optional (an acceleration needs the velocity). An axis without a
//! column stays at 0; at least one axis must have one. Columns may come in any order; an
//! unknown column is an error that suggests the nearest known name. At most
//! [`MAX_ROWS`] rows. The rows are interpolated as [`stage_model::tabulated`] documents:
//! quintic or cubic Hermite where velocities are given, otherwise the cubic spline through
//! the positions at rest at both ends; before the first row and after the last the reference
//! rests there.
//!
//! ```
//! use geso::trajectory_file::parse;
//! use stage_model::trajectory::Trajectory;
//! let csv = "t,q\n0,0\n0.1,0.001\n0.2,0.002\n0.3,0.002\n";
//! let r = parse(csv.as_bytes(), &["q".to_string()]).unwrap();
//! assert!((r.motion(0.2)[0][0] - 0.002).abs() < 1e-15);
//! let typo = parse("t,qq\n0,0\n1,0\n".as_bytes(), &["q".to_string()]).unwrap_err();
//! assert_eq!(typo.to_string(), "unknown column \"qq\" (did you mean \"q\"?)");
//! ```

pub use stage_model::tabulated::MAX_ROWS;
use stage_model::tabulated::{AxisTable, TableError, Tabulated};

/// Why a trajectory file cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryFileError {
    /// the CSV itself (quoting, a row with another number of fields, I/O)
    #[error("{0}")]
    Csv(String),
    /// a column the format does not know
    #[error("unknown column {name:?}{}", suggestion.as_ref().map(|s| format!(" (did you mean {s:?}?)")).unwrap_or_default())]
    UnknownColumn {
        /// the column
        name: String,
        /// the nearest known column, if one is close
        suggestion: Option<String>,
    },
    /// a column given twice
    #[error("column {0:?} appears twice")]
    Duplicate(String),
    /// no `t` column
    #[error("no column \"t\" (the time in s)")]
    NoTime,
    /// a field that is not a number
    #[error("row {row}, column {column:?}: {text:?} is not a number")]
    NotANumber {
        /// the line of the file (1 = the header)
        row: usize,
        /// the column
        column: String,
        /// the field
        text: String,
    },
    /// more rows than [`MAX_ROWS`]
    #[error("more than {MAX_ROWS} rows")]
    TooManyRows,
    /// the rows do not make a reference
    #[error(transparent)]
    Table(#[from] TableError),
}

/// The nearest of `known` to `name` when it is close (Jaro-Winkler similarity >= 0.8).
pub fn suggest<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> Option<String> {
    known
        .into_iter()
        .map(|k| (strsim::jaro_winkler(name, k), k))
        .filter(|(s, _)| *s >= 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, k)| k.to_string())
}

/// Where a column's values go.
#[derive(Clone, Copy)]
enum Slot {
    Time,
    /// axis, derivative 0..=2
    Axis(usize, usize),
}

/// Reads a trajectory for a plant with the axes `axis_names` (1..=3 of them).
pub fn parse(
    reader: impl std::io::Read,
    axis_names: &[String],
) -> Result<Tabulated, TrajectoryFileError> {
    let csv_error = |e: csv::Error| TrajectoryFileError::Csv(e.to_string());
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(reader);
    let known: Vec<(String, Slot)> = std::iter::once(("t".to_string(), Slot::Time))
        .chain(axis_names.iter().take(3).enumerate().flat_map(|(a, n)| {
            [
                (n.clone(), Slot::Axis(a, 0)),
                (format!("{n}_vel"), Slot::Axis(a, 1)),
                (format!("{n}_acc"), Slot::Axis(a, 2)),
            ]
        }))
        .collect();
    let headers = rd.headers().map_err(csv_error)?.clone();
    let mut slots = Vec::with_capacity(headers.len());
    for (i, h) in headers.iter().enumerate() {
        let Some((_, slot)) = known.iter().find(|(k, _)| k == h) else {
            return Err(TrajectoryFileError::UnknownColumn {
                name: h.to_string(),
                suggestion: suggest(h, known.iter().map(|(k, _)| k.as_str())),
            });
        };
        if headers.iter().take(i).any(|earlier| earlier == h) {
            return Err(TrajectoryFileError::Duplicate(h.to_string()));
        }
        slots.push(*slot);
    }
    if !slots.iter().any(|s| matches!(s, Slot::Time)) {
        return Err(TrajectoryFileError::NoTime);
    }
    let mut t = Vec::new();
    let mut columns: [[Option<Vec<f64>>; 3]; 3] = Default::default();
    for (a, d) in slots.iter().filter_map(|s| match s {
        Slot::Axis(a, d) => Some((*a, *d)),
        Slot::Time => None,
    }) {
        columns[a][d] = Some(Vec::new());
    }
    for (line, record) in rd.records().enumerate() {
        let record = record.map_err(csv_error)?;
        if t.len() >= MAX_ROWS {
            return Err(TrajectoryFileError::TooManyRows);
        }
        for (field, (slot, name)) in record.iter().zip(slots.iter().zip(headers.iter())) {
            let value: f64 = field.parse().map_err(|_| TrajectoryFileError::NotANumber {
                row: line + 2,
                column: name.to_string(),
                text: field.chars().take(40).collect(),
            })?;
            match slot {
                Slot::Time => t.push(value),
                Slot::Axis(a, d) => columns[*a][*d]
                    .as_mut()
                    .expect("a column for every slot")
                    .push(value),
            }
        }
    }
    let axes = columns.map(|[p, v, acc]| {
        if p.is_none() && (v.is_some() || acc.is_some()) {
            // a velocity without the position: refused below as a missing position column
            return Some(AxisTable {
                position: Vec::new(),
                velocity: v,
                acceleration: acc,
            });
        }
        p.map(|position| AxisTable {
            position,
            velocity: v,
            acceleration: acc,
        })
    });
    Ok(Tabulated::new(t, axes)?)
}
