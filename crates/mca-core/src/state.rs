//! The simulation state as a struct of arrays: one flat `Vec` per automaton quantity and one per
//! pair quantity, indexed by `u32` ids (docs/model.md, "State and inertia").
//!
//! Owns: the layout, the construction from an `mca_lattice::Sample` (mass, inertia, volume,
//! contact areas, initial distances). Every array has one meaning between steps,
//! so observers may read any of them; the intermediate values the stages hand each other within
//! a step live in the step workspace of the simulation, not here. Knows nothing about the order
//! of the stages or about loading.
//!
//! Units: SI. Stresses are tension-positive. Symmetric tensors are stored as
//! `[xx, yy, zz, yz, xz, xy]`.

use std::sync::Arc;

use mca_lattice::{HalfAdjacency, Sample};

use crate::error::CoreError;
use crate::material::Material;
use crate::palette::Palette;
use crate::surface::{SurfaceRule, divisors_and_areas};

/// Where a pair stands with respect to fracture and contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[repr(u8)]
pub enum PairState {
    /// Bonded: carries tension, compression, shear and moment.
    Bonded = 0,
    /// Broken, in contact: compression only, Coulomb friction on shear and moment.
    Contact = 1,
    /// Broken and open: no interaction until the distance falls below the contact distance.
    Open = 2,
}

/// Per-automaton arrays.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Automata {
    pub position: Vec<[f64; 3]>,
    /// The positions at the end of the last completed step (at construction, the sample's): the
    /// reference of the pair directions n^n = (x_j − x_i)/r^n. Equal to `position` between steps
    /// unless `position` was moved, which imposes that displacement over the next step. Kept per
    /// automaton (24 bytes) instead of a direction per pair (24 bytes × about 6 pairs).
    pub reference_position: Vec<[f64; 3]>,
    pub velocity: Vec<[f64; 3]>,
    /// Rotation vector θ, summed as small rotations (docs/model.md, "State and inertia").
    pub rotation: Vec<[f64; 3]>,
    pub angular_velocity: Vec<[f64; 3]>,
    /// Force F^n and torque M^n of the last completed step.
    pub force: Vec<[f64; 3]>,
    pub torque: Vec<[f64; 3]>,
    /// Mass m of every automaton (kg). The packing's automata have one size and one material,
    /// so mass, inertia and strength are one number each, not an array of equal values (24 bytes
    /// per automaton).
    pub mass: f64,
    /// Moment of inertia J = 0.4 m r_eq² of the equal-volume ball (docs/model.md, "State and
    /// inertia").
    pub inertia: f64,
    /// Homogenisation volume V_i = V_0 · c_i / c_bulk of the surface rule.
    pub volume: Vec<f64>,
    /// Stress tensor σ_i (symmetrised), `[xx, yy, zz, yz, xz, xy]`.
    pub stress: Vec<[f64; 6]>,
    /// Mean stress σm^n = tr σ / 3.
    pub mean_stress: Vec<f64>,
    /// σm^(n−1), which only the lagged predictor reads: empty otherwise (8 bytes per automaton
    /// saved). [`crate::Simulation`] allocates it when its predictor is lagged, and the step
    /// keeps it when it is there.
    pub mean_stress_prev: Vec<f64>,
    /// Strength σc of every automaton (Pa).
    pub strength: f64,
    /// Boundary-condition group (0 = free; the boundary condition defines the others).
    pub group: Vec<u8>,
}

/// Per-pair arrays. `first[p] < second[p]`; n points from first to second.
///
/// The topology (`first`, `second` and the adjacency) is fixed for the life of a state and
/// shared with the sample it was built from (`Arc`, no copy); the other arrays are the pair's
/// own.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pairs {
    pub first: Arc<[u32]>,
    pub second: Arc<[u32]>,
    /// The sample's pairs of each automaton (the sample's own, shared).
    pub adjacency: HalfAdjacency,
    /// The pairs the new-contact search appended (ids from `sample_pairs` on, in no order of
    /// `first`), as a full CSR: those of automaton a are
    /// `appended_pairs[appended_start[a]..appended_start[a + 1]]`, ascending. Empty without
    /// appended pairs.
    pub appended_start: Vec<u32>,
    pub appended_pairs: Vec<u32>,
    pub state: Vec<PairState>,
    /// Distance r^n at the last completed step (the reference of the increment). The direction
    /// n^n is not stored: it is (x_j − x_i)/r^n of the reference positions
    /// ([`State::pair_direction`]), bit for bit the value the step formed, since every writer of
    /// `distance` takes r as the norm of that same difference.
    pub distance: Vec<f64>,
    /// Normal specific force σ_p (Pa, tension-positive).
    pub normal_stress: Vec<f64>,
    /// Strains ε_ij (of `first`) and ε_ji (of `second`); q = R(1 + ε).
    pub strain_first: Vec<f64>,
    pub strain_second: Vec<f64>,
    /// Tangential specific force τ_p acting on `first` (Pa), ⊥ n.
    pub shear_stress: Vec<[f64; 3]>,
    /// Relative-rotation specific moment μ_p acting on `first` (Pa·m).
    pub moment: Vec<[f64; 3]>,
    /// Contact area S_p (m²).
    pub area: Palette,
    /// Contact distance r_c of a broken pair: open while r ≥ r_c (∞ while bonded).
    pub contact_distance: Vec<f64>,
    /// Pairs `0..sample_pairs` are the sample's; those after were added by the new-contact
    /// search (`crate::contact`) and are contact springs without the many-body term (their
    /// normal law leaves out the mean stresses: the homogenisation volumes belong to the initial
    /// neighbourhoods, and a contact beyond them must not raise the mean-stress coupling of an
    /// automaton past its stable bound).
    pub sample_pairs: usize,
}

impl Pairs {
    /// Appends `new` (automaton pairs i < j, not yet listed) as unlinked pairs at the distance
    /// and direction of `positions`: open, stress-free, with contact distance `contact_distance`
    /// and area `area`. The CSR is rebuilt, each automaton's pairs still ascending, so the
    /// gathers keep their fixed order. The topology stops being shared with the sample.
    pub fn append_unlinked(
        &mut self,
        new: &[(u32, u32)],
        positions: &[[f64; 3]],
        contact_distance: f64,
        area: f64,
    ) -> Result<(), CoreError> {
        if new.is_empty() {
            return Ok(());
        }
        // the only fallible part first, so that a refusal leaves the pairs as they were
        self.area.extend(area, new.len())?;
        let n = self.adjacency.first_start.len() - 1;
        let first: Vec<u32> = self
            .first
            .iter()
            .copied()
            .chain(new.iter().map(|e| e.0))
            .collect();
        let second: Vec<u32> = self
            .second
            .iter()
            .copied()
            .chain(new.iter().map(|e| e.1))
            .collect();
        for &(i, j) in new {
            let rv = sub(positions[j as usize], positions[i as usize]);
            let r = norm(rv);
            self.state.push(PairState::Open);
            self.distance.push(r);
            self.normal_stress.push(0.0);
            self.strain_first.push(0.0);
            self.strain_second.push(0.0);
            self.shear_stress.push([0.0; 3]);
            self.moment.push([0.0; 3]);
            self.contact_distance.push(contact_distance);
        }
        // the sample's adjacency stays; the appended pairs get a CSR of their own
        let m = self.sample_pairs;
        let (start, local) = mca_lattice::csr(
            n,
            first[m..].iter().copied().zip(second[m..].iter().copied()),
        );
        self.appended_start = start;
        self.appended_pairs = local.into_iter().map(|q| q + m as u32).collect();
        self.first = first.into();
        self.second = second.into();
        Ok(())
    }

    /// The pair ids of automaton `i`, ascending: the sample's pairs where it is `second` (each
    /// below its own range as `first`, since the sample's pairs are sorted by `first`), those
    /// where it is `first`, then the appended ones.
    #[inline(always)]
    pub fn pairs_of(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        let appended = match self.appended_start.get(i..i + 2) {
            Some(&[lo, hi]) => &self.appended_pairs[lo as usize..hi as usize],
            _ => &[][..],
        };
        self.adjacency
            .pairs_of(i)
            .chain(appended.iter().map(|&q| q as usize))
    }
}

/// The whole state plus the constants every stage needs.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct State {
    pub automata: Automata,
    pub pairs: Pairs,
    /// Automaton radius R = d/2 (m).
    pub radius: f64,
    /// Bulk contact area S_0 and cell volume V_0 of the packing.
    pub contact_area0: f64,
    pub volume0: f64,
    pub surface_rule: SurfaceRule,
}

impl State {
    /// Builds the state of `sample` at rest, all pairs bonded and stress-free.
    pub fn new(
        sample: &Sample,
        material: &Material,
        rule: SurfaceRule,
    ) -> Result<State, CoreError> {
        material.validate()?;
        let n = sample.positions.len();
        let pl = &sample.pairs;
        if n == 0 {
            return Err(CoreError::BadSample {
                reason: "no automata".into(),
            });
        }
        if pl.first.len() != pl.second.len()
            || pl.adjacency.first_start.len() != n + 1
            || pl.adjacency.second_start.len() != n + 1
            || pl.adjacency.second_pairs.len() != pl.len()
            || pl.first.windows(2).any(|w| w[0] > w[1])
        {
            return Err(CoreError::BadSample {
                reason: "inconsistent pair list (the pairs must be sorted by first)".into(),
            });
        }
        let d = sample.brick.diameter_m;
        let packing = sample.brick.packing;
        let s0 = packing.contact_area(d);
        let v0 = packing.cell_volume(d);
        let mass = material.density_kg_m3 * v0;
        let r_eq = (3.0 * v0 / (4.0 * std::f64::consts::PI)).cbrt();
        let inertia = 0.4 * mass * r_eq * r_eq;
        let np = pl.len();
        let mut distance = Vec::with_capacity(np);
        let mut direction = Vec::with_capacity(np);
        for p in 0..np {
            let (i, j) = (pl.first[p] as usize, pl.second[p] as usize);
            if i >= n || j >= n || i >= j {
                return Err(CoreError::BadSample {
                    reason: format!("pair {p} ({i}, {j}) is not first < second < n"),
                });
            }
            let rv = sub(sample.positions[j], sample.positions[i]);
            let r = norm(rv);
            if !(r.is_finite() && r > 0.0) {
                return Err(CoreError::BadSample {
                    reason: format!("pair {p} has zero or non-finite length"),
                });
            }
            distance.push(r);
            direction.push(scale(rv, 1.0 / r));
        }
        if let Some(a) = sample
            .positions
            .iter()
            .position(|x| x.iter().any(|c| !c.is_finite()))
        {
            return Err(CoreError::BadSample {
                reason: format!("automaton {a} has a non-finite position"),
            });
        }
        let mut loaded = vec![false; n];
        let mut group = vec![0u8; n];
        for &a in &sample.bottom {
            loaded[a as usize] = true;
            group[a as usize] = 0;
        }
        for &a in &sample.top {
            loaded[a as usize] = true;
        }
        let (divisor, area_factor) =
            divisors_and_areas(rule, n, &pl.first, &pl.second, &direction, &loaded, packing);
        // the state does not keep the directions (`State::pair_direction` forms them)
        drop(direction);
        let c_bulk = packing.coordination() as f64 / 3.0;
        let zeros3 = vec![[0.0; 3]; n];
        let automata = Automata {
            position: sample.positions.clone(),
            reference_position: sample.positions.clone(),
            velocity: zeros3.clone(),
            rotation: zeros3.clone(),
            angular_velocity: zeros3.clone(),
            force: zeros3.clone(),
            torque: zeros3,
            mass,
            inertia,
            volume: divisor.iter().map(|c| v0 * c / c_bulk).collect(),
            stress: vec![[0.0; 6]; n],
            mean_stress: vec![0.0; n],
            mean_stress_prev: Vec::new(),
            strength: material.strength_pa,
            group,
        };
        let pairs = Pairs {
            first: pl.first.clone(),
            second: pl.second.clone(),
            adjacency: pl.adjacency.clone(),
            appended_start: Vec::new(),
            appended_pairs: Vec::new(),
            state: vec![PairState::Bonded; np],
            distance,
            normal_stress: vec![0.0; np],
            strain_first: vec![0.0; np],
            strain_second: vec![0.0; np],
            shear_stress: vec![[0.0; 3]; np],
            moment: vec![[0.0; 3]; np],
            area: Palette::from_values(area_factor.iter().map(|a| a * s0))?,
            contact_distance: vec![f64::INFINITY; np],
            sample_pairs: np,
        };
        Ok(State {
            automata,
            pairs,
            radius: 0.5 * d,
            contact_area0: s0,
            volume0: v0,
            surface_rule: rule,
        })
    }

    pub fn n_automata(&self) -> usize {
        self.automata.position.len()
    }

    pub fn n_pairs(&self) -> usize {
        self.pairs.first.len()
    }

    /// The unit direction n^n of pair `q`, from `first` to `second`: (x_j − x_i)/r of the
    /// reference positions and the stored distance r, bit for bit the direction the last step
    /// used (r is the norm of that difference).
    pub fn pair_direction(&self, q: usize) -> [f64; 3] {
        let p = &self.pairs;
        let (i, j) = (p.first[q] as usize, p.second[q] as usize);
        direction(&self.automata.reference_position, i, j, p.distance[q])
    }

    /// Number of pairs that are no longer bonded.
    pub fn broken_pairs(&self) -> usize {
        self.pairs
            .state
            .iter()
            .filter(|&&s| s != PairState::Bonded)
            .count()
    }

    /// Kinetic energy (translation + rotation), J.
    pub fn kinetic_energy(&self) -> f64 {
        let a = &self.automata;
        (0..self.n_automata())
            .map(|i| {
                0.5 * a.mass * dot(a.velocity[i], a.velocity[i])
                    + 0.5 * a.inertia * dot(a.angular_velocity[i], a.angular_velocity[i])
            })
            .sum()
    }

    /// Total linear momentum Σ m v.
    pub fn linear_momentum(&self) -> [f64; 3] {
        let a = &self.automata;
        let mut p = [0.0; 3];
        for i in 0..self.n_automata() {
            p = add(p, scale(a.velocity[i], a.mass));
        }
        p
    }

    /// Total angular momentum about the origin, Σ (m x × v + J ω).
    pub fn angular_momentum(&self) -> [f64; 3] {
        let a = &self.automata;
        let mut l = [0.0; 3];
        for i in 0..self.n_automata() {
            l = add(
                l,
                add(
                    scale(cross(a.position[i], a.velocity[i]), a.mass),
                    scale(a.angular_velocity[i], a.inertia),
                ),
            );
        }
        l
    }

    /// Memory held by the state, in bytes (capacities of every array).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of_val;
        let a = &self.automata;
        let p = &self.pairs;
        let v3 = |v: &Vec<[f64; 3]>| v.capacity() * 24;
        let f = |v: &Vec<f64>| v.capacity() * 8;
        // the shared topology counts in full: the state keeps it alive
        let u = |v: &Arc<[u32]>| v.len() * 4;
        v3(&a.position)
            + v3(&a.reference_position)
            + v3(&a.velocity)
            + v3(&a.rotation)
            + v3(&a.angular_velocity)
            + v3(&a.force)
            + v3(&a.torque)
            + f(&a.volume)
            + a.stress.capacity() * 48
            + f(&a.mean_stress)
            + f(&a.mean_stress_prev)
            + a.group.capacity()
            + u(&p.first)
            + u(&p.second)
            + p.adjacency.memory_bytes()
            + 4 * (p.appended_start.capacity() + p.appended_pairs.capacity())
            + p.state.capacity()
            + f(&p.distance)
            + f(&p.normal_stress)
            + f(&p.strain_first)
            + f(&p.strain_second)
            + v3(&p.shear_stress)
            + v3(&p.moment)
            + p.area.memory_bytes()
            + f(&p.contact_distance)
            + size_of_val(self)
    }
}

/// The unit direction (x_j − x_i)/r from automaton i to j, with r the norm of that difference
/// (stored or computed earlier). Every reader of a pair direction forms it here, so the step,
/// the gather and the observers see the same bits.
#[inline(always)]
pub(crate) fn direction(x: &[[f64; 3]], i: usize, j: usize, r: f64) -> [f64; 3] {
    scale(sub(x[j], x[i]), 1.0 / r)
}

#[inline(always)]
pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline(always)]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline(always)]
pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline(always)]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline(always)]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline(always)]
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
