//! `lumis`: render, inspect and compare.
//!
//! Exit status: 0 success; 1 bad input or a failure (including an internal
//! error, which is caught and reported, never shown as a panic); 2 bad usage;
//! 130 interrupted by Ctrl-C.

mod args;
mod env;
mod info;
mod merge;
mod render;
mod resume;
mod shard;

use std::io::{self, Write};
use std::panic::{self, AssertUnwindSafe};
use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;

use args::{Cli, Command, DiffArgs};

/// A mistake in how the command was called (exit status 2), found after
/// clap's own checks (which exit 2 by themselves).
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// How a command ended, when it did not fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Done,
    /// Stopped by Ctrl-C (exit status 130).
    Interrupted,
}

pub const EXIT_FAILURE: u8 = 1;
pub const EXIT_USAGE: u8 = 2;
pub const EXIT_INTERRUPTED: u8 = 130;

fn main() -> ExitCode {
    // A bug must not reach the user as a panic message and status 101: report
    // it in one line and exit 1. The hook runs on the panicking thread (a
    // rayon worker, say); the unwind then reaches `catch_unwind` below.
    panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string());
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!("internal error: {msg}{at}");
        eprintln!("This is a bug in lumis; please report it with the command line and scene.");
    }));

    let cli = Cli::parse(); // usage errors: clap prints them and exits 2
    match panic::catch_unwind(AssertUnwindSafe(|| run(cli))) {
        Ok(Ok(Outcome::Done)) => ExitCode::SUCCESS,
        Ok(Ok(Outcome::Interrupted)) => ExitCode::from(EXIT_INTERRUPTED),
        Ok(Err(e)) => {
            if let Some(u) = e.downcast_ref::<UsageError>() {
                eprintln!("error: {u}\n\nFor more information, try '--help'.");
                ExitCode::from(EXIT_USAGE)
            } else {
                eprintln!("error: {}", error_chain(&e));
                ExitCode::from(EXIT_FAILURE)
            }
        }
        Err(_) => ExitCode::from(EXIT_FAILURE),
    }
}

/// The error and its causes joined by ": ", leaving out a cause whose text
/// the message before it already contains (scene errors embed their source).
fn error_chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let msg = cause.to_string();
        if !out.contains(&msg) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&msg);
        }
    }
    out
}

fn run(cli: Cli) -> Result<Outcome> {
    // Test hook: proves that a bug's panic reaches the user as one clean line
    // and exit status 1 (see tests/cli.rs). Not a user-facing feature.
    if std::env::var_os("LUMIS_TEST_INTERNAL_PANIC").is_some() {
        panic!("deliberate panic for testing (LUMIS_TEST_INTERNAL_PANIC is set)");
    }
    match cli.command {
        Command::Render(a) => render::run(&a),
        Command::Info(a) => info::run(&a),
        Command::Diff(a) => diff(&a),
        Command::Merge(a) => merge::run(&a),
    }
}

/// Writes `text` to stdout; a closed pipe (`lumis info x | head -1`) is not an error.
pub fn print_stdout(text: &str) -> Result<()> {
    let mut out = io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != io::ErrorKind::BrokenPipe => Err(e).context("cannot write to stdout"),
        _ => Ok(()),
    }
}

fn read_exr_checked(path: &Path) -> Result<lumis_cli::Image> {
    if !path.exists() {
        anyhow::bail!("{}: no such file", path.display());
    }
    lumis_cli::read_exr(path)
}

fn diff(a: &DiffArgs) -> Result<Outcome> {
    let img_a = read_exr_checked(&a.a)?;
    let img_b = read_exr_checked(&a.b)?;
    let s = lumis_cli::diff(&img_a, &img_b)
        .with_context(|| format!("cannot compare {} with {}", a.a.display(), a.b.display()))?;
    let text = if a.json {
        let v = serde_json::json!({
            "a": a.a.display().to_string(),
            "b": a.b.display().to_string(),
            "width": img_a.width,
            "height": img_a.height,
            "mse": s.mse,
            "rel_mse": s.rel_mse,
            "rel_mse_trimmed": s.rel_mse_trimmed,
            "mean_abs": s.mean_abs,
            "max_abs": s.max_abs,
            "non_finite": s.non_finite,
            "non_finite_a": s.non_finite_a,
            "non_finite_b": s.non_finite_b,
        });
        format!("{}\n", serde_json::to_string_pretty(&v)?)
    } else {
        format!(
            "{} vs reference {} ({}x{})\n\
             MSE          {:.6e}\n\
             relMSE       {:.6e}\n\
             relMSE trim  {:.6e} (worst 0.1 % of pixels left out)\n\
             mean abs     {:.6e}\n\
             max abs      {:.6e}\n\
             non-finite   {} pixels ({} in A, {} in B)\n",
            a.a.display(),
            a.b.display(),
            img_a.width,
            img_a.height,
            s.mse,
            s.rel_mse,
            s.rel_mse_trimmed,
            s.mean_abs,
            s.max_abs,
            s.non_finite,
            s.non_finite_a,
            s.non_finite_b
        )
    };
    print_stdout(&text)?;
    Ok(Outcome::Done)
}
