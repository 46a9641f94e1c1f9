//! The whole suite: every problem fitted from both start points, and its report (a table of
//! the LREs, the runs below [`PASS_LRE`] with their estimates beside the certified values, and
//! the files whose certified values do not reproduce their certified RSS). With the `serde`
//! feature it serializes to `{"runs": [{"problem", "start", "lre", "iterations"}]}`.

use std::fmt;

use super::problem::{Problem, Start};
use super::run::{PASS_LRE, Run, run};
use crate::error::Result;
use crate::solver::SolverOptions;

/// The outcome of one problem from one start: a fit, or the solver's error.
#[derive(Debug)]
pub struct Outcome<'a> {
    /// The problem.
    pub problem: &'a Problem,
    /// The start point.
    pub start: Start,
    /// The fit, or why there is none.
    pub result: Result<Run>,
}

impl Outcome<'_> {
    /// The worst parameter's LRE (0 without a fit).
    pub fn lre(&self) -> f64 {
        self.result.as_ref().map_or(0.0, |r| r.lre)
    }

    /// The solver's iterations (0 without a fit).
    pub fn iterations(&self) -> usize {
        self.result.as_ref().map_or(0, |r| r.iterations)
    }
}

/// Every problem of a suite fitted from both start points, in problem order.
#[derive(Debug)]
pub struct Suite<'a> {
    /// The problems.
    pub problems: &'a [Problem],
    /// One outcome per problem and start, start 1 first.
    pub outcomes: Vec<Outcome<'a>>,
}

/// Fits every problem from both start points with `options`.
pub fn run_suite<'a>(problems: &'a [Problem], options: &SolverOptions) -> Suite<'a> {
    let outcomes = problems
        .iter()
        .flat_map(|p| Start::BOTH.map(|start| (p, start)))
        .map(|(problem, start)| Outcome {
            problem,
            start,
            result: run(problem, start, options),
        })
        .collect();
    Suite { problems, outcomes }
}

/// The values in 11-digit scientific notation, the precision of the certified values.
fn scientific(values: &[f64]) -> String {
    let v: Vec<String> = values.iter().map(|x| format!("{x:.10e}")).collect();
    v.join("  ")
}

impl Suite<'_> {
    /// The report's lines: the table, the pass count, the failures, the data check.
    fn lines(&self) -> Vec<String> {
        let mut lines = vec![format!(
            "{:<10} {:>5} {:>6} {:>8} {:>6}  termination",
            "problem", "start", "LRE", "RSS LRE", "iters"
        )];
        for o in &self.outcomes {
            let (name, start) = (&o.problem.name, o.start.number());
            lines.push(match &o.result {
                Ok(r) => format!(
                    "{name:<10} {start:>5} {:>6.1} {:>8.1} {:>6}  {:?}",
                    r.lre, r.residual_lre, r.iterations, r.summary.termination
                ),
                Err(e) => format!(
                    "{name:<10} {start:>5} {:>6} {:>8} {:>6}  error: {e}",
                    "-", "-", "-"
                ),
            });
        }
        let failures: Vec<&Outcome> = self
            .outcomes
            .iter()
            .filter(|o| o.lre() < PASS_LRE)
            .collect();
        lines.push(format!(
            "\n{} of {} runs reach LRE >= {PASS_LRE} on every parameter",
            self.outcomes.len() - failures.len(),
            self.outcomes.len()
        ));
        if !failures.is_empty() {
            lines.push("failures:".into());
        }
        for o in failures {
            let (name, start) = (&o.problem.name, o.start.number());
            lines.push(format!("  {name} start {start}: LRE {:.1}", o.lre()));
            if let Ok(r) = &o.result {
                lines.push(format!("    estimate  {}", scientific(&r.parameters)));
                lines.push(format!(
                    "    certified {}",
                    scientific(&o.problem.certified())
                ));
            }
        }
        for p in self.problems {
            if let Some(rss) = p.certified_rss_mismatch() {
                lines.push(format!(
                    "data check: {}: the certified values give RSS {rss:.10e}, the file certifies \
                     {:.10e}",
                    p.name, p.residual_sum_of_squares
                ));
            }
        }
        lines
    }
}

impl fmt::Display for Suite<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.lines().join("\n"))
    }
}

#[cfg(feature = "serde")]
impl serde::Serialize for Suite<'_> {
    /// `{"runs": [...]}`, one `{"problem", "start", "lre", "iterations"}` per outcome.
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;

        #[derive(serde::Serialize)]
        struct RunEntry<'a> {
            problem: &'a str,
            start: usize,
            lre: f64,
            iterations: usize,
        }
        let runs: Vec<RunEntry> = self
            .outcomes
            .iter()
            .map(|o| RunEntry {
                problem: &o.problem.name,
                start: o.start.number(),
                lre: o.lre(),
                iterations: o.iterations(),
            })
            .collect();
        let mut s = serializer.serialize_struct("Suite", 1)?;
        s.serialize_field("runs", &runs)?;
        s.end()
    }
}

#[cfg(test)]
mod tests {
    use super::super::problem::tests::MINI;
    use super::*;

    #[test]
    fn suite_fits_every_problem_from_both_starts_and_reports_each() {
        let problems = [Problem::parse(MINI, "mini.dat").unwrap()];
        let suite = run_suite(&problems, &super::super::solver_options());
        let starts: Vec<usize> = suite.outcomes.iter().map(|o| o.start.number()).collect();
        assert_eq!(starts, [1, 2]);
        for o in &suite.outcomes {
            let fit = o.result.as_ref().expect("Misra1a fits");
            assert_eq!((o.lre(), o.iterations()), (fit.lre, fit.iterations));
        }
        let text = suite.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[0].starts_with("problem"));
        assert!(
            lines[1].starts_with("Misra1a        1") && lines[2].starts_with("Misra1a        2")
        );
        assert!(
            lines
                .iter()
                .any(|l| l.ends_with(" of 2 runs reach LRE >= 4 on every parameter"))
        );
        // three observations do not reproduce the full file's certified RSS
        assert!(lines.last().unwrap().starts_with("data check: Misra1a: "));
    }
}
