//! End-to-end tests of `mca run`: the files of a run, the summary's fields, VTK output, and
//! the bad-input contract (exit 2, one-line error naming the key, nothing written).

use std::path::PathBuf;

use crate::common::mca;

fn temp_dir(name: &str) -> PathBuf {
    crate::common::temp_dir("run-cli", name)
}

#[test]
fn a_run_writes_diagram_summary_scene_and_vtk() {
    let out = temp_dir("files");
    let mut args = vec![
        "run",
        "--json",
        "--threads",
        "2",
        "--vtk",
        "50",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(crate::common::TINY);
    let o = mca(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary, on_disk);
    for key in [
        "e_eff_pa",
        "nu_eff",
        "max_stress_pa",
        "strain_at_peak",
        "porosity",
        "n_automata",
        "n_pairs",
        "steps",
        "dt_s",
        "wall_s",
        "automaton_steps_per_s",
        "threads",
        "seed",
        "scene",
    ] {
        assert!(!summary[key].is_null(), "summary.{key} missing");
    }
    assert_eq!(summary["complete"], true);
    // 0.3 % strain of a σc = 2 GPa brick ends on the rising branch: no strength is claimed,
    // the largest stress so far is the lower bound
    assert_eq!(summary["peak_passed"], false);
    assert!(summary["strength_pa"].is_null());
    assert_eq!(summary["rotation_law"], "paper-eq14");
    assert_eq!(summary["threads"], 2);
    assert_eq!(summary["scene"]["sample"]["base"], 3.0);
    let e = summary["e_eff_pa"].as_f64().unwrap();
    assert!(
        e > 40e9 && e < 100e9,
        "a 3 d brick of 80 GPa material: E_eff = {e}"
    );

    let csv = std::fs::read_to_string(out.join("diagram.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "step,time_s,strain,stress_pa,lateral_strain,kinetic_energy_j,elastic_energy_j,broken_pairs"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len() as u64, summary["diagram_rows"].as_u64().unwrap());
    assert!(rows.windows(2).all(|w| w[1][0] > w[0][0]), "steps ascend");
    assert!(
        std::fs::read_to_string(out.join("scene.toml"))
            .unwrap()
            .contains("[sample]")
    );
    let pvd = std::fs::read_to_string(out.join("run.pvd")).unwrap();
    assert!(pvd.contains("vtk/frame_final.vtu"));
    assert!(summary["vtk_frames"].as_u64().unwrap() >= 2);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn thread_count_does_not_change_the_result() {
    let run = |threads: &str| {
        let out = temp_dir(&format!("threads{threads}"));
        let mut args = vec![
            "run",
            "--json",
            "--threads",
            threads,
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(crate::common::TINY);
        let o = mca(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let csv = std::fs::read_to_string(out.join("diagram.csv")).unwrap();
        std::fs::remove_dir_all(&out).unwrap();
        csv
    };
    assert_eq!(
        run("1"),
        run("2"),
        "diagram bit-identical for 1 and 2 threads"
    );
}

fn assert_input_error(sets: &[&str], names: &str) {
    let out = temp_dir("bad");
    let mut args = vec!["run", "--out", out.to_str().unwrap()];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let o = mca(&args);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{sets:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(names), "should name {names}: {err}");
    assert!(!out.exists(), "nothing written on bad input");
}

#[test]
fn bad_scene_values_are_refused_before_anything_is_written() {
    assert_input_error(
        &["material.young_modulus_pa=-1"],
        "material.young_modulus_pa",
    );
    assert_input_error(&["material.poisson_ratio=0.5"], "material.poisson_ratio");
    assert_input_error(&["material.poisson_ratio=-1.2"], "material.poisson_ratio");
    assert_input_error(&["material.density_kg_m3=0"], "material.density_kg_m3");
    assert_input_error(
        &["material.young_modulus_pa=nan"],
        "material.young_modulus_pa",
    );
    assert_input_error(&["sample.base=1"], "sample.base");
    assert_input_error(&["engine.dt_factor=50"], "engine.dt_factor");
    assert_input_error(&["engine.predictor=magic"], "engine.predictor");
    assert_input_error(&["loading.max_strain=0"], "loading.max_strain");
    assert_input_error(&["fracture.criterion=tresca"], "fracture.criterion");
    assert_input_error(&["engine.dt_s=1e-6"], "engine.dt_s");
    assert_input_error(
        &["engine.rotation_stiffness_factor=-1"],
        "engine.rotation_stiffness_factor",
    );
    assert_input_error(&["engine.friction=-0.1"], "engine.friction");
    assert_input_error(&["engine.rotation_law=stiff"], "engine.rotation_law");
    assert_input_error(
        &["loading.static_start_fraction=1.5"],
        "loading.static_start_fraction",
    );
}

/// A scene in which pairs can break must state the friction of broken pairs (physics the paper
/// does not give); without fracture it is not needed.
#[test]
fn friction_is_required_when_pairs_can_break() {
    let dir = temp_dir("friction");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[sample]\nbase = 3\nheight = 4\ndiameter_m = 1e-6\nporosity = 0\n\n\
         [material]\nyoung_modulus_pa = 80e9\npoisson_ratio = 0.3\ndensity_kg_m3 = 6000\n\
         strength_pa = 2e9\n\n[loading]\nmax_strain = 0.003\nvelocity_m_s = 2\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = mca(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("engine.friction is required"), "{err}");
    assert!(!out.exists(), "nothing written on bad input");
    // without fracture the scene needs no friction
    let o = mca(&[
        "run",
        scene.to_str().unwrap(),
        "--set",
        "material.strength_pa=inf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_dir_all(&dir).unwrap();
}
