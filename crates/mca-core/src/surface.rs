//! Free-surface rules: how an automaton with missing neighbours (lateral faces, pore walls)
//! homogenises its stress, and which contact area its pairs carry (docs/model.md,
//! "Free surfaces").
//!
//! Every rule is a per-automaton divisor c_i (the automaton's stress is
//! σ_i = (1/V_i) Σ_j q_ij n_ij ⊗ F_ij with V_i = V_0 · c_i / c_bulk, c_bulk = N_c/3 = 4 for fcc) plus a per-pair area factor
//! a_p (S_p = a_p · S_0). Both are scalars fixed by the initial geometry, which keeps the
//! normal stiffness symmetric and the undamped dynamics conservative (docs/model.md,
//! "Free surfaces"): pair-dependent mean-stress weights are not offered for that reason.
//!
//! Owns: the detection of free cube directions and the five rules. Knows nothing about time
//! stepping or loading; the loaded end layers are passed in as a mask (the default rule treats
//! their free side as a loaded face, the others leave them plain).

/// Which free-surface rule the engine uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum SurfaceRule {
    /// Missing neighbours contribute nothing, V_i = V_0 (the reference code's equilibrium).
    Plain,
    /// The divisor rule: c_i = 3 on a (100) face, 2 on an edge, 4 elsewhere.
    Divisor,
    /// V_i = the volume of the existing pyramids only: c_i = n_i / 3 for every automaton.
    PyramidVolume,
    /// The default: pairs lying in a free face carry the load share of the missing bonds
    /// (a_p = 3/2 per free face the pair lies in), and c_i is the divisor of the rule
    /// (c) computed with those areas (4 on a face, 3 on an edge). Exact for the homogeneous
    /// plane-stress state of a (100) face. The loaded end layers are faces too, loaded by a
    /// normal traction instead of a tangential one: their c_i is Σ a_p n_z² over their pairs
    /// (2 on a (001) face), which makes their tensor exact in the uniaxial state. Every c_i is
    /// floored at Σ a_p / 3, which keeps the mean-stress gain at or below the bulk's (pore
    /// walls); see docs/model.md.
    FaceArea,
    /// [`SurfaceRule::FaceArea`] on the lateral faces with plain loaded end layers (c = 4,
    /// a_p = 1): the default until the end-layer study of docs/model.md, kept for comparison.
    FaceAreaPlainEnds,
}

impl SurfaceRule {
    /// The name used in scene files (`engine.surface_rule`; the scene reads it through serde).
    pub fn name(self) -> &'static str {
        match self {
            SurfaceRule::Plain => "plain",
            SurfaceRule::Divisor => "divisor",
            SurfaceRule::PyramidVolume => "pyramid-volume",
            SurfaceRule::FaceArea => "face-area",
            SurfaceRule::FaceAreaPlainEnds => "face-area-plain-ends",
        }
    }

    pub const ALL: [SurfaceRule; 5] = [
        SurfaceRule::FaceArea,
        SurfaceRule::FaceAreaPlainEnds,
        SurfaceRule::Divisor,
        SurfaceRule::PyramidVolume,
        SurfaceRule::Plain,
    ];
}

/// The load share a pair in a free (100) face of fcc takes over from the missing bonds: across a
/// lattice plane normal to the face, a face site keeps its 2 in-face bonds and loses 1 of its 2
/// outward-leaning ones, so each in-face bond carries 1 + 1/2. (Simple cubic loses no bond across
/// such planes: its factor is 1.)
pub fn face_area_factor(packing: mca_lattice::Packing) -> f64 {
    match packing {
        mca_lattice::Packing::Fcc => 1.5,
        mca_lattice::Packing::SimpleCubic => 1.0,
    }
}

/// A direction counts as "having a neighbour" when n·e exceeds this (fcc/sc neighbours have
/// n·e ∈ {0, ±1/√2, ±1}; the margin only absorbs round-off).
const DIRECTION_TOLERANCE: f64 = 0.1;

/// The axis of the loaded end layers (the uniaxial scene loads along z).
pub const LOADING_AXIS: usize = 2;

/// Area factor of the pairs lying in a loaded end layer. The loaded length runs between the
/// end layers' centres, so only the inner half of an end automaton lies inside the sample: half
/// its volume (c = 2 on a (001) face) and half the cross-section of its in-layer pairs. With
/// that half the mean-stress gain of an end site, Γ = Σ a/(3c) = (4·½ + 4)/6, equals the bulk's
/// 1; with full areas it is 5/3, the two-pass predictor's 1 − D Γ turns negative at ν = 0.3, and
/// the explicit step goes non-finite within 100 steps at any time step (measured,
/// docs/model.md). In the uniaxial state these pairs carry no force.
pub const END_LAYER_IN_PLANE_AREA: f64 = 0.5;

/// Divisors c_i (per automaton) and area factors a_p (per pair) of `rule`.
///
/// `directions[p]` is the initial unit vector from `first[p]` to `second[p]`; `loaded[a]` marks
/// the automata of the end layers normal to [`LOADING_AXIS`] (the kinematically loaded ones).
/// [`SurfaceRule::FaceArea`] gives them the loaded-face divisor; every other rule keeps them
/// plain (c = 4, their pairs a_p = 1).
pub fn divisors_and_areas(
    rule: SurfaceRule,
    n_automata: usize,
    first: &[u32],
    second: &[u32],
    directions: &[[f64; 3]],
    loaded: &[bool],
    packing: mca_lattice::Packing,
) -> (Vec<f64>, Vec<f64>) {
    // the rules that leave the loaded layers alone treat them as plain automata
    let plain_ends = rule != SurfaceRule::FaceArea;
    let plain = |a: usize| plain_ends && loaded[a];
    let bulk_c = packing.coordination() as f64 / 3.0;
    let mut c = vec![bulk_c; n_automata];
    let mut area = vec![1.0; first.len()];
    if rule == SurfaceRule::Plain {
        return (c, area);
    }
    if rule == SurfaceRule::PyramidVolume {
        let mut count = vec![0usize; n_automata];
        for p in 0..first.len() {
            count[first[p] as usize] += 1;
            count[second[p] as usize] += 1;
        }
        for a in 0..n_automata {
            if !plain(a) && count[a] > 0 {
                c[a] = count[a] as f64 / 3.0;
            }
        }
        return (c, area);
    }
    // has[a][k]: automaton a has a neighbour along cube direction k = (axis, sign)
    let mut has = vec![[false; 6]; n_automata];
    for p in 0..first.len() {
        let n = directions[p];
        for axis in 0..3 {
            if n[axis] > DIRECTION_TOLERANCE {
                has[first[p] as usize][2 * axis] = true;
                has[second[p] as usize][2 * axis + 1] = true;
            } else if n[axis] < -DIRECTION_TOLERANCE {
                has[first[p] as usize][2 * axis + 1] = true;
                has[second[p] as usize][2 * axis] = true;
            }
        }
    }
    // the loaded side of an end layer faces the platen, not a free surface
    let platen_side = |a: usize, k: usize| !plain_ends && loaded[a] && k / 2 == LOADING_AXIS;
    let free = |a: usize, k: usize| !plain(a) && !has[a][k] && !platen_side(a, k);
    if matches!(rule, SurfaceRule::FaceArea | SurfaceRule::FaceAreaPlainEnds) {
        for p in 0..first.len() {
            let (i, j) = (first[p] as usize, second[p] as usize);
            for k in 0..6 {
                if free(i, k) && free(j, k) && directions[p][k / 2].abs() < DIRECTION_TOLERANCE {
                    area[p] *= face_area_factor(packing);
                }
            }
            let in_end_layer = loaded[i] && loaded[j];
            if !plain_ends
                && in_end_layer
                && directions[p][LOADING_AXIS].abs() < DIRECTION_TOLERANCE
            {
                area[p] *= END_LAYER_IN_PLANE_AREA;
            }
        }
    }
    // c_i = (1/|kept|) Σ_kept axes Σ_j a_ij (n_ij·e)², over the axes without a free side;
    // Σ_j a_ij is the numerator of the mean-stress gain (the floor below)
    let mut m = vec![[0.0f64; 3]; n_automata];
    let mut area_sum = vec![0.0f64; n_automata];
    for p in 0..first.len() {
        for axis in 0..3 {
            let w = area[p] * directions[p][axis] * directions[p][axis];
            m[first[p] as usize][axis] += w;
            m[second[p] as usize][axis] += w;
        }
        area_sum[first[p] as usize] += area[p];
        area_sum[second[p] as usize] += area[p];
    }
    for a in 0..n_automata {
        let free_axes: Vec<usize> = (0..3)
            .filter(|&ax| free(a, 2 * ax) || free(a, 2 * ax + 1))
            .collect();
        if free_axes.is_empty() || free_axes.len() == 3 {
            continue;
        }
        let kept: Vec<usize> = (0..3).filter(|ax| !free_axes.contains(ax)).collect();
        let ci = kept.iter().map(|&ax| m[a][ax]).sum::<f64>() / kept.len() as f64;
        // a degenerate wall site without a load path on its kept axes falls back to plain
        if ci >= 1.0 {
            c[a] = ci;
        }
    }
    if !plain_ends {
        // A loaded face carries a normal traction σ_zz: every kept pair's force S σ n is along
        // z, so (1/V) Σ q n ⊗ F has σ_zz = σ_zz (Σ a n_z²)/c and zero tangential components
        // (Σ a n_x n_z cancels on a face). c = Σ a n_z² (bulk 4, (001) face 2) makes it exact,
        // and with it the end layers' mean stress, which the normal law of their pairs needs.
        for a in 0..n_automata {
            let normal_weight = m[a][LOADING_AXIS];
            // a loaded site almost cut off keeps the lateral value rather than a tiny volume
            if loaded[a] && normal_weight >= 1.0 {
                c[a] = normal_weight;
            }
        }
    }
    if rule == SurfaceRule::FaceArea {
        // The floor Σ a / 3 keeps every automaton's mean-stress gain Γ = Σ a/(3c) at or below
        // the bulk's 1, so that the two-pass predictor's 1 − D Γ stays positive for every
        // ν < 0.5. Solid bricks never reach it; some pore-wall sites do (Γ up to 4/3 at C = 0.5,
        // where the explicit step ran away within 130 steps at ν = 0.45) and so do end sites cut
        // by pores (docs/model.md "Free surfaces").
        for a in 0..n_automata {
            if !plain(a) && area_sum[a] > 0.0 {
                c[a] = c[a].max(area_sum[a] / 3.0);
            }
        }
    }
    (c, area)
}
