//! Integration and property tests of mca-lattice: pair lists, exact porosity,
//! reproducibility, fragment removal.

use mca_lattice::{Brick, BrickSpec, LatticeError, Packing, PoreSpec, Sample};
use mca_percolation::Clusters;
use proptest::prelude::*;

fn spec(packing: Packing, base: f64, height: f64) -> BrickSpec {
    BrickSpec {
        packing,
        diameter_m: 1e-6,
        base,
        height,
    }
}

fn pores(porosity: f64, seed: u64) -> PoreSpec {
    PoreSpec {
        porosity,
        seed,
        ..PoreSpec::default()
    }
}

#[test]
fn brick_sizes_match_the_reference_code_bricks() {
    // The reference code's (LIGGGHTS-MCA's) solid ZrO2 bricks, docs/model.md "Free surfaces":
    // base 5/10/15/20 d at height 1.5 × base hold 270 / 2058 / 7056 / 16464 automata.
    for (base, n) in [(5.0, 270), (10.0, 2058), (15.0, 7056), (20.0, 16464)] {
        let s = Sample::solid(spec(Packing::Fcc, base, 1.5 * base)).unwrap();
        assert_eq!(s.len(), n, "base {base}");
    }
}

#[test]
fn interior_sites_have_full_coordination_and_counts_match_geometry() {
    for packing in [Packing::Fcc, Packing::SimpleCubic] {
        let s = Sample::solid(spec(packing, 6.0, 7.0)).unwrap();
        let ext = s.extent;
        let mut pair_count_sum = 0;
        for a in 0..s.len() as u32 {
            let ijk = s.lattice_coordinates(a as usize);
            let interior = (0..3).all(|k| ijk[k] > 0 && ijk[k] < ext[k] - 1);
            let n = s.pairs.count_of(a);
            pair_count_sum += n;
            if interior {
                assert_eq!(n, packing.coordination(), "{packing:?} site {ijk:?}");
            } else {
                assert!(n < packing.coordination());
            }
        }
        assert_eq!(pair_count_sum, 2 * s.pairs.len());
    }
}

#[test]
fn pairs_are_at_distance_d() {
    let s = Sample::solid(spec(Packing::Fcc, 4.0, 5.0)).unwrap();
    for p in 0..s.pairs.len() {
        let (a, b) = (s.pairs.first[p] as usize, s.pairs.second[p] as usize);
        let r: f64 = (0..3)
            .map(|k| (s.positions[a][k] - s.positions[b][k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((r - 1e-6).abs() < 1e-15, "pair {p}: r = {r}");
    }
}

#[test]
fn loading_layers_are_the_end_planes() {
    let s = Sample::build(spec(Packing::Fcc, 6.0, 9.0), pores(0.3, 3)).unwrap();
    let nz = s.extent[2];
    assert!(
        s.bottom
            .iter()
            .all(|&a| s.lattice_coordinates(a as usize)[2] == 0)
    );
    assert!(
        s.top
            .iter()
            .all(|&a| s.lattice_coordinates(a as usize)[2] == nz - 1)
    );
    // kept intact by default: every site of both end planes is present
    let brick = Brick::new(s.brick).unwrap();
    assert_eq!(s.bottom.len(), brick.face(2, false).len());
    assert_eq!(s.top.len(), brick.face(2, true).len());
    let z = s.positions[s.top[0] as usize][2] - s.positions[s.bottom[0] as usize][2];
    assert!((z - s.loaded_length_m).abs() < 1e-18);
}

#[test]
fn bad_input_names_the_key() {
    let e = Sample::build(spec(Packing::Fcc, 1.0, 5.0), PoreSpec::default()).unwrap_err();
    assert!(matches!(e, LatticeError::BaseOutOfRange { .. }));
    assert!(e.to_string().contains("sample.base"));
    let e = Sample::build(spec(Packing::Fcc, 5.0, 5.0), pores(1.0, 1)).unwrap_err();
    assert!(e.to_string().contains("sample.porosity"));
    let e = Sample::build(spec(Packing::Fcc, 5.0, f64::NAN), PoreSpec::default()).unwrap_err();
    assert!(e.to_string().contains("sample.height"));
    // more pores than removable sites when the loading layers stay intact
    let e = Sample::build(spec(Packing::Fcc, 3.0, 3.0), pores(0.9, 1)).unwrap_err();
    assert!(matches!(e, LatticeError::TooManyPores { .. }), "{e}");
}

#[test]
fn fragments_are_removed_and_counted() {
    // at 55 % porosity the solid (fraction 0.45, above the fcc site threshold 0.199) still
    // percolates, but small solid islands are cut off; they must be removed and everything
    // left must be connected to both loading layers.
    let s = Sample::build(spec(Packing::Fcc, 8.0, 8.0), pores(0.55, 11)).unwrap();
    assert!(
        s.report.n_fragment_automata > 0,
        "expected cut-off islands at 45 % porosity"
    );
    assert_eq!(
        s.report.n_automata + s.report.n_fragment_automata + s.report.n_pores,
        s.report.n_sites
    );
    let occupied = vec![true; s.len()];
    let edges = (0..s.pairs.len()).map(|p| (s.pairs.first[p], s.pairs.second[p]));
    let clusters = Clusters::from_edges(&occupied, edges);
    let spans = clusters.spanning(&s.bottom, &s.top);
    assert!(spans.iter().all(|&x| x), "every kept cluster carries load");
    // keeping the fragments gives the same pores and more automata
    let kept = Sample::build(
        s.brick,
        PoreSpec {
            remove_fragments: false,
            ..s.pores
        },
    )
    .unwrap();
    assert_eq!(
        kept.report.n_fragment_automata,
        s.report.n_fragment_automata
    );
    assert_eq!(kept.len(), s.len() + s.report.n_fragment_automata);
}

#[test]
fn larger_pores_keep_the_exact_count_and_form_clusters() {
    let single = Sample::build(spec(Packing::Fcc, 10.0, 10.0), pores(0.1, 5)).unwrap();
    let big = Sample::build(
        spec(Packing::Fcc, 10.0, 10.0),
        PoreSpec {
            pore_size: 2,
            ..pores(0.1, 5)
        },
    )
    .unwrap();
    assert_eq!(single.report.n_pores, big.report.n_pores);
    assert!(big.report.pores.n_clusters < single.report.pores.n_clusters);
    assert!(
        big.report.pores.largest_cluster >= 13,
        "a size-2 fcc pore is a site and its 12 neighbours"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn porosity_is_exact_and_reproducible(
        base in 3.0f64..9.0, height in 3.0f64..9.0, c in 0.0f64..0.4, seed in 0u64..1000,
        fcc in any::<bool>(), keep in any::<bool>(), size in 1u32..3,
    ) {
        let packing = if fcc { Packing::Fcc } else { Packing::SimpleCubic };
        let ps = PoreSpec { porosity: c, seed, keep_loading_layers: keep, pore_size: size, remove_fragments: true };
        match Sample::build(spec(packing, base, height), ps) {
            Ok(a) => {
                let n = a.report.n_sites as f64;
                // within one automaton of the target
                prop_assert!((a.report.n_pores as f64 - c * n).abs() <= 0.5 + 1e-9);
                prop_assert!((a.report.porosity - c).abs() <= 1.0 / n);
                // the positions are lattice sites: their coordinates come back exactly
                let brick = Brick::new(a.brick).unwrap();
                for k in 0..a.len() {
                    let ijk = a.lattice_coordinates(k);
                    prop_assert!(brick.site_at(ijk).is_some(), "automaton {} at {:?}", k, ijk);
                    prop_assert_eq!(brick.position(ijk).map(f64::to_bits), a.positions[k].map(f64::to_bits));
                }
                let b = Sample::build(spec(packing, base, height), ps).unwrap();
                prop_assert_eq!(&a.pairs, &b.pairs);
                prop_assert_eq!(
                    a.positions.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    b.positions.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>()
                );
                prop_assert_eq!(a.report, b.report);
            }
            Err(LatticeError::NoLoadPath { .. }) | Err(LatticeError::TooManyPores { .. }) => {}
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }

    #[test]
    fn pair_list_is_symmetric_and_sorted(base in 2.0f64..7.0, c in 0.0f64..0.3, seed in 0u64..100, fcc in any::<bool>()) {
        let packing = if fcc { Packing::Fcc } else { Packing::SimpleCubic };
        if let Ok(s) = Sample::build(spec(packing, base, base + 1.0), pores(c, seed)) {
            let pl = &s.pairs;
            for p in 0..pl.len() {
                prop_assert!(pl.first[p] < pl.second[p]);
                if p > 0 {
                    prop_assert!((pl.first[p - 1], pl.second[p - 1]) < (pl.first[p], pl.second[p]));
                }
                // the pair appears in the lists of both its automata
                prop_assert!(pl.pairs_of(pl.first[p]).any(|q| q == p as u32));
                prop_assert!(pl.pairs_of(pl.second[p]).any(|q| q == p as u32));
                prop_assert_eq!(pl.other(p as u32, pl.first[p]), pl.second[p]);
            }
            // the half adjacency lists each automaton's pairs as the full CSR does, in order
            let (offsets, site_pairs) = mca_lattice::csr(
                s.len(),
                pl.first.iter().copied().zip(pl.second.iter().copied()),
            );
            for a in 0..s.len() as u32 {
                let list: Vec<u32> = pl.pairs_of(a).collect();
                let full = &site_pairs[offsets[a as usize] as usize..offsets[a as usize + 1] as usize];
                prop_assert_eq!(&list[..], full);
                prop_assert!(list.windows(2).all(|w| w[0] < w[1]), "the lists ascend");
                prop_assert_eq!(pl.count_of(a), list.len());
                prop_assert!(list.len() <= packing.coordination());
            }
        }
    }

    #[test]
    fn removing_sites_never_grows_the_largest_solid_cluster(
        base in 3.0f64..7.0, c in 0.0f64..0.6, seed in 0u64..1000, extra in 0usize..50,
    ) {
        let brick = Brick::new(spec(Packing::Fcc, base, base)).unwrap();
        let edges = brick.edges();
        let s = Sample::build(brick.spec, PoreSpec { keep_loading_layers: false, remove_fragments: false, ..pores(c, seed) });
        if let Ok(s) = s {
            let mut solid = vec![false; brick.len()];
            for a in 0..s.len() {
                solid[brick.site_at(s.lattice_coordinates(a)).unwrap() as usize] = true;
            }
            let before = Clusters::from_edges(&solid, edges.iter().copied()).largest().map_or(0, |x| x.1);
            // remove a few more sites, deterministically spread
            let mut removed = 0;
            for site in (0..brick.len()).step_by(7).skip(seed as usize % 5) {
                if removed == extra { break; }
                if solid[site] { solid[site] = false; removed += 1; }
            }
            let after = Clusters::from_edges(&solid, edges.iter().copied()).largest().map_or(0, |x| x.1);
            prop_assert!(after <= before);
        }
    }
}

/// The half adjacency needs the pairs sorted by `first`: unsorted edges, or an automaton
/// outside the sample, are refused rather than listed wrongly.
#[test]
fn pair_lists_refuse_unsorted_edges_and_foreign_automata() {
    assert!(mca_lattice::PairList::from_sorted_edges(3, &[(0, 1), (1, 2), (0, 2)]).is_none());
    assert!(mca_lattice::PairList::from_sorted_edges(2, &[(0, 2)]).is_none());
    let pl = mca_lattice::PairList::from_sorted_edges(3, &[(0, 1), (0, 2), (1, 2)]).unwrap();
    assert_eq!(pl.pairs_of(2).collect::<Vec<_>>(), [1, 2]);
    assert_eq!(pl.pairs_of(1).collect::<Vec<_>>(), [0, 2]);
}
