//! Reading the NIST StRD `.dat` files: model text, data, the two start points, certified values
//! and residual sum of squares.
//!
//! The files have a fixed layout, but rather than trusting the line ranges of their headers the
//! parser recognises each part by its content (`b1 = …` parameter rows, the
//! `Residual Sum of Squares:` line, the `Data:  y  x` column header followed by the data rows),
//! so that any malformed line is reported with its number.

use super::model::{MAX_PARAMETERS, Model};
use crate::error::{Error, Result};
use std::path::Path;

/// One parameter `b_k` of a problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Its name in the file (`"b1"`).
    pub name: String,
    /// The values of start points 1 and 2.
    pub starts: [f64; 2],
    /// The certified value.
    pub certified: f64,
    /// Its certified standard deviation.
    pub standard_deviation: f64,
}

/// One observation: the response and its predictors.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// The observed response `y` (as in the file, before any transform of the model).
    pub y: f64,
    /// The predictors `x` (one, or two for Nelson).
    pub x: Vec<f64>,
}

/// A NIST nonlinear regression problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The dataset name (`"Misra1a"`).
    pub name: String,
    /// The model as the file states it (class, parameter count, formula).
    pub model_text: String,
    /// The model function this problem uses.
    pub model: Model,
    /// The parameters with start points and certified values.
    pub parameters: Vec<Parameter>,
    /// The certified residual sum of squares at the certified values.
    pub residual_sum_of_squares: f64,
    /// The data.
    pub observations: Vec<Observation>,
}

/// One of the two start points each problem gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Start {
    /// Start 1 (usually far from the solution).
    One,
    /// Start 2 (usually closer).
    Two,
}

impl Start {
    /// Both start points, in order.
    pub const BOTH: [Start; 2] = [Start::One, Start::Two];

    /// 1 or 2, as the files number them.
    pub fn number(self) -> usize {
        match self {
            Start::One => 1,
            Start::Two => 2,
        }
    }
}

impl Problem {
    /// Reads and parses a `.dat` file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses the text of a `.dat` file; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<Self> {
        Parser::new(path).run(text)
    }

    /// The values of a start point, in parameter order.
    pub fn start(&self, start: Start) -> Vec<f64> {
        let i = start.number() - 1;
        self.parameters.iter().map(|p| p.starts[i]).collect()
    }

    /// `Σ (y_i − f(x_i; b))²` (on the model's response scale): at the certified values it
    /// reproduces the certified residual sum of squares, which checks model and data.
    pub fn residual_sum_of_squares_at(&self, b: &[f64]) -> f64 {
        let mut gradient = [0.0; MAX_PARAMETERS];
        let n = self.model.num_parameters();
        self.observations
            .iter()
            .map(|o| {
                let r = self.model.response(o.y) - self.model.evaluate(&o.x, b, &mut gradient[..n]);
                r * r
            })
            .sum()
    }

    /// The certified values, in parameter order.
    pub fn certified(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.certified).collect()
    }

    /// The residual sum of squares at the certified values when it does not reproduce the
    /// certified one: a defect of the file (or of a model), not of the solver. The RSS at the
    /// 11-digit certified values may exceed the certified one by rounding, relative to the size
    /// of the responses (Lanczos1 certifies 1.4e-25), hence the second term of the tolerance.
    pub fn certified_rss_mismatch(&self) -> Option<f64> {
        let rss = self.residual_sum_of_squares_at(&self.certified());
        let total: f64 = self
            .observations
            .iter()
            .map(|o| self.model.response(o.y).powi(2))
            .sum();
        let certified = self.residual_sum_of_squares;
        ((rss - certified).abs() > 1e-6 * certified + 1e-12 * total).then_some(rss)
    }
}

/// Which part of the file the parser is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Section {
    /// Before the `Model:` line, or between the parts.
    Header,
    /// From `Model:` to the start-value table.
    Model,
    /// After the `Data:  y  x` column header.
    Data,
}

/// A value with the number of the line it came from.
type Located<T> = (T, usize);

struct Parser<'a> {
    path: &'a str,
    section: Section,
    name: Option<Located<String>>,
    model_lines: Vec<String>,
    parameters: Vec<Parameter>,
    residual_sum_of_squares: Option<f64>,
    declared_observations: Option<Located<usize>>,
    columns: usize,
    observations: Vec<Located<Observation>>,
}

impl<'a> Parser<'a> {
    fn new(path: &'a str) -> Self {
        Self {
            path,
            section: Section::Header,
            name: None,
            model_lines: Vec::new(),
            parameters: Vec::new(),
            residual_sum_of_squares: None,
            declared_observations: None,
            columns: 0,
            observations: Vec::new(),
        }
    }

    fn error(&self, line: usize, token: &str, message: impl Into<String>) -> Error {
        Error::Parse {
            path: self.path.to_string(),
            line,
            token: token.to_string(),
            message: message.into(),
        }
    }

    fn number(&self, line: usize, token: &str) -> Result<f64> {
        token
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.error(line, token, "expected a finite number"))
    }

    fn run(mut self, text: &str) -> Result<Problem> {
        let mut last_line = 0;
        for (index, line) in text.lines().enumerate() {
            last_line = index + 1;
            self.line(last_line, line)?;
        }
        self.finish(last_line + 1)
    }

    fn line(&mut self, number: usize, line: &str) -> Result<()> {
        let trimmed = line.trim();
        if self.section == Section::Data {
            return if trimmed.is_empty() {
                Ok(())
            } else {
                self.data_row(number, trimmed)
            };
        }
        if let Some(rest) = trimmed.strip_prefix("Dataset Name:") {
            let name = rest
                .split_whitespace()
                .next()
                .ok_or_else(|| self.error(number, trimmed, "missing dataset name"))?;
            self.name = Some((name.to_string(), number));
        } else if let Some(rest) = trimmed.strip_prefix("Model:") {
            self.section = Section::Model;
            self.model_lines.push(rest.trim().to_string());
        } else if self.section == Section::Model {
            if trimmed.to_ascii_lowercase().starts_with("starting values") {
                self.section = Section::Header;
            } else if !trimmed.is_empty() {
                self.model_lines.push(trimmed.to_string());
            }
        } else if let Some(rest) = trimmed.strip_prefix("Residual Sum of Squares:") {
            self.residual_sum_of_squares = Some(self.number(number, rest.trim())?);
        } else if let Some(rest) = trimmed.strip_prefix("Number of Observations:") {
            let count = rest
                .trim()
                .parse::<usize>()
                .map_err(|_| self.error(number, rest.trim(), "expected an integer"))?;
            self.declared_observations = Some((count, number));
        } else if let Some(rest) = trimmed.strip_prefix("Data:") {
            let columns: Vec<&str> = rest.split_whitespace().collect();
            // `Data:  y  x1  x2` heads the data; `Data:  1 Response …` only describes them.
            if columns.first() == Some(&"y") {
                self.columns = columns.len();
                self.section = Section::Data;
            }
        } else if let Some((name, values)) = parameter_row(trimmed) {
            self.parameter(number, name, values)?;
        }
        Ok(())
    }

    /// `b3 =  start1  start2  certified  deviation`.
    fn parameter(&mut self, number: usize, name: &str, values: &str) -> Result<()> {
        let expected = format!("b{}", self.parameters.len() + 1);
        if name != expected {
            return Err(self.error(number, name, format!("expected parameter {expected}")));
        }
        let tokens: Vec<&str> = values.split_whitespace().collect();
        if tokens.len() != 4 {
            return Err(self.error(
                number,
                values.trim(),
                "expected start 1, start 2, certified value and standard deviation",
            ));
        }
        let v = tokens
            .iter()
            .map(|t| self.number(number, t))
            .collect::<Result<Vec<_>>>()?;
        self.parameters.push(Parameter {
            name: name.to_string(),
            starts: [v[0], v[1]],
            certified: v[2],
            standard_deviation: v[3],
        });
        Ok(())
    }

    fn data_row(&mut self, number: usize, row: &str) -> Result<()> {
        let tokens: Vec<&str> = row.split_whitespace().collect();
        if tokens.len() != self.columns {
            return Err(self.error(
                number,
                row,
                format!("expected {} columns, found {}", self.columns, tokens.len()),
            ));
        }
        let v = tokens
            .iter()
            .map(|t| self.number(number, t))
            .collect::<Result<Vec<_>>>()?;
        let observation = Observation {
            y: v[0],
            x: v[1..].to_vec(),
        };
        self.observations.push((observation, number));
        Ok(())
    }

    fn finish(self, end: usize) -> Result<Problem> {
        let missing = |what: &str| self.error(end, "", format!("missing {what}"));
        let (name, name_line) = self
            .name
            .clone()
            .ok_or_else(|| missing("`Dataset Name:`"))?;
        let model = Model::for_problem(&name)
            .ok_or_else(|| self.error(name_line, &name, "not a problem of the NIST suite"))?;
        if self.model_lines.is_empty() {
            return Err(missing("`Model:` section"));
        }
        if self.parameters.len() != model.num_parameters() {
            return Err(missing(&format!(
                "parameters: {name} has {}, found {}",
                model.num_parameters(),
                self.parameters.len()
            )));
        }
        let residual_sum_of_squares = self
            .residual_sum_of_squares
            .ok_or_else(|| missing("`Residual Sum of Squares:`"))?;
        if self.section != Section::Data {
            return Err(missing("`Data:  y  x` table"));
        }
        if self.columns != 1 + model.num_predictors() {
            return Err(missing(&format!(
                "columns: {name} needs y and {} predictor(s), the table has {} columns",
                model.num_predictors(),
                self.columns
            )));
        }
        if self.observations.is_empty() {
            return Err(missing("data rows"));
        }
        if let Some((count, line)) = self.declared_observations
            && count != self.observations.len()
        {
            return Err(self.error(
                line,
                &count.to_string(),
                format!("the file has {} data rows", self.observations.len()),
            ));
        }
        for (o, line) in &self.observations {
            if !model.response(o.y).is_finite() {
                return Err(self.error(
                    *line,
                    &o.y.to_string(),
                    "response outside the model's domain",
                ));
            }
        }
        Ok(Problem {
            name,
            model_text: self.model_lines.join("\n"),
            model,
            parameters: self.parameters,
            residual_sum_of_squares,
            observations: self.observations.into_iter().map(|(o, _)| o).collect(),
        })
    }
}

/// Splits `b12 = rest` into `("b12", "rest")`; `None` for any other line.
fn parameter_row(line: &str) -> Option<(&str, &str)> {
    let (name, rest) = line.split_once('=')?;
    let name = name.trim();
    let digits = name.strip_prefix('b')?;
    (!digits.is_empty() && digits.bytes().all(|c| c.is_ascii_digit())).then_some((name, rest))
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// Misra1a shortened to three observations, in the layout of the NIST files.
    pub(in crate::nist) const MINI: &str = "NIST/ITL StRD
Dataset Name:  Misra1a           (Misra1a.dat)

Model:         Exponential Class
               2 Parameters (b1 and b2)

               y = b1*(1-exp[-b2*x])  +  e


          Starting values                  Certified Values

        Start 1     Start 2           Parameter     Standard Deviation
  b1 =   500         250           2.3894212918E+02  2.7070075241E+00
  b2 =     0.0001      0.0005      5.5015643181E-04  7.2668688436E-06

Residual Sum of Squares:                    1.2455138894E-01
Number of Observations:                            3

Data:   y               x
      10.07E0      77.6E0
      14.73E0     114.9E0
      17.94E0     141.1E0
";

    #[test]
    fn certified_rss_mismatch_flags_a_file_that_certifies_another_rss() {
        // MINI keeps the full file's certified RSS but only three of its observations
        let mut p = Problem::parse(MINI, "mini.dat").unwrap();
        let rss = p
            .certified_rss_mismatch()
            .expect("three observations give another RSS");
        assert_eq!(rss, p.residual_sum_of_squares_at(&p.certified()));
        p.residual_sum_of_squares = rss;
        assert_eq!(p.certified_rss_mismatch(), None);
    }

    fn parse_err(text: &str) -> String {
        Problem::parse(text, "mini.dat").unwrap_err().to_string()
    }

    /// The error of `MINI` with `from` replaced by `to`.
    fn mini_err(from: &str, to: &str) -> String {
        parse_err(&MINI.replace(from, to))
    }

    #[test]
    fn parses_every_part() {
        let p = Problem::parse(MINI, "mini.dat").unwrap();
        assert_eq!(p.name, "Misra1a");
        assert_eq!(p.model, Model::ExponentialRise);
        assert_eq!(
            p.model_text,
            "Exponential Class\n2 Parameters (b1 and b2)\ny = b1*(1-exp[-b2*x])  +  e"
        );
        assert_eq!(p.parameters.len(), 2);
        assert_eq!(p.parameters[1].name, "b2");
        assert_eq!(p.start(Start::One), vec![500.0, 0.0001]);
        assert_eq!(p.start(Start::Two), vec![250.0, 0.0005]);
        assert_eq!(p.certified(), vec![2.3894212918E+02, 5.5015643181E-04]);
        assert_eq!(p.parameters[0].standard_deviation, 2.7070075241E+00);
        assert_eq!(p.residual_sum_of_squares, 1.2455138894E-01);
        assert_eq!(p.observations.len(), 3);
        let rss: f64 = [(10.07, 77.6), (14.73, 114.9), (17.94, 141.1)]
            .iter()
            .map(|&(y, x): &(f64, f64)| {
                (y - 2.3894212918E+02 * (1.0 - (-5.5015643181E-04 * x).exp())).powi(2)
            })
            .sum();
        let at = p.residual_sum_of_squares_at(&p.certified());
        assert!((at - rss).abs() <= 1e-14 * rss, "{at} vs {rss}");
        assert_eq!(
            p.observations[2],
            Observation {
                y: 17.94,
                x: vec![141.1]
            }
        );
    }

    #[test]
    fn malformed_data_names_file_and_line() {
        assert_eq!(
            mini_err("114.9E0", "114.9X0"),
            "mini.dat:21: expected a finite number (token `114.9X0`)"
        );
        assert!(
            mini_err("14.73E0     114.9E0", "14.73E0")
                .starts_with("mini.dat:21: expected 2 columns, found 1")
        );
    }

    #[test]
    fn malformed_parameters_are_reported() {
        assert!(mini_err("b2 =", "b3 =").starts_with("mini.dat:14: expected parameter b2"));
        assert!(
            mini_err("2.7070075241E+00", "").starts_with("mini.dat:13: expected start 1, start 2")
        );
        assert_eq!(
            mini_err("250  ", "NaN  "),
            "mini.dat:13: expected a finite number (token `NaN`)"
        );
    }

    #[test]
    fn missing_parts_are_reported() {
        assert!(
            mini_err("Residual Sum of Squares:", "Residual:")
                .contains("missing `Residual Sum of Squares:`")
        );
        assert!(mini_err("Data:   y", "Values: y").contains("missing `Data:  y  x` table"));
        assert_eq!(
            mini_err(
                "Observations:                            3",
                "Observations: 4"
            ),
            "mini.dat:17: the file has 3 data rows (token `4`)"
        );
        assert!(
            mini_err("Misra1a   ", "Misra9z   ")
                .starts_with("mini.dat:2: not a problem of the NIST suite")
        );
        assert!(parse_err("").contains("missing `Dataset Name:`"));
    }

    #[test]
    fn nelson_rejects_non_positive_response() {
        let nelson = MINI
            .replace("Misra1a   ", "Nelson    ")
            .replace(
                "  b2 =     0.0001      0.0005      5.5015643181E-04  7.2668688436E-06",
                "  b2 = 1 2 3 4\n  b3 = 1 2 3 4",
            )
            .replace("Data:   y               x", "Data: y x1 x2")
            .replace("10.07E0      77.6E0", "-1.0 1 180")
            .replace("14.73E0     114.9E0", "1.0 1 180")
            .replace("17.94E0     141.1E0", "2.0 1 180");
        assert_eq!(
            parse_err(&nelson),
            "mini.dat:21: response outside the model's domain (token `-1`)"
        );
    }
}
