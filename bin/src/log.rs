//! What the command line says on stderr besides results: the global `--quiet` / `--verbose`, and
//! `analyze`'s progress as a bar (a terminal), plain lines (a log file: Slurm, CI, `2> log`) or
//! JSON lines (`--log-format json`, [`LOG_SCHEMA`]).

use std::sync::atomic::{AtomicU8, Ordering};
use std::time::{Duration, Instant};

/// How much the commands say on stderr (errors always).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verbosity {
    /// `--quiet`: no progress and no notes; warnings, errors and a batch's summary line.
    Quiet = 0,
    /// Progress, notes, warnings.
    Normal = 1,
    /// `--verbose`: also every image's line (with its outcome and time) and each command's wall
    /// time.
    Verbose = 2,
}

static VERBOSITY: AtomicU8 = AtomicU8::new(Verbosity::Normal as u8);

/// Sets the process's verbosity (once, from the global flags).
pub fn set_verbosity(v: Verbosity) {
    VERBOSITY.store(v as u8, Ordering::Relaxed);
}

/// The process's verbosity.
pub fn verbosity() -> Verbosity {
    match VERBOSITY.load(Ordering::Relaxed) {
        0 => Verbosity::Quiet,
        1 => Verbosity::Normal,
        _ => Verbosity::Verbose,
    }
}

/// Prints `semvis: note: MESSAGE` unless `--quiet`.
pub fn note(message: impl std::fmt::Display) {
    if verbosity() > Verbosity::Quiet {
        eprintln!("semvis: note: {message}");
    }
}

/// The version of the JSON lines of `analyze --log-format json`: bumped when a field changes
/// meaning or goes away (new fields may be added without a bump).
pub const LOG_SCHEMA: u32 = 1;

/// `--log-format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LogFormat {
    /// Words: a progress bar on a terminal, plain progress lines otherwise.
    #[default]
    Text,
    /// One JSON object per line (events `run_started`, `image`, `warning`, `note`, `summary`;
    /// each with `schema` and `event`).
    Json,
}

/// One JSON line on stderr: `{"schema": LOG_SCHEMA, "event": EVENT, ...fields}`.
pub fn json_event(event: &str, fields: serde_json::Value) {
    let mut line = serde_json::json!({ "schema": LOG_SCHEMA, "event": event });
    if let (Some(m), serde_json::Value::Object(f)) = (line.as_object_mut(), fields) {
        m.extend(f);
    }
    eprintln!("{line}");
}

/// Plain progress lines for a log file: at most one per `every` (and the last), each with the
/// count, the rate and the time left.
pub struct ProgressLines {
    total: usize,
    done: usize,
    start: Instant,
    last: Option<Instant>,
    every: Duration,
}

impl ProgressLines {
    /// For `total` images, a line at most every `every`.
    pub fn new(total: usize, every: Duration) -> Self {
        ProgressLines {
            total,
            done: 0,
            start: Instant::now(),
            last: None,
            every,
        }
    }

    /// One image more (`name`); the line to print now, if one is due.
    pub fn advance(&mut self, name: &str) -> Option<String> {
        self.done += 1;
        let now = Instant::now();
        let due = self.done == self.total
            || self
                .last
                .is_none_or(|t| now.duration_since(t) >= self.every);
        if !due {
            return None;
        }
        self.last = Some(now);
        Some(self.line(now.duration_since(self.start).as_secs_f64(), name))
    }

    /// The line after `elapsed_s` seconds, `name` the last image done.
    fn line(&self, elapsed_s: f64, name: &str) -> String {
        let rate = self.done as f64 / elapsed_s.max(1e-9);
        let left = self.total.saturating_sub(self.done) as f64 / rate;
        let pct = 100.0 * self.done as f64 / self.total.max(1) as f64;
        format!(
            "semvis analyze: {}/{} images ({pct:.0} %), {} images/s, {} left; last {name}",
            self.done,
            self.total,
            significant(rate),
            duration(left)
        )
    }
}

/// A rate with two significant digits (0.42, 3.1, 27, 130).
fn significant(x: f64) -> String {
    if x >= 10.0 {
        format!("{x:.0}")
    } else if x >= 1.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.2}")
    }
}

/// Seconds as `5 s`, `3 min 4 s`, `2 h 5 min`.
pub fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, (s % 3600) / 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_rate_limited_and_the_last_always_shows() {
        let mut p = ProgressLines::new(5, Duration::from_secs(3600));
        assert!(p.advance("a").is_some(), "the first line shows");
        for n in ["b", "c", "d"] {
            assert_eq!(p.advance(n), None);
        }
        let last = p.advance("e").unwrap();
        assert!(
            last.starts_with("semvis analyze: 5/5 images (100 %)"),
            "{last}"
        );
        assert!(last.ends_with("0 s left; last e"), "{last}");
        let mut every = ProgressLines::new(3, Duration::ZERO);
        assert!((0..3).all(|_| every.advance("x").is_some()));
    }

    #[test]
    fn a_line_says_count_rate_and_time_left() {
        let mut p = ProgressLines::new(100, Duration::ZERO);
        p.done = 25;
        // 25 images in 10 s: 2.5 images/s, 75 left -> 30 s.
        assert_eq!(
            p.line(10.0, "S1_a.tif"),
            "semvis analyze: 25/100 images (25 %), 2.5 images/s, 30 s left; last S1_a.tif"
        );
        assert_eq!(duration(184.0), "3 min 4 s");
        assert_eq!(duration(7500.0), "2 h 5 min");
    }
}
