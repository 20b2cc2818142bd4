//! Observer pole sets: validation, parsing (`-3+4i`), and characteristic polynomials.
//!
//! A [`PoleSet`] is a list of continuous-time poles that is ready for design: every pole is
//! finite, strictly in the open left half plane, and complex poles come in conjugate pairs.
//! Its characteristic polynomial `p(s) = prod (s - s_i) = s^n + c_1 s^(n-1) + ... + c_n` is
//! expanded over real factors `(s + a)` and `(s^2 + 2 a s + a^2 + b^2)`; for a stable set all
//! factor coefficients are positive, so the expansion has no cancellation and every `c_k` is
//! accurate to a few ulps.
//!
//! ```
//! use observer_core::poles::PoleSet;
//! let p = PoleSet::bandwidth(3, 2.0).unwrap();          // (s + 2)^3
//! assert_eq!(p.char_poly(), vec![1.0, 6.0, 12.0, 8.0]);
//! let q = PoleSet::parse_list("-1, -3+4i, -3-4i").unwrap();
//! assert_eq!(q.char_poly(), vec![1.0, 7.0, 31.0, 25.0]);
//! ```

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// Errors in a pole specification.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PoleError {
    /// No poles were given.
    #[error("the pole list is empty")]
    Empty,
    /// A pole is NaN or infinite.
    #[error("pole {pole} is not finite")]
    NonFinite {
        /// the offending pole as text
        pole: String,
    },
    /// A pole is not in the open left half plane.
    #[error("pole {pole} is not stable: its real part must be < 0")]
    Unstable {
        /// the offending pole as text
        pole: String,
    },
    /// A complex pole has no conjugate partner.
    #[error("complex pole {pole} has no conjugate partner in the list")]
    Unpaired {
        /// the offending pole as text
        pole: String,
    },
    /// The text could not be read as a complex number.
    #[error(
        "cannot read {text:?} as a pole: write a real number like -3 or a complex one like -3+4i"
    )]
    Parse {
        /// the text
        text: String,
    },
    /// The bandwidth is not a positive finite number.
    #[error("bandwidth {value} must be a finite number > 0 (rad/s)")]
    Bandwidth {
        /// the bad value
        value: f64,
    },
    /// The number of poles does not match the observer order.
    #[error("{got} poles given, but the extended state has dimension {expected} (order m + 2)")]
    Count {
        /// poles needed
        expected: usize,
        /// poles given
        got: usize,
    },
}

/// Formats a complex pole like the CLI reads it (`-3+4i`).
pub fn format_pole(p: Complex64) -> String {
    use crate::limits::num;
    if p.im == 0.0 {
        num(p.re)
    } else if p.im > 0.0 {
        format!("{}+{}i", num(p.re), num(p.im))
    } else {
        format!("{}-{}i", num(p.re), num(-p.im))
    }
}

/// Reads one pole: `-3`, `-3.5e2`, `-3+4i`, `-3-4i`, `-4i`... (`j` works like `i`; spaces
/// are ignored). The text is read by `num_complex`'s parser (which also takes the
/// imaginary part first, `4i-3`); whether the pole is finite and stable is checked by
/// [`PoleSet::new`].
pub fn parse_pole(text: &str) -> Result<Complex64, PoleError> {
    let s: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    s.parse::<Complex64>().map_err(|_| PoleError::Parse {
        text: text.to_string(),
    })
}

/// A validated set of stable continuous-time poles, closed under conjugation.
///
/// ```
/// use observer_core::poles::PoleSet;
/// let p = PoleSet::parse_list("-300, -400+100i, -400-100i").unwrap();
/// assert_eq!((p.len(), p.alpha(), p.max_modulus()), (3, 300.0, 100.0f64.hypot(400.0)));
/// // (s + 300) (s^2 + 800 s + 170000), ascending after the leading 1
/// assert_eq!(PoleSet::bandwidth(2, 10.0).unwrap().char_poly(), vec![1.0, 20.0, 100.0]);
/// // an unstable pole or a missing conjugate is refused
/// assert!(PoleSet::parse_list("-1, 2").is_err());
/// assert!(PoleSet::parse_list("-1+1i").is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<[f64; 2]>", into = "Vec<[f64; 2]>")]
pub struct PoleSet {
    poles: Vec<Complex64>,
}

impl TryFrom<Vec<[f64; 2]>> for PoleSet {
    type Error = PoleError;
    fn try_from(v: Vec<[f64; 2]>) -> Result<Self, PoleError> {
        PoleSet::new(
            v.into_iter()
                .map(|[re, im]| Complex64::new(re, im))
                .collect(),
        )
    }
}

impl From<PoleSet> for Vec<[f64; 2]> {
    fn from(p: PoleSet) -> Self {
        p.poles.iter().map(|z| [z.re, z.im]).collect()
    }
}

impl PoleSet {
    /// Validates `poles`: non-empty, finite, real part < 0, complex poles paired with their
    /// conjugates (matched to a relative tolerance of 1e-12, then made exactly conjugate).
    /// The stored order is: real poles as given, then each pair as `(a + bi, a - bi)`.
    pub fn new(poles: Vec<Complex64>) -> Result<Self, PoleError> {
        if poles.is_empty() {
            return Err(PoleError::Empty);
        }
        for &p in &poles {
            if !p.re.is_finite() || !p.im.is_finite() {
                return Err(PoleError::NonFinite {
                    pole: format_pole(p),
                });
            }
            if p.re >= 0.0 {
                return Err(PoleError::Unstable {
                    pole: format_pole(p),
                });
            }
        }
        Ok(Self {
            poles: conjugate_ordered(&poles)?,
        })
    }

    /// `n` poles at `-w_o` (bandwidth parameterization), `w_o > 0` in rad/s.
    pub fn bandwidth(n: usize, w_o: f64) -> Result<Self, PoleError> {
        if !(w_o.is_finite() && w_o > 0.0) {
            return Err(PoleError::Bandwidth { value: w_o });
        }
        Self::new(vec![Complex64::new(-w_o, 0.0); n])
    }

    /// Parses a comma- or space-separated list such as `-1, -3+4i, -3-4i`.
    pub fn parse_list(text: &str) -> Result<Self, PoleError> {
        let poles = text
            .split([',', ';'])
            .flat_map(|s| s.split_whitespace())
            .filter(|s| !s.is_empty())
            .map(parse_pole)
            .collect::<Result<Vec<_>, _>>()?;
        Self::new(poles)
    }

    /// The poles.
    pub fn as_slice(&self) -> &[Complex64] {
        &self.poles
    }

    /// Number of poles.
    pub fn len(&self) -> usize {
        self.poles.len()
    }

    /// Always false (a pole set is never empty).
    pub fn is_empty(&self) -> bool {
        self.poles.is_empty()
    }

    /// Decay rate `alpha = min_i |Re s_i|`.
    pub fn alpha(&self) -> f64 {
        self.poles
            .iter()
            .map(|p| -p.re)
            .fold(f64::INFINITY, f64::min)
    }

    /// Largest pole modulus (used as the time scale of scaled coordinates).
    pub fn max_modulus(&self) -> f64 {
        self.poles.iter().map(|p| p.norm()).fold(0.0, f64::max)
    }

    /// Real factors of `p(s)`: `(1, a)` for `s + a`, `(2a, a^2 + b^2)` pairs as
    /// `[1, c1, c2]` quadratics. Returned as coefficient vectors, highest power first.
    pub fn real_factors(&self) -> Vec<Vec<f64>> {
        real_factors(&self.poles)
    }

    /// Monic characteristic polynomial `[1, c_1, ..., c_n]` (highest power first).
    pub fn char_poly(&self) -> Vec<f64> {
        char_poly_of(&self.poles)
    }

    /// Characteristic polynomial of the poles divided by `w`: `c_k / w^k`.
    pub fn char_poly_scaled(&self, w: f64) -> Vec<f64> {
        let scaled = Self {
            poles: self.poles.iter().map(|p| p / w).collect(),
        };
        scaled.char_poly()
    }
}

/// Orders `poles` as a [`PoleSet`] stores them (real poles as given, then each pair as
/// `(a + bi, a - bi)`), pairing each complex pole with its conjugate to a relative tolerance of
/// 1e-12 and making the pair exactly conjugate. No stability check: pole placement itself
/// works in either half plane.
pub fn conjugate_ordered(poles: &[Complex64]) -> Result<Vec<Complex64>, PoleError> {
    let mut real = Vec::new();
    let mut upper: Vec<Complex64> = Vec::new();
    let mut lower: Vec<Complex64> = Vec::new();
    for &p in poles {
        if p.im == 0.0 {
            real.push(p);
        } else if p.im > 0.0 {
            upper.push(p);
        } else {
            lower.push(p);
        }
    }
    let mut out = real;
    let mut used = vec![false; lower.len()];
    for &u in &upper {
        let tol = 1e-12 * u.norm();
        let partner = lower
            .iter()
            .enumerate()
            .find(|(k, l)| !used[*k] && (u.conj() - **l).norm() <= tol);
        match partner {
            Some((k, _)) => {
                used[k] = true;
                out.push(u);
                out.push(u.conj());
            }
            None => {
                return Err(PoleError::Unpaired {
                    pole: format_pole(u),
                })
            }
        }
    }
    if let Some(k) = used.iter().position(|u| !u) {
        return Err(PoleError::Unpaired {
            pole: format_pole(lower[k]),
        });
    }
    Ok(out)
}

/// Real factors of `prod (s - s_i)` for poles ordered by [`conjugate_ordered`]: `[1, -a]` for
/// a real pole `a`, `[1, -2 a, a^2 + b^2]` for a pair `a +- bi` (highest power first).
pub fn real_factors(poles: &[Complex64]) -> Vec<Vec<f64>> {
    let mut f = Vec::new();
    let mut k = 0;
    while k < poles.len() {
        let p = poles[k];
        if p.im == 0.0 {
            f.push(vec![1.0, -p.re]);
            k += 1;
        } else {
            f.push(vec![1.0, -2.0 * p.re, p.re * p.re + p.im * p.im]);
            k += 2;
        }
    }
    f
}

/// Monic `prod (s - s_i)` (`[1, c_1, ..., c_n]`) for poles ordered by
/// [`conjugate_ordered`], over their real factors.
pub fn char_poly_of(poles: &[Complex64]) -> Vec<f64> {
    let mut c = vec![1.0];
    for f in real_factors(poles) {
        c = poly_mul(&c, &f);
    }
    c
}

/// Product of two polynomials given highest power first.
pub fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_forms() {
        assert_eq!(parse_pole("-3+4i").unwrap(), Complex64::new(-3.0, 4.0));
        assert_eq!(parse_pole("-3-4j").unwrap(), Complex64::new(-3.0, -4.0));
        assert_eq!(
            parse_pole("-1e3-2.5e2i").unwrap(),
            Complex64::new(-1e3, -2.5e2)
        );
        assert_eq!(parse_pole("-2").unwrap(), Complex64::new(-2.0, 0.0));
        assert_eq!(parse_pole("-i").unwrap(), Complex64::new(0.0, -1.0));
        assert!(parse_pole("abc").is_err());
        // a complex pole needs its `i`: "-3+4" is neither a real nor a complex number
        assert!(matches!(parse_pole("-3+4"), Err(PoleError::Parse { .. })));
    }

    #[test]
    fn validation() {
        assert!(matches!(
            PoleSet::parse_list("-1, 2"),
            Err(PoleError::Unstable { .. })
        ));
        assert!(matches!(
            PoleSet::parse_list("-1+2i"),
            Err(PoleError::Unpaired { .. })
        ));
        assert!(matches!(PoleSet::parse_list(""), Err(PoleError::Empty)));
        assert!(matches!(
            PoleSet::bandwidth(3, f64::NAN),
            Err(PoleError::Bandwidth { .. })
        ));
        assert!(matches!(
            PoleSet::parse_list("-1, 0"),
            Err(PoleError::Unstable { .. })
        ));
    }

    #[test]
    fn chain_of_fifteen_is_exact() {
        let poles: Vec<_> = (1..=15).map(|k| Complex64::new(-(k as f64), 0.0)).collect();
        let c = PoleSet::new(poles).unwrap().char_poly();
        // unsigned Stirling numbers of the first kind |s(16, 16-k)|, exact integers
        assert_eq!(c[1], 120.0);
        assert_eq!(c[15], 1_307_674_368_000.0);
    }
}

#[cfg(test)]
mod parse_tests {
    use super::parse_pole;
    use num_complex::Complex64;

    #[test]
    fn the_documented_pole_syntax_reads_as_written() {
        let c = |re, im| Some(Complex64::new(re, im));
        for (text, want) in [
            ("-3", c(-3.0, 0.0)),
            ("-3.5e2", c(-350.0, 0.0)),
            ("-3+4i", c(-3.0, 4.0)),
            ("-3 - 4i", c(-3.0, -4.0)),
            ("-4i", c(0.0, -4.0)),
            ("-3+i", c(-3.0, 1.0)),
            ("-3-j", c(-3.0, -1.0)),
            ("-1e-3+2e+2i", c(-0.001, 200.0)),
            ("-3e-4i", c(0.0, -3e-4)),
            ("-3.+.5i", c(-3.0, 0.5)),
            ("", None),
            ("-3+", None),
            ("abc", None),
            ("--3", None),
            ("-3+4ii", None),
        ] {
            assert_eq!(parse_pole(text).ok(), want, "{text:?}");
        }
        assert_eq!(
            parse_pole("-3+4k").unwrap_err().to_string(),
            super::PoleError::Parse {
                text: "-3+4k".into()
            }
            .to_string()
        );
    }
}
