//! Checkpoint files: the full state of an explicit run between two steps, so that a run killed
//! by a wall-time limit, a pre-emption or a power cut continues where it was, to the same result
//! bit for bit (`mca run --checkpoint-every`, `mca run --restart DIR`, `mca sweep
//! --checkpoint-every`).
//!
//! Layout: a short text header, then a binary payload.
//!
//! ```text
//! MCA-CHECKPOINT format 3
//! mca 0.1.0 sources 1f0c9a2b3d4e5f60 (git 5c92661)
//! payload 123456 bytes crc32 89abcdef
//!
//! <payload: postcard encoding of the scene, the cadence, the output bookkeeping and the run>
//! ```
//!
//! Rules:
//! - Written atomically ([`write_atomic`]): the previous checkpoint stays in place, whole, until
//!   the new one is complete on disk, so a kill at any moment leaves one valid checkpoint (or
//!   none yet).
//! - Continued only by a build of the same sources (same mca version and source fingerprint,
//!   see build.rs; the git revision is recorded for provenance only): the continuation is
//!   bit-identical only when the step is the same code, and the payload layout follows the
//!   code's types. Another build's checkpoint is refused with both builds named.
//! - The payload's length and CRC-32 are checked before it is decoded: a truncated or corrupted
//!   file is refused, never continued.
//! - Every float is stored as its exact bits (postcard writes f64 little-endian as is).

use std::path::Path;
use std::time::Duration;

use anyhow::{Context, Result};
use mca_core::RunCheckpoint;
use serde::{Deserialize, Serialize};

use crate::error::input_error;
use crate::job::{GIT_REVISION, SOURCE_FINGERPRINT};
use crate::output::atomic::write_atomic;

/// The checkpoint's name in a run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.mca";

const MAGIC: &str = "MCA-CHECKPOINT";
/// The layout version of the header and payload; raised when either changes.
const FORMAT: u32 = 7;
/// The header is a few short lines; anything longer is not a checkpoint.
const MAX_HEADER_BYTES: usize = 1024;

/// How often a run writes a checkpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CheckpointEvery {
    /// Every N completed steps.
    Steps(u64),
    /// When this much wall time has passed since the last checkpoint (or the start).
    Wall(Duration),
}

impl CheckpointEvery {
    /// Parses `--checkpoint-every`: a step count (`20000`) or a wall-clock duration with a unit
    /// (`30s`, `10min`, `1h`).
    pub fn parse(text: &str) -> Result<CheckpointEvery> {
        let text = text.trim();
        let bad = |why: &str| {
            input_error(format!(
                "--checkpoint-every {text}: {why}; give a step count >= 1 (e.g. 20000) or a wall \
                 time with a unit (e.g. 30s, 10min, 1h)"
            ))
        };
        if text.chars().all(|c| c.is_ascii_digit()) && !text.is_empty() {
            let steps: u64 = text.parse().map_err(|_| bad("too large"))?;
            if steps == 0 {
                return Err(bad("must be >= 1"));
            }
            return Ok(CheckpointEvery::Steps(steps));
        }
        let wall = humantime::parse_duration(text).map_err(|e| bad(&e.to_string()))?;
        if wall.is_zero() {
            return Err(bad("must be longer than 0 s"));
        }
        Ok(CheckpointEvery::Wall(wall))
    }
}

impl CheckpointEvery {
    /// Whether a checkpoint is due after `step`, `since_last` after the last one (or the start).
    pub fn due(&self, step: u64, since_last: Duration) -> bool {
        match *self {
            CheckpointEvery::Steps(n) => step.is_multiple_of(n),
            CheckpointEvery::Wall(d) => since_last >= d,
        }
    }

    /// The value as `--checkpoint-every` takes it, in one shell word (`20000`, `600s`).
    pub fn as_flag(&self) -> String {
        match self {
            CheckpointEvery::Steps(n) => n.to_string(),
            CheckpointEvery::Wall(d) if d.subsec_nanos() == 0 => format!("{}s", d.as_secs()),
            CheckpointEvery::Wall(d) => format!("{}ms", d.as_millis().max(1)),
        }
    }
}

impl std::fmt::Display for CheckpointEvery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CheckpointEvery::Steps(n) => write!(f, "every {n} steps"),
            CheckpointEvery::Wall(d) => write!(f, "every {}", humantime::format_duration(*d)),
        }
    }
}

/// Where the writers of a run stood at the checkpoint, so that a restart can bring its files
/// back to that moment (the diagram is rewritten from the checkpoint's rows).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct OutputMarks {
    /// The VTK frames written so far (time, path relative to the run directory): run.pvd's list.
    pub vtk_frames: Vec<(f64, String)>,
    /// The length of dump.lammpstrj (flushed), when the run writes one.
    pub dump_bytes: Option<u64>,
    /// The step of the last LAMMPS dump frame.
    pub last_dump_step: Option<u64>,
    /// The time of the last progress report, s (the time of a VTK frame written before any row).
    pub last_time_s: f64,
}

/// A checkpoint as written: borrowed, so a run is not copied once more to be stored.
#[derive(Serialize)]
struct PayloadRef<'a> {
    scene_source: &'a str,
    scene_toml: &'a str,
    every: CheckpointEvery,
    marks: &'a OutputMarks,
    run: &'a RunCheckpoint,
}

/// A checkpoint as read back.
#[derive(Debug, Deserialize)]
pub struct Checkpoint {
    /// Where the run's scene came from (a file, the embedded default), as its summary says.
    pub scene_source: String,
    /// The fully resolved scene of the run (TOML), which a restart runs again.
    pub scene_toml: String,
    /// The cadence the run was writing checkpoints at.
    pub every: CheckpointEvery,
    pub marks: OutputMarks,
    pub run: RunCheckpoint,
}

/// What identifies a build for a continuation: its version and source fingerprint.
fn this_build() -> String {
    format!(
        "mca {} sources {SOURCE_FINGERPRINT}",
        env!("CARGO_PKG_VERSION")
    )
}

fn header(payload: &[u8]) -> String {
    format!(
        "{MAGIC} format {FORMAT}\n{} (git {GIT_REVISION})\npayload {} bytes crc32 {:08x}\n\n",
        this_build(),
        payload.len(),
        crc32fast::hash(payload)
    )
}

/// Encodes a checkpoint and writes it atomically to `path`.
pub fn write(
    path: &Path,
    scene_source: &str,
    scene_toml: &str,
    every: CheckpointEvery,
    marks: &OutputMarks,
    run: &RunCheckpoint,
) -> Result<()> {
    let payload = postcard::to_stdvec(&PayloadRef {
        scene_source,
        scene_toml,
        every,
        marks,
        run,
    })
    .context("encoding the checkpoint")?;
    let mut bytes = header(&payload).into_bytes();
    bytes.extend_from_slice(&payload);
    write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
}

/// Reads and checks the checkpoint at `path`. Every refusal is an input error (exit 2) that
/// names the file and what is wrong with it.
pub fn read(path: &Path) -> Result<Checkpoint> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    decode(&bytes).map_err(|why| input_error(format!("{}: {why}", path.display())))
}

/// Checks and decodes a checkpoint file's bytes; the error says why they are refused.
pub fn decode(bytes: &[u8]) -> Result<Checkpoint, String> {
    decode_from(bytes, true)
}

/// How far the run of the checkpoint at `path` had got: (steps, wall seconds), read from a
/// checkpoint of any build of the same format (a report of a sweep's progress reads the
/// checkpoints of the build that runs it; only continuing a run needs the same build).
pub fn read_progress(path: &Path) -> Result<(u64, f64), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("reading {}: {e}", path.display()))?;
    let c = decode_from(&bytes, false)?;
    Ok((c.run.steps(), c.run.wall_s()))
}

fn decode_from(bytes: &[u8], this_build_only: bool) -> Result<Checkpoint, String> {
    let not_one = || format!("not an mca checkpoint (it does not start with `{MAGIC} format`)");
    let head_len = bytes
        .windows(2)
        .take(MAX_HEADER_BYTES)
        .position(|w| w == b"\n\n")
        .ok_or_else(not_one)?;
    let head = std::str::from_utf8(&bytes[..head_len]).map_err(|_| not_one())?;
    let payload = &bytes[head_len + 2..];
    let lines: Vec<&str> = head.lines().collect();
    let format = lines
        .first()
        .and_then(|l| l.strip_prefix(MAGIC))
        .and_then(|l| l.trim().strip_prefix("format "))
        .ok_or_else(not_one)?;
    let this_build = this_build();
    let writer = lines.get(1).copied().unwrap_or("an unknown build");
    let writer_build = writer.split(" (git ").next().unwrap_or(writer);
    if format != FORMAT.to_string() || (this_build_only && writer_build != this_build) {
        return Err(format!(
            "written by {writer} (checkpoint format {format}), but this is {this_build} (format \
             {FORMAT}): a run continues only with the build that wrote its checkpoint, since only \
             the same step continues it bit for bit; restart the run from its scene.toml, or \
             continue it with that build"
        ));
    }
    let sizes = lines.get(2).copied().unwrap_or("");
    let parsed = sizes
        .strip_prefix("payload ")
        .and_then(|s| s.split_once(" bytes crc32 "))
        .and_then(|(n, crc)| Some((n.parse::<usize>().ok()?, u32::from_str_radix(crc, 16).ok()?)));
    let Some((expected_len, expected_crc)) = parsed else {
        return Err(format!(
            "its header line `{sizes}` is not `payload N bytes crc32 X`"
        ));
    };
    if payload.len() != expected_len {
        return Err(format!(
            "truncated or padded: the header announces {expected_len} payload bytes, the file \
             holds {}; it was not written completely and cannot be continued",
            payload.len()
        ));
    }
    let crc = crc32fast::hash(payload);
    if crc != expected_crc {
        return Err(format!(
            "corrupted: the payload's CRC-32 is {crc:08x}, the header says {expected_crc:08x}; it \
             cannot be continued"
        ));
    }
    postcard::from_bytes(payload).map_err(|e| {
        format!("corrupted: the payload passed its checksum but does not decode ({e})")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cadence_is_steps_or_a_wall_time_and_nothing_else() {
        assert_eq!(
            CheckpointEvery::parse("20000").unwrap(),
            CheckpointEvery::Steps(20000)
        );
        assert_eq!(
            CheckpointEvery::parse("10min").unwrap(),
            CheckpointEvery::Wall(Duration::from_secs(600))
        );
        for every in ["20000", "10min", "1h 30min", "250ms"] {
            let parsed = CheckpointEvery::parse(every).unwrap();
            assert_eq!(CheckpointEvery::parse(&parsed.as_flag()).unwrap(), parsed);
            assert!(!parsed.as_flag().contains(' '));
        }
        for bad in ["0", "0s", "-5", "ten", "", "5 parsecs"] {
            let e = CheckpointEvery::parse(bad).unwrap_err();
            assert_eq!(crate::error::exit_code(&e), 2, "{bad}");
            assert!(e.to_string().starts_with("--checkpoint-every"), "{e}");
        }
    }

    #[test]
    fn anything_but_a_whole_checkpoint_of_this_build_is_refused() {
        assert!(decode(b"").unwrap_err().contains("not an mca checkpoint"));
        assert!(
            decode(b"{\"complete\": true}\n\n")
                .unwrap_err()
                .contains("not an mca checkpoint")
        );
        let payload = b"some payload bytes";
        let mut file = header(payload).into_bytes();
        file.extend_from_slice(payload);
        // a build of other sources
        let other = String::from_utf8(file.clone()).unwrap().replacen(
            &format!("sources {SOURCE_FINGERPRINT}"),
            "sources 0000000000000000",
            1,
        );
        let e = decode(other.as_bytes()).unwrap_err();
        assert!(
            e.contains("sources 0000000000000000") && e.contains("build that wrote"),
            "{e}"
        );
        // another commit of the same sources is the same build: it gets past the build check
        // (and stops only at this test payload, which is not a run)
        let other_commit = String::from_utf8(file.clone()).unwrap().replacen(
            &format!("git {GIT_REVISION}"),
            "git 0000000",
            1,
        );
        let e = decode(other_commit.as_bytes()).unwrap_err();
        assert!(e.contains("does not decode"), "{e}");
        // cut short
        let e = decode(&file[..file.len() - 3]).unwrap_err();
        assert!(e.contains("truncated"), "{e}");
        // one bit flipped in the payload
        let mut flipped = file.clone();
        *flipped.last_mut().unwrap() ^= 0x10;
        let e = decode(&flipped).unwrap_err();
        assert!(e.contains("CRC-32"), "{e}");
        // whole and checksummed, but not a run
        let e = decode(&file).unwrap_err();
        assert!(e.contains("does not decode"), "{e}");
    }
}
