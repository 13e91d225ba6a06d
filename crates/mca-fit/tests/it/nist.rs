//! NIST StRD nonlinear regression acceptance: certified parameters, standard deviations
//! and residual sum of squares from both NIST starting points.
//!
//! Owns: the NIST models (analytic gradients, and the same models without gradients to
//! exercise finite differences) and the data files in `tests/data/nist/` (verbatim copies of
//! the certified StRD files: Misra1a, Chwirut2 (lower difficulty), Thurber, MGH09, MGH10,
//! Eckerle4 (higher); each JSON names its source). Must not know: the laws of the paper.
//!
//! Tolerances: NIST certifies 11 digits; the acceptance asks for 6 significant digits in
//! every parameter and standard deviation and 8 in the RSS. Agreement is measured as
//! −log₁₀|a − c|/|c| ("digits").

use mca_fit::{FitOptions, Model, fit_curve};
use serde_json::Value;

struct Nist {
    name: String,
    x: Vec<f64>,
    y: Vec<f64>,
    starts: [Vec<f64>; 2],
    certified: Vec<f64>,
    certified_sd: Vec<f64>,
    rss: f64,
}

fn load(name: &str) -> Nist {
    let path = format!("{}/tests/data/nist/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let vec = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_f64().unwrap())
            .collect()
    };
    Nist {
        name: name.to_string(),
        x: vec("x"),
        y: vec("y"),
        starts: [vec("start1"), vec("start2")],
        certified: vec("certified"),
        certified_sd: vec("certified_sd"),
        rss: v["rss"].as_f64().unwrap(),
    }
}

/// Agreement in significant digits.
fn digits(a: f64, c: f64) -> f64 {
    let rel = ((a - c) / c).abs();
    if rel == 0.0 { 16.0 } else { -rel.log10() }
}

#[derive(Clone, Copy)]
enum Problem {
    Misra1a,
    Chwirut2,
    Thurber,
    Mgh09,
    Mgh10,
    Eckerle4,
}

struct NistModel {
    problem: Problem,
    analytic: bool,
}

impl Model for NistModel {
    fn param_names(&self) -> Vec<String> {
        let p = match self.problem {
            Problem::Misra1a => 2,
            Problem::Chwirut2 => 3,
            Problem::Thurber => 7,
            Problem::Mgh09 => 4,
            Problem::Mgh10 | Problem::Eckerle4 => 3,
        };
        (1..=p).map(|i| format!("b{i}")).collect()
    }
    fn value(&self, x: f64, b: &[f64]) -> f64 {
        match self.problem {
            Problem::Misra1a => b[0] * (1.0 - (-b[1] * x).exp()),
            Problem::Chwirut2 => (-b[0] * x).exp() / (b[1] + b[2] * x),
            Problem::Thurber => {
                let num = b[0] + b[1] * x + b[2] * x * x + b[3] * x * x * x;
                let den = 1.0 + b[4] * x + b[5] * x * x + b[6] * x * x * x;
                num / den
            }
            Problem::Mgh09 => b[0] * (x * x + x * b[1]) / (x * x + x * b[2] + b[3]),
            Problem::Mgh10 => b[0] * (b[1] / (x + b[2])).exp(),
            Problem::Eckerle4 => (b[0] / b[1]) * (-0.5 * ((x - b[2]) / b[1]).powi(2)).exp(),
        }
    }
    fn gradient(&self, x: f64, b: &[f64], g: &mut [f64]) -> bool {
        if !self.analytic {
            return false;
        }
        match self.problem {
            Problem::Misra1a => {
                let e = (-b[1] * x).exp();
                g[0] = 1.0 - e;
                g[1] = b[0] * x * e;
            }
            Problem::Chwirut2 => {
                let e = (-b[0] * x).exp();
                let d = b[1] + b[2] * x;
                g[0] = -x * e / d;
                g[1] = -e / (d * d);
                g[2] = -x * e / (d * d);
            }
            Problem::Thurber => {
                let num = b[0] + b[1] * x + b[2] * x * x + b[3] * x * x * x;
                let den = 1.0 + b[4] * x + b[5] * x * x + b[6] * x * x * x;
                let pw = [1.0, x, x * x, x * x * x];
                for k in 0..4 {
                    g[k] = pw[k] / den;
                }
                for k in 0..3 {
                    g[4 + k] = -num * pw[k + 1] / (den * den);
                }
            }
            Problem::Mgh09 => {
                let num = x * x + x * b[1];
                let den = x * x + x * b[2] + b[3];
                g[0] = num / den;
                g[1] = b[0] * x / den;
                g[2] = -b[0] * num * x / (den * den);
                g[3] = -b[0] * num / (den * den);
            }
            Problem::Mgh10 => {
                let d = x + b[2];
                let e = (b[1] / d).exp();
                g[0] = e;
                g[1] = b[0] * e / d;
                g[2] = -b[0] * e * b[1] / (d * d);
            }
            Problem::Eckerle4 => {
                let u = (x - b[2]) / b[1];
                let e = (-0.5 * u * u).exp();
                g[0] = e / b[1];
                g[1] = -b[0] * e / (b[1] * b[1]) + (b[0] / b[1]) * e * u * u / b[1];
                g[2] = (b[0] / b[1]) * e * u / b[1];
            }
        }
        true
    }
}

/// Fits from both starts and returns the worst digits of (params, sd, rss) per start.
fn check(problem: Problem, name: &str, analytic: bool, need: (f64, f64, f64)) {
    let data = load(name);
    let model = NistModel { problem, analytic };
    for (s, start) in data.starts.iter().enumerate() {
        let r = fit_curve(
            &model,
            &data.x,
            &data.y,
            None,
            start,
            &FitOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{} start {}: {e}", data.name, s + 1));
        let dp = (0..start.len())
            .map(|j| digits(r.params[j], data.certified[j]))
            .fold(f64::INFINITY, f64::min);
        let ds = (0..start.len())
            .map(|j| digits(r.stderr[j], data.certified_sd[j]))
            .fold(f64::INFINITY, f64::min);
        let dr = digits(r.rss, data.rss);
        eprintln!(
            "{} start {} analytic={analytic}: params {dp:.1} digits, sd {ds:.1}, rss {dr:.1} \
             ({} iterations, {} evaluations, {:?})",
            data.name,
            s + 1,
            r.iterations,
            r.evaluations,
            r.reason
        );
        assert!(r.converged, "{} start {}: {:?}", data.name, s + 1, r.reason);
        assert!(
            dp >= need.0,
            "{} start {}: params {dp:.2} digits {:?}",
            data.name,
            s + 1,
            r.params
        );
        assert!(
            ds >= need.1,
            "{} start {}: sd {ds:.2} digits {:?}",
            data.name,
            s + 1,
            r.stderr
        );
        assert!(
            dr >= need.2,
            "{} start {}: rss {dr:.2} digits {}",
            data.name,
            s + 1,
            r.rss
        );
    }
}

// The acceptance: 6 digits in parameters and standard deviations, 8 in the RSS.
const ACCEPT: (f64, f64, f64) = (6.0, 6.0, 8.0);

#[test]
fn misra1a_analytic() {
    check(Problem::Misra1a, "Misra1a", true, ACCEPT);
}
#[test]
fn chwirut2_analytic() {
    check(Problem::Chwirut2, "Chwirut2", true, ACCEPT);
}
#[test]
fn thurber_analytic() {
    check(Problem::Thurber, "Thurber", true, ACCEPT);
}

// Without gradients the solver iterates on forward differences and the report uses
// central differences: the same acceptance must hold.
#[test]
fn misra1a_finite_differences() {
    check(Problem::Misra1a, "Misra1a", false, ACCEPT);
}
#[test]
fn chwirut2_finite_differences() {
    check(Problem::Chwirut2, "Chwirut2", false, ACCEPT);
}
#[test]
fn thurber_finite_differences() {
    check(Problem::Thurber, "Thurber", false, ACCEPT);
}

// Higher difficulty (MGH09, MGH10, Eckerle4): the cases where textbook LM codes fail from
// start 1. MGH10 from start 1 takes 249 Jacobian and 287 function evaluations here,
// the counts Eigen's MINPACK port reports for lmder, a sign the trust region is MINPACK's.
#[test]
fn mgh09_analytic() {
    check(Problem::Mgh09, "MGH09", true, ACCEPT);
}
#[test]
fn mgh10_analytic() {
    check(Problem::Mgh10, "MGH10", true, ACCEPT);
}
#[test]
fn eckerle4_analytic() {
    check(Problem::Eckerle4, "Eckerle4", true, ACCEPT);
}
#[test]
fn mgh09_finite_differences() {
    check(Problem::Mgh09, "MGH09", false, ACCEPT);
}
#[test]
fn mgh10_finite_differences() {
    check(Problem::Mgh10, "MGH10", false, ACCEPT);
}
#[test]
fn eckerle4_finite_differences() {
    check(Problem::Eckerle4, "Eckerle4", false, ACCEPT);
}

/// The same problems typed as user formulas: exmex parses them and differentiates them
/// symbolically, and the fit must meet the same acceptance.
#[test]
fn all_problems_as_user_formulas() {
    use mca_fit::ExprModel;
    let cases = [
        ("Misra1a", "b1*(1-exp(-b2*x))"),
        ("Chwirut2", "exp(-b1*x)/(b2+b3*x)"),
        ("Thurber", "(b1+b2*x+b3*x^2+b4*x^3)/(1+b5*x+b6*x^2+b7*x^3)"),
        ("MGH09", "b1*(x^2+x*b2)/(x^2+x*b3+b4)"),
        ("MGH10", "b1*exp(b2/(x+b3))"),
        ("Eckerle4", "(b1/b2)*exp(-0.5*((x-b3)/b2)^2)"),
    ];
    for (name, formula) in cases {
        let data = load(name);
        let model = ExprModel::parse(formula, "x").unwrap();
        assert!(model.has_analytic_gradient(), "{name}");
        for (s, start) in data.starts.iter().enumerate() {
            let r = fit_curve(
                &model,
                &data.x,
                &data.y,
                None,
                start,
                &FitOptions::default(),
            )
            .unwrap_or_else(|e| panic!("{name} start {}: {e}", s + 1));
            let dp = (0..start.len())
                .map(|j| digits(r.params[j], data.certified[j]))
                .fold(f64::INFINITY, f64::min);
            let ds = (0..start.len())
                .map(|j| digits(r.stderr[j], data.certified_sd[j]))
                .fold(f64::INFINITY, f64::min);
            let dr = digits(r.rss, data.rss);
            eprintln!(
                "{name} start {} formula (analytic={}): params {dp:.1} digits, sd {ds:.1}, rss {dr:.1} ({} iterations)",
                s + 1,
                r.analytic_jacobian,
                r.iterations
            );
            assert!(
                dp >= ACCEPT.0 && ds >= ACCEPT.1 && dr >= ACCEPT.2,
                "{name} start {}",
                s + 1
            );
        }
    }
}
