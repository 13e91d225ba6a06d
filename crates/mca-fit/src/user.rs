//! User laws: a formula in x and named parameters, parsed and differentiated by exmex.
//!
//! Owns: [`ExprModel`] (the parsed formula, its symbolic partial derivatives per
//! parameter and the mapping from parameter vectors to exmex's alphabetical variable
//! order) and the matching of named starting values. Must not know: where the formula or
//! the names come from (command line, files).
//!
//! Why exmex: it is maintained, evaluates a flattened expression quickly and derives
//! partial derivatives symbolically, so user laws get an analytic Jacobian like the
//! built-in ones; a formula whose derivative exmex cannot form falls back to finite
//! differences instead of failing.

use crate::curve::Model;
use crate::error::FitError;
use exmex::FlatEx;
use exmex::prelude::*;

/// A parsed user law y = f(x; p₁, …, p_k).
pub struct ExprModel {
    text: String,
    expr: FlatEx<f64>,
    /// ∂f/∂pⱼ in parameter order; `None` when exmex could not differentiate.
    partials: Option<Vec<FlatEx<f64>>>,
    /// parameter names, in the order of exmex's (alphabetical) variables without x
    names: Vec<String>,
    /// position of x among exmex's variables, if x occurs
    x_slot: Option<usize>,
    /// exmex variable slot of each parameter
    param_slots: Vec<usize>,
    n_vars: usize,
}

impl std::fmt::Debug for ExprModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExprModel")
            .field("text", &self.text)
            .field("names", &self.names)
            .field("analytic", &self.partials.is_some())
            .finish()
    }
}

impl ExprModel {
    /// Parses `text`, a formula in the covariate `x_name` and any other names, which become
    /// the parameters (in alphabetical order).
    pub fn parse(text: &str, x_name: &str) -> Result<ExprModel, FitError> {
        let err = |message: String| FitError::Expression {
            expr: text.to_string(),
            message,
        };
        if text.trim().is_empty() {
            return Err(err("the expression is empty".into()));
        }
        let expr = exmex::parse::<f64>(text).map_err(|e| err(e.msg().to_string()))?;
        let vars: Vec<String> = expr.var_names().to_vec();
        let x_slot = vars.iter().position(|v| v == x_name);
        let mut names = Vec::new();
        let mut param_slots = Vec::new();
        for (k, v) in vars.iter().enumerate() {
            if Some(k) != x_slot {
                names.push(v.clone());
                param_slots.push(k);
            }
        }
        if names.is_empty() {
            return Err(err(format!(
                "it has no parameters (names other than `{x_name}`) to fit"
            )));
        }
        // a derivative keeps the variable list of its parent in exmex; check rather
        // than assume, since evaluation is positional
        let partials: Option<Vec<FlatEx<f64>>> = param_slots
            .iter()
            .map(|&slot| {
                expr.clone()
                    .partial(slot)
                    .ok()
                    .filter(|d| d.var_names().len() == vars.len())
            })
            .collect();
        let model = ExprModel {
            text: text.to_string(),
            expr,
            partials,
            names,
            x_slot,
            param_slots,
            n_vars: vars.len(),
        };
        Ok(model)
    }

    /// The formula as given.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Whether exmex produced symbolic derivatives for every parameter.
    pub fn has_analytic_gradient(&self) -> bool {
        self.partials.is_some()
    }

    /// The start vector (in [`Model::param_names`] order) from (name, value) pairs: every
    /// name must be a parameter of the formula and every parameter must get a value.
    pub fn start_from(&self, named: &[(String, f64)]) -> Result<Vec<f64>, FitError> {
        let mut start = vec![None; self.names.len()];
        for (name, value) in named {
            match self.names.iter().position(|n| n == name) {
                Some(j) => start[j] = Some(*value),
                None => {
                    return Err(FitError::UnknownParameter {
                        name: name.clone(),
                        known: self.names.join(", "),
                    });
                }
            }
        }
        start
            .iter()
            .zip(&self.names)
            .map(|(v, n)| v.ok_or_else(|| FitError::MissingStart { name: n.clone() }))
            .collect()
    }

    fn vars(&self, x: f64, params: &[f64]) -> Vec<f64> {
        let mut vars = vec![0.0; self.n_vars];
        if let Some(s) = self.x_slot {
            vars[s] = x;
        }
        for (j, &slot) in self.param_slots.iter().enumerate() {
            vars[slot] = params[j];
        }
        vars
    }
}

impl Model for ExprModel {
    fn param_names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn value(&self, x: f64, params: &[f64]) -> f64 {
        // an evaluation error (impossible for float operators once parsed) reads as NaN,
        // which the solver treats as outside the model's domain
        self.expr.eval(&self.vars(x, params)).unwrap_or(f64::NAN)
    }

    fn gradient(&self, x: f64, params: &[f64], grad: &mut [f64]) -> bool {
        let Some(partials) = &self.partials else {
            return false;
        };
        let vars = self.vars(x, params);
        for (g, d) in grad.iter_mut().zip(partials) {
            *g = d.eval(&vars).unwrap_or(f64::NAN);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn misra_formula_has_alphabetical_parameters_and_exact_derivatives() {
        let m = ExprModel::parse("b1*(1-exp(-b2*x))", "x").unwrap();
        assert_eq!(m.param_names(), vec!["b1", "b2"]);
        assert!(m.has_analytic_gradient());
        let p = [238.9f64, 5.5e-4];
        let x = 300.0;
        let e = (-p[1] * x).exp();
        assert!((m.value(x, &p) - p[0] * (1.0 - e)).abs() < 1e-12);
        let mut g = [0.0; 2];
        assert!(m.gradient(x, &p, &mut g));
        // symbolic derivatives: equal to the hand-written ones to rounding
        assert!((g[0] - (1.0 - e)).abs() < 1e-14);
        assert!((g[1] - p[0] * x * e).abs() < 1e-9);
    }

    #[test]
    fn x_may_sort_anywhere_among_the_variables() {
        // "a" < "x" < "z": x sits in the middle of exmex's variable list
        let m = ExprModel::parse("a + z*x", "x").unwrap();
        assert_eq!(m.param_names(), vec!["a", "z"]);
        assert_eq!(m.value(2.0, &[1.0, 3.0]), 7.0);
    }

    #[test]
    fn bad_formulas_and_names_are_typed_errors() {
        assert!(matches!(
            ExprModel::parse("b1*(1-", "x"),
            Err(FitError::Expression { .. })
        ));
        assert!(matches!(
            ExprModel::parse("", "x"),
            Err(FitError::Expression { .. })
        ));
        assert!(matches!(
            ExprModel::parse("2*x", "x"),
            Err(FitError::Expression { .. })
        ));
        let m = ExprModel::parse("b1*x+b2", "x").unwrap();
        assert!(matches!(
            m.start_from(&[("b1".into(), 1.0), ("b3".into(), 2.0)]),
            Err(FitError::UnknownParameter { .. })
        ));
        assert!(matches!(
            m.start_from(&[("b1".into(), 1.0)]),
            Err(FitError::MissingStart { .. })
        ));
        assert_eq!(
            m.start_from(&[("b2".into(), 2.0), ("b1".into(), 1.0)])
                .unwrap(),
            vec![1.0, 2.0]
        );
    }
}
