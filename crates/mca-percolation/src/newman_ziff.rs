//! One Newman–Ziff trial: occupy the sites of a periodic lattice one by one in a random
//! order and record the occupation numbers at which a wrapping cluster first appears.
//!
//! Owns: the union-find with displacement vectors (Newman & Ziff, PRE 64, 016706 (2001),
//! Sec. II.D), the portable per-trial random stream, and [`FirstWrap`].
//!
//! Must not know about: canonical averaging, threshold estimation, thread pools or
//! output. A trial is a pure function of (lattice, seed, stream).
//!
//! # Why not `petgraph::unionfind::UnionFind`
//! Wrapping on a torus is detected by storing, with each site, its displacement (in cell
//! units, unwrapped) to its parent. When a new bond joins two sites already in one
//! cluster, the two routes to the root give displacements that differ by a non-zero
//! multiple of `L` exactly when the closed loop winds around the torus. petgraph's
//! union-find carries no per-node payload, so this module keeps its own (union by size,
//! full path compression, displacements updated along the path).

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};

use crate::lattice::Lattice;

const EMPTY: u32 = u32::MAX;

/// Occupation numbers (1-based: the number of occupied sites right after the site that
/// caused it was added) at which wrapping first occurred in one trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FirstWrap {
    /// Some cluster winds around the torus in any direction (NZ's R^(e), "either").
    pub any: u32,
    /// Some cluster winds with a non-zero x component (NZ's R^(1), one given direction).
    pub x: u32,
    /// Windings with non-zero components along every axis have been seen (possibly in
    /// different clusters).
    pub all: u32,
}

/// Reusable per-thread buffers of a trial (the hot loop never allocates).
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    parent: Vec<u32>,
    /// For a root: cluster size. Unused otherwise.
    size: Vec<u32>,
    /// Displacement from a site to its parent, in cell units.
    disp: Vec<[i32; 3]>,
    order: Vec<u32>,
}

impl Scratch {
    /// Buffers for a lattice of `n_sites` sites.
    pub(crate) fn new(n_sites: usize) -> Scratch {
        Scratch {
            parent: vec![EMPTY; n_sites],
            size: vec![0; n_sites],
            disp: vec![[0; 3]; n_sites],
            order: (0..n_sites as u32).collect(),
        }
    }

    /// Root of `x` and the displacement of `x` relative to it, compressing the path.
    fn find(&mut self, x: u32) -> (u32, [i32; 3]) {
        // pass 1: root and total displacement
        let mut r = x;
        let mut total = [0i32; 3];
        while self.parent[r as usize] != r {
            add(&mut total, self.disp[r as usize]);
            r = self.parent[r as usize];
        }
        // pass 2: point every node on the path at the root with its own total
        let mut y = x;
        let mut rest = total;
        while y != r {
            let next = self.parent[y as usize];
            let dy = self.disp[y as usize];
            self.parent[y as usize] = r;
            self.disp[y as usize] = rest;
            sub(&mut rest, dy);
            y = next;
        }
        (r, total)
    }

    /// Empty every site.
    pub(crate) fn reset(&mut self) {
        self.parent.fill(EMPTY);
    }

    /// Occupy `site` and join it to its occupied neighbours. Returns the bit mask of
    /// axes (bit 0 = x, 1 = y, 2 = z) along which a loop closed by this site winds
    /// around the torus; 0 when no new bond closed a winding loop.
    ///
    /// # Panics
    /// When `site` is out of range or the scratch was built for another site count
    /// (index out of bounds); [`run_trial`] checks both.
    pub(crate) fn occupy(&mut self, lattice: &Lattice, site: u32) -> u8 {
        let s = site as usize;
        self.parent[s] = site;
        self.size[s] = 1;
        self.disp[s] = [0; 3];
        let hops = lattice.hops(lattice.coords(site).1);
        let mut mask = 0u8;
        for (h, &nb) in lattice.neighbours_of(site).iter().enumerate() {
            if self.parent[nb as usize] == EMPTY {
                continue;
            }
            let (ri, di) = self.find(site);
            let (rj, dj) = self.find(nb);
            // position of nb's root relative to site's root, through the new bond
            let mut via = di;
            add(&mut via, hops[h].cell);
            sub(&mut via, dj);
            if ri == rj {
                // same cluster: `via` is the winding of the loop just closed (a multiple
                // of L per axis; zero for a loop that does not wind)
                for a in 0..3 {
                    if via[a] != 0 {
                        mask |= 1 << a;
                    }
                }
            } else if self.size[ri as usize] >= self.size[rj as usize] {
                self.parent[rj as usize] = ri;
                self.disp[rj as usize] = via;
                self.size[ri as usize] += self.size[rj as usize];
            } else {
                self.parent[ri as usize] = rj;
                self.disp[ri as usize] = [-via[0], -via[1], -via[2]];
                self.size[rj as usize] += self.size[ri as usize];
            }
        }
        mask
    }
}

fn add(a: &mut [i32; 3], b: [i32; 3]) {
    for k in 0..3 {
        a[k] += b[k];
    }
}

fn sub(a: &mut [i32; 3], b: [i32; 3]) {
    for k in 0..3 {
        a[k] -= b[k];
    }
}

/// The random stream of trial `stream` under `seed`: ChaCha8 keyed by the seed with the
/// stream number as ChaCha's stream id, so each trial's numbers are fixed by
/// `(seed, stream)` alone, whatever thread runs it.
pub(crate) fn trial_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Uniform integer in `0..n` (`n >= 1`) by Lemire's multiply-and-reject, written out so
/// the sequence depends only on the ChaCha output (portable, independent of `usize`).
fn below(rng: &mut ChaCha8Rng, n: u32) -> u32 {
    let mut m = u64::from(rng.next_u32()) * u64::from(n);
    if (m as u32) < n {
        let threshold = n.wrapping_neg() % n;
        while (m as u32) < threshold {
            m = u64::from(rng.next_u32()) * u64::from(n);
        }
    }
    (m >> 32) as u32
}

/// Run one trial on `lattice` with random stream `rng`, stopping as soon as all three
/// wrapping events of [`FirstWrap`] have happened (a full lattice always wraps, so
/// every field ends up in `1..=n_sites`).
pub(crate) fn run_trial(lattice: &Lattice, rng: &mut ChaCha8Rng, s: &mut Scratch) -> FirstWrap {
    let n = lattice.n_sites();
    if s.parent.len() != n {
        // scratch from another lattice: start afresh rather than index out of bounds
        *s = Scratch::new(n);
    }
    s.reset();
    for (i, o) in s.order.iter_mut().enumerate() {
        *o = i as u32;
    }
    let all_mask: u8 = (1 << lattice.kind().dim()) - 1;
    let mut seen_mask = 0u8;
    let mut first = FirstWrap {
        any: 0,
        x: 0,
        all: 0,
    };
    for k in 0..n {
        // lazy Fisher–Yates: position k gets a uniform pick of the not-yet-used sites
        let j = k + below(rng, (n - k) as u32) as usize;
        s.order.swap(k, j);
        let site = s.order[k];
        let mask = s.occupy(lattice, site);
        if mask == 0 {
            continue;
        }
        let occupied_now = k as u32 + 1;
        if first.any == 0 {
            first.any = occupied_now;
        }
        if first.x == 0 && mask & 1 != 0 {
            first.x = occupied_now;
        }
        seen_mask |= mask;
        if first.all == 0 && seen_mask == all_mask {
            first.all = occupied_now;
            // `all` is the last of the three to fire
            break;
        }
    }
    first
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::LatticeKind;

    #[test]
    fn below_is_in_range_and_covers() {
        let mut rng = trial_rng(1, 0);
        let mut seen = [false; 7];
        for _ in 0..1000 {
            let v = below(&mut rng, 7);
            assert!(v < 7);
            seen[v as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn every_trial_wraps_before_the_lattice_is_full() {
        for kind in LatticeKind::ALL {
            let lat = Lattice::new(kind, 4).unwrap();
            let mut s = Scratch::new(lat.n_sites());
            for t in 0..20 {
                let w = run_trial(&lat, &mut trial_rng(7, t), &mut s);
                let n = lat.n_sites() as u32;
                assert!(
                    w.any >= 1 && w.any <= w.x && w.x <= w.all && w.all <= n,
                    "{kind}: {w:?}"
                );
                // a winding loop needs at least L sites
                assert!(w.any >= lat.l(), "{kind}: {w:?}");
            }
        }
    }

    #[test]
    fn same_stream_same_result() {
        let lat = Lattice::new(LatticeKind::SimpleCubic, 6).unwrap();
        let mut s = Scratch::new(lat.n_sites());
        let a = run_trial(&lat, &mut trial_rng(42, 3), &mut s);
        let b = run_trial(&lat, &mut trial_rng(42, 3), &mut s);
        assert_eq!(a, b);
    }

    fn occupy_all(lat: &Lattice, sites: &[u32]) -> Vec<u8> {
        let mut s = Scratch::new(lat.n_sites());
        s.reset();
        sites.iter().map(|&site| s.occupy(lat, site)).collect()
    }

    #[test]
    fn wrap_detected_exactly_when_a_row_closes() {
        let lat = Lattice::new(LatticeKind::Square, 5).unwrap();
        // row y = 2 in a scrambled order: only the last site closes the ring
        let row: Vec<u32> = [3, 0, 4, 1, 2]
            .iter()
            .map(|&x| lat.site([x, 2, 0], 0))
            .collect();
        assert_eq!(occupy_all(&lat, &row), vec![0, 0, 0, 0, 0b01]);
        let col: Vec<u32> = [1, 3, 0, 2, 4]
            .iter()
            .map(|&y| lat.site([2, y, 0], 0))
            .collect();
        assert_eq!(occupy_all(&lat, &col), vec![0, 0, 0, 0, 0b10]);
    }

    #[test]
    fn a_local_loop_does_not_wrap() {
        let lat = Lattice::new(LatticeKind::Square, 5).unwrap();
        let square: Vec<u32> = [[0, 0], [1, 0], [1, 1], [0, 1]]
            .iter()
            .map(|c| lat.site([c[0], c[1], 0], 0))
            .collect();
        assert_eq!(occupy_all(&lat, &square), vec![0; 4]);
        // the same loop straddling the periodic boundary
        let square: Vec<u32> = [[4, 4], [0, 4], [0, 0], [4, 0]]
            .iter()
            .map(|c| lat.site([c[0], c[1], 0], 0))
            .collect();
        assert_eq!(occupy_all(&lat, &square), vec![0; 4]);
    }

    #[test]
    fn triangular_diagonal_winds_both_axes() {
        let lat = Lattice::new(LatticeKind::Triangular, 4).unwrap();
        let diag: Vec<u32> = (0..4).map(|i| lat.site([i, i, 0], 0)).collect();
        assert_eq!(occupy_all(&lat, &diag), vec![0, 0, 0, 0b11]);
    }

    #[test]
    fn fcc_face_diagonal_line_winds() {
        // basis 1 sits at (½,½,0): hopping (0,0,0)b0 -> (0,0,0)b1 -> (1,1,0)b0 -> ...
        let lat = Lattice::new(LatticeKind::Fcc, 3).unwrap();
        let mut line = Vec::new();
        for i in 0..3 {
            line.push(lat.site([i, i, 0], 0));
            line.push(lat.site([i, i, 0], 1));
        }
        let masks = occupy_all(&lat, &line);
        assert_eq!(&masks[..5], &[0; 5]);
        assert_eq!(masks[5], 0b11);
    }
}
