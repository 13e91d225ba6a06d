//! The face-area surface rule against the exact homogeneous state (docs/model.md "Free
//! surfaces"): in a uniaxial stress state σ_zz the face automata's homogenised tensor is exact,
//! and the load carried across a lattice plane misses only the edge lines' share.

use mca_core::{EngineParams, InteractionModel, Simulation, State, SurfaceRule};

use crate::helpers::{fcc, zro2_elastic};

/// A ZrO2 elastic simulation of `sample` under `rule`.
fn with_rule(sample: &mca_lattice::Sample, rule: SurfaceRule) -> Simulation {
    Simulation::new(
        sample,
        &zro2_elastic(),
        &EngineParams {
            model: InteractionModel {
                surface_rule: rule,
                ..InteractionModel::default()
            },
            ..EngineParams::default()
        },
    )
    .unwrap()
}

/// Puts every pair into the exact homogeneous state of `sigma` (p = n·σ·n, τ = σn − p n) and every
/// automaton's mean stress to its rule's mean of those pair stresses, so that one step changes
/// nothing but recomputes the tensors.
fn impose(sim: &mut Simulation, sigma: [[f64; 3]; 3]) {
    let st: &mut State = sim.state_mut();
    let np = st.n_pairs();
    for p in 0..np {
        let n = st.pair_direction(p);
        let sn = [0, 1, 2].map(|a| (0..3).map(|b| sigma[a][b] * n[b]).sum::<f64>());
        let pn = sn[0] * n[0] + sn[1] * n[1] + sn[2] * n[2];
        st.pairs.normal_stress[p] = pn;
        st.pairs.shear_stress[p] = [0, 1, 2].map(|a| sn[a] - pn * n[a]);
    }
    let r = st.radius;
    let n = st.n_automata();
    let mut mean = vec![0.0; n];
    for p in 0..np {
        let c = r * st.pairs.area[p] * st.pairs.normal_stress[p];
        mean[st.pairs.first[p] as usize] += c;
        mean[st.pairs.second[p] as usize] += c;
    }
    for a in 0..n {
        st.automata.mean_stress[a] = mean[a] / (3.0 * st.automata.volume[a]);
        if let Some(prev) = st.automata.mean_stress_prev.get_mut(a) {
            *prev = st.automata.mean_stress[a];
        }
    }
}

#[test]
fn face_area_rule_is_exact_on_faces_in_uniaxial_stress() {
    let sample = fcc(6.0, 8.0, 0.0, 1);
    let e = sample.extent;
    let sigma_zz = 1e8;
    let sigma = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, sigma_zz]];
    for (rule, exact) in [(SurfaceRule::FaceArea, true), (SurfaceRule::Plain, false)] {
        let mut sim = with_rule(&sample, rule);
        impose(&mut sim, sigma);
        sim.step().unwrap();
        let st = sim.state();
        let mut checked = 0;
        for a in 0..st.n_automata() {
            let l = sample.lattice_coordinates(a);
            let on_x_face = l[0] == 0 || l[0] == e[0] - 1;
            let on_y_face = l[1] == 0 || l[1] == e[1] - 1;
            let inside_z = l[2] >= 2 && l[2] <= e[2] - 3;
            if on_x_face == on_y_face || !inside_z {
                continue; // not a face (edge, bulk) or next to an end layer
            }
            let s = st.automata.stress[a];
            let err = (s[2] - sigma_zz).abs() / sigma_zz;
            if exact {
                // the one step moves nothing measurably (faces are in equilibrium): 1e-9
                assert!(
                    err < 1e-9,
                    "{rule:?}: face automaton {a}: σzz = {} ({err:e})",
                    s[2]
                );
                for k in [0, 1, 3, 4, 5] {
                    assert!(
                        s[k].abs() < 1e-9 * sigma_zz,
                        "{rule:?}: automaton {a} component {k} = {}",
                        s[k]
                    );
                }
            } else {
                // the plain rule gives 3/4 of σzz on a (100) face
                assert!(
                    (s[2] / sigma_zz - 0.75).abs() < 1e-6,
                    "plain face: {}",
                    s[2] / sigma_zz
                );
            }
            checked += 1;
        }
        assert!(checked > 50, "{checked}");
    }
}

/// The load across a (001) lattice plane in the exact uniaxial state: the plain rule transmits
/// (1 − 1/(2n)) of σ·N_layer d² (docs/model.md, "Free surfaces"), the face-area rule (1 − 1/(4n²)) (only the
/// four edge lines keep a deficit, half a bond each per layer).
#[test]
fn load_across_a_plane_misses_only_the_edges() {
    let sample = fcc(6.0, 8.0, 0.0, 1);
    let n_cells = sample.extent[0] as f64 / 2.0;
    let d = sample.brick.diameter_m;
    let n_layer = (0..sample.len())
        .filter(|&a| sample.lattice_coordinates(a)[2] == 0)
        .count() as f64;
    let k_mid = sample.extent[2] / 2;
    for (rule, expect) in [
        (SurfaceRule::Plain, 1.0 - 1.0 / (2.0 * n_cells)),
        (SurfaceRule::FaceArea, 1.0 - 1.0 / (4.0 * n_cells * n_cells)),
    ] {
        let sim = with_rule(&sample, rule);
        let st = sim.state();
        // σ_zz = 1: a crossing pair carries S (σ·n)_z = S n_z
        let mut load = 0.0;
        for p in 0..st.n_pairs() {
            let (i, j) = (st.pairs.first[p] as usize, st.pairs.second[p] as usize);
            let (zi, zj) = (
                sample.lattice_coordinates(i)[2],
                sample.lattice_coordinates(j)[2],
            );
            if zi.min(zj) == k_mid && zi.max(zj) == k_mid + 1 {
                load += st.pairs.area[p] * st.pair_direction(p)[2].abs();
            }
        }
        let ratio = load / (n_layer * d * d);
        assert!(
            (ratio - expect).abs() < 1e-12,
            "{rule:?}: {ratio} vs {expect}"
        );
    }
}

/// The homogenised tensor σ_i = (1/V_i) Σ_p R S_p n ⊗ (σ n) of automaton `a` when every pair
/// carries the exact traction of `sigma` (the engine's tensor of those pair stresses).
fn tensor_of_exact_tractions(st: &State, a: usize, sigma: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut t = [[0.0; 3]; 3];
    for p in 0..st.n_pairs() {
        if st.pairs.first[p] as usize != a && st.pairs.second[p] as usize != a {
            continue;
        }
        let n = st.pair_direction(p);
        let sn = [0, 1, 2].map(|r| (0..3).map(|c| sigma[r][c] * n[c]).sum::<f64>());
        for r in 0..3 {
            for c in 0..3 {
                t[r][c] += st.radius * st.pairs.area[p] * n[r] * sn[c];
            }
        }
    }
    t.map(|row| row.map(|x| x / st.automata.volume[a]))
}

/// The loaded end layers under the default rule (docs/model.md "End layers"): with exact pair
/// tractions of a uniaxial σ_zz, an end-face automaton's tensor is σ exactly (c = Σ a n_z² = 2),
/// so its mean stress is the bulk's; with plain ends (c = 4) it is σ_zz / 2. Round-off bound 1e-12.
#[test]
fn end_layer_tensor_is_exact_under_the_loading_traction() {
    let sample = fcc(6.0, 8.0, 0.0, 1);
    let e = sample.extent;
    let sigma_zz = 1e8;
    let sigma = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, sigma_zz]];
    for (rule, zz_ratio) in [
        (SurfaceRule::FaceArea, 1.0),
        (SurfaceRule::FaceAreaPlainEnds, 0.5),
    ] {
        let sim = with_rule(&sample, rule);
        let st = sim.state();
        let mut checked = 0;
        for &a in sample.top.iter().chain(sample.bottom.iter()) {
            let a = a as usize;
            let l = sample.lattice_coordinates(a);
            if l[0] == 0 || l[0] == e[0] - 1 || l[1] == 0 || l[1] == e[1] - 1 {
                continue; // a lateral edge of the end face: its shear components are not exact
            }
            let t = tensor_of_exact_tractions(st, a, sigma);
            assert!(
                (t[2][2] / sigma_zz - zz_ratio).abs() < 1e-12,
                "{rule:?}: end automaton {a}: σzz/σ = {}",
                t[2][2] / sigma_zz
            );
            for (r, c) in [(0, 0), (1, 1), (0, 1), (0, 2), (1, 2)] {
                assert!(t[r][c].abs() < 1e-12 * sigma_zz, "{rule:?}: {a} σ{r}{c}");
            }
            checked += 1;
        }
        assert!(checked >= 2 * 9, "{checked}");
    }
}

/// The mean-stress gain Γ_i = Σ_p R S_p / (3 V_i) (how strongly an automaton's mean stress feeds
/// back into its own pairs; 1 in the bulk) stays at or below the bulk's for every automaton,
/// porous or not: the two-pass predictor divides by 1 − D Γ. Above it an end layer went
/// non-finite within 100 steps, and pore-wall sites with Γ up to 4/3 (C = 0.5, base 10, seed 1:
/// 18 of 1020 automata above 1) ran away at ν = 0.45.
#[test]
fn mean_stress_gain_never_exceeds_the_bulk() {
    for (base, height, porosity, seed) in [
        (6.0, 8.0, 0.0, 1),
        (6.0, 8.0, 0.2, 3),
        (6.0, 8.0, 0.4, 5),
        (10.0, 15.0, 0.5, 1),
    ] {
        let sample = fcc(base, height, porosity, seed);
        let sim = Simulation::new(&sample, &zro2_elastic(), &EngineParams::default()).unwrap();
        let st = sim.state();
        let mut gain = vec![0.0; st.n_automata()];
        for p in 0..st.n_pairs() {
            let w = st.radius * st.pairs.area[p];
            gain[st.pairs.first[p] as usize] += w;
            gain[st.pairs.second[p] as usize] += w;
        }
        for (a, g) in gain.iter().enumerate() {
            let g = g / (3.0 * st.automata.volume[a]);
            assert!(g <= 1.0 + 1e-12, "C {porosity}: automaton {a}: gain {g}");
        }
        // and a bulk automaton has exactly 1 (the normalisation the formula assumes)
        if porosity == 0.0 {
            let bulk = (0..st.n_automata())
                .find(|&a| {
                    let l = sample.lattice_coordinates(a);
                    (0..3).all(|k| l[k] >= 2 && l[k] + 2 < sample.extent[k])
                })
                .unwrap();
            let g = gain[bulk] / (3.0 * st.automata.volume[bulk]);
            assert!((g - 1.0).abs() < 1e-12, "bulk gain {g}");
        }
    }
}
