//! `mca fit DATA.csv ...`: fit a porosity law, a user formula or a change point to a CSV
//! table and print a report (a table, or one JSON object with `--json`).
//!
//! Owns: the command-line surface of fitting (flags, `--param NAME=VALUE`, `--range`),
//! reading the CSV columns, turning `FitError`s into one-line messages that name the file
//! line or the flag, exit codes (bad input → 2 via `input_error`, a fit that fails after it
//! started → 1), and the report formats. Must not know: how fitting works (`mca-fit`).

use crate::error::input_error;
use clap::Args;
use mca_fit::{
    ChangePointReport, ExprModel, FitError, FitOptions, FitReport, Law, LawKind, Model,
    fit_change_point, fit_curve,
};
use serde_json::{Map, Value, json};
use std::path::{Path, PathBuf};

/// Fit a porosity law, a user formula or a change point to a CSV table.
#[derive(Args, Debug)]
pub struct FitArgs {
    /// Data file: CSV with a header row (comma, tab, semicolon or whitespace separated;
    /// lines starting with # are comments).
    pub data: PathBuf,
    /// Built-in law: power (Eq. 15), shifted-power (Eq. 16), exp, eq17 (Eq. 17).
    #[arg(long, value_name = "LAW")]
    pub model: Option<String>,
    /// User law: a formula in x and named parameters, e.g. "b1*(1-exp(-b2*x))" (x is
    /// always called x in the formula, whatever the column is called).
    #[arg(long, value_name = "FORMULA")]
    pub expr: Option<String>,
    /// Starting value NAME=VALUE of a parameter (repeatable; required for every
    /// parameter of --expr, optional for a built-in law).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Change-point fit: BELOW:ABOVE laws split at a fitted porosity C*, e.g.
    /// power:shifted-power.
    #[arg(long, value_name = "BELOW:ABOVE")]
    pub change_point: Option<String>,
    /// Column of x: a header name or a 1-based number (default: the first column).
    #[arg(long, value_name = "COL")]
    pub x: Option<String>,
    /// Column of y: a header name or a 1-based number (default: the second column).
    #[arg(long, value_name = "COL")]
    pub y: Option<String>,
    /// Column of the standard deviations of y (weights 1/σ²; the covariance is then not
    /// rescaled by the residuals).
    #[arg(long, value_name = "COL")]
    pub sigma: Option<String>,
    /// Keep only the points with LO ≤ x ≤ HI (either side may be left empty).
    #[arg(long, value_name = "LO:HI")]
    pub range: Option<String>,
    /// Fit ln y against ln f (as the paper plots log(E/E0)); needs y > 0.
    #[arg(long)]
    pub log: bool,
    /// Fit y0 too (built-in laws; by default y0 is fixed, for normalised data).
    #[arg(long)]
    pub fit_y0: bool,
    /// The fixed value of y0 when it is not fitted.
    #[arg(long, default_value_t = 1.0)]
    pub y0: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The columns read from the file, and the file line of each kept point.
struct Table {
    x: Vec<f64>,
    y: Vec<f64>,
    sigma: Option<Vec<f64>>,
    lines: Vec<usize>,
    x_name: String,
    y_name: String,
}

pub fn execute(args: FitArgs) -> anyhow::Result<()> {
    let modes = [
        args.model.is_some(),
        args.expr.is_some(),
        args.change_point.is_some(),
    ];
    match modes.iter().filter(|&&m| m).count() {
        0 => {
            return Err(input_error(
                "give one of --model LAW, --expr FORMULA or --change-point BELOW:ABOVE",
            ));
        }
        1 => {}
        _ => {
            return Err(input_error(
                "--model, --expr and --change-point are exclusive: give only one",
            ));
        }
    }
    if !args.y0.is_finite() {
        return Err(input_error(format!("--y0 must be finite, got {}", args.y0)));
    }
    let named = parse_params(&args.params)?;
    if args.change_point.is_some() && !named.is_empty() {
        return Err(input_error(
            "--param is not used by --change-point (both sides start automatically)",
        ));
    }
    let range = args.range.as_deref().map(parse_range).transpose()?;
    let table = read_table(&args.data, &args, range)?;
    let options = FitOptions {
        log_space: args.log,
        ..FitOptions::default()
    };
    let path = args.data.display().to_string();
    let sigma = table.sigma.as_deref();

    if let Some(spec) = &args.change_point {
        let (below, above) = spec.split_once(':').ok_or_else(|| {
            input_error(format!(
                "--change-point wants BELOW:ABOVE (e.g. power:shifted-power), got `{spec}`"
            ))
        })?;
        let below = change_point_law(below, &args)?;
        let above = change_point_law(above, &args)?;
        let report = fit_change_point(&below, &above, &table.x, &table.y, sigma, &options)
            .map_err(|e| fit_error(e, &table, &path))?;
        let header = format!(
            "change point {}:{} on {path}, {} points, x = {}, y = {}",
            below.kind.name(),
            above.kind.name(),
            table.x.len(),
            table.x_name,
            table.y_name
        );
        if args.json {
            emit(&format!("{}\n", change_point_json(&report, spec, &table)));
        } else {
            emit(&change_point_table(&report, &header));
        }
        return finish(
            report.below.converged && report.above.converged,
            "change-point",
        );
    }

    let (report, label) = if let Some(text) = &args.expr {
        let model = ExprModel::parse(text, "x").map_err(|e| input_error(e.to_string()))?;
        let start = model.start_from(&named).map_err(|e| match e {
            FitError::MissingStart { name } => input_error(format!(
                "parameter `{name}` of the expression has no starting value: give --param {name}=VALUE"
            )),
            other => input_error(other.to_string()),
        })?;
        let r = fit_curve(&model, &table.x, &table.y, sigma, &start, &options)
            .map_err(|e| fit_error(e, &table, &path))?;
        (r, format!("expr {text}"))
    } else {
        let name = args.model.as_deref().unwrap_or_default();
        let law = law_from(name, &args)?;
        let mut start = law.start(&table.x, &table.y);
        let names = law.param_names();
        for (n, v) in &named {
            match names.iter().position(|k| k == n) {
                Some(j) => start[j] = *v,
                None => {
                    return Err(input_error(format!(
                        "--param {n}: law `{name}` has no parameter `{n}` (its parameters: {})",
                        names.join(", ")
                    )));
                }
            }
        }
        let r = law
            .fit_from(&table.x, &table.y, sigma, &start, &options)
            .map_err(|e| fit_error(e, &table, &path))?;
        (r, law_label(&law))
    };
    let header = format!(
        "{label} on {path}, {} points, x = {}, y = {}{}",
        table.x.len(),
        table.x_name,
        table.y_name,
        if args.log {
            ", fitted in log space"
        } else {
            ""
        }
    );
    if args.json {
        let mut obj = report_json(&report);
        obj.insert("model".into(), json!(label));
        obj.insert("n_points".into(), json!(table.x.len()));
        emit(&format!("{}\n", Value::Object(obj)));
    } else {
        emit(&report_table(&report, &header));
    }
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    finish(report.converged, "fit")
}

/// Writes the report to stdout; a closed pipe (`| head`) is not an error of the fit.
fn emit(text: &str) {
    crate::outln!("{}", text.trim_end_matches('\n'));
}

/// A report was printed; a non-converged fit still exits 1 so scripts notice.
fn finish(converged: bool, what: &str) -> anyhow::Result<()> {
    if converged {
        Ok(())
    } else {
        anyhow::bail!(
            "{what} did not converge (evaluation limit reached); the report above is not a minimum"
        )
    }
}

fn law_from(name: &str, args: &FitArgs) -> anyhow::Result<Law> {
    let kind = LawKind::from_name(name).ok_or_else(|| {
        input_error(format!(
            "unknown --model `{name}` (choose from {})",
            LawKind::ALL.map(|k| k.name()).join(", ")
        ))
    })?;
    if args.fit_y0 {
        Law::with_fitted_y0(kind).map_err(|e| input_error(format!("--fit-y0: {e}")))
    } else {
        Ok(Law {
            y0: args.y0,
            ..Law::normalised(kind)
        })
    }
}

/// Like [`law_from`] but `--fit-y0` does not apply to `shifted-power`, whose prefactor
/// EP already carries the level.
fn change_point_law(name: &str, args: &FitArgs) -> anyhow::Result<Law> {
    let kind = LawKind::from_name(name.trim()).ok_or_else(|| {
        input_error(format!(
            "unknown law `{name}` in --change-point (choose from {})",
            LawKind::ALL.map(|k| k.name()).join(", ")
        ))
    })?;
    if args.fit_y0 && kind != LawKind::ShiftedPower {
        Law::with_fitted_y0(kind).map_err(|e| input_error(e.to_string()))
    } else {
        Ok(Law {
            y0: args.y0,
            ..Law::normalised(kind)
        })
    }
}

fn law_label(law: &Law) -> String {
    let eq = match law.kind {
        LawKind::Power => "Eq. 15: y = y0 (1 - C/Cmax)^m",
        LawKind::ShiftedPower => "Eq. 16: y = y0 EP (1 - C/Cmax)^m",
        LawKind::Exp => "y = y0 exp(-m C)",
        LawKind::Eq17 => "Eq. 17: y = y0 (1 - (C/Cmax)^m) / (1 + (C/C1)^n)",
    };
    let y0 = if law.fit_y0 {
        String::new()
    } else {
        format!(", y0 = {}", law.y0)
    };
    format!("{} ({eq}{y0})", law.kind.name())
}

/// `--param NAME=VALUE` pairs.
fn parse_params(raw: &[String]) -> anyhow::Result<Vec<(String, f64)>> {
    let mut out: Vec<(String, f64)> = Vec::new();
    for p in raw {
        let (name, value) = p
            .split_once('=')
            .ok_or_else(|| input_error(format!("--param wants NAME=VALUE, got `{p}`")))?;
        let name = name.trim();
        if name.is_empty() {
            return Err(input_error(format!("--param `{p}` has no name")));
        }
        let v: f64 = value.trim().parse().map_err(|_| {
            input_error(format!(
                "--param {name}: `{}` is not a number",
                value.trim()
            ))
        })?;
        if !v.is_finite() {
            return Err(input_error(format!(
                "--param {name}: value must be finite, got {v}"
            )));
        }
        if out.iter().any(|(n, _)| n == name) {
            return Err(input_error(format!("--param {name} is given twice")));
        }
        out.push((name.to_string(), v));
    }
    Ok(out)
}

/// `LO:HI` with either side optional.
fn parse_range(s: &str) -> anyhow::Result<(f64, f64)> {
    let bad = || {
        input_error(format!(
            "--range wants LO:HI (e.g. 0:0.3 or :0.3), got `{s}`"
        ))
    };
    let (lo, hi) = s.split_once(':').ok_or_else(bad)?;
    let side = |t: &str, default: f64| -> anyhow::Result<f64> {
        let t = t.trim();
        if t.is_empty() {
            Ok(default)
        } else {
            t.parse::<f64>()
                .ok()
                .filter(|v| !v.is_nan())
                .ok_or_else(bad)
        }
    };
    let lo = side(lo, f64::NEG_INFINITY)?;
    let hi = side(hi, f64::INFINITY)?;
    if lo > hi {
        return Err(input_error(format!("--range {s}: LO is above HI")));
    }
    Ok((lo, hi))
}

/// The rows of a table as (line number, fields), blank lines and `#` comments skipped. Comma-,
/// tab- or semicolon-separated tables (the delimiter is the first of these in the header row)
/// are read by the csv crate, so a quoted field may hold the delimiter; any other table is
/// split at whitespace.
fn table_rows(text: &str, shown: &str) -> anyhow::Result<Vec<(usize, Vec<String>)>> {
    let header_line = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .unwrap_or("");
    let Some(delim) = [b',', b'\t', b';']
        .into_iter()
        .find(|&d| header_line.as_bytes().contains(&d))
    else {
        return Ok(text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
            .map(|(i, l)| {
                let unquote = |f: &str| f.trim_matches('"').to_string();
                (i, l.split_whitespace().map(unquote).collect())
            })
            .collect());
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .delimiter(delim)
        .comment(Some(b'#'))
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| input_error(format!("{shown}: {e}")))?;
        if record.iter().all(str::is_empty) {
            continue;
        }
        let line = record.position().map_or(0, |p| p.line() as usize);
        rows.push((line, record.iter().map(str::to_string).collect()));
    }
    Ok(rows)
}

/// Finds a column by header name, else by 1-based number.
fn column(header: &[String], spec: &str, flag: &str, path: &str) -> anyhow::Result<usize> {
    if let Some(i) = header.iter().position(|h| h == spec) {
        return Ok(i);
    }
    if let Ok(k) = spec.parse::<usize>()
        && (1..=header.len()).contains(&k)
    {
        return Ok(k - 1);
    }
    Err(input_error(format!(
        "{flag} {spec}: no such column in {path} (columns: {})",
        header.join(", ")
    )))
}

fn read_table(path: &Path, args: &FitArgs, range: Option<(f64, f64)>) -> anyhow::Result<Table> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| input_error(format!("cannot read {shown}: {e}")))?;
    let rows = table_rows(&text, &shown)?;
    // a row with more or fewer fields than the header is an error, not silently cut or padded
    if let Some((_, header)) = rows.first()
        && let Some((line, row)) = rows.iter().find(|(_, r)| r.len() != header.len())
    {
        return Err(input_error(format!(
            "{shown}, line {line}: {} fields where the header has {} ({})",
            row.len(),
            header.len(),
            header.join(", ")
        )));
    }
    let mut rows = rows.into_iter();
    let Some((_, header)) = rows.next() else {
        return Err(input_error(format!("{shown} is empty (no header row)")));
    };
    let ix = match &args.x {
        Some(s) => column(&header, s, "--x", &shown)?,
        None => 0,
    };
    let iy = match &args.y {
        Some(s) => column(&header, s, "--y", &shown)?,
        None => {
            if header.len() < 2 {
                return Err(input_error(format!(
                    "{shown} has one column ({}); name the y column with --y",
                    header.join(", ")
                )));
            }
            1
        }
    };
    let is = args
        .sigma
        .as_ref()
        .map(|s| column(&header, s, "--sigma", &shown))
        .transpose()?;

    let mut t = Table {
        x: Vec::new(),
        y: Vec::new(),
        sigma: is.map(|_| Vec::new()),
        lines: Vec::new(),
        x_name: header[ix].clone(),
        y_name: header[iy].clone(),
    };
    let mut any_row = false;
    for (line_no, fields) in rows {
        any_row = true;
        let get = |i: usize| -> anyhow::Result<f64> {
            let name = &header[i];
            let f = fields.get(i).ok_or_else(|| {
                input_error(format!(
                    "{shown} line {line_no}: missing column `{name}` ({} fields, header has {})",
                    fields.len(),
                    header.len()
                ))
            })?;
            let v: f64 = f.parse().map_err(|_| {
                input_error(format!(
                    "{shown} line {line_no}: column `{name}`: `{f}` is not a number"
                ))
            })?;
            if !v.is_finite() {
                return Err(input_error(format!(
                    "{shown} line {line_no}: column `{name}` is {v} (data must be finite)"
                )));
            }
            Ok(v)
        };
        let x = get(ix)?;
        let y = get(iy)?;
        let s = is.map(get).transpose()?;
        if let Some((lo, hi)) = range
            && (x < lo || x > hi)
        {
            continue;
        }
        t.x.push(x);
        t.y.push(y);
        if let (Some(col), Some(v)) = (t.sigma.as_mut(), s) {
            col.push(v);
        }
        t.lines.push(line_no);
    }
    if !any_row {
        return Err(input_error(format!(
            "{shown} has a header but no data rows"
        )));
    }
    if t.x.is_empty() {
        return Err(input_error(format!(
            "--range {}: no point of {shown} lies in it",
            args.range.as_deref().unwrap_or("")
        )));
    }
    Ok(t)
}

/// One-line message for a fit error, naming file lines where the error names a point.
/// Input problems exit 2; a singular Jacobian at the solution is a result about the data
/// and the model, reported with exit 1 and the best parameters found.
fn fit_error(e: FitError, t: &Table, path: &str) -> anyhow::Error {
    let line = |i: usize| t.lines.get(i).copied().unwrap_or(0);
    match e {
        FitError::NonPositiveForLog { index, value } => input_error(format!(
            "{path} line {}: y = {value} is not positive, but --log needs y > 0",
            line(index)
        )),
        FitError::NonPositiveSigma { index, value } => input_error(format!(
            "{path} line {}: sigma = {value} must be positive",
            line(index)
        )),
        FitError::NonFiniteStart { index, x, detail } => input_error(format!(
            "{path} line {} (x = {x}): {detail} at the starting values; give other starts with --param NAME=VALUE",
            line(index)
        )),
        FitError::TooFewPoints {
            points,
            params,
            needed,
        } => input_error(format!(
            "{path}: {points} data points but {params} parameters need at least {needed}"
        )),
        e @ FitError::SingularJacobian { .. } => {
            let FitError::SingularJacobian { params, rss, .. } = &e else {
                unreachable!()
            };
            anyhow::anyhow!("{e} (best parameters {params:?}, rss {rss:e})")
        }
        FitError::NonFiniteJacobian { .. } => anyhow::anyhow!("{e}"),
        other => input_error(other.to_string()),
    }
}

fn named_map(names: &[String], values: &[f64]) -> Value {
    let mut m = Map::new();
    for (n, v) in names.iter().zip(values) {
        m.insert(n.clone(), json!(v));
    }
    Value::Object(m)
}

/// A p × p matrix as nested arrays (row-major).
fn matrix_json(p: usize, get: impl Fn(usize, usize) -> f64) -> Value {
    Value::Array(
        (0..p)
            .map(|i| Value::Array((0..p).map(|j| json!(get(i, j))).collect()))
            .collect(),
    )
}

fn report_json(r: &FitReport) -> Map<String, Value> {
    let mut o = Map::new();
    o.insert("params".into(), named_map(&r.names, &r.params));
    o.insert("stderr".into(), named_map(&r.names, &r.stderr));
    o.insert("param_order".into(), json!(r.names));
    o.insert(
        "covariance".into(),
        matrix_json(r.names.len(), |i, j| r.covariance[(i, j)]),
    );
    o.insert(
        "correlation".into(),
        matrix_json(r.names.len(), |i, j| r.correlation[(i, j)]),
    );
    o.insert("rss".into(), json!(r.rss));
    o.insert("reduced_chi2".into(), json!(r.reduced_chi2));
    o.insert("dof".into(), json!(r.dof));
    o.insert("iterations".into(), json!(r.iterations));
    o.insert("evaluations".into(), json!(r.evaluations));
    o.insert("converged".into(), json!(r.converged));
    o.insert("reason".into(), json!(r.reason.code()));
    o.insert("reason_text".into(), json!(r.reason.describe()));
    o.insert("log_space".into(), json!(r.log_space));
    o.insert("weighted".into(), json!(r.weighted));
    o.insert("analytic_jacobian".into(), json!(r.analytic_jacobian));
    o.insert("condition".into(), json!(r.condition));
    o.insert("identifiable".into(), json!(r.identifiable()));
    o.insert("warnings".into(), json!(r.warnings));
    let at: Vec<&String> = r
        .names
        .iter()
        .zip(&r.at_bound)
        .filter(|(_, b)| **b)
        .map(|(n, _)| n)
        .collect();
    o.insert("at_bound".into(), json!(at));
    o
}

fn change_point_json(r: &ChangePointReport, spec: &str, t: &Table) -> Value {
    // top level: the contract keys, with the two sides' parameters prefixed
    let mut names = vec!["C*".to_string()];
    let mut values = vec![r.c_star];
    let mut errs = vec![r.c_star_stderr];
    for (side, rep) in [("below", &r.below), ("above", &r.above)] {
        for j in 0..rep.names.len() {
            names.push(format!("{side}.{}", rep.names[j]));
            values.push(rep.params[j]);
            errs.push(rep.stderr[j]);
        }
    }
    let reason = format!(
        "below: {}; above: {}",
        r.below.reason.code(),
        r.above.reason.code()
    );
    json!({
        "model": format!("change-point {spec}"),
        "n_points": t.x.len(),
        "params": named_map(&names, &values),
        "stderr": named_map(&names, &errs),
        "c_star": r.c_star,
        "c_star_stderr": r.c_star_stderr,
        "interval": [r.interval.0, r.interval.1],
        "crossing": r.crossing,
        "rss": r.rss,
        "single_law_rss": r.single_law_rss,
        "f_statistic": r.f_statistic,
        "iterations": r.below.iterations + r.above.iterations,
        "converged": r.below.converged && r.above.converged,
        "reason": reason,
        "below": Value::Object(report_json(&r.below)),
        "above": Value::Object(report_json(&r.above)),
        "profile": r.profile.iter().map(|p| json!({"lo": p.lo, "hi": p.hi, "rss": p.rss})).collect::<Vec<_>>(),
    })
}

fn params_block(r: &FitReport, out: &mut String) {
    use std::fmt::Write;
    let w = r.names.iter().map(|n| n.len()).max().unwrap_or(5).max(5);
    let _ = writeln!(
        out,
        "  {:<w$}  {:>16}  {:>12}  {:>9}",
        "param", "value", "stderr", "rel"
    );
    for j in 0..r.names.len() {
        let rel = if r.params[j] != 0.0 {
            format!("{:.3}%", 100.0 * r.stderr[j] / r.params[j].abs())
        } else {
            "-".into()
        };
        let flag = if r.at_bound[j] { "  (at bound)" } else { "" };
        let _ = writeln!(
            out,
            "  {:<w$}  {:>16.9e}  {:>12.4e}  {:>9}{flag}",
            r.names[j], r.params[j], r.stderr[j], rel
        );
    }
    let _ = writeln!(
        out,
        "  rss {:.6e}, reduced chi2 {:.6e}, dof {}{}",
        r.rss,
        r.reduced_chi2,
        r.dof,
        if r.weighted {
            " (sigma given)"
        } else {
            " (s² from residuals)"
        }
    );
    let _ = writeln!(
        out,
        "  {}: {} ({} iterations, {} evaluations, {} Jacobian)",
        if r.converged {
            "converged"
        } else {
            "NOT converged"
        },
        r.reason.describe(),
        r.iterations,
        r.evaluations,
        if r.analytic_jacobian {
            "analytic"
        } else {
            "finite-difference"
        }
    );
    for w in &r.warnings {
        let _ = writeln!(out, "  WARNING: {w}");
    }
    if r.names.len() > 1 {
        let _ = writeln!(out, "  correlation:");
        let _ = write!(out, "  {:<w$}", "");
        for n in &r.names {
            let _ = write!(out, " {n:>8}");
        }
        let _ = writeln!(out);
        for i in 0..r.names.len() {
            let _ = write!(out, "  {:<w$}", r.names[i]);
            for j in 0..r.names.len() {
                let _ = write!(out, " {:>8.4}", r.correlation[(i, j)]);
            }
            let _ = writeln!(out);
        }
    }
}

fn report_table(r: &FitReport, header: &str) -> String {
    let mut out = format!("{header}\n");
    params_block(r, &mut out);
    out
}

fn change_point_table(r: &ChangePointReport, header: &str) -> String {
    use std::fmt::Write;
    let mut out = format!("{header}\n");
    let _ = writeln!(
        out,
        "  C* = {:.6} ± {:.6} (68% profile interval {:.6} .. {:.6}; {})",
        r.c_star,
        r.c_star_stderr,
        r.interval.0,
        r.interval.1,
        if r.crossing {
            "where the fitted curves cross"
        } else {
            "midpoint of the best gap"
        }
    );
    let _ = writeln!(
        out,
        "  total rss {:.6e}, {} points, {} parameters",
        r.rss, r.n_points, r.n_params
    );
    let _ = writeln!(
        out,
        "  break vs the below law on all points: rss {:.6e}, F = {:.3} (F of order 1: the data show no break)",
        r.single_law_rss, r.f_statistic
    );
    let _ = writeln!(out, "below C* ({} points):", r.below.n_points);
    params_block(&r.below, &mut out);
    let _ = writeln!(out, "above C* ({} points):", r.above.n_points);
    params_block(&r.above, &mut out);
    out
}
