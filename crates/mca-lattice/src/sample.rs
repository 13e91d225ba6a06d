//! A sample: the full brick with its pores (automata removed at random) and without the solid
//! fragments that are not connected to both loading layers, ready for the physics.
//!
//! Owns: the seeded, portable choice of pore sites (ChaCha8 from `rand_chacha`, so the same
//! seed gives the same sample on every machine and thread count), exact pore counts
//! (`round(C · N)` sites), larger pores (a site with its neighbour shells), the fragment
//! removal and the pore-cluster report computed with `mca-percolation`.

use std::collections::VecDeque;

use mca_percolation::{Clusters, classify};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::brick::{Brick, BrickSpec, PairList};
use crate::error::LatticeError;

/// How pores are placed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoreSpec {
    /// Target porosity C in [0, 1): exactly `round(C · N_full)` sites are removed.
    pub porosity: f64,
    /// Seed of the pore placement.
    pub seed: u64,
    /// Keep the top and bottom loading layers free of pores (the default).
    pub keep_loading_layers: bool,
    /// Pore size in neighbour shells: 1 removes single automata (the paper's pores); s > 1
    /// removes a site together with every site within s − 1 neighbour steps (13 sites for
    /// s = 2 in fcc), the extension the paper's conclusion proposes. The last pore is cut
    /// short so that the count stays exact.
    pub pore_size: u32,
    /// Remove solid fragments not connected to both loading layers (the default): they carry
    /// no load and would only drift.
    pub remove_fragments: bool,
}

impl Default for PoreSpec {
    fn default() -> Self {
        PoreSpec {
            porosity: 0.0,
            seed: 1,
            keep_loading_layers: true,
            pore_size: 1,
            remove_fragments: true,
        }
    }
}

/// Pore-cluster analysis of a sample (pores = removed sites, adjacency = the packing's
/// nearest neighbours).
#[derive(Debug, Clone, PartialEq)]
pub struct PoreReport {
    pub n_clusters: usize,
    pub largest_cluster: u32,
    /// Whether some pore cluster connects the two opposite faces, per axis x, y, z.
    pub spanning_axis: [bool; 3],
    /// Fraction of pore volume in clusters that span some axis.
    pub spanning_fraction: f64,
    /// Fraction of pore volume in clusters that touch no face of the brick (closed pores).
    pub closed_fraction: f64,
    /// The rest: open to a face but not spanning.
    pub open_fraction: f64,
    /// Cluster size → number of clusters of that size, ascending.
    pub size_distribution: Vec<(u32, u32)>,
}

/// Counts and porosity of a built sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleReport {
    /// Sites of the full brick.
    pub n_sites: usize,
    /// Pore sites removed (`round(C · n_sites)`).
    pub n_pores: usize,
    /// Solid automata not connected to both loading layers (removed unless
    /// `remove_fragments` is false).
    pub n_fragment_automata: usize,
    /// Automata that remain and are simulated.
    pub n_automata: usize,
    pub n_pairs: usize,
    pub porosity_target: f64,
    /// Actual porosity: pores / sites of the full brick.
    pub porosity: f64,
    pub pores: PoreReport,
}

/// A sample ready for the physics: positions, loading layers and pairs of the automata that remain.
#[derive(Debug, Clone)]
pub struct Sample {
    pub brick: BrickSpec,
    pub pores: PoreSpec,
    /// Integer extent of the full brick.
    pub extent: [i32; 3],
    /// Positions in metres, in z-y-x order of their integer lattice coordinates (not stored:
    /// [`Sample::lattice_coordinates`] recovers them, and a run keeps its sample for as long as
    /// it lasts).
    pub positions: Vec<[f64; 3]>,
    pub pairs: PairList,
    /// Automata of the bottom (z = 0) and top (z = max) loading layers, ascending.
    pub bottom: Vec<u32>,
    pub top: Vec<u32>,
    /// Nominal widths (x, y) and height (z) in metres (see `brick.rs`).
    pub nominal_size_m: [f64; 3],
    /// Distance between the bottom and top layer centres, in metres.
    pub loaded_length_m: f64,
    pub report: SampleReport,
}

impl Sample {
    /// Builds a solid brick (no pores).
    pub fn solid(brick: BrickSpec) -> Result<Sample, LatticeError> {
        Sample::build(brick, PoreSpec::default())
    }

    /// Builds the brick, places the pores, removes load-free fragments and analyses the pores.
    pub fn build(brick_spec: BrickSpec, pores: PoreSpec) -> Result<Sample, LatticeError> {
        if !(pores.porosity.is_finite() && (0.0..1.0).contains(&pores.porosity)) {
            return Err(LatticeError::PorosityOutOfRange {
                porosity: pores.porosity,
            });
        }
        if !(1..=8).contains(&pores.pore_size) {
            return Err(LatticeError::PoreSizeOutOfRange {
                pore_size: pores.pore_size,
            });
        }
        let brick = Brick::new(brick_spec)?;
        let n = brick.len();
        let nz = brick.extent[2];
        let in_loading_layer = |s: u32| {
            let k = brick.sites[s as usize][2];
            k == 0 || k == nz - 1
        };

        // 1. pores
        let requested = (pores.porosity * n as f64).round() as usize;
        let eligible: Vec<u32> = (0..n as u32)
            .filter(|&s| !(pores.keep_loading_layers && in_loading_layer(s)))
            .collect();
        if requested > eligible.len() {
            return Err(LatticeError::TooManyPores {
                porosity: pores.porosity,
                requested,
                eligible: eligible.len(),
            });
        }
        let pore = choose_pores(&brick, &eligible, requested, pores);

        // 2. solid clusters: keep those touching both loading layers
        let solid: Vec<bool> = pore.iter().map(|&p| !p).collect();
        let edges = brick.edges();
        let solid_clusters = Clusters::from_edges(&solid, edges.iter().copied());
        let bottom_face = brick.face(2, false);
        let top_face = brick.face(2, true);
        let carrying = solid_clusters.spanning(&bottom_face, &top_face);
        if !carrying.iter().any(|&c| c) {
            return Err(LatticeError::NoLoadPath {
                porosity: pores.porosity,
            });
        }
        let carries_load = |s: usize| {
            solid_clusters
                .label(s as u32)
                .is_some_and(|c| carrying[c as usize])
        };
        let n_fragment_automata = (0..n).filter(|&s| solid[s] && !carries_load(s)).count();
        let keep: Vec<bool> = (0..n)
            .map(|s| solid[s] && (carries_load(s) || !pores.remove_fragments))
            .collect();

        // 3. pore clusters against the six faces
        let pore_clusters = Clusters::from_edges(&pore, edges.iter().copied());
        let faces: Vec<(Vec<u32>, Vec<u32>)> = (0..3)
            .map(|a| (brick.face(a, false), brick.face(a, true)))
            .collect();
        let face_refs: Vec<(&[u32], &[u32])> = faces
            .iter()
            .map(|(lo, hi)| (lo.as_slice(), hi.as_slice()))
            .collect();
        let class = classify(&pore_clusters, &face_refs);
        let spanning_axis = [0, 1, 2].map(|a| class.spanning_per_axis[a]);
        let largest_cluster = pore_clusters.largest().map_or(0, |(_, size)| size);
        let pore_report = PoreReport {
            n_clusters: pore_clusters.len(),
            largest_cluster,
            spanning_axis,
            spanning_fraction: class.spanning_fraction,
            closed_fraction: class.closed_fraction,
            open_fraction: class.open_fraction,
            size_distribution: pore_clusters.size_distribution().into_iter().collect(),
        };

        // 4. renumber the kept automata (z-y-x order is preserved) and build their pairs
        let mut new_id = vec![u32::MAX; n];
        let mut lattice = Vec::with_capacity(keep.iter().filter(|&&k| k).count());
        for s in 0..n {
            if keep[s] {
                new_id[s] = lattice.len() as u32;
                lattice.push(brick.sites[s]);
            }
        }
        let kept_edges: Vec<(u32, u32)> = edges
            .iter()
            .filter(|&&(a, b)| keep[a as usize] && keep[b as usize])
            .map(|&(a, b)| (new_id[a as usize], new_id[b as usize]))
            .collect();
        // renumbering is monotone, so the kept edges stay sorted with first < second
        let pairs = PairList::from_sorted_edges(lattice.len(), &kept_edges)
            .expect("the brick's edges are sorted and renumbered monotonically");
        let positions = lattice.iter().map(|&ijk| brick.position(ijk)).collect();
        let layer_members = |k: i32| -> Vec<u32> {
            (0..lattice.len() as u32)
                .filter(|&a| lattice[a as usize][2] == k)
                .collect()
        };
        let bottom = layer_members(0);
        let top = layer_members(nz - 1);
        let n_pores = pore.iter().filter(|&&p| p).count();
        let report = SampleReport {
            n_sites: n,
            n_pores,
            n_fragment_automata,
            n_automata: lattice.len(),
            n_pairs: pairs.len(),
            porosity_target: pores.porosity,
            porosity: n_pores as f64 / n as f64,
            pores: pore_report,
        };
        Ok(Sample {
            brick: brick_spec,
            pores,
            extent: brick.extent,
            positions,
            pairs,
            bottom,
            top,
            nominal_size_m: brick.nominal_size_m(),
            loaded_length_m: brick_spec.loaded_length_m(),
            report,
        })
    }

    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The integer lattice coordinates of automaton `a`: its position over the lattice unit,
    /// rounded (exact, since the position is that integer times the unit).
    pub fn lattice_coordinates(&self, a: usize) -> [i32; 3] {
        let u = self.brick.packing.unit() * self.brick.diameter_m;
        self.positions[a].map(|x| (x / u).round() as i32)
    }

    /// Nominal cross-section (width_x · width_y) in m², the area the nominal stress uses.
    pub fn nominal_area_m2(&self) -> f64 {
        self.nominal_size_m[0] * self.nominal_size_m[1]
    }
}

/// Chooses exactly `count` pore sites among `eligible`, seeded and portable.
fn choose_pores(brick: &Brick, eligible: &[u32], count: usize, spec: PoreSpec) -> Vec<bool> {
    let mut pore = vec![false; brick.len()];
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    // a random permutation of the eligible sites (Fisher–Yates with u64 draws, portable)
    let mut order = eligible.to_vec();
    for i in (1..order.len()).rev() {
        let j = rng.random_range(0..=i as u64) as usize;
        order.swap(i, j);
    }
    let is_eligible = {
        let mut e = vec![false; brick.len()];
        for &s in eligible {
            e[s as usize] = true;
        }
        e
    };
    let mut removed = 0usize;
    let mut queue = VecDeque::new();
    let mut depth = vec![u32::MAX; brick.len()];
    let mut buf = Vec::new();
    for &centre in &order {
        if removed == count {
            break;
        }
        if pore[centre as usize] {
            continue;
        }
        // breadth-first over neighbour shells: the pore is the centre plus every eligible site
        // within pore_size − 1 steps; shells are visited in the packing's offset order
        queue.clear();
        queue.push_back(centre);
        depth[centre as usize] = 0;
        let mut visited = vec![centre];
        while let Some(s) = queue.pop_front() {
            if removed == count {
                break;
            }
            if !pore[s as usize] {
                pore[s as usize] = true;
                removed += 1;
            }
            let ds = depth[s as usize];
            if ds + 1 >= spec.pore_size {
                continue;
            }
            buf.clear();
            brick.neighbours(s, &mut buf);
            for &nb in &buf {
                if is_eligible[nb as usize] && depth[nb as usize] == u32::MAX {
                    depth[nb as usize] = ds + 1;
                    visited.push(nb);
                    queue.push_back(nb);
                }
            }
        }
        for &v in &visited {
            depth[v as usize] = u32::MAX;
        }
    }
    pore
}
