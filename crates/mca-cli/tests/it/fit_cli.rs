//! End-to-end tests of `mca fit`: the built binary on small CSV files in a temp dir.
//!
//! Owns: the CLI contract of fitting — the JSON keys, the NIST Misra1a example from the
//! issue reproduced through `--expr`, the change-point mode, and the bad-input contract
//! (one line on stderr naming the problem, exit code 2). Must not know: solver internals.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Output;

use crate::common::mca;
use std::sync::atomic::{AtomicUsize, Ordering};

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// Writes `content` to a fresh file in a per-test temp directory.
fn write_csv(content: &str) -> PathBuf {
    let k = COUNTER.fetch_add(1, Ordering::SeqCst);
    // under the target directory (cargo's scratch for integration tests), not the system's
    // temp dir, which these small files would litter run after run
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("mca-fit-cli-{}-{k}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("data.csv");
    std::fs::write(&path, content).unwrap();
    path
}

fn json_of(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn misra_csv() -> PathBuf {
    let path = format!(
        "{}/../mca-fit/tests/data/nist/Misra1a.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut csv = String::from("x,y\n");
    for (x, y) in v["x"]
        .as_array()
        .unwrap()
        .iter()
        .zip(v["y"].as_array().unwrap())
    {
        csv.push_str(&format!(
            "{},{}\n",
            x.as_f64().unwrap(),
            y.as_f64().unwrap()
        ));
    }
    write_csv(&csv)
}

/// Porosity data from Eq. 15 (Cmax = 0.7213, m = 1.9026) with a small deterministic
/// perturbation, so the fit has residuals and standard errors.
fn porosity_csv() -> PathBuf {
    let mut csv = String::from("C,E,sE\n");
    for i in 0..31 {
        let c = 0.015 * i as f64;
        let e = (1.0 - c / 0.7213f64).powf(1.9026) + 0.004 * ((i * 7919 % 13) as f64 / 6.0 - 1.0);
        csv.push_str(&format!("{c},{e},0.004\n"));
    }
    write_csv(&csv)
}

fn digits(a: f64, c: f64) -> f64 {
    -((a - c) / c).abs().max(1e-16).log10()
}

#[test]
fn misra1a_through_expr_matches_the_certified_values() {
    let csv = misra_csv();
    let out = mca(&[
        "fit",
        csv.to_str().unwrap(),
        "--expr",
        "b1*(1-exp(-b2*x))",
        "--param",
        "b1=500",
        "--param",
        "b2=1e-4",
        "--json",
    ]);
    let v = json_of(&out);
    // NIST certified values; the acceptance is 6 significant digits (8 for the RSS)
    let cert = [
        ("b1", 2.3894212918E+02, 2.7070075241E+00),
        ("b2", 5.5015643181E-04, 7.2668688436E-06),
    ];
    for (name, value, sd) in cert {
        let p = v["params"][name].as_f64().unwrap();
        let s = v["stderr"][name].as_f64().unwrap();
        assert!(digits(p, value) >= 6.0, "{name} = {p}");
        assert!(digits(s, sd) >= 6.0, "se {name} = {s}");
    }
    assert!(digits(v["rss"].as_f64().unwrap(), 1.2455138894E-01) >= 8.0);
    assert_eq!(v["converged"], Value::Bool(true));
    assert!(v["iterations"].as_u64().unwrap() > 0);
    assert!(v["reason"].is_string());
}

#[test]
fn built_in_law_json_has_the_contract_keys() {
    let csv = porosity_csv();
    let out = mca(&[
        "fit",
        csv.to_str().unwrap(),
        "--model",
        "power",
        "--x",
        "C",
        "--y",
        "E",
        "--sigma",
        "sE",
        "--json",
    ]);
    let v = json_of(&out);
    for key in [
        "params",
        "stderr",
        "rss",
        "iterations",
        "converged",
        "reason",
        "covariance",
        "correlation",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    let cmax = v["params"]["Cmax"].as_f64().unwrap();
    let se = v["stderr"]["Cmax"].as_f64().unwrap();
    assert!((cmax - 0.7213).abs() < 3.0 * se, "Cmax {cmax} ± {se}");
    assert_eq!(v["weighted"], Value::Bool(true));
}

#[test]
fn table_output_lists_the_parameters() {
    let csv = porosity_csv();
    let out = mca(&[
        "fit",
        csv.to_str().unwrap(),
        "--model",
        "eq17",
        "--range",
        "0:0.45",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in ["Cmax", "C1", "stderr", "correlation", "converged"] {
        assert!(text.contains(needle), "no `{needle}` in\n{text}");
    }
}

#[test]
fn log_space_and_fitted_y0() {
    let csv = porosity_csv();
    let out = mca(&[
        "fit",
        csv.to_str().unwrap(),
        "--model",
        "exp",
        "--log",
        "--fit-y0",
        "--range",
        ":0.3",
        "--json",
    ]);
    let v = json_of(&out);
    assert!(v["params"]["y0"].as_f64().unwrap() > 0.5);
    assert_eq!(v["log_space"], Value::Bool(true));
}

#[test]
fn change_point_reports_c_star_with_an_uncertainty() {
    let mut csv = String::from("C,E\n");
    for i in 0..=45 {
        let c = 0.01 * i as f64 + 0.0025;
        let below = |c: f64| (1.0 - c / 0.7213f64).powf(1.9026);
        let e = if c < 0.2 {
            below(c)
        } else {
            below(0.2) * ((1.0 - c / 0.5f64) / (1.0 - 0.2 / 0.5f64)).powf(2.2)
        };
        csv.push_str(&format!(
            "{c},{}\n",
            e + 0.003 * ((i * 37 % 11) as f64 / 5.0 - 1.0)
        ));
    }
    let path = write_csv(&csv);
    let out = mca(&[
        "fit",
        path.to_str().unwrap(),
        "--change-point",
        "power:shifted-power",
        "--json",
    ]);
    let v = json_of(&out);
    let c = v["c_star"].as_f64().unwrap();
    let s = v["c_star_stderr"].as_f64().unwrap();
    assert!((c - 0.2).abs() <= s, "C* = {c} ± {s}");
    assert!(v["params"]["C*"].is_number());
    assert!(v["f_statistic"].as_f64().unwrap() > 10.0);
    assert!(v["stderr"]["below.Cmax"].is_number());
    assert_eq!(v["converged"], Value::Bool(true));
}

/// Bad input: exit code 2 and exactly one line on stderr that contains `needle`.
fn refuses(args: &[&str], needle: &str) {
    let out = mca(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: stderr {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
    assert!(
        out.stdout.is_empty(),
        "{args:?}: printed a report on bad input"
    );
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let good = porosity_csv();
    let g = good.to_str().unwrap();
    let empty = write_csv("");
    let header_only = write_csv("C,E\n");
    let nan = write_csv("C,E\n0,1\n0.1,NaN\n0.2,0.6\n0.3,0.4\n");
    let text = write_csv("C,E\n0,1\n0.1,abc\n");
    let two = write_csv("C,E\n0.1,0.8\n0.2,0.6\n");
    let nonpos = write_csv("C,E\n0,1\n0.1,0.8\n0.2,0.0\n0.3,0.3\n");
    let e = empty.to_str().unwrap();
    refuses(&["fit", e, "--model", "power"], "empty");
    refuses(
        &["fit", header_only.to_str().unwrap(), "--model", "power"],
        "no data rows",
    );
    refuses(
        &["fit", g, "--model", "power", "--y", "stiffness"],
        "stiffness",
    );
    refuses(
        &["fit", nan.to_str().unwrap(), "--model", "power"],
        "line 3",
    );
    refuses(&["fit", text.to_str().unwrap(), "--model", "power"], "abc");
    refuses(
        &["fit", two.to_str().unwrap(), "--model", "power"],
        "2 data points",
    );
    refuses(
        &["fit", nonpos.to_str().unwrap(), "--model", "power", "--log"],
        "line 4",
    );
    refuses(
        &["fit", g, "--expr", "b1*(1-", "--param", "b1=1"],
        "cannot parse",
    );
    refuses(
        &[
            "fit", g, "--expr", "b1*x", "--param", "b1=1", "--param", "b7=2",
        ],
        "b7",
    );
    refuses(&["fit", g, "--expr", "b1*x+b2", "--param", "b1=1"], "b2");
    refuses(&["fit", g, "--expr", "b1*x", "--param", "b1"], "NAME=VALUE");
    refuses(&["fit", g, "--model", "linear"], "linear");
    refuses(&["fit", g], "--model");
    refuses(
        &["fit", g, "--model", "power", "--expr", "a*x"],
        "exclusive",
    );
    refuses(
        &["fit", "/nonexistent/data.csv", "--model", "power"],
        "cannot read",
    );
    refuses(&["fit", g, "--model", "power", "--range", "2:3"], "--range");
    refuses(&["fit", g, "--model", "power", "--range", "x"], "LO:HI");
    refuses(&["fit", g, "--model", "shifted-power", "--fit-y0"], "y0");
    refuses(&["fit", g, "--change-point", "power"], "BELOW:ABOVE");
    refuses(&["fit", g, "--model", "power", "--param", "k=2"], "k");
}

/// `mca fit --model eq17` recovers the paper's Fig. 10b parameters (Cmax 0.3481, m 4.8947,
/// C1 0.4018, n 0.6903) to 1e-4 from noise-free data over the paper's range 0 ≤ C ≤ 0.25.
/// The data are Eq. 17 written out here, σ/σ0 = (1 − (C/Cmax)^m) / (1 + (C/C1)^n), printed
/// with 17 significant digits, so only the fit limits the recovery.
#[test]
fn eq17_recovers_the_paper_parameters_from_noise_free_data() {
    let truth = [
        ("Cmax", 0.3481),
        ("m", 4.8947),
        ("C1", 0.4018),
        ("n", 0.6903),
    ];
    let mut csv = String::from("C,strength\n");
    for i in 0..=25 {
        let c = 0.01 * i as f64;
        let y = (1.0 - (c / 0.3481f64).powf(4.8947)) / (1.0 + (c / 0.4018f64).powf(0.6903));
        csv.push_str(&format!("{c:.17e},{y:.17e}\n"));
    }
    let path = write_csv(&csv);
    let v = json_of(&mca(&[
        "fit",
        path.to_str().unwrap(),
        "--model",
        "eq17",
        "--json",
    ]));
    for (name, value) in truth {
        let p = v["params"][name].as_f64().unwrap();
        assert!(
            ((p - value) / value).abs() <= 1e-4,
            "{name} = {p}, paper {value}: {v}"
        );
    }
}

/// A quoted field may hold the delimiter (a column named "porosity, C" and a label column
/// with commas): the columns stay where the header puts them, and the fit is the same as
/// on the plain file.
#[test]
fn quoted_fields_with_commas_keep_their_columns() {
    let law = |c: f64| (1.0 - c / 0.7213).powf(1.9026);
    let mut plain = String::from("C,E\n");
    let mut quoted = String::from("\"sample, as built\",\"porosity, C\",E\n");
    for k in 0..8 {
        let c = 0.05 * k as f64;
        plain.push_str(&format!("{c},{}\n", law(c)));
        quoted.push_str(&format!("\"brick {k}, seed 1\",{c},{}\n", law(c)));
    }
    let fit = |path: PathBuf, x: &str| {
        json_of(&mca(&[
            "fit",
            path.to_str().unwrap(),
            "--model",
            "power",
            "--x",
            x,
            "--y",
            "E",
            "--json",
        ]))
    };
    let a = fit(write_csv(&plain), "C");
    let b = fit(write_csv(&quoted), "porosity, C");
    assert_eq!(a["params"], b["params"]);
    assert!((b["params"]["Cmax"].as_f64().unwrap() - 0.7213).abs() < 1e-6);
}

/// A row with more fields than the header is refused naming its line (not cut silently), a
/// UTF-8 byte-order mark is not part of the first column's name, and a fit the data do not
/// determine says so in its JSON and on stderr.
#[test]
fn ragged_rows_bom_and_undetermined_fits() {
    let o = mca(&[
        "fit",
        write_csv("porosity,e_rel\n0,1\n0.1,0.8,7\n0.2,0.6\n")
            .to_str()
            .unwrap(),
        "--model",
        "exp",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("line 3") && err.contains("3 fields"), "{err}");

    let o = mca(&[
        "fit",
        write_csv("\u{feff}porosity,e_rel\n0,1\n0.1,0.8\n0.2,0.6\n0.3,0.45\n")
            .to_str()
            .unwrap(),
        "--model",
        "exp",
        "--x",
        "porosity",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // constant y: Cmax and m of Eq. 15 are not identified
    let o = mca(&[
        "fit",
        write_csv("porosity,e_rel\n0,0.5\n0.1,0.5\n0.2,0.5\n0.3,0.5\n0.4,0.5\n")
            .to_str()
            .unwrap(),
        "--model",
        "power",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["identifiable"], false, "{v}");
    assert!(!v["warnings"].as_array().unwrap().is_empty());
    assert!(String::from_utf8_lossy(&o.stderr).contains("warning: "));
}
