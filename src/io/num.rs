//! How numbers are printed in every CSV and message: Rust's shortest
//! round-trip form, switching to scientific notation for very large and very
//! small magnitudes, like Python's `repr`. Plain `{}` never switches (1e300
//! prints as 301 digits, a subnormal as 300 zeros), while `{:e}` everywhere
//! would rewrite every ordinary number. Both forms are shortest round-trip,
//! so `parse::<f64>()` gives back the same bits either way.
//!
//! Why not `ryu`: std already prints the shortest digits; only the switch was
//! missing, and std's form keeps every file that never held an extreme value
//! byte-identical to what earlier versions wrote (`1` stays `1`, not `1.0`).

use std::fmt;

/// Magnitudes at or above this print in scientific notation.
pub const SCI_ABOVE: f64 = 1e16;
/// Nonzero magnitudes below this print in scientific notation.
pub const SCI_BELOW: f64 = 1e-5;

/// Display wrapper: `format!("{}", Num(x))`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let a = x.abs();
        if x.is_finite() && a != 0.0 && !(SCI_BELOW..SCI_ABOVE).contains(&a) {
            write!(f, "{x:e}")
        } else {
            write!(f, "{x}")
        }
    }
}

/// `Num(x).to_string()`.
pub fn num(x: f64) -> String {
    Num(x).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn switches_to_scientific_at_the_extremes_only() {
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(-2.5e-300), "-2.5e-300");
        assert_eq!(num(5e-324), "5e-324");
        assert_eq!(num(1e16), "1e16");
        assert_eq!(num(9999999999999998.0), "9999999999999998");
        assert_eq!(num(1e-5), "0.00001");
        assert_eq!(num(9.9e-6), "9.9e-6");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(-0.0), "-0");
        assert_eq!(num(1.0), "1");
        assert_eq!(num(0.9555555555555557), "0.9555555555555557");
        assert_eq!(num(f64::INFINITY), "inf");
        assert_eq!(num(f64::NAN), "NaN");
    }

    #[test]
    fn round_trips_bit_for_bit() {
        // A spread of magnitudes, signs and subnormals from a fixed generator.
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..200_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let x = f64::from_bits(s);
            if x.is_nan() {
                continue;
            }
            let t = num(x);
            assert_eq!(t.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{t}");
            assert!(t.len() <= 24, "{t} is not short");
        }
    }
}
