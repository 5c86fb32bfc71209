//! Progress of long commands on stderr: an indicatif bar when stderr is a terminal, a plain
//! line at every tenth of the work otherwise (logs, pipes), nothing with `--quiet`. Never
//! touches stdout, whose tables and JSON are the commands' output contract.

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

enum Kind {
    Off,
    Bar(ProgressBar),
    Plain { next_tenth: u64 },
}

/// Progress of `total` units of work (`label`: what runs, `unit`: what is counted).
pub struct Progress {
    kind: Kind,
    label: String,
    unit: &'static str,
    total: u64,
    start: Instant,
}

impl Progress {
    /// A bar, plain lines or nothing (see the module doc).
    pub fn new(label: &str, total: u64, unit: &'static str, quiet: bool) -> Self {
        let kind = if quiet || total == 0 {
            Kind::Off
        } else if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(total);
            let style = ProgressStyle::with_template(
                "{prefix} [{bar:32.cyan/blue}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
            )
            .expect("the progress template is valid")
            .progress_chars("=> ");
            bar.set_style(style);
            bar.set_prefix(label.to_string());
            Kind::Bar(bar)
        } else {
            Kind::Plain { next_tenth: 1 }
        };
        Self {
            kind,
            label: label.to_string(),
            unit,
            total,
            start: Instant::now(),
        }
    }

    /// Reports `pos` units done, with a note (e.g. episodes ended) built only when shown.
    pub fn set(&mut self, pos: u64, note: impl FnOnce() -> String) {
        match &mut self.kind {
            Kind::Off => {}
            Kind::Bar(b) => {
                b.set_position(pos);
                b.set_message(note());
            }
            Kind::Plain { next_tenth } => {
                if pos * 10 >= *next_tenth * self.total {
                    while pos * 10 >= *next_tenth * self.total {
                        *next_tenth += 1;
                    }
                    eprintln!(
                        "{}: {pos}/{} {} ({}%) {}",
                        self.label,
                        self.total,
                        self.unit,
                        pos * 100 / self.total,
                        note()
                    );
                }
            }
        }
    }

    /// Prints `line` on stdout without tearing the bar.
    pub fn println(&self, line: &str) {
        match &self.kind {
            Kind::Bar(b) => b.suspend(|| outln!("{line}")),
            _ => outln!("{line}"),
        }
    }

    /// Ends the progress display (the bar is cleared; plain mode says how long it took).
    pub fn finish(self) {
        match self.kind {
            Kind::Off => {}
            Kind::Bar(b) => b.finish_and_clear(),
            Kind::Plain { .. } => eprintln!(
                "{}: done in {:.1} s",
                self.label,
                self.start.elapsed().as_secs_f64()
            ),
        }
    }
}
