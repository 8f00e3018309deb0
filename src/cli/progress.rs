//! The render's progress bar: what the render is waiting for.
//!
//! With a pass count alone (`--spp`, or the default 256 passes) the bar counts passes, with
//! the time left at the rate so far. Under `--time` it fills by the elapsed time against the
//! budget. Under `--target-error` it shows the latest error estimate against the target
//! and fills by `(target / estimate)²`: the share of the passes needed that is done, if
//! the error keeps falling as 1/√passes (before the first estimate it stays empty). Given
//! several, it names each and fills by the one nearest its end, as the render stops at the
//! first one reached.

use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// What ends a render, as far as the bar shows it.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Goals {
    /// Passes to render in this run (`None` while only a time or an error ends it).
    pub passes: Option<u32>,
    /// `--time`.
    pub budget: Option<Duration>,
    /// `--target-error`.
    pub target_error: Option<f64>,
}

/// Where the render is after a pass.
#[derive(Clone, Copy, Debug)]
pub(super) struct Status {
    /// Passes rendered in this run.
    pub passes: u32,
    /// Render time so far (what `--time` is compared with).
    pub elapsed: Duration,
    /// The latest error estimate (`--target-error` looks at it every few passes).
    pub error: Option<f64>,
    /// The last pass's ray rate.
    pub mrays_per_second: f64,
}

/// Length of the bar in the time and error modes: it fills in thousandths.
const STEPS: u64 = 1000;

/// The progress bar of one render.
pub(super) struct Progress {
    bar: ProgressBar,
    goals: Goals,
}

impl Progress {
    /// The bar on stderr (none under `--quiet`).
    pub fn new(quiet: bool, goals: Goals) -> Self {
        let target = if quiet {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        Self::with_target(target, goals)
    }

    /// The bar drawn to `target`.
    pub fn with_target(target: ProgressDrawTarget, goals: Goals) -> Self {
        let by_passes = goals.budget.is_none() && goals.target_error.is_none();
        let (len, template) = match goals.passes {
            Some(n) if by_passes => (
                u64::from(n),
                "{spinner} pass {pos}/{len} [{wide_bar}] {elapsed}<{eta} {msg}",
            ),
            _ => (STEPS, "{spinner} {prefix} [{wide_bar}] {msg}"),
        };
        let bar = ProgressBar::with_draw_target(Some(len), target);
        bar.set_style(
            ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        let p = Progress { bar, goals };
        if !by_passes {
            p.bar.set_prefix(p.prefix(&Status {
                passes: 0,
                elapsed: Duration::ZERO,
                error: None,
                mrays_per_second: 0.0,
            }));
        }
        p
    }

    /// Shows `s`.
    pub fn update(&self, s: &Status) {
        self.bar
            .set_message(format!("{:.1} Mray/s", s.mrays_per_second));
        if self.goals.budget.is_none() && self.goals.target_error.is_none() {
            self.bar.set_position(u64::from(s.passes));
            return;
        }
        self.bar.set_prefix(self.prefix(s));
        self.bar
            .set_position((self.fraction(s) * STEPS as f64).round() as u64);
    }

    /// Removes the bar.
    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
    }

    /// How far the nearest goal is, 0 to 1.
    fn fraction(&self, s: &Status) -> f64 {
        let g = &self.goals;
        let passes = g
            .passes
            .map_or(0.0, |n| f64::from(s.passes) / f64::from(n.max(1)));
        let time = g
            .budget
            .map_or(0.0, |b| s.elapsed.as_secs_f64() / b.as_secs_f64().max(1e-9));
        let error = match (g.target_error, s.error) {
            (Some(t), Some(e)) if e > 0.0 => (t / e).powi(2),
            (Some(_), Some(_)) => 1.0,
            _ => 0.0,
        };
        passes.max(time).max(error).clamp(0.0, 1.0)
    }

    /// The words before the bar: the passes, then each goal with where the render is.
    fn prefix(&self, s: &Status) -> String {
        let g = &self.goals;
        let mut parts = vec![match g.passes {
            Some(n) => format!("pass {}/{n}", s.passes),
            None => format!("pass {}", s.passes),
        }];
        if let Some(b) = g.budget {
            parts.push(format!(
                "{} of {}",
                seconds(s.elapsed.as_secs_f64()),
                seconds(b.as_secs_f64())
            ));
        }
        if let Some(t) = g.target_error {
            let now = s
                .error
                .map_or_else(|| "not yet estimated".to_string(), percent);
            parts.push(format!("error {now}, target {}", percent(t)));
        }
        parts.join(" · ")
    }
}

/// `12.3 s`, `45 s`.
fn seconds(s: f64) -> String {
    if s < 10.0 {
        format!("{s:.1} s")
    } else {
        format!("{s:.0} s")
    }
}

/// A relative error as a percentage: `2.31 %`.
fn percent(e: f64) -> String {
    format!("{:.2} %", 100.0 * e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use indicatif::TermLike;
    use std::io;
    use std::sync::{Arc, Mutex};

    /// A terminal in memory: its lines and the cursor's row, which is all a one-line bar
    /// moves.
    #[derive(Debug, Default, Clone)]
    struct Screen(Arc<Mutex<(Vec<String>, usize)>>);

    impl Screen {
        /// The screen's text, lines joined by newlines, trailing blanks cut.
        fn text(&self) -> String {
            let s = self.0.lock().unwrap();
            let lines: Vec<&str> = s.0.iter().map(|l| l.trim_end()).collect();
            lines.join("\n").trim_end().to_string()
        }
        fn with<R>(&self, f: impl FnOnce(&mut Vec<String>, &mut usize) -> R) -> R {
            let mut s = self.0.lock().unwrap();
            let (lines, row) = &mut *s;
            while lines.len() <= *row {
                lines.push(String::new());
            }
            f(lines, row)
        }
    }

    impl TermLike for Screen {
        fn width(&self) -> u16 {
            100
        }
        fn move_cursor_up(&self, n: usize) -> io::Result<()> {
            self.with(|_, row| *row = row.saturating_sub(n));
            Ok(())
        }
        fn move_cursor_down(&self, n: usize) -> io::Result<()> {
            self.with(|_, row| *row += n);
            Ok(())
        }
        fn move_cursor_right(&self, _: usize) -> io::Result<()> {
            Ok(())
        }
        fn move_cursor_left(&self, _: usize) -> io::Result<()> {
            Ok(())
        }
        fn write_line(&self, s: &str) -> io::Result<()> {
            self.with(|lines, row| {
                lines[*row].push_str(s);
                *row += 1;
            });
            Ok(())
        }
        fn write_str(&self, s: &str) -> io::Result<()> {
            self.with(|lines, row| lines[*row].push_str(s));
            Ok(())
        }
        fn clear_line(&self) -> io::Result<()> {
            self.with(|lines, row| lines[*row].clear());
            Ok(())
        }
        fn flush(&self) -> io::Result<()> {
            Ok(())
        }
    }

    /// The bar's text after each of `steps`.
    fn drawn(goals: Goals, steps: &[Status]) -> Vec<String> {
        let screen = Screen::default();
        let p = Progress::with_target(
            ProgressDrawTarget::term_like(Box::new(screen.clone())),
            goals,
        );
        steps
            .iter()
            .map(|s| {
                p.update(s);
                p.bar.tick();
                screen.text()
            })
            .collect()
    }

    fn status(passes: u32, secs: f64, error: Option<f64>) -> Status {
        Status {
            passes,
            elapsed: Duration::from_secs_f64(secs),
            error,
            mrays_per_second: 7.5,
        }
    }

    /// The bar between its brackets: (filled cells, all cells).
    fn fill(text: &str) -> (usize, usize) {
        let inner = &text[text.find('[').unwrap() + 1..text.rfind(']').unwrap()];
        let all = inner.chars().count();
        let empty = inner.chars().filter(|&c| c == '░').count();
        (all - empty, all)
    }

    fn share(text: &str) -> f64 {
        let (filled, all) = fill(text);
        filled as f64 / all as f64
    }

    #[test]
    fn a_pass_count_counts_passes() {
        let goals = Goals {
            passes: Some(256),
            ..Goals::default()
        };
        let t = drawn(goals, &[status(64, 1.0, None), status(192, 3.0, None)]);
        assert!(t[0].contains("pass 64/256 ["), "{}", t[0]);
        assert!(t[0].ends_with("7.5 Mray/s"), "{}", t[0]);
        assert!((share(&t[0]) - 0.25).abs() < 0.05, "{}", t[0]);
        assert!(t[1].contains("pass 192/256 ["), "{}", t[1]);
        assert!((share(&t[1]) - 0.75).abs() < 0.05, "{}", t[1]);
    }

    #[test]
    fn a_time_budget_fills_by_elapsed_time() {
        let goals = Goals {
            budget: Some(Duration::from_secs(3)),
            ..Goals::default()
        };
        // The pass count grows without an end; the bar follows the clock.
        let t = drawn(
            goals,
            &[
                status(10, 0.75, None),
                status(60, 1.5, None),
                status(136, 3.02, None),
            ],
        );
        assert!(t[0].contains("pass 10 · 0.8 s of 3.0 s ["), "{}", t[0]);
        assert!((share(&t[0]) - 0.25).abs() < 0.05, "{}", t[0]);
        assert!(t[1].contains("pass 60 · 1.5 s of 3.0 s ["), "{}", t[1]);
        assert!((share(&t[1]) - 0.5).abs() < 0.05, "{}", t[1]);
        assert!(t[2].contains("pass 136 · 3.0 s of 3.0 s ["), "{}", t[2]);
        assert_eq!(fill(&t[2]).0, fill(&t[2]).1, "{}", t[2]);
    }

    #[test]
    fn a_target_error_shows_the_estimate_against_the_target() {
        let goals = Goals {
            target_error: Some(0.01),
            ..Goals::default()
        };
        let t = drawn(
            goals,
            &[
                status(4, 0.5, None),
                status(8, 1.0, Some(0.04)),
                status(32, 4.0, Some(0.02)),
            ],
        );
        assert!(
            t[0].contains("pass 4 · error not yet estimated, target 1.00 % ["),
            "{}",
            t[0]
        );
        assert_eq!(fill(&t[0]).0, 0, "{}", t[0]);
        assert!(
            t[1].contains("pass 8 · error 4.00 %, target 1.00 % ["),
            "{}",
            t[1]
        );
        // (0.01 / 0.04)² = 1/16 of the passes the target needs.
        assert!((share(&t[1]) - 1.0 / 16.0).abs() < 0.03, "{}", t[1]);
        assert!(t[2].contains("error 2.00 %, target 1.00 % ["), "{}", t[2]);
        assert!((share(&t[2]) - 0.25).abs() < 0.05, "{}", t[2]);
    }

    #[test]
    fn several_goals_fill_by_the_nearest() {
        let goals = Goals {
            passes: Some(1000),
            budget: Some(Duration::from_secs(10)),
            target_error: Some(0.01),
        };
        let t = drawn(goals, &[status(100, 5.0, Some(0.02))]);
        assert!(
            t[0].contains("pass 100/1000 · 5.0 s of 10 s · error 2.00 %, target 1.00 % ["),
            "{}",
            t[0]
        );
        assert!((share(&t[0]) - 0.5).abs() < 0.05, "{}", t[0]);
    }
}
