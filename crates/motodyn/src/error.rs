//! Error types of the library. Every parameter error names the dotted key of the
//! scenario file it comes from, the offending value and what is accepted.

use thiserror::Error;

/// One invalid parameter.
#[derive(Debug, Clone, PartialEq, Error)]
pub struct ParamError {
    /// Dotted key path as used in scenario files, e.g. `body.mass_kg`.
    pub key: String,
    /// The offending value, as text.
    pub value: String,
    /// What is accepted.
    pub expected: String,
    /// Line and column (from 1) of the key in its scenario file, when it is written there
    /// (not for a preset's value or a `--set`).
    pub at: Option<(usize, usize)>,
}

impl std::fmt::Display for ParamError {
    /// `line 4, column 1: body.mass_kg = -5: expected …` (the location only when known).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some((line, col)) = self.at {
            write!(f, "line {line}, column {col}: ")?;
        }
        f.write_str(&self.message())
    }
}

/// Longest value echoed in a message, characters (a 50 MB string is not repeated back).
pub const MAX_VALUE_CHARS: usize = 80;

/// Most problems a message lists; the rest are counted.
pub const MAX_PROBLEMS_SHOWN: usize = 100;

/// `text` safe for a terminal: control characters (escape sequences, newlines) written as
/// escapes (`\u{1b}`, `\n`), so that a value from a file can neither move the cursor nor
/// retitle the terminal nor hide the rest of a message.
pub fn printable(text: &str) -> String {
    if !text.chars().any(char::is_control) {
        return text.to_string();
    }
    text.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// `text` cut to [`MAX_VALUE_CHARS`] characters, saying how long it was, with its control
/// characters escaped ([`printable`]).
pub fn clip(text: String) -> String {
    let text = printable(&text);
    match text.char_indices().nth(MAX_VALUE_CHARS) {
        None => text,
        Some((cut, _)) => format!("{}… ({} characters)", &text[..cut], text.chars().count()),
    }
}

impl ParamError {
    /// Build an error for `key` holding `value` (echoed up to [`MAX_VALUE_CHARS`]).
    pub fn new(
        key: impl Into<String>,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        Self {
            key: clip(key.into()),
            value: clip(value.to_string()),
            expected: expected.into(),
            at: None,
        }
    }

    /// The problem without its location: `body.mass_kg = -5: expected a finite number > 0`.
    pub fn message(&self) -> String {
        format!("{} = {}: expected {}", self.key, self.value, self.expected)
    }
}

/// All problems of a parameter set, collected at once (the message lists the first
/// [`MAX_PROBLEMS_SHOWN`] and counts the rest).
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{}", self.lines(|e| e.to_string()).join("\n"))]
pub struct ParamErrors(pub Vec<ParamError>);

impl ParamErrors {
    /// One line per problem through `line`, the first [`MAX_PROBLEMS_SHOWN`] of them, and a
    /// last line counting the others.
    pub fn lines(&self, line: impl Fn(&ParamError) -> String) -> Vec<String> {
        let mut out: Vec<String> = self.0.iter().take(MAX_PROBLEMS_SHOWN).map(line).collect();
        if self.0.len() > MAX_PROBLEMS_SHOWN {
            out.push(format!(
                "… and {} more problems (the first {MAX_PROBLEMS_SHOWN} are listed)",
                self.0.len() - MAX_PROBLEMS_SHOWN
            ));
        }
        out
    }

    /// The problems as the command line reports them, a line each: `SOURCE:LINE:COLUMN: …`
    /// for a key written in the file (editors jump to it), `SOURCE: …` for one that is not (a
    /// preset's value, an override), each followed by `suffix` of the problem.
    pub fn located(&self, source: &str, suffix: impl Fn(&ParamError) -> String) -> String {
        self.lines(|e| match e.at {
            Some((line, col)) => format!("{source}:{line}:{col}: {}{}", e.message(), suffix(e)),
            None => format!("{source}: {}{}", e.message(), suffix(e)),
        })
        .join("\n")
    }
}

/// Failure of a simulation after its parameters were accepted.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// The step size fell below the smallest admissible value.
    #[error("step size {step_s:e} s too small at t = {time_s} s (solver gave up)")]
    StepSizeTooSmall { time_s: f64, step_s: f64 },
    /// The right-hand side produced a non-finite value that step reduction could not cure.
    #[error("non-finite state or derivative at t = {time_s} s")]
    NonFinite { time_s: f64 },
    /// The step budget was exhausted.
    #[error("more than {max_steps} steps needed; stopped at t = {time_s} s")]
    TooManySteps { time_s: f64, max_steps: usize },
    /// The Newton matrix was singular.
    #[error("singular iteration matrix at t = {time_s} s")]
    Singular { time_s: f64 },
    /// Events kept occurring without time advancing (a mode that cannot settle).
    #[error("{count} events at t = {time_s} s without time advancing (the model chatters between modes)")]
    EventLoop { time_s: f64, count: usize },
    /// The energy ledger is not finite (a parameter so large that an energy overflows), so
    /// the run cannot be checked and is not reported as a success.
    #[error("the energy ledger is not finite at t = {time_s} s ({what}); a parameter is too large for the energies to be represented")]
    LedgerNotFinite { time_s: f64, what: String },
}

impl SimError {
    /// Simulated time reached when the solver gave up.
    pub fn time_s(&self) -> f64 {
        match *self {
            SimError::StepSizeTooSmall { time_s, .. }
            | SimError::NonFinite { time_s }
            | SimError::TooManySteps { time_s, .. }
            | SimError::Singular { time_s }
            | SimError::EventLoop { time_s, .. }
            | SimError::LedgerNotFinite { time_s, .. } => time_s,
        }
    }
}

/// A number as people write it: `1e-12`, not `0.000000000001`.
pub fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && (v.abs() < 1e-3 || v.abs() >= 1e6) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Collects parameter problems under a key prefix.
#[derive(Debug, Default)]
pub struct Check {
    prefix: String,
    /// Problems found so far.
    pub errors: Vec<ParamError>,
}

impl Check {
    /// A checker whose keys start with `prefix` (e.g. `engine`).
    pub fn new(prefix: &str) -> Self {
        Self {
            prefix: prefix.to_string(),
            errors: Vec::new(),
        }
    }

    fn key(&self, name: &str) -> String {
        if self.prefix.is_empty() {
            name.to_string()
        } else {
            format!("{}.{}", self.prefix, name)
        }
    }

    /// Record an arbitrary problem.
    pub fn fail(&mut self, name: &str, value: impl std::fmt::Display, expected: &str) {
        let key = self.key(name);
        self.errors.push(ParamError::new(key, value, expected));
    }

    /// Record a problem between two keys: both are named with their values, so the message
    /// shows the one the user changed whichever it was.
    pub fn fail_pair(&mut self, a: (&str, f64), b: (&str, f64), expected: &str) {
        let (ka, kb) = (self.key(a.0), self.key(b.0));
        self.errors.push(ParamError::new(
            ka,
            format!("{} and {kb} = {}", num(a.1), num(b.1)),
            expected,
        ));
    }

    /// Finite and > 0.
    pub fn positive(&mut self, name: &str, v: f64) {
        if !(v.is_finite() && v > 0.0) {
            self.fail(name, num(v), "a finite number > 0");
        }
    }

    /// In (0, 1]: an efficiency.
    pub fn efficiency(&mut self, name: &str, v: f64) {
        if !(v.is_finite() && v > 0.0 && v <= 1.0) {
            self.fail(name, num(v), "a number in (0, 1]");
        }
    }

    /// Finite and ≥ 0.
    pub fn non_negative(&mut self, name: &str, v: f64) {
        if !(v.is_finite() && v >= 0.0) {
            self.fail(name, num(v), "a finite number >= 0");
        }
    }

    /// Finite.
    pub fn finite(&mut self, name: &str, v: f64) {
        if !v.is_finite() {
            self.fail(name, num(v), "a finite number");
        }
    }

    /// Finite and within `[lo, hi]`.
    pub fn within(&mut self, name: &str, v: f64, lo: f64, hi: f64) {
        if !(v.is_finite() && v >= lo && v <= hi) {
            self.fail(
                name,
                num(v),
                &format!("a number in [{}, {}]", num(lo), num(hi)),
            );
        }
    }

    /// Absorb the problems of a nested checker.
    pub fn absorb(&mut self, other: Check) {
        self.errors.extend(other.errors);
    }

    /// `Ok` if nothing was found.
    pub fn finish(self) -> Result<(), ParamErrors> {
        if self.errors.is_empty() {
            Ok(())
        } else {
            Err(ParamErrors(self.errors))
        }
    }
}
