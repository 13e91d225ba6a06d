//! VTK XML writers for ParaView: one `.vtu` UnstructuredGrid per snapshot and a `.pvd`
//! collection that indexes the series by time.
//!
//! A snapshot holds the automata as vertex cells (point data: displacement, stresses, ...)
//! and the pairs as line cells between automaton centres. Cell data `pair_state` is 1 for a
//! linked pair, 0 for an unlinked (broken) pair and −1 for the automaton vertex cells, so a
//! threshold filter on it shows the crack pattern as in the paper's Figs. 5 and 6.
//! Knows nothing about the physics: it writes the arrays it is given.

use std::fmt::Write as _;
use std::path::Path;

use super::atomic::write_atomic;

/// One snapshot: points, per-point fields, and line cells with a state each.
pub struct VtkSnapshot<'a> {
    pub points: &'a [[f64; 3]],
    pub point_scalars: Vec<(&'a str, &'a [f64])>,
    pub point_vectors: Vec<(&'a str, &'a [[f64; 3]])>,
    /// Line cells as (automaton, automaton).
    pub lines: &'a [[u32; 2]],
    /// Per line: 1 linked, 0 unlinked.
    pub line_state: &'a [i32],
}

/// Writes one `.vtu` file (ASCII XML, readable by ParaView and VTK-reading crates).
pub fn write_vtu(path: &Path, snap: &VtkSnapshot) -> std::io::Result<()> {
    let n_points = snap.points.len();
    let n_lines = snap.lines.len();
    assert_eq!(snap.line_state.len(), n_lines, "one state per line");
    let mut s = String::with_capacity(64 * (n_points + n_lines));
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    s.push_str("<UnstructuredGrid>\n");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"{}\">",
        n_points + n_lines
    );

    s.push_str("<PointData>\n");
    for (name, values) in &snap.point_scalars {
        assert_eq!(values.len(), n_points, "point field {name}");
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
        );
        push_numbers(&mut s, values.iter().copied());
        s.push_str("</DataArray>\n");
    }
    for (name, values) in &snap.point_vectors {
        assert_eq!(values.len(), n_points, "point field {name}");
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
        );
        push_numbers(&mut s, values.iter().flatten().copied());
        s.push_str("</DataArray>\n");
    }
    s.push_str("</PointData>\n");

    s.push_str("<CellData>\n<DataArray type=\"Int32\" Name=\"pair_state\" format=\"ascii\">\n");
    push_ints(
        &mut s,
        std::iter::repeat_n(-1i64, n_points).chain(snap.line_state.iter().map(|&v| v as i64)),
    );
    s.push_str("</DataArray>\n</CellData>\n");

    s.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    push_numbers(&mut s, snap.points.iter().flatten().copied());
    s.push_str("</DataArray>\n</Points>\n");

    s.push_str("<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    push_ints(
        &mut s,
        (0..n_points as i64).chain(snap.lines.iter().flat_map(|l| [l[0] as i64, l[1] as i64])),
    );
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    push_ints(
        &mut s,
        (1..=n_points as i64).chain((1..=n_lines as i64).map(|k| n_points as i64 + 2 * k)),
    );
    // VTK_VERTEX = 1, VTK_LINE = 3
    s.push_str("</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    push_ints(
        &mut s,
        std::iter::repeat_n(1i64, n_points).chain(std::iter::repeat_n(3i64, n_lines)),
    );
    s.push_str("</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

/// Writes a `.pvd` collection indexing `(time, file name relative to the .pvd)` entries.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> std::io::Result<()> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (time, file) in entries {
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{time:e}\" part=\"0\" file=\"{file}\"/>"
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

fn push_numbers(s: &mut String, values: impl Iterator<Item = f64>) {
    for (k, v) in values.enumerate() {
        // VTK readers reject "NaN"/"inf" tokens inconsistently; snapshots are only taken of
        // finite states, so a non-finite value is written as 0 rather than breaking the file
        let v = if v.is_finite() { v } else { 0.0 };
        let _ = write!(s, "{v:e}");
        s.push(if k % 9 == 8 { '\n' } else { ' ' });
    }
    s.push('\n');
}

fn push_ints(s: &mut String, values: impl Iterator<Item = i64>) {
    for (k, v) in values.enumerate() {
        let _ = write!(s, "{v}");
        s.push(if k % 20 == 19 { '\n' } else { ' ' });
    }
    s.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;
    use vtkio::model::{Attribute, CellType, DataSet, Piece, VertexNumbers};

    #[test]
    fn vtu_parses_back_with_a_vtk_reader() {
        let dir = std::env::temp_dir().join(format!("mca-vtk-{}", std::process::id()));
        let points = [[0.0, 0.0, 0.0], [1e-6, 0.0, 0.0], [0.0, 1e-6, 0.0]];
        let mises = [1.0e9, 2.5e9, -3.0];
        let disp = [[0.0; 3], [1e-9, 0.0, 0.0], [0.0, -2e-9, 1e-10]];
        let lines = [[0, 1], [1, 2]];
        let state = [1, 0];
        let snap = VtkSnapshot {
            points: &points,
            point_scalars: vec![("mises_stress_pa", &mises)],
            point_vectors: vec![("displacement_m", &disp)],
            lines: &lines,
            line_state: &state,
        };
        let path = dir.join("frame_000000.vtu");
        write_vtu(&path, &snap).unwrap();
        write_pvd(&dir.join("run.pvd"), &[(0.0, "frame_000000.vtu".into())]).unwrap();

        let vtk = vtkio::Vtk::import(&path).expect("vtkio parses the .vtu");
        let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
            panic!("not a grid")
        };
        let Piece::Inline(piece) = &pieces[0] else {
            panic!("inline piece")
        };
        assert_eq!(piece.num_points(), 3);
        let read_points: Vec<f64> = piece.points.clone().cast_into().unwrap();
        assert_eq!(
            read_points,
            points.iter().flatten().copied().collect::<Vec<_>>()
        );
        assert_eq!(
            piece.cells.types,
            vec![
                CellType::Vertex,
                CellType::Vertex,
                CellType::Vertex,
                CellType::Line,
                CellType::Line
            ]
        );
        let VertexNumbers::XML {
            connectivity,
            offsets,
        } = &piece.cells.cell_verts
        else {
            panic!("xml cells")
        };
        assert_eq!(connectivity, &vec![0, 1, 2, 0, 1, 1, 2]);
        assert_eq!(offsets, &vec![1, 2, 3, 5, 7]);
        let find = |attrs: &[Attribute], name: &str| -> Vec<f64> {
            attrs
                .iter()
                .find_map(|a| match a {
                    Attribute::DataArray(d) if d.name == name => d.data.clone().cast_into(),
                    _ => None,
                })
                .unwrap_or_else(|| panic!("array {name}"))
        };
        assert_eq!(find(&piece.data.point, "mises_stress_pa"), mises.to_vec());
        assert_eq!(
            find(&piece.data.point, "displacement_m"),
            disp.iter().flatten().copied().collect::<Vec<_>>()
        );
        assert_eq!(
            find(&piece.data.cell, "pair_state"),
            vec![-1.0, -1.0, -1.0, 1.0, 0.0]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
