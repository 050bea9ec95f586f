//! Parameter checks for the laws' `problems` functions, worded like the
//! scene validator's (tests and users see one style of message).

/// (field, message) pairs a law reports; the loader locates each at `slot.field`.
pub type Problems = Vec<(&'static str, String)>;

fn finite(p: &mut Problems, field: &'static str, v: f64) -> bool {
    if v.is_finite() {
        true
    } else {
        p.push((field, format!("must be a finite number, got {v}")));
        false
    }
}

/// v > 0.
pub fn positive(p: &mut Problems, field: &'static str, v: f64, unit: &str) {
    if finite(p, field, v) && v <= 0.0 {
        p.push((field, format!("must be > 0 {unit}, got {v}")));
    }
}

/// v ≥ 0.
pub fn non_negative(p: &mut Problems, field: &'static str, v: f64, unit: &str) {
    if finite(p, field, v) && v < 0.0 {
        p.push((field, format!("must be ≥ 0 {unit}, got {v}")));
    }
}

/// v in (lo, hi] (`lo_open`) or [lo, hi].
pub fn in_range(p: &mut Problems, field: &'static str, v: f64, lo: f64, hi: f64, lo_open: bool) {
    if !finite(p, field, v) {
        return;
    }
    let ok = if lo_open { v > lo } else { v >= lo } && v <= hi;
    if !ok {
        let l = if lo_open { "(" } else { "[" };
        p.push((field, format!("must be in {l}{lo}, {hi}], got {v}")));
    }
}

/// v in the open interval (lo, hi).
pub fn in_open(p: &mut Problems, field: &'static str, v: f64, lo: f64, hi: f64) {
    if finite(p, field, v) && !(v > lo && v < hi) {
        p.push((field, format!("must be in ({lo}, {hi}), got {v}")));
    }
}
