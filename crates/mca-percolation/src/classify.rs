//! Pore-volume classification of clusters against pairs of opposite faces.
//!
//! Owns: [`classify`] and [`Classification`]: which clusters span which face pair,
//! which are closed (touch no face at all), and the volume fractions of spanning,
//! closed and open-but-not-spanning clusters.
//!
//! Must not know about: what the faces are geometrically (the caller passes site-id
//! lists, e.g. the x-, y- and z-faces of a voxel brick), units, or porosity models.

use crate::clusters::Clusters;

/// Classification of every cluster of a [`Clusters`] against face pairs.
///
/// Per-cluster vectors are indexed by cluster id. The three fractions are fractions of
/// the occupied-site count (volume) and sum to 1 when any site is occupied; they are all
/// 0 when no site is occupied (rather than NaN).
#[derive(Debug, Clone, PartialEq)]
pub struct Classification {
    /// `spanning_axes[pair][cluster]`: the cluster touches both faces of face pair `pair`.
    pub spanning_axes: Vec<Vec<bool>>,
    /// Per cluster: spans at least one face pair.
    pub spans_any: Vec<bool>,
    /// Per cluster: touches none of the faces.
    pub closed: Vec<bool>,
    /// Per cluster: touches some face but spans no pair ("open", dead-end porosity).
    pub open: Vec<bool>,
    /// Per face pair: some cluster spans it.
    pub spanning_per_axis: Vec<bool>,
    /// Occupied volume in spanning clusters / occupied volume.
    pub spanning_fraction: f64,
    /// Occupied volume in closed clusters / occupied volume.
    pub closed_fraction: f64,
    /// Occupied volume in open, non-spanning clusters / occupied volume.
    pub open_fraction: f64,
}

/// Classify clusters against pairs of opposite faces `(side_a, side_b)`.
///
/// A cluster *spans* pair `k` when it contains a site of `faces[k].0` and a site of
/// `faces[k].1`; it is *closed* when it contains no site of any face; otherwise it is
/// *open*. Unoccupied or out-of-range face sites are ignored.
///
/// ```
/// use mca_percolation::{Clusters, classify};
///
/// // 1D row 0..5, site 2 empty: {0,1} touches the left face, {3,4} the right face
/// let occ = [true, true, false, true, true];
/// let c = Clusters::from_edges(&occ, (0..4).map(|i| (i, i + 1)));
/// let k = classify(&c, &[(&[0], &[4])]);
/// assert_eq!(k.spanning_per_axis, vec![false]);
/// assert_eq!(k.open, vec![true, true]);
/// assert_eq!(k.open_fraction, 1.0);
/// ```
pub fn classify(clusters: &Clusters, faces: &[(&[u32], &[u32])]) -> Classification {
    let n = clusters.len();
    let mut spanning_axes = Vec::with_capacity(faces.len());
    let mut touches_face = vec![false; n];
    for &(a, b) in faces {
        let ta = clusters.touching(a);
        let tb = clusters.touching(b);
        for c in 0..n {
            touches_face[c] |= ta[c] || tb[c];
        }
        spanning_axes.push(
            ta.iter()
                .zip(&tb)
                .map(|(&x, &y)| x && y)
                .collect::<Vec<bool>>(),
        );
    }
    let spans_any: Vec<bool> = (0..n)
        .map(|c| spanning_axes.iter().any(|axis| axis[c]))
        .collect();
    let closed: Vec<bool> = touches_face.iter().map(|&t| !t).collect();
    let open: Vec<bool> = (0..n).map(|c| touches_face[c] && !spans_any[c]).collect();
    let spanning_per_axis = spanning_axes
        .iter()
        .map(|axis| axis.iter().any(|&s| s))
        .collect();

    let sizes = clusters.sizes();
    let volume = |mask: &[bool]| -> u64 {
        (0..n)
            .filter(|&c| mask[c])
            .map(|c| u64::from(sizes[c]))
            .sum()
    };
    let total = clusters.n_occupied() as f64;
    let frac = |v: u64| if total > 0.0 { v as f64 / total } else { 0.0 };
    Classification {
        spanning_fraction: frac(volume(&spans_any)),
        closed_fraction: frac(volume(&closed)),
        open_fraction: frac(volume(&open)),
        spanning_axes,
        spans_any,
        closed,
        open,
        spanning_per_axis,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3x3 grid, x = i % 3, y = i / 3, 4-neighbour edges.
    fn grid_edges() -> Vec<(u32, u32)> {
        let mut e = Vec::new();
        for y in 0..3u32 {
            for x in 0..3u32 {
                let i = y * 3 + x;
                if x < 2 {
                    e.push((i, i + 1));
                }
                if y < 2 {
                    e.push((i, i + 3));
                }
            }
        }
        e
    }

    #[test]
    fn full_row_spans_x_but_not_y() {
        // only the row y = 0 is occupied
        let mut occ = [false; 9];
        for i in [0, 1, 2] {
            occ[i] = true;
        }
        let c = Clusters::from_edges(&occ, grid_edges());
        let x_faces: (&[u32], &[u32]) = (&[0, 3, 6], &[2, 5, 8]);
        let y_faces: (&[u32], &[u32]) = (&[0, 1, 2], &[6, 7, 8]);
        let k = classify(&c, &[x_faces, y_faces]);
        assert_eq!(k.spanning_per_axis, vec![true, false]);
        assert_eq!(k.spanning_fraction, 1.0);
        assert_eq!(k.closed_fraction, 0.0);
    }

    #[test]
    fn interior_cluster_is_closed() {
        let mut occ = [false; 9];
        occ[4] = true; // centre touches no face of a 3x3 grid
        occ[0] = true; // a corner: touches x-min and y-min, spans nothing
        let c = Clusters::from_edges(&occ, grid_edges());
        let k = classify(&c, &[(&[0, 3, 6], &[2, 5, 8]), (&[0, 1, 2], &[6, 7, 8])]);
        assert_eq!(k.closed, vec![false, true]);
        assert_eq!(k.open, vec![true, false]);
        assert_eq!(k.closed_fraction, 0.5);
        assert_eq!(k.open_fraction, 0.5);
        assert_eq!(k.spanning_fraction, 0.0);
    }

    #[test]
    fn empty_occupancy_gives_zero_fractions() {
        let c = Clusters::from_edges(&[false; 9], grid_edges());
        let k = classify(&c, &[(&[0], &[8])]);
        assert_eq!(
            (k.spanning_fraction, k.closed_fraction, k.open_fraction),
            (0.0, 0.0, 0.0)
        );
        assert_eq!(k.spanning_per_axis, vec![false]);
    }
}
