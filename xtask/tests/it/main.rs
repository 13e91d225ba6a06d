//! End-to-end checks of xtask commands that run the xtask binary itself (commands that spawn
//! fresh xtask processes cannot run inside a unit-test harness).

use std::process::Command;

#[test]
fn memory_measures_each_run_in_its_own_process_and_fits_a_slope() {
    let out = std::env::temp_dir().join(format!("mca-xtask-memory-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["memory", "--bases", "4,6", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    // one row per base, each with the automata the brick has (fcc, base b, height 1.5 b)
    assert!(
        md.contains("| 4 | 144 |") && md.contains("| 6 | 416 |"),
        "{md}"
    );
    assert!(md.contains("**Slope: "), "{md}");
    // a single base gives no slope: refused with the flag named
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["memory", "--bases", "4", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--bases"));
    std::fs::remove_dir_all(&out).unwrap();
}
