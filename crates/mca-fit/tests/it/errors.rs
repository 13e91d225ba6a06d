//! Typed refusals and closed-form checks: every bad input gives its own `FitError` variant
//! before iterating, the covariance matches textbook formulas (unweighted and weighted), and a
//! model that does not determine its parameters is reported as a singular Jacobian.
//!
//! Owns: small hand-made models and data for each refusal. Must not know: the CLI's
//! messages or exit codes.

use mca_fit::{ExprModel, FitError, FitOptions, Law, LawKind, Model, fit_curve};

struct Line;
impl Model for Line {
    fn param_names(&self) -> Vec<String> {
        vec!["a".into(), "b".into()]
    }
    fn value(&self, x: f64, p: &[f64]) -> f64 {
        p[0] + p[1] * x
    }
}

/// a·b·x: only the product a·b is determined.
struct Product;
impl Model for Product {
    fn param_names(&self) -> Vec<String> {
        vec!["a".into(), "b".into()]
    }
    fn value(&self, x: f64, p: &[f64]) -> f64 {
        p[0] * p[1] * x
    }
    fn gradient(&self, x: f64, p: &[f64], g: &mut [f64]) -> bool {
        g[0] = p[1] * x;
        g[1] = p[0] * x;
        true
    }
}

fn opts() -> FitOptions {
    FitOptions::default()
}

#[test]
fn too_few_points() {
    // two parameters need three points without σ (one degree of freedom for s²)
    let e = fit_curve(&Line, &[1.0, 2.0], &[1.0, 2.0], None, &[0.0, 1.0], &opts()).unwrap_err();
    assert_eq!(
        e,
        FitError::TooFewPoints {
            points: 2,
            params: 2,
            needed: 3
        }
    );
    // with σ, two points determine two parameters
    let r = fit_curve(
        &Line,
        &[1.0, 2.0],
        &[1.0, 3.0],
        Some(&[1.0, 1.0]),
        &[0.0, 1.0],
        &opts(),
    )
    .unwrap();
    assert!((r.params[1] - 2.0).abs() < 1e-12);
    let e = fit_curve(&Line, &[], &[], None, &[0.0, 1.0], &opts()).unwrap_err();
    assert!(matches!(e, FitError::TooFewPoints { points: 0, .. }));
}

#[test]
fn non_finite_data_names_the_point() {
    let e = fit_curve(
        &Line,
        &[1.0, 2.0, 3.0],
        &[1.0, f64::NAN, 3.0],
        None,
        &[0.0, 1.0],
        &opts(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            FitError::NonFiniteData {
                what: "y",
                index: 1,
                ..
            }
        ),
        "{e:?}"
    );
    let e = fit_curve(
        &Line,
        &[1.0, f64::INFINITY, 3.0],
        &[1.0, 2.0, 3.0],
        None,
        &[0.0, 1.0],
        &opts(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            FitError::NonFiniteData {
                what: "x",
                index: 1,
                ..
            }
        ),
        "{e:?}"
    );
    let e = fit_curve(
        &Line,
        &[1.0, 2.0, 3.0],
        &[1.0, 2.0, 3.0],
        Some(&[1.0, 0.0, 1.0]),
        &[0.0, 1.0],
        &opts(),
    )
    .unwrap_err();
    assert!(
        matches!(e, FitError::NonPositiveSigma { index: 1, .. }),
        "{e:?}"
    );
}

#[test]
fn log_space_needs_positive_y() {
    let o = FitOptions {
        log_space: true,
        ..opts()
    };
    let law = Law::normalised(LawKind::Power);
    let e = law
        .fit(&[0.1, 0.2, 0.3], &[0.8, 0.0, 0.4], None, &o)
        .unwrap_err();
    assert_eq!(
        e,
        FitError::NonPositiveForLog {
            index: 1,
            value: 0.0
        }
    );
}

#[test]
fn a_model_that_is_not_finite_at_the_start() {
    let m = ExprModel::parse("a/(x-b)", "x").unwrap();
    let e = fit_curve(
        &m,
        &[0.0, 1.0, 2.0],
        &[1.0, 2.0, 3.0],
        None,
        &[1.0, 1.0],
        &opts(),
    )
    .unwrap_err();
    assert!(
        matches!(e, FitError::NonFiniteStart { index: 1, .. }),
        "{e:?}"
    );
}

#[test]
fn bounds_that_exclude_the_start() {
    let o = FitOptions {
        lower: vec![0.0, 0.0],
        upper: vec![1.0, 1.0],
        ..opts()
    };
    let e = fit_curve(
        &Line,
        &[1.0, 2.0, 3.0],
        &[1.0, 2.0, 3.0],
        None,
        &[0.5, 2.0],
        &o,
    )
    .unwrap_err();
    assert!(
        matches!(e, FitError::StartOutsideBounds { ref name, .. } if name == "b"),
        "{e:?}"
    );
    let o = FitOptions {
        lower: vec![0.0, 2.0],
        upper: vec![1.0, 1.0],
        ..opts()
    };
    let e = fit_curve(
        &Line,
        &[1.0, 2.0, 3.0],
        &[1.0, 2.0, 3.0],
        None,
        &[0.5, 1.0],
        &o,
    )
    .unwrap_err();
    assert!(matches!(e, FitError::InvalidBounds { .. }), "{e:?}");
}

#[test]
fn an_undetermined_parameter_is_a_singular_jacobian_not_a_huge_stderr() {
    let x = [1.0, 2.0, 3.0, 4.0];
    let y = [2.1, 3.9, 6.0, 8.1];
    let e = fit_curve(&Product, &x, &y, None, &[1.0, 1.0], &opts()).unwrap_err();
    match e {
        FitError::SingularJacobian { rank, params, .. } => {
            assert_eq!(rank, 1);
            // the determined combination is still right: a·b = Σxy/Σx². Tolerance 1e-8: the
            // RSS is quadratic in the error of a·b, so ftol = 1e-15 stops within ~√1e-15
            let ab = (2.1 + 7.8 + 18.0 + 32.4) / 30.0;
            assert!(
                (params[0] * params[1] - ab).abs() < 1e-8,
                "{} vs {ab}",
                params[0] * params[1]
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_linear_model_gives_the_textbook_standard_errors() {
    // y = a + b x on x = 0..4: with s² = RSS/(n−2) the standard errors are exact
    // closed-form values, so this checks the covariance scaling to rounding (1e-10).
    let x = [0.0, 1.0, 2.0, 3.0, 4.0];
    let y = [1.1, 2.9, 5.2, 6.8, 9.1];
    let r = fit_curve(&Line, &x, &y, None, &[0.0, 0.0], &opts()).unwrap();
    let n = 5.0;
    let sx: f64 = x.iter().sum();
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    let d = n * sxx - sx * sx;
    let s2 = r.rss / 3.0;
    let se_a = (s2 * sxx / d).sqrt();
    let se_b = (s2 * n / d).sqrt();
    assert!(
        (r.stderr[0] / se_a - 1.0).abs() < 1e-10,
        "{} {se_a}",
        r.stderr[0]
    );
    assert!(
        (r.stderr[1] / se_b - 1.0).abs() < 1e-10,
        "{} {se_b}",
        r.stderr[1]
    );
    // correlation of intercept and slope: −Σx/√(n Σx²)
    let rho = -sx / (n * sxx).sqrt();
    assert!((r.correlation[(0, 1)] - rho).abs() < 1e-10);
    assert!((r.reduced_chi2 - s2).abs() < 1e-15);
}

#[test]
fn weights_give_the_closed_form_weighted_covariance() {
    // Weighted straight line: with σ given the covariance is (XᵀWX)⁻¹ exactly, not rescaled
    // by the residuals; rounding-level tolerance (1e-10) because it is closed form.
    let x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
    let y = [0.9, 3.2, 4.8, 7.1, 9.3, 10.8];
    let s = [0.1, 0.2, 0.1, 0.4, 0.2, 0.3];
    let r = fit_curve(&Line, &x, &y, Some(&s), &[0.0, 0.0], &opts()).unwrap();
    let w: Vec<f64> = s.iter().map(|v| 1.0 / (v * v)).collect();
    let sw: f64 = w.iter().sum();
    let swx: f64 = w.iter().zip(&x).map(|(a, b)| a * b).sum();
    let swxx: f64 = w.iter().zip(&x).map(|(a, b)| a * b * b).sum();
    let d = sw * swxx - swx * swx;
    let (var_a, var_b, cov_ab) = (swxx / d, sw / d, -swx / d);
    assert!((r.covariance[(0, 0)] / var_a - 1.0).abs() < 1e-10);
    assert!((r.covariance[(1, 1)] / var_b - 1.0).abs() < 1e-10);
    assert!((r.covariance[(0, 1)] / cov_ab - 1.0).abs() < 1e-10);
    assert!(r.weighted);
    // the RSS is the weighted χ²
    let chi2: f64 = (0..6)
        .map(|i| w[i] * (y[i] - r.params[0] - r.params[1] * x[i]).powi(2))
        .sum();
    assert!((r.rss / chi2 - 1.0).abs() < 1e-10);
}
