//! The progress bars of `run`, `resume` and `sweep`, and how rates print.
//!
//! One helper so every command shows progress the same way: a bar only on a
//! terminal (and never with `--quiet`), rates with an SI prefix and a unit
//! ("93.4k steps/s", never "93,363.9195/s").

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressState, ProgressStyle};

/// `x` with three significant digits and an SI prefix: 93363.9 → "93.4k".
pub fn si(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    // Promote before rounding could print "1000": 999.6 is "1.00k".
    let (v, prefix) = [(1e12, "T"), (1e9, "G"), (1e6, "M"), (1e3, "k")]
        .into_iter()
        .find(|(scale, _)| x.abs() >= 0.9995 * scale)
        .map_or((x, ""), |(scale, p)| (x / scale, p));
    let digits = match v.abs() {
        a if a >= 99.95 => 0,
        a if a >= 9.995 => 1,
        _ => 2,
    };
    format!("{v:.digits$}{prefix}")
}

/// A rate for people: `rate(93363.9, "steps")` → "93.4k steps/s".
pub fn rate(per_second: f64, unit: &str) -> String {
    format!("{} {unit}/s", si(per_second))
}

/// A run's bar: position is steps (or thousandths of the simulated time for
/// runs whose step varies); the rate is always in steps per second, counted
/// from where this invocation started (a resumed run does not claim the
/// steps it did not take).
pub struct StepBar {
    bar: ProgressBar,
    t0: Instant,
    step0: u64,
}

impl StepBar {
    /// `len` positions; `prefix` goes before the bar (e.g. a stage name).
    pub fn new(len: u64, quiet: bool, step0: u64) -> StepBar {
        let bar = if quiet || !std::io::stderr().is_terminal() {
            ProgressBar::hidden()
        } else {
            let b = ProgressBar::new(len);
            b.set_style(
                ProgressStyle::with_template("{bar:40.cyan/blue} {percent:>3}% {msg} ETA {eta}")
                    .expect("valid template"),
            );
            b
        };
        StepBar {
            bar,
            t0: Instant::now(),
            step0,
        }
    }
    /// Move to `pos`, saying the step, the simulated time and the rate.
    pub fn update(&self, pos: u64, step: u64, time: f64) {
        self.bar.set_position(pos);
        let dt = self.t0.elapsed().as_secs_f64();
        let r = if dt > 0.0 {
            step.saturating_sub(self.step0) as f64 / dt
        } else {
            0.0
        };
        self.bar.set_message(format!(
            "step {step}, t = {} s, {}",
            crate::io::num::Num(time),
            rate(r, "steps")
        ));
    }
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// A sweep's bar: runs done of `len`, with a clock that keeps moving
/// between runs that take minutes.
pub fn runs_bar(len: u64, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40.cyan/blue} {pos}/{len} runs {msg} {rate} [{elapsed}, ETA {eta}]",
        )
        .expect("valid template")
        .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = w.write_str(&per_minute(s.per_sec(), "runs"));
        }),
    );
    bar.enable_steady_tick(Duration::from_millis(500));
    bar
}

/// Slow rates read better per minute: "12.5 runs/min".
pub fn per_minute(per_second: f64, unit: &str) -> String {
    format!("{} {unit}/min", si(per_second * 60.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_have_three_digits_a_prefix_and_a_unit() {
        assert_eq!(rate(93363.9195, "steps"), "93.4k steps/s");
        assert_eq!(rate(4.47e4, "steps"), "44.7k steps/s");
        assert_eq!(rate(999.6, "steps"), "1.00k steps/s");
        assert_eq!(rate(5.8e6, "particle-steps"), "5.80M particle-steps/s");
        assert_eq!(rate(12.0, "steps"), "12.0 steps/s");
        assert_eq!(rate(0.5, "steps"), "0.50 steps/s");
        assert_eq!(per_minute(11.0, "runs"), "660 runs/min");
    }
}
