//! Integration tests of mca-percolation: the public API only, as a user would call it.
//!
//! Owns: differential tests of the cluster labelling against petgraph, invariance of
//! spanning under reflection, determinism across thread counts, and a fast check that
//! the threshold estimator reproduces the square-lattice threshold.
//!
//! Must not know about: crate internals (no `pub(crate)` access) or anything outside
//! this crate.

use std::collections::{BTreeMap, VecDeque};

use mca_percolation::{
    Clusters, Lattice, LatticeKind, NO_CLUSTER, Par, ThresholdConfig, WrapCurve, classify,
    estimate_threshold, sample_first_wraps,
};
use petgraph::graph::UnGraph;
use proptest::prelude::*;

/// A random graph: occupancy per site and an edge list (may include self loops and
/// repeated edges).
fn graph_strategy() -> impl Strategy<Value = (Vec<bool>, Vec<(u32, u32)>)> {
    (1usize..60).prop_flat_map(|n| {
        let occ = proptest::collection::vec(proptest::bool::weighted(0.6), n);
        let edges = proptest::collection::vec((0..n as u32, 0..n as u32), 0..2 * n);
        (occ, edges)
    })
}

/// Components of the occupied subgraph by breadth-first search (an independent
/// reference): component index per site, `usize::MAX` for unoccupied.
fn bfs_components(occ: &[bool], edges: &[(u32, u32)]) -> Vec<usize> {
    let n = occ.len();
    let mut adj = vec![Vec::new(); n];
    for &(a, b) in edges {
        if occ[a as usize] && occ[b as usize] {
            adj[a as usize].push(b as usize);
            adj[b as usize].push(a as usize);
        }
    }
    let mut comp = vec![usize::MAX; n];
    let mut next = 0;
    for s in 0..n {
        if !occ[s] || comp[s] != usize::MAX {
            continue;
        }
        comp[s] = next;
        let mut queue = VecDeque::from([s]);
        while let Some(u) = queue.pop_front() {
            for &v in &adj[u] {
                if comp[v] == usize::MAX {
                    comp[v] = next;
                    queue.push_back(v);
                }
            }
        }
        next += 1;
    }
    comp
}

proptest! {
    #[test]
    fn cluster_count_equals_petgraph_connected_components((occ, edges) in graph_strategy()) {
        let clusters = Clusters::from_edges(&occ, edges.iter().copied());
        // petgraph on the graph of occupied–occupied edges counts every unoccupied site
        // as a component of its own
        let kept: Vec<(u32, u32)> =
            edges.iter().copied().filter(|&(a, b)| occ[a as usize] && occ[b as usize]).collect();
        let mut g = UnGraph::<(), ()>::with_capacity(occ.len(), kept.len());
        for _ in 0..occ.len() {
            g.add_node(());
        }
        for &(a, b) in &kept {
            g.add_edge(a.into(), b.into(), ());
        }
        let unoccupied = occ.iter().filter(|&&o| !o).count();
        prop_assert_eq!(clusters.len(), petgraph::algo::connected_components(&g) - unoccupied);
        // and from_graph on the full graph agrees with from_edges (the self loop on the
        // last site only makes petgraph create all `n` nodes; it joins nothing)
        let last = occ.len() as u32 - 1;
        let full = UnGraph::<(), ()>::from_edges(edges.iter().copied().chain([(last, last)]));
        prop_assert_eq!(&Clusters::from_graph(&full, &occ), &clusters);
    }

    #[test]
    fn cluster_partition_equals_bfs_and_ids_follow_smallest_site((occ, edges) in graph_strategy()) {
        let clusters = Clusters::from_edges(&occ, edges.iter().copied());
        let comp = bfs_components(&occ, &edges);
        // BFS numbers components in order of their smallest site too, so labels match exactly
        for s in 0..occ.len() {
            let expect = if occ[s] { comp[s] as u32 } else { NO_CLUSTER };
            prop_assert_eq!(clusters.labels()[s], expect);
        }
    }

    #[test]
    fn sizes_sum_to_occupied_count((occ, edges) in graph_strategy()) {
        let clusters = Clusters::from_edges(&occ, edges.iter().copied());
        let occupied = occ.iter().filter(|&&o| o).count();
        prop_assert_eq!(clusters.sizes().iter().map(|&s| s as usize).sum::<usize>(), occupied);
        prop_assert_eq!(clusters.n_occupied(), occupied);
        let from_hist: u32 = clusters.size_distribution().iter().map(|(s, c)| s * c).sum();
        prop_assert_eq!(from_hist as usize, occupied);
        prop_assert!(clusters.sizes().iter().all(|&s| s >= 1));
    }

    #[test]
    fn labels_do_not_depend_on_edge_order_or_direction(
        (occ, edges) in graph_strategy(),
        key in any::<u64>(),
    ) {
        let a = Clusters::from_edges(&occ, edges.iter().copied());
        // flip some edges end for end
        let mut shuffled: Vec<(u32, u32)> = edges
            .iter()
            .map(|&(x, y)| if u64::from(x ^ y) & key & 1 == 1 { (y, x) } else { (x, y) })
            .collect();
        // a deterministic permutation driven by `key`
        shuffled.sort_by_key(|&(x, y)| ((u64::from(x) * 2_654_435_761) ^ u64::from(y) ^ key) % 1_000_003);
        let b = Clusters::from_edges(&occ, shuffled);
        prop_assert_eq!(a, b);
    }

    #[test]
    fn spanning_is_invariant_under_reflecting_a_brick(
        (nx, ny, nz) in (2u32..7, 2u32..7, 2u32..7),
        seed in any::<u64>(),
        axis in 0usize..3,
    ) {
        let brick = Brick { n: [nx, ny, nz] };
        // pseudo-random occupancy near the 3D threshold so that spanning varies
        let occ: Vec<bool> =
            (0..brick.len()).map(|i| splitmix(seed ^ i as u64) % 1000 < 400).collect();
        let reflected: Vec<bool> =
            (0..brick.len()).map(|i| occ[brick.reflect(i as u32, axis) as usize]).collect();
        let faces = brick.faces();
        let faces: Vec<(&[u32], &[u32])> =
            faces.iter().map(|(lo, hi)| (lo.as_slice(), hi.as_slice())).collect();
        let a = classify(&Clusters::from_edges(&occ, brick.edges()), &faces);
        let b = classify(&Clusters::from_edges(&reflected, brick.edges()), &faces);
        prop_assert_eq!(&a.spanning_per_axis, &b.spanning_per_axis);
        prop_assert_eq!(a.spanning_fraction, b.spanning_fraction);
        prop_assert_eq!(a.closed_fraction, b.closed_fraction);
        prop_assert_eq!(a.open_fraction, b.open_fraction);
        let total = a.spanning_fraction + a.closed_fraction + a.open_fraction;
        prop_assert!(total == 0.0 || (total - 1.0).abs() < 1e-12);
    }
}

/// A little `nx × ny × nz` brick with 6-neighbour, non-periodic adjacency.
struct Brick {
    n: [u32; 3],
}

impl Brick {
    fn len(&self) -> usize {
        (self.n[0] * self.n[1] * self.n[2]) as usize
    }
    fn id(&self, c: [u32; 3]) -> u32 {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }
    fn coords(&self, i: u32) -> [u32; 3] {
        [
            i % self.n[0],
            (i / self.n[0]) % self.n[1],
            i / (self.n[0] * self.n[1]),
        ]
    }
    fn reflect(&self, i: u32, axis: usize) -> u32 {
        let mut c = self.coords(i);
        c[axis] = self.n[axis] - 1 - c[axis];
        self.id(c)
    }
    fn edges(&self) -> Vec<(u32, u32)> {
        let mut e = Vec::new();
        for i in 0..self.len() as u32 {
            let c = self.coords(i);
            for a in 0..3 {
                if c[a] + 1 < self.n[a] {
                    let mut d = c;
                    d[a] += 1;
                    e.push((i, self.id(d)));
                }
            }
        }
        e
    }
    /// `(min face, max face)` per axis.
    fn faces(&self) -> Vec<(Vec<u32>, Vec<u32>)> {
        (0..3)
            .map(|a| {
                let lo = (0..self.len() as u32)
                    .filter(|&i| self.coords(i)[a] == 0)
                    .collect();
                let hi = (0..self.len() as u32)
                    .filter(|&i| self.coords(i)[a] == self.n[a] - 1)
                    .collect();
                (lo, hi)
            })
            .collect()
    }
}

fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

#[test]
fn a_fully_occupied_lattice_is_one_cluster() {
    for kind in LatticeKind::ALL {
        let lat = Lattice::new(kind, 4).unwrap();
        let occ = vec![true; lat.n_sites()];
        let by_nb = Clusters::from_neighbours(&occ, |s, buf| lat.neighbours(s, buf));
        let by_edges = Clusters::from_edges(&occ, lat.edges());
        assert_eq!(by_nb.len(), 1, "{kind}");
        assert_eq!(by_nb, by_edges, "{kind}");
        assert_eq!(by_nb.largest(), Some((0, lat.n_sites() as u32)));
        assert_eq!(
            by_nb.size_distribution(),
            BTreeMap::from([(lat.n_sites() as u32, 1)])
        );
    }
}

#[test]
fn threshold_is_identical_for_one_and_two_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let cfg = ThresholdConfig::new(LatticeKind::SimpleCubic, 8, 200, 2024);
        pool.install(|| estimate_threshold(&cfg).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.pc.to_bits(), two.pc.to_bits());
    assert_eq!(one.pc_stderr.to_bits(), two.pc_stderr.to_bits());
    let mut seq = ThresholdConfig::new(LatticeKind::SimpleCubic, 8, 200, 2024);
    seq.par = Par::Seq;
    assert_eq!(
        estimate_threshold(&seq).unwrap().pc.to_bits(),
        one.pc.to_bits()
    );
}

/// The estimator must land on the published square-lattice threshold. With L = 32 and
/// 4000 trials the jackknife error is about 1e-3; the crossing's own finite-size bias at
/// L = 32 is below 3e-4 (measured with 20 000 trials), so 4 standard errors is a fair
/// band and the test also demands that the error itself is small enough to mean
/// something.
#[test]
fn square_threshold_lands_near_published_value() {
    let est = estimate_threshold(&ThresholdConfig::new(LatticeKind::Square, 32, 4000, 7)).unwrap();
    let dev = est.pc - LatticeKind::Square.published_pc();
    assert!(
        est.pc_stderr > 0.0 && est.pc_stderr < 0.002,
        "stderr {}",
        est.pc_stderr
    );
    assert!(
        dev.abs() < 4.0 * est.pc_stderr,
        "pc = {} ± {} (dev {dev})",
        est.pc,
        est.pc_stderr
    );
}

/// Guards the wrapping detection itself: on an L x L square torus at p_c the
/// probabilities that a cluster wraps in either direction, along x, and along both axes
/// tend to the exact universal values 0.690473725, 0.521058290 and 0.351642855 (Pinson,
/// J. Stat. Phys. 75, 1167 (1994); NZ 2001, Sec. IV). With 3000 trials the binomial
/// noise is about 0.009; finite-size shifts at L = 32 are below 0.005.
#[test]
fn square_torus_wrapping_probabilities_match_universal_values() {
    let lat = Lattice::new(LatticeKind::Square, 32).unwrap();
    let wraps = sample_first_wraps(&lat, 3000, 11, 0, Par::Rayon);
    let pc = LatticeKind::Square.published_pc();
    let at_pc = |pick: fn(&mca_percolation::FirstWrap) -> u32| {
        let first: Vec<u32> = wraps.iter().map(pick).collect();
        WrapCurve::new(lat.n_sites(), &first).at(pc)
    };
    let any = at_pc(|w| w.any);
    let x = at_pc(|w| w.x);
    let all = at_pc(|w| w.all);
    assert!((any - 0.690_473_725).abs() < 0.035, "R_any(pc) = {any}");
    assert!((x - 0.521_058_290).abs() < 0.035, "R_x(pc) = {x}");
    assert!((all - 0.351_642_855).abs() < 0.035, "R_all(pc) = {all}");
}
