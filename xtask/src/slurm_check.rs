//! `cargo xtask slurm-check`: `mca sweep` on a real Slurm. Starts a single-node cluster on this
//! machine (Debian's `slurmctld`, `slurmd` and `munge`, run as root with a configuration of its
//! own under target/repro/slurm-check/), submits a 12-run sweep as a 3-task job array plus the
//! dependent aggregate job that `mca sweep --emit-slurm` writes, waits, and checks that the
//! aggregate's rows are byte-identical to those of the same sweep run unsharded. Stops the
//! daemons at the end. Too slow to start for every CI run; the shard and aggregate logic runs in
//! the test suite without Slurm.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

use crate::common;

/// The sweep of the check, shared with the test suite's shard test.
const SWEEP_FILE: &str = "configs/sweeps/tiny-elastic.toml";

fn need(program: &str) -> Result<()> {
    let found = std::env::var_os("PATH")
        .map(|paths| std::env::split_paths(&paths).any(|d| d.join(program).is_file()))
        .unwrap_or(false)
        || Path::new("/usr/sbin").join(program).is_file();
    if !found {
        bail!(
            "`{program}` was not found: install Debian's Slurm and munge with \
             `apt-get install -y slurmctld slurmd slurm-client munge` (as root), then rerun"
        );
    }
    Ok(())
}

fn sbin(program: &str) -> PathBuf {
    let p = Path::new("/usr/sbin").join(program);
    if p.is_file() {
        p
    } else {
        PathBuf::from(program)
    }
}

fn run(cmd: &mut Command, what: &str) -> Result<String> {
    let o = cmd.output().with_context(|| format!("starting {what}"))?;
    if !o.status.success() {
        bail!(
            "{what} failed ({}): {}{}",
            o.status,
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
    }
    Ok(String::from_utf8_lossy(&o.stdout).into_owned())
}

fn short_host() -> String {
    Command::new("hostname")
        .arg("-s")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "localhost".into())
}

fn config(dir: &Path, host: &str) -> String {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let d = dir.display();
    format!(
        "ClusterName=mca-check\nSlurmctldHost={host}\nAuthType=auth/munge\nSlurmUser=root\n\
         SlurmdUser=root\nProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
         MpiDefault=none\nReturnToService=2\nSchedulerType=sched/backfill\n\
         SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n\
         AccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/none\n\
         SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
         SlurmdSpoolDir={d}/spool\nStateSaveLocation={d}/state\n\
         SlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\n\
         SlurmctldPort=6917\nSlurmdPort=6918\n\
         NodeName={host} CPUs={cpus} State=UNKNOWN\n\
         PartitionName=check Nodes={host} Default=YES MaxTime=INFINITE State=UP\n"
    )
}

fn stop(dir: &Path) {
    for pid_file in ["slurmd.pid", "slurmctld.pid"] {
        if let Ok(pid) = std::fs::read_to_string(dir.join(pid_file)) {
            let _ = Command::new("kill").arg(pid.trim()).status();
        }
    }
}

pub fn run_check() -> Result<()> {
    for p in ["slurmctld", "slurmd", "munged", "sbatch", "squeue", "sinfo"] {
        need(p)?;
    }
    let start = Instant::now();
    let root = common::workspace_root();
    eprintln!("building the release mca binary the jobs run");
    run(
        Command::new("cargo")
            .args(["build", "--release", "-p", "mca-cli"])
            .current_dir(&root),
        "cargo build",
    )?;
    let mca = root.join("target/release/mca");
    let dir = root.join("target/repro/slurm-check");
    stop(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    for sub in ["spool", "state"] {
        std::fs::create_dir_all(dir.join(sub))?;
    }
    let host = short_host();
    let conf = dir.join("slurm.conf");
    std::fs::write(&conf, config(&dir, &host))?;

    // munge: the package made a key; the daemon refuses root without --force
    if !Path::new("/run/munge/munge.socket.2").exists() {
        std::fs::create_dir_all("/run/munge")?;
        run(Command::new(sbin("munged")).arg("--force"), "munged")?;
    }
    run(
        Command::new(sbin("slurmctld")).args(["-f"]).arg(&conf),
        "slurmctld",
    )?;
    run(
        Command::new(sbin("slurmd")).args(["-f"]).arg(&conf),
        "slurmd",
    )?;
    let result = submit_and_compare(&dir, &conf, &mca, start);
    stop(&dir);
    result
}

fn submit_and_compare(dir: &Path, conf: &Path, mca: &Path, start: Instant) -> Result<()> {
    let env = |c: &mut Command| {
        c.env("SLURM_CONF", conf);
    };
    // wait for the node
    let t = Instant::now();
    loop {
        let mut c = Command::new("sinfo");
        c.args(["-h", "-o", "%t"]);
        env(&mut c);
        let state = run(&mut c, "sinfo").unwrap_or_default();
        if state.trim().starts_with("idle") {
            break;
        }
        if t.elapsed() > Duration::from_secs(60) {
            bail!(
                "the Slurm node did not become idle in 60 s (sinfo: {}); see {}",
                state.trim(),
                dir.join("slurmctld.log").display()
            );
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    let ready_s = start.elapsed().as_secs_f64();
    let sweep = common::workspace_root().join(SWEEP_FILE);
    let (whole, sharded) = (dir.join("whole"), dir.join("sharded"));
    run(
        Command::new(mca)
            .arg("sweep")
            .arg(&sweep)
            .arg("--out")
            .arg(&whole),
        "the unsharded sweep",
    )?;
    run(
        Command::new(mca)
            .arg("sweep")
            .arg(&sweep)
            .arg("--out")
            .arg(&sharded)
            .args(["--emit-slurm", "3"]),
        "mca sweep --emit-slurm",
    )?;
    let submitted = Instant::now();
    let mut c = Command::new("bash");
    c.arg(sharded.join("slurm/submit.sh"));
    env(&mut c);
    let out = run(&mut c, "submit.sh")?;
    eprintln!("{}", out.trim());
    loop {
        let mut c = Command::new("squeue");
        c.args(["-h", "-o", "%i %T"]);
        env(&mut c);
        let queue = run(&mut c, "squeue")?;
        if queue.trim().is_empty() {
            break;
        }
        if submitted.elapsed() > Duration::from_secs(600) {
            bail!("the jobs did not finish in 600 s: {queue}");
        }
        std::thread::sleep(Duration::from_secs(1));
    }
    let jobs_s = submitted.elapsed().as_secs_f64();
    let a = std::fs::read_to_string(whole.join("aggregate.csv"))?;
    let b = std::fs::read_to_string(sharded.join("aggregate.csv")).with_context(|| {
        format!(
            "the aggregate job wrote no aggregate.csv; see {}",
            sharded.join("slurm").display()
        )
    })?;
    if a != b {
        bail!("the Slurm aggregate differs from the unsharded sweep:\n{a}\n---\n{b}");
    }
    eprintln!(
        "slurm-check passed: 12 runs in a 3-task array + aggregate job gave the unsharded rows \
         byte for byte ({} data rows); cluster up in {ready_s:.1} s, jobs {jobs_s:.1} s, total \
         {:.1} s",
        a.lines().count() - 1,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
