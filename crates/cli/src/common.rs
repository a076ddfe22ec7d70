//! Pieces shared by subcommands: context, progress bars, JSON output.
#![allow(dead_code)]

use indicatif::{ProgressBar, ProgressStyle};
use std::cell::RefCell;
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

/// Global options, and the state of standard output.
pub struct Ctx {
    /// `--quiet`: no summary, no progress.
    pub quiet: bool,
    /// The first error writing to stdout (a closed pipe, a full disk). Printing stops there;
    /// the command runs to its end (its files are written) and `main` reports it.
    stdout_error: RefCell<Option<std::io::Error>>,
}

impl Ctx {
    /// A context with the given `--quiet`.
    pub fn new(quiet: bool) -> Self {
        Ctx {
            quiet,
            stdout_error: RefCell::new(None),
        }
    }

    /// Prints a summary line unless quiet.
    pub fn say(&self, msg: impl AsRef<str>) {
        if !self.quiet {
            self.print(&format!("{}\n", msg.as_ref()));
        }
    }

    /// Writes `text` to stdout, even when quiet (`--print-example`). A write error is kept,
    /// not raised (no `println!` panic on a closed pipe): see [`Ctx::finish`].
    pub fn print(&self, text: &str) {
        let mut err = self.stdout_error.borrow_mut();
        if err.is_none() {
            let mut out = std::io::stdout().lock();
            if let Err(e) = out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
                *err = Some(e);
            }
        }
    }

    /// The exit code once the command returned `code`: stdout is flushed; a closed pipe
    /// (`softgrasp … | head -1`) ends quietly with the command's own code (the reader chose to
    /// stop reading, the files the command wrote are complete), any other write error (a full
    /// disk) is one line on stderr and exit 2.
    pub fn finish(&self, code: ExitCode) -> ExitCode {
        if self.stdout_error.borrow().is_none() {
            if let Err(e) = std::io::stdout().flush() {
                *self.stdout_error.borrow_mut() = Some(e);
            }
        }
        match self.stdout_error.borrow().as_ref() {
            None => code,
            Some(e) if e.kind() == std::io::ErrorKind::BrokenPipe => code,
            Some(e) => {
                eprintln!("error: writing the summary to stdout: {e}");
                ExitCode::from(2)
            }
        }
    }

    /// A progress bar over `len` steps (hidden when quiet or not a terminal).
    pub fn progress(&self, len: u64, what: &str) -> ProgressBar {
        if self.quiet {
            return ProgressBar::hidden();
        }
        let pb = ProgressBar::new(len);
        pb.set_style(
            ProgressStyle::with_template(
                "{msg:>12} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        pb.set_message(what.to_string());
        pb
    }

    /// A spinner for work of unknown length.
    pub fn spinner(&self, what: &str) -> ProgressBar {
        if self.quiet {
            return ProgressBar::hidden();
        }
        let pb = ProgressBar::new_spinner();
        pb.set_message(what.to_string());
        pb.enable_steady_tick(std::time::Duration::from_millis(120));
        pb
    }
}

/// Writes a JSON envelope if `path` is given.
pub fn write_json<I: serde::Serialize, R: serde::Serialize>(
    path: Option<&Path>,
    env: softgrasp::report::Envelope<'_, I, R>,
) -> anyhow::Result<()> {
    if let Some(p) = path {
        env.write(p)
            .map_err(|e| anyhow::anyhow!("writing {}: {e}", p.display()))?;
    }
    Ok(())
}

/// Refuses a result that holds a NaN or an infinity, before anything is printed or any file
/// is written: `what` names the computation (e.g. "static solve of box.msh"). The CLI exits 2:
/// such a result comes from inputs beyond double precision (E = 1e-300, ρ = 1e300, …).
pub fn ensure_finite<T: serde::Serialize + ?Sized>(what: &str, results: &T) -> anyhow::Result<()> {
    softgrasp::report::check_finite(results).map_err(|e| {
        anyhow::anyhow!(
            "{what}: the result is not finite ({}): an input is beyond what double precision \
             can compute with (check the modulus, density, g, loads and sizes); nothing was written",
            e.0.replace(" at .", " at results.")
        )
    })
}

/// Exit code for an outcome: 0 when it succeeded, 1 when the solve or grasp failed.
pub fn outcome(success: bool) -> ExitCode {
    if success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
