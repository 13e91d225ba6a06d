//! Cluster labelling of occupied sites on an arbitrary graph.
//!
//! Owns: [`Clusters`] (labels, sizes, largest cluster, which clusters touch or span
//! given site sets, the size distribution) and the typed [`ClusterError`] of its
//! fallible constructors.
//!
//! Must not know about: what a site is (a voxel, an automaton, a lattice point), where
//! the graph came from, geometry or periodicity. Sites are plain `u32` ids `0..n_sites`;
//! the caller supplies occupancy and adjacency.
//!
//! Cluster ids are deterministic: clusters are numbered `0, 1, 2, …` in increasing order
//! of their smallest site id, so the labelling depends only on the partition, never on
//! the order in which edges were given or on union-find internals.

use std::collections::BTreeMap;

use petgraph::graph::UnGraph;
use petgraph::unionfind::UnionFind;
use petgraph::visit::EdgeRef;

/// Label of an unoccupied site in [`Clusters::labels`].
pub const NO_CLUSTER: u32 = u32::MAX;

/// Why a [`Clusters`] could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ClusterError {
    /// `n_sites` must be below `u32::MAX`, which is reserved for [`NO_CLUSTER`].
    #[error("too many sites: {n_sites} (at most {max})", max = u32::MAX - 1)]
    TooManySites { n_sites: usize },
    /// An edge or neighbour names a site outside `0..n_sites`.
    #[error("site {site} is out of range (n_sites = {n_sites})")]
    SiteOutOfRange { site: u32, n_sites: usize },
    /// A graph's node count differs from the length of the occupancy slice.
    #[error("graph has {nodes} nodes but occupancy has {n_sites} entries")]
    NodeCountMismatch { nodes: usize, n_sites: usize },
}

/// Connected clusters of the occupied sites of a graph.
///
/// Only edges whose two ends are both occupied join sites; edges may freely touch
/// unoccupied sites. Every occupied site belongs to exactly one cluster (an isolated
/// occupied site is a cluster of size 1).
///
/// ```
/// use mca_percolation::{Clusters, NO_CLUSTER};
///
/// // a path 0-1-2-3-4 with site 2 empty: two clusters {0,1} and {3,4}
/// let occupied = [true, true, false, true, true];
/// let c = Clusters::from_edges(&occupied, [(0, 1), (1, 2), (2, 3), (3, 4)]);
/// assert_eq!(c.len(), 2);
/// assert_eq!(c.labels(), &[0, 0, NO_CLUSTER, 1, 1]);
/// assert_eq!(c.sizes(), &[2, 2]);
/// assert_eq!(c.largest(), Some((0, 2))); // tie: smallest id wins
/// assert_eq!(c.spanning(&[0], &[4]), vec![false, false]);
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Clusters {
    labels: Vec<u32>,
    sizes: Vec<u32>,
}

impl Clusters {
    /// Clusters from an edge list. Edges may touch unoccupied sites; only
    /// occupied–occupied edges join. `occupied.len()` is the number of sites.
    ///
    /// # Panics
    /// When an edge names a site `>= occupied.len()` or there are `u32::MAX` or more
    /// sites. Use [`Clusters::try_from_edges`] for untrusted input.
    pub fn from_edges<I: IntoIterator<Item = (u32, u32)>>(occupied: &[bool], edges: I) -> Clusters {
        match Self::try_from_edges(occupied, edges) {
            Ok(c) => c,
            Err(e) => panic!("Clusters::from_edges: {e}"),
        }
    }

    /// Fallible [`Clusters::from_edges`]: out-of-range sites are reported, not panicked on.
    pub fn try_from_edges<I: IntoIterator<Item = (u32, u32)>>(
        occupied: &[bool],
        edges: I,
    ) -> Result<Clusters, ClusterError> {
        let n = check_len(occupied)?;
        let mut uf = UnionFind::<u32>::new(n);
        for (a, b) in edges {
            check_site(a, n)?;
            check_site(b, n)?;
            if occupied[a as usize] && occupied[b as usize] {
                uf.union(a, b);
            }
        }
        Ok(Self::from_union_find(occupied, uf))
    }

    /// Clusters from a neighbour function: `neighbours(site, &mut buf)` pushes the
    /// neighbours of `site` into `buf` (which arrives empty). It is called only for
    /// occupied sites; it may list unoccupied neighbours and need not be symmetric
    /// (an edge listed from either end joins).
    ///
    /// # Panics
    /// When a neighbour is `>= occupied.len()` or there are `u32::MAX` or more sites.
    /// Use [`Clusters::try_from_neighbours`] for untrusted input.
    pub fn from_neighbours<F: FnMut(u32, &mut Vec<u32>)>(
        occupied: &[bool],
        neighbours: F,
    ) -> Clusters {
        match Self::try_from_neighbours(occupied, neighbours) {
            Ok(c) => c,
            Err(e) => panic!("Clusters::from_neighbours: {e}"),
        }
    }

    /// Fallible [`Clusters::from_neighbours`].
    pub fn try_from_neighbours<F: FnMut(u32, &mut Vec<u32>)>(
        occupied: &[bool],
        mut neighbours: F,
    ) -> Result<Clusters, ClusterError> {
        let n = check_len(occupied)?;
        let mut uf = UnionFind::<u32>::new(n);
        let mut buf = Vec::new();
        for site in 0..n as u32 {
            if !occupied[site as usize] {
                continue;
            }
            buf.clear();
            neighbours(site, &mut buf);
            for &nb in &buf {
                check_site(nb, n)?;
                if occupied[nb as usize] {
                    uf.union(site, nb);
                }
            }
        }
        Ok(Self::from_union_find(occupied, uf))
    }

    /// Clusters of an undirected petgraph graph; node index `i` is site `i`, so
    /// `occupied.len()` must equal `graph.node_count()`. Node and edge weights are
    /// ignored.
    ///
    /// # Panics
    /// When `occupied.len() != graph.node_count()`. Use [`Clusters::try_from_graph`]
    /// to get an error instead.
    pub fn from_graph<N, E>(graph: &UnGraph<N, E>, occupied: &[bool]) -> Clusters {
        match Self::try_from_graph(graph, occupied) {
            Ok(c) => c,
            Err(e) => panic!("Clusters::from_graph: {e}"),
        }
    }

    /// Fallible [`Clusters::from_graph`].
    pub fn try_from_graph<N, E>(
        graph: &UnGraph<N, E>,
        occupied: &[bool],
    ) -> Result<Clusters, ClusterError> {
        if graph.node_count() != occupied.len() {
            return Err(ClusterError::NodeCountMismatch {
                nodes: graph.node_count(),
                n_sites: occupied.len(),
            });
        }
        Self::try_from_edges(
            occupied,
            graph
                .edge_references()
                .map(|e| (e.source().index() as u32, e.target().index() as u32)),
        )
    }

    /// Relabel union-find roots to ids in order of each cluster's smallest site.
    fn from_union_find(occupied: &[bool], mut uf: UnionFind<u32>) -> Clusters {
        let n = occupied.len();
        // root_id[root] = cluster id, assigned when the root's first (smallest) site is met
        let mut root_id = vec![NO_CLUSTER; n];
        let mut labels = vec![NO_CLUSTER; n];
        let mut sizes: Vec<u32> = Vec::new();
        for site in 0..n {
            if !occupied[site] {
                continue;
            }
            let root = uf.find_mut(site as u32) as usize;
            if root_id[root] == NO_CLUSTER {
                root_id[root] = sizes.len() as u32;
                sizes.push(0);
            }
            let id = root_id[root];
            labels[site] = id;
            sizes[id as usize] += 1;
        }
        Clusters { labels, sizes }
    }

    /// Number of sites (occupied or not).
    pub fn n_sites(&self) -> usize {
        self.labels.len()
    }

    /// Number of clusters.
    pub fn len(&self) -> usize {
        self.sizes.len()
    }

    /// True when no site is occupied.
    pub fn is_empty(&self) -> bool {
        self.sizes.is_empty()
    }

    /// Number of occupied sites (the sum of all cluster sizes).
    pub fn n_occupied(&self) -> usize {
        self.sizes.iter().map(|&s| s as usize).sum()
    }

    /// Cluster id of `site`; `None` when the site is unoccupied or out of range.
    pub fn label(&self, site: u32) -> Option<u32> {
        match self.labels.get(site as usize) {
            Some(&l) if l != NO_CLUSTER => Some(l),
            _ => None,
        }
    }

    /// Cluster id per site, [`NO_CLUSTER`] for unoccupied sites.
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// Size (number of sites) per cluster id.
    pub fn sizes(&self) -> &[u32] {
        &self.sizes
    }

    /// The largest cluster as `(id, size)`; ties go to the smallest id. `None` when empty.
    pub fn largest(&self) -> Option<(u32, u32)> {
        // strict `>` keeps the first (smallest) id on ties
        let mut best: Option<(u32, u32)> = None;
        for (id, &size) in self.sizes.iter().enumerate() {
            if best.is_none_or(|(_, s)| size > s) {
                best = Some((id as u32, size));
            }
        }
        best
    }

    /// Per cluster: does it contain any of `sites`? Unoccupied and out-of-range sites
    /// contribute nothing.
    pub fn touching(&self, sites: &[u32]) -> Vec<bool> {
        let mut hit = vec![false; self.len()];
        for &s in sites {
            if let Some(id) = self.label(s) {
                hit[id as usize] = true;
            }
        }
        hit
    }

    /// Per cluster: does it touch both `side_a` and `side_b`?
    pub fn spanning(&self, side_a: &[u32], side_b: &[u32]) -> Vec<bool> {
        let a = self.touching(side_a);
        let b = self.touching(side_b);
        a.iter().zip(&b).map(|(&x, &y)| x && y).collect()
    }

    /// Cluster-size histogram: size → number of clusters of that size.
    pub fn size_distribution(&self) -> BTreeMap<u32, u32> {
        let mut dist = BTreeMap::new();
        for &s in &self.sizes {
            *dist.entry(s).or_insert(0) += 1;
        }
        dist
    }
}

fn check_len(occupied: &[bool]) -> Result<usize, ClusterError> {
    // u32::MAX is NO_CLUSTER, so site ids and cluster ids must stay below it
    if occupied.len() >= u32::MAX as usize {
        return Err(ClusterError::TooManySites {
            n_sites: occupied.len(),
        });
    }
    Ok(occupied.len())
}

fn check_site(site: u32, n: usize) -> Result<(), ClusterError> {
    if (site as usize) < n {
        Ok(())
    } else {
        Err(ClusterError::SiteOutOfRange { site, n_sites: n })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_graph_has_no_clusters() {
        let c = Clusters::from_edges(&[], std::iter::empty());
        assert!(c.is_empty());
        assert_eq!(c.n_sites(), 0);
        assert_eq!(c.largest(), None);
    }

    #[test]
    fn isolated_occupied_sites_are_singletons() {
        let c = Clusters::from_edges(&[true, false, true], std::iter::empty());
        assert_eq!(c.labels(), &[0, NO_CLUSTER, 1]);
        assert_eq!(c.size_distribution(), BTreeMap::from([(1, 2)]));
    }

    #[test]
    fn ids_follow_smallest_site_not_edge_order() {
        let occ = [true; 6];
        let a = Clusters::from_edges(&occ, [(5, 3), (4, 1), (2, 0)]);
        let b = Clusters::from_edges(&occ, [(0, 2), (1, 4), (3, 5)]);
        assert_eq!(a, b);
        assert_eq!(a.labels(), &[0, 1, 0, 2, 1, 2]);
    }

    #[test]
    fn edges_through_empty_sites_do_not_join() {
        let c = Clusters::from_edges(&[true, false, true], [(0, 1), (1, 2)]);
        assert_eq!(c.len(), 2);
    }

    #[test]
    fn largest_breaks_ties_by_smallest_id() {
        let c = Clusters::from_edges(&[true; 5], [(0, 1), (2, 3), (3, 4)]);
        assert_eq!(c.largest(), Some((1, 3)));
        let c = Clusters::from_edges(&[true; 4], [(0, 1), (2, 3)]);
        assert_eq!(c.largest(), Some((0, 2)));
    }

    #[test]
    fn out_of_range_edge_is_an_error() {
        let e = Clusters::try_from_edges(&[true, true], [(0, 7)]).unwrap_err();
        assert_eq!(
            e,
            ClusterError::SiteOutOfRange {
                site: 7,
                n_sites: 2
            }
        );
        let e = Clusters::try_from_neighbours(&[true], |_, b| b.push(3)).unwrap_err();
        assert_eq!(
            e,
            ClusterError::SiteOutOfRange {
                site: 3,
                n_sites: 1
            }
        );
    }

    #[test]
    fn graph_node_count_must_match() {
        let mut g = UnGraph::<(), ()>::new_undirected();
        g.add_node(());
        let e = Clusters::try_from_graph(&g, &[true, true]).unwrap_err();
        assert_eq!(
            e,
            ClusterError::NodeCountMismatch {
                nodes: 1,
                n_sites: 2
            }
        );
    }

    #[test]
    fn three_constructors_agree() {
        let occ = [true, true, false, true, true, true];
        let edges = [(0u32, 1u32), (1, 2), (3, 4), (4, 5)];
        let a = Clusters::from_edges(&occ, edges);
        let adj: Vec<Vec<u32>> = (0..6)
            .map(|s| {
                edges
                    .iter()
                    .filter_map(|&(x, y)| {
                        if x == s {
                            Some(y)
                        } else if y == s {
                            Some(x)
                        } else {
                            None
                        }
                    })
                    .collect()
            })
            .collect();
        let b = Clusters::from_neighbours(&occ, |s, buf| buf.extend(&adj[s as usize]));
        let g = UnGraph::<(), ()>::from_edges(edges);
        let c = Clusters::from_graph(&g, &occ);
        assert_eq!(a, b);
        assert_eq!(a, c);
        assert_eq!(a.label(2), None);
        assert_eq!(a.label(99), None);
        assert_eq!(a.touching(&[2, 5, 99]), vec![false, true]);
    }
}
