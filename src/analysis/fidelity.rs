//! Cumulative fragment-mass distributions and the fidelity parameter of
//! Schwartz, Michel & Richardson (2013), Eq. 6:
//!
//! ```text
//! A = ∫₀¹ |F(m) − G(m)| dm,     G(m) = Σ_{g_i ≤ m} g_i
//! ```
//!
//! where F is the simulated and G the experimental cumulative distribution
//! over fragment mass fractions g_i = m_i / M_t. Both are right-continuous
//! step functions, so the integral is evaluated exactly as a sum over the
//! merged breakpoints rather than by quadrature: no resolution parameter, and
//! A(F, F) is exactly zero.
//!
//! Also here: the reader for the experiment's fragment table
//! (`data/experiment1_fragments.csv`).

use std::path::Path;

use thiserror::Error;

use crate::io::csv::{Csv, CsvError, Options};

/// A mass fraction outside [0, 1] or not a number.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{list} mass fraction #{index} is {value}: {reason}")]
pub struct FractionError {
    /// Which list it came from ("simulation", "experiment", ...).
    pub list: &'static str,
    /// Position in that list.
    pub index: usize,
    /// The value.
    pub value: f64,
    /// What is wrong with it.
    pub reason: &'static str,
}

/// Checks that every fraction is finite and in [0, 1]. `list` names the list
/// in the error message.
pub fn validate_fractions(list: &'static str, fractions: &[f64]) -> Result<(), FractionError> {
    for (index, &value) in fractions.iter().enumerate() {
        let reason = if !value.is_finite() {
            "not a finite number"
        } else if value < 0.0 {
            "negative"
        } else if value > 1.0 {
            "greater than 1"
        } else {
            continue;
        };
        return Err(FractionError {
            list,
            index,
            value,
            reason,
        });
    }
    Ok(())
}

fn sorted(fractions: &[f64]) -> Vec<f64> {
    let mut v = fractions.to_vec();
    v.sort_by(f64::total_cmp);
    v
}

/// The jumps of G(m): one `(m, G(m))` per distinct fraction, ascending in m,
/// with equal fractions merged into one jump. G is 0 left of the first jump
/// and holds each value up to the next one (right-continuous).
pub fn cumulative_steps(fractions: &[f64]) -> Result<Vec<(f64, f64)>, FractionError> {
    validate_fractions("fragment", fractions)?;
    let mut steps: Vec<(f64, f64)> = Vec::new();
    let mut total = 0.0;
    for g in sorted(fractions) {
        total += g;
        match steps.last_mut() {
            Some(last) if last.0 == g => last.1 = total,
            _ => steps.push((g, total)),
        }
    }
    Ok(steps)
}

/// G(m) = Σ_{g_i ≤ m} g_i, summed in ascending order of g_i so that it agrees
/// bit-for-bit with [`cumulative_steps`].
pub fn cumulative_at(fractions: &[f64], m: f64) -> f64 {
    sorted(fractions).into_iter().filter(|&g| g <= m).sum()
}

/// Fidelity parameter A = ∫₀¹ |F(m) − G(m)| dm between the simulated
/// fractions `sim` (F) and the experimental fractions `exp` (G). Lower is
/// better; 0 means identical distributions.
///
/// Neither list has to sum to 1 (experimental tables are rounded and may miss
/// dust), and either may be empty (G ≡ 0).
pub fn fidelity(sim: &[f64], exp: &[f64]) -> Result<f64, FractionError> {
    validate_fractions("simulation", sim)?;
    validate_fractions("experiment", exp)?;
    let a = sorted(sim);
    let b = sorted(exp);
    let (mut i, mut j) = (0, 0);
    let (mut fa, mut fb) = (0.0, 0.0);
    let mut x = 0.0;
    let mut area = 0.0;
    loop {
        // Absorb every jump at or before x: right-continuity.
        while i < a.len() && a[i] <= x {
            fa += a[i];
            i += 1;
        }
        while j < b.len() && b[j] <= x {
            fb += b[j];
            j += 1;
        }
        let next = a
            .get(i)
            .copied()
            .unwrap_or(1.0)
            .min(b.get(j).copied().unwrap_or(1.0));
        area += (fa - fb).abs() * (next - x);
        if next >= 1.0 {
            return Ok(area);
        }
        x = next;
    }
}

/// Problems reading an experimental fragment table. Every variant names the
/// file and, where there is one, the 1-based line.
#[derive(Debug, Error)]
pub enum ExperimentError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// File name.
        file: String,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Only comments and blank lines.
    #[error("{file}: no header row (expected e.g. `fragment,beads,mass_fraction`)")]
    MissingHeader {
        /// File name.
        file: String,
    },
    /// The header does not name a `mass_fraction` column.
    #[error("{file}:{line}: header has no `mass_fraction` column (found: {columns})")]
    MissingColumn {
        /// File name.
        file: String,
        /// Line of the header.
        line: usize,
        /// The column names that were found.
        columns: String,
    },
    /// A data row too short to reach the `mass_fraction` column.
    #[error("{file}:{line}: row has {found} fields but `mass_fraction` is field {needed}")]
    MissingField {
        /// File name.
        file: String,
        /// Line of the row.
        line: usize,
        /// Fields in the row.
        found: usize,
        /// 1-based position of the `mass_fraction` column.
        needed: usize,
    },
    /// The `mass_fraction` field does not parse as a finite number.
    #[error("{file}:{line}: mass_fraction `{text}` is not a finite number")]
    NotANumber {
        /// File name.
        file: String,
        /// Line of the row.
        line: usize,
        /// The field as written.
        text: String,
    },
    /// A negative fraction.
    #[error("{file}:{line}: mass_fraction {value} is negative")]
    Negative {
        /// File name.
        file: String,
        /// Line of the row.
        line: usize,
        /// The value.
        value: f64,
    },
    /// A fraction above 1: bigger than the whole target.
    #[error("{file}:{line}: mass_fraction {value} is greater than 1")]
    AboveOne {
        /// File name.
        file: String,
        /// Line of the row.
        line: usize,
        /// The value.
        value: f64,
    },
    /// The fractions add up to clearly more than the target mass, which no
    /// rounding of the table can explain.
    #[error("{file}: mass fractions sum to {sum}, more than 1 + {SUM_TOLERANCE}")]
    SumAboveOne {
        /// File name.
        file: String,
        /// The sum.
        sum: f64,
    },
    /// Text the CSV parser cannot read.
    #[error("{file}:{line}: {message}")]
    Malformed {
        /// File name.
        file: String,
        /// Line where the problem is.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A header but no data rows.
    #[error("{file}: no fragments listed after the header on line {header_line}")]
    Empty {
        /// File name.
        file: String,
        /// Line of the header.
        header_line: usize,
    },
}

/// Slack on Σg ≤ 1: tables print fractions to ~6 digits, so their sum can
/// overshoot 1 by rounding, but not by this much.
pub const SUM_TOLERANCE: f64 = 1e-3;

/// Reads the experiment's fragment mass fractions from a CSV file (through
/// `io::csv`): `#` comment lines and blank lines are skipped, the first
/// other line is the header, and the `mass_fraction` column is found by
/// name.
pub fn read_experiment_fragments(path: &Path) -> Result<Vec<f64>, ExperimentError> {
    let file = path.display().to_string();
    // Regular files only: a FIFO here would block the end of a run forever.
    let bytes =
        crate::io::paths::read_regular(path, 256 << 20).map_err(|e| ExperimentError::Io {
            file: file.clone(),
            source: std::io::Error::other(e),
        })?;
    let text = String::from_utf8(bytes).map_err(|e| ExperimentError::Io {
        file: file.clone(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })?;
    parse_experiment_fragments(&text, &file)
}

/// Parses the CSV text of a fragment table; `file` is only used in error
/// messages. See [`read_experiment_fragments`].
pub fn parse_experiment_fragments(text: &str, file: &str) -> Result<Vec<f64>, ExperimentError> {
    let table = Csv::parse(Path::new(file), text, Options::LENIENT).map_err(|e| match e {
        CsvError::Empty { .. } => ExperimentError::MissingHeader {
            file: file.to_string(),
        },
        CsvError::Malformed { line, message, .. } => ExperimentError::Malformed {
            file: file.to_string(),
            line,
            message,
        },
        other => ExperimentError::Malformed {
            file: file.to_string(),
            line: other.line().unwrap_or(0),
            message: other.to_string(),
        },
    })?;
    let file = file.to_string();
    let header_line = table.header_line;
    let Some(col) = table.col("mass_fraction") else {
        return Err(ExperimentError::MissingColumn {
            file,
            line: header_line,
            columns: table.header.join(", "),
        });
    };

    let mut fractions = Vec::new();
    for (line, fields) in &table.rows {
        let line = *line;
        let Some(field) = fields.get(col) else {
            return Err(ExperimentError::MissingField {
                file,
                line,
                found: fields.len(),
                needed: col + 1,
            });
        };
        let value = match field.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            _ => {
                return Err(ExperimentError::NotANumber {
                    file,
                    line,
                    text: field.clone(),
                });
            }
        };
        if value < 0.0 {
            return Err(ExperimentError::Negative { file, line, value });
        }
        if value > 1.0 {
            return Err(ExperimentError::AboveOne { file, line, value });
        }
        fractions.push(value);
    }
    if fractions.is_empty() {
        return Err(ExperimentError::Empty { file, header_line });
    }
    let sum: f64 = fractions.iter().sum();
    if sum > 1.0 + SUM_TOLERANCE {
        return Err(ExperimentError::SumAboveOne { file, sum });
    }
    Ok(fractions)
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = "\
# Impact experiment 1 ... comment lines start with '#'
fragment,beads,mass_fraction
1,46,0.511111
2,9,0.100000
";

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn parses_the_example() {
        let g = parse_experiment_fragments(EXAMPLE, "example.csv").unwrap();
        assert_eq!(g, vec![0.511111, 0.1]);
    }

    #[test]
    fn column_found_by_name_crlf_bom_and_blank_lines() {
        let text =
            "\u{feff}# c\r\n\r\n mass_fraction , beads\r\n0.25,2\r\n# mid comment\r\n0.5 ,4\r\n";
        let g = parse_experiment_fragments(text, "x.csv").unwrap();
        assert_eq!(g, vec![0.25, 0.5]);
    }

    #[test]
    fn parse_errors_name_file_line_and_problem() {
        let cases: [(&str, &str); 7] = [
            ("# only comments\n", "x.csv: no header row"),
            (
                "fragment,beads,mass\n1,2,0.5\n",
                "x.csv:1: header has no `mass_fraction`",
            ),
            (
                "#c\nfragment,beads,mass_fraction\n1,2,abc\n",
                "x.csv:3: mass_fraction `abc`",
            ),
            (
                "fragment,beads,mass_fraction\n1,2,0.1\n2,3,-0.2\n",
                "x.csv:3: mass_fraction -0.2 is negative",
            ),
            (
                "fragment,beads,mass_fraction\n1,2,1.5\n",
                "x.csv:2: mass_fraction 1.5 is greater than 1",
            ),
            (
                "fragment,beads,mass_fraction\n1,2\n",
                "x.csv:2: row has 2 fields",
            ),
            (
                "# c\nfragment,beads,mass_fraction\n# none\n",
                "x.csv: no fragments listed after the header on line 2",
            ),
        ];
        for (text, expected) in cases {
            let msg = parse_experiment_fragments(text, "x.csv")
                .unwrap_err()
                .to_string();
            assert!(
                msg.starts_with(expected),
                "{msg:?} should start with {expected:?}"
            );
        }
        let nan = parse_experiment_fragments("mass_fraction\nNaN\n", "x.csv").unwrap_err();
        assert!(matches!(nan, ExperimentError::NotANumber { line: 2, .. }));
        let sum = parse_experiment_fragments("mass_fraction\n0.7\n0.7\n", "x.csv").unwrap_err();
        assert!(matches!(sum, ExperimentError::SumAboveOne { .. }));
    }

    #[test]
    fn missing_file_names_the_file() {
        let err = read_experiment_fragments(Path::new("/nonexistent/frags.csv")).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("/nonexistent/frags.csv: cannot read")
        );
    }

    #[test]
    fn cumulative_steps_merge_equal_fractions() {
        let steps = cumulative_steps(&[0.5, 0.1, 0.1, 0.3]).unwrap();
        assert_eq!(steps.len(), 3);
        assert_eq!(steps[0], (0.1, 0.2));
        assert!(close(steps[1].1, 0.5) && steps[1].0 == 0.3);
        assert!(close(steps[2].1, 1.0) && steps[2].0 == 0.5);
        assert!(cumulative_steps(&[]).unwrap().is_empty());
        assert!(cumulative_steps(&[0.2, -0.1]).is_err());
    }

    #[test]
    fn cumulative_is_right_continuous() {
        let g = [0.2, 0.3, 0.5];
        assert_eq!(cumulative_at(&g, 0.0), 0.0);
        assert_eq!(cumulative_at(&g, 0.1999), 0.0);
        assert_eq!(cumulative_at(&g, 0.2), 0.2);
        assert_eq!(cumulative_at(&g, 0.3), 0.5);
        assert_eq!(cumulative_at(&g, 1.0), 1.0);
    }

    #[test]
    fn unbroken_target_closed_form() {
        let exp = parse_experiment_fragments(EXAMPLE, "example.csv").unwrap();
        let cases: [&[f64]; 4] = [
            &exp,                                 // does not sum to 1
            &[0.511111, 0.1, 0.2, 0.1, 0.088889], // sums to 1
            &[0.25; 4],                           // ties
            &[0.9, 0.01, 0.01, 0.01, 0.03, 0.04], // one big remnant
        ];
        for g in cases {
            let s1: f64 = g.iter().sum();
            let s2: f64 = g.iter().map(|x| x * x).sum();
            let a = fidelity(&[1.0], g).unwrap();
            assert!(close(a, s1 - s2), "A = {a}, Σg − Σg² = {}", s1 - s2);
        }
        // Against an empty experiment (G ≡ 0) the intact target scores 0,
        // because F only reaches 1 at m = 1, a set of measure zero.
        assert_eq!(fidelity(&[1.0], &[]).unwrap(), 0.0);
    }

    #[test]
    fn hand_computed_cases() {
        // F: jump of 0.5 at 0.5; G: jump of 0.25 at 0.25.
        // |F − G| = 0.25 on [0.25, 0.5) and |0.5 − 0.25| on [0.5, 1)
        // → A = 0.0625 + 0.125 = 0.1875.
        assert!(close(fidelity(&[0.5], &[0.25]).unwrap(), 0.1875));
        // F = {0.5, 0.5}: F = 0 on [0, .5), 1 on [.5, 1].
        // G = {0.25, 0.75}: G = 0 on [0, .25), .25 on [.25, .75), 1 after.
        // |F − G| = .25 on [.25,.5) + .75 on [.5,.75) = .0625 + .1875 = 0.25.
        assert!(close(fidelity(&[0.5, 0.5], &[0.25, 0.75]).unwrap(), 0.25));
        // Total disintegration into 10 dust grains vs. intact: Σg − Σg² = 0.9.
        assert!(close(fidelity(&[0.1; 10], &[1.0]).unwrap(), 0.9));
        // A zero-mass fragment changes nothing; F = 0.3 on [0.3, 1) → 0.21.
        assert!(close(fidelity(&[0.0, 0.3], &[]).unwrap(), 0.21));
        assert_eq!(
            fidelity(&[0.0, 0.3], &[]).unwrap(),
            fidelity(&[0.3], &[]).unwrap()
        );
    }

    #[test]
    fn symmetric_and_zero_on_self() {
        let f = [0.4, 0.2, 0.2, 0.1, 0.05, 0.05];
        let g = [0.511111, 0.1, 0.15, 0.05, 0.05];
        let ab = fidelity(&f, &g).unwrap();
        let ba = fidelity(&g, &f).unwrap();
        assert_eq!(ab, ba);
        assert!(ab > 0.0);
        assert_eq!(fidelity(&f, &f).unwrap(), 0.0);
        // Input order must not matter.
        let mut f_rev = f;
        f_rev.reverse();
        assert_eq!(fidelity(&f_rev, &g).unwrap(), ab);
    }

    #[test]
    fn fidelity_matches_brute_force_quadrature() {
        let f = [0.37, 0.21, 0.13, 0.13, 0.08, 0.05, 0.03];
        let g = [0.45, 0.2, 0.1, 0.1, 0.06, 0.04, 0.02, 0.01];
        let n = 200_000;
        let mut brute = 0.0;
        for k in 0..n {
            let m = (k as f64 + 0.5) / n as f64;
            brute += (cumulative_at(&f, m) - cumulative_at(&g, m)).abs() / n as f64;
        }
        let exact = fidelity(&f, &g).unwrap();
        assert!((exact - brute).abs() < 1e-4, "{exact} vs {brute}");
    }

    #[test]
    fn invalid_fractions_are_errors() {
        let e = fidelity(&[0.5, f64::NAN], &[0.5]).unwrap_err();
        assert_eq!((e.list, e.index), ("simulation", 1));
        let e = fidelity(&[0.5], &[1.2]).unwrap_err();
        assert_eq!((e.list, e.reason), ("experiment", "greater than 1"));
        assert!(fidelity(&[-0.1], &[]).is_err());
    }
}
