//! Cluster analysis of a user-defined graph with mca-percolation alone.
//!
//! Owns: a worked example: a small "pore network" given as an edge list, some pores
//! blocked, and the questions a user asks of it (how many clusters, which one is the
//! largest, does any cluster connect the inlet to the outlet, how much pore volume is
//! closed). Knows nothing of automata or lattices: the graph is plain data.
//!
//! Run with `cargo run -p mca-percolation --example user_graph`.

use mca_percolation::{Clusters, classify};
use petgraph::graph::UnGraph;

fn main() {
    // A 4 x 3 grid of pores, numbered row by row:
    //
    //   0 - 1 - 2 - 3        inlet  = left column  {0, 4, 8}
    //   |   |   |   |        outlet = right column {3, 7, 11}
    //   4 - 5 - 6 - 7
    //   |   |   |   |
    //   8 - 9 - 10- 11
    let mut edges = Vec::new();
    for row in 0..3u32 {
        for col in 0..4u32 {
            let i = row * 4 + col;
            if col < 3 {
                edges.push((i, i + 1));
            }
            if row < 2 {
                edges.push((i, i + 4));
            }
        }
    }
    // Pores 1, 5 and 10 are blocked (unoccupied); the rest are open.
    let mut open = vec![true; 12];
    for blocked in [1, 5, 10] {
        open[blocked] = false;
    }

    let clusters = Clusters::from_edges(&open, edges.iter().copied());
    println!(
        "{} clusters over {} open pores",
        clusters.len(),
        clusters.n_occupied()
    );
    for (id, size) in clusters.sizes().iter().enumerate() {
        let members: Vec<usize> = (0..12)
            .filter(|&s| clusters.label(s as u32) == Some(id as u32))
            .collect();
        println!("  cluster {id}: size {size}, pores {members:?}");
    }
    if let Some((id, size)) = clusters.largest() {
        println!("largest: cluster {id} with {size} pores");
    }

    let inlet = [0u32, 4, 8];
    let outlet = [3u32, 7, 11];
    let spans = clusters.spanning(&inlet, &outlet);
    println!("connects inlet to outlet: {}", spans.iter().any(|&s| s));

    // The same question through `classify`, which also splits the pore volume.
    let k = classify(&clusters, &[(&inlet, &outlet)]);
    println!(
        "volume: {:.0}% spanning, {:.0}% open dead-end, {:.0}% closed",
        100.0 * k.spanning_fraction,
        100.0 * k.open_fraction,
        100.0 * k.closed_fraction
    );

    // Graphs already held in petgraph work the same way (node index = site).
    let g = UnGraph::<(), ()>::from_edges(edges);
    assert_eq!(Clusters::from_graph(&g, &open), clusters);
}
