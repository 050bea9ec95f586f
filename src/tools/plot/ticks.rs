//! Tick values and labels: compact numbers without float noise, 10ⁿ on
//! wide log axes, and the log axis itself, whose tick choice replaces
//! plotters' (see [`LogAxis`]). Separate because axis labelling is the one
//! part of a chart that is pure text and arithmetic.

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};

use super::figure::AxisSpec;

/// Compact tick label: up to 6 significant digits, no float noise, and
/// exponent notation for very large or small magnitudes.
pub(super) fn format_tick(v: f64, zero_below: f64) -> String {
    if v.abs() < zero_below || v == 0.0 {
        return "0".to_string();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        format_sig(v, 6)
    } else {
        let s = format!("{v:.5e}");
        match s.split_once('e') {
            Some((mantissa, exp)) => {
                let mantissa = trim_zeros(mantissa);
                format!("{mantissa}e{exp}")
            }
            None => s,
        }
    }
}

/// Fixed-point rendering of `v` with `sig` significant digits, trailing
/// zeros removed.
pub(super) fn format_sig(v: f64, sig: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let magnitude = v.abs().log10().floor() as i32;
    let decimals = (sig - 1 - magnitude).clamp(0, 17) as usize;
    trim_zeros(&format!("{v:.decimals$}")).to_string()
}

pub(super) fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// Log-axis tick label: with three or more decades visible only decades are
/// ticked (see [`log_ticks`]) and shown as 10ⁿ; narrower axes carry 1-2-5
/// multiples, shown as plain numbers.
pub(super) fn format_log_tick(v: f64, decades_visible: usize) -> String {
    if decades_visible >= 3 && v > 0.0 {
        let k = v.log10().round();
        if (v / 10f64.powf(k) - 1.0).abs() < 1e-9 {
            return format!("10{}", superscript(k as i64));
        }
    }
    format_tick(v, 0.0)
}

/// Number of powers of ten within `[lo, hi]`.
pub(super) fn decades_in(lo: f64, hi: f64) -> usize {
    let first = lo.log10().ceil();
    let last = hi.log10().floor();
    if last >= first {
        (last - first) as usize + 1
    } else {
        0
    }
}

pub(super) fn superscript(n: i64) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s: String = n
        .unsigned_abs()
        .to_string()
        .chars()
        .map(|c| DIGITS[c.to_digit(10).unwrap_or(0) as usize])
        .collect();
    if n < 0 {
        s.insert(0, '⁻');
    }
    s
}

/// Logarithmic axis with our own tick choice. plotters' log coordinate labels
/// every 1…9 multiple on narrow ranges, repeats the decade that closes each
/// run of multiples (drawing its label twice), and has no ticks at all on a
/// range without a power of ten.
pub(super) struct LogAxis {
    pub(super) lo: f64,
    pub(super) hi: f64,
}

impl LogAxis {
    pub(super) fn new(axis: AxisSpec) -> Self {
        Self {
            lo: axis.lo,
            hi: axis.hi,
        }
    }
}

impl Ranged for LogAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (a, b) = (self.lo.log10(), self.hi.log10());
        // Non-positive values (clipped error bars) go to the bottom edge.
        let t = (value.max(f64::MIN_POSITIVE).log10() - a) / (b - a);
        let pixels = f64::from(limit.1 - limit.0) * t;
        // Far off-chart values are clamped so the i32 cast cannot wrap.
        limit.0 + pixels.clamp(-1e6, 1e6).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        log_ticks(
            self.lo,
            self.hi,
            hint.weight().allow_light_points(),
            hint.max_num_points(),
        )
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// Tick values on a log axis over `[lo, hi]`, ascending and unique.
/// Labelled (bold) ticks: decades when at least three are visible, else the
/// 1-2-5 multiples; decades are thinned to at most `max_points`. Light ticks
/// (grid only): every 1…9 multiple while that stays below 120 lines.
pub(super) fn log_ticks(lo: f64, hi: f64, light: bool, max_points: usize) -> Vec<f64> {
    let multiples = |set: &[u32]| -> Vec<f64> {
        let first = lo.log10().floor() as i32;
        let last = hi.log10().ceil() as i32;
        let mut out = Vec::new();
        for k in first..=last {
            for &m in set {
                // Dividing by an exact power of ten keeps 0.3 from coming
                // out as 0.30000000000000004.
                let v = if k >= 0 {
                    f64::from(m) * 10f64.powi(k)
                } else {
                    f64::from(m) / 10f64.powi(-k)
                };
                if v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12) {
                    out.push(v);
                }
            }
        }
        out
    };
    if light {
        let all = multiples(&[1, 2, 3, 4, 5, 6, 7, 8, 9]);
        if all.len() <= 120 {
            return all;
        }
    }
    if decades_in(lo, hi) >= 3 {
        let decades = multiples(&[1]);
        let stride = decades.len().div_ceil(max_points.max(1)).max(1);
        decades.into_iter().step_by(stride).collect()
    } else {
        multiples(&[1, 2, 5])
    }
}

pub(super) fn tick_formatter(axis: AxisSpec) -> impl Fn(&f64) -> String {
    // Ticks computed as multiples of a step can land at ±1e-17 instead of 0.
    let zero_below = 1e-9 * (axis.hi - axis.lo).abs();
    let decades = if axis.log {
        decades_in(axis.lo, axis.hi)
    } else {
        0
    };
    move |v: &f64| {
        if axis.log {
            format_log_tick(*v, decades)
        } else {
            format_tick(*v, zero_below)
        }
    }
}
