//! The LAMMPS text dump (`dump custom` format), so that OVITO and LAMMPS's own tools open a run
//! directly: one `dump.lammpstrj` with a frame per dump step.
//!
//! Each frame: `ITEM: TIMESTEP`, `ITEM: NUMBER OF ATOMS`, `ITEM: BOX BOUNDS ss ss ss` (the
//! bounding box of the automata, shrink-wrapped as the sample has free surfaces), then
//! `ITEM: ATOMS id type x y z radius vx vy vz mean_stress_pa mises_stress_pa broken_pairs`.
//! Ids are 1-based (LAMMPS's convention; VTK's `automaton_id` + 1); the type is the automaton's
//! boundary group + 1 (1 free, then the loading layers). SI units throughout.

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use mca_core::State;
use mca_core::fracture::{FractureCriterion, Mises};

/// The columns of every frame's `ITEM: ATOMS` line.
pub const COLUMNS: &str =
    "id type x y z radius vx vy vz mean_stress_pa mises_stress_pa broken_pairs";

/// A dump file being written.
pub struct LammpsDump {
    file: BufWriter<File>,
    path: PathBuf,
}

impl LammpsDump {
    pub fn create(path: &Path) -> std::io::Result<LammpsDump> {
        Ok(LammpsDump {
            file: BufWriter::new(File::create(path)?),
            path: path.to_path_buf(),
        })
    }

    /// Reopens the dump of a restarted run, cut back to its first `len` bytes (the frames the
    /// checkpoint knew of; a killed run may have written more, which the continued run writes
    /// again).
    pub fn reopen(path: &Path, len: u64) -> std::io::Result<LammpsDump> {
        let mut file = std::fs::OpenOptions::new().write(true).open(path)?;
        file.set_len(len)?;
        file.seek(SeekFrom::End(0))?;
        Ok(LammpsDump {
            file: BufWriter::new(file),
            path: path.to_path_buf(),
        })
    }

    /// Flushes and returns the file's length: what a checkpoint records.
    pub fn flushed_len(&mut self) -> std::io::Result<u64> {
        self.file.flush()?;
        self.file.get_mut().stream_position()
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends the frame of `state` at `step` and flushes it, so a killed run keeps every
    /// finished frame whole.
    pub fn frame(&mut self, step: u64, state: &State) -> std::io::Result<()> {
        let a = &state.automata;
        let n = state.n_automata();
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &a.position {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k] - state.radius);
                hi[k] = hi[k].max(p[k] + state.radius);
            }
        }
        let mut broken = vec![0u32; n];
        for (p, s) in state.pairs.state.iter().enumerate() {
            if *s != mca_core::PairState::Bonded {
                broken[state.pairs.first[p] as usize] += 1;
                broken[state.pairs.second[p] as usize] += 1;
            }
        }
        let f = &mut self.file;
        writeln!(f, "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}")?;
        writeln!(f, "ITEM: BOX BOUNDS ss ss ss")?;
        for k in 0..3 {
            writeln!(f, "{:e} {:e}", lo[k], hi[k])?;
        }
        writeln!(f, "ITEM: ATOMS {COLUMNS}")?;
        for i in 0..n {
            let (x, v) = (a.position[i], a.velocity[i]);
            writeln!(
                f,
                "{} {} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {}",
                i + 1,
                a.group[i] as u32 + 1,
                x[0],
                x[1],
                x[2],
                state.radius,
                v[0],
                v[1],
                v[2],
                a.mean_stress[i],
                Mises.equivalent_stress(&a.stress[i]),
                broken[i]
            )?;
        }
        self.file.flush()
    }
}
