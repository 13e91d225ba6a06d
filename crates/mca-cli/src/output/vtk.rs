//! VTK XML writers for ParaView: one `.vtu` UnstructuredGrid per snapshot and a `.pvd`
//! collection that indexes the series by time.
//!
//! A snapshot holds the automata as vertex cells (point data: displacement, stresses, ...)
//! and the pairs as line cells between automaton centres. Cell data `pair_state` is 1 for a
//! linked pair, 0 for an unlinked (broken) pair and −1 for the automaton vertex cells, so a
//! threshold filter on it shows the crack pattern as in the paper's Figs. 5 and 6.
//! Arrays are binary, appended and zlib-compressed, as ParaView writes them. Knows nothing
//! about the physics: it writes the arrays it is given.

use std::fmt::Write as _;
use std::path::Path;

use super::atomic::write_atomic;

/// One snapshot: points, per-point fields, and line cells with a state each.
pub struct VtkSnapshot<'a> {
    pub points: &'a [[f64; 3]],
    pub point_scalars: Vec<(&'a str, &'a [f64])>,
    /// Integer point fields (the automaton id).
    pub point_ints: Vec<(&'a str, &'a [i64])>,
    pub point_vectors: Vec<(&'a str, &'a [[f64; 3]])>,
    /// Line cells as (automaton, automaton): `line_first[k]`–`line_second[k]` (the pair arrays of
    /// the state as they are, so a frame copies no topology).
    pub line_first: &'a [u32],
    pub line_second: &'a [u32],
    /// Per line: 1 linked, 0 unlinked.
    pub line_state: &'a [i32],
}

/// The arrays of a piece, in the order they are appended: XML attributes and raw
/// little-endian bytes.
struct Appended {
    xml: String,
    data: Vec<u8>,
}

impl Appended {
    /// Adds one array: its `<DataArray>` element (pointing at the appended offset) and its
    /// block, zlib-compressed, behind the VTK header of UInt64 words (number of blocks, block
    /// size, last block size, compressed size).
    fn push(&mut self, vtk_type: &str, attributes: &str, raw: Vec<u8>) -> std::io::Result<()> {
        use std::io::Write as _;
        let _ = writeln!(
            self.xml,
            "<DataArray type=\"{vtk_type}\" {attributes} format=\"appended\" offset=\"{}\"/>",
            self.data.len()
        );
        if raw.is_empty() {
            for word in [0u64, 0, 0] {
                self.data.extend_from_slice(&word.to_le_bytes());
            }
            return Ok(());
        }
        let mut encoder = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
        encoder.write_all(&raw)?;
        let compressed = encoder.finish()?;
        for word in [
            1u64,
            raw.len() as u64,
            raw.len() as u64,
            compressed.len() as u64,
        ] {
            self.data.extend_from_slice(&word.to_le_bytes());
        }
        self.data.extend_from_slice(&compressed);
        Ok(())
    }
}

fn f64_bytes(values: impl Iterator<Item = f64>) -> Vec<u8> {
    values.flat_map(f64::to_le_bytes).collect()
}

fn i64_bytes(values: impl Iterator<Item = i64>) -> Vec<u8> {
    values.flat_map(i64::to_le_bytes).collect()
}

/// Writes one `.vtu` file: XML with every array in binary appended data, zlib-compressed
/// (ParaView's own format; a frame of 42 000 automata is a few MB instead of tens in ASCII).
pub fn write_vtu(path: &Path, snap: &VtkSnapshot) -> std::io::Result<()> {
    let n_points = snap.points.len();
    let n_lines = snap.line_first.len();
    assert_eq!(snap.line_second.len(), n_lines, "two ends per line");
    assert_eq!(snap.line_state.len(), n_lines, "one state per line");
    let mut point_data = Appended {
        xml: String::new(),
        data: Vec::new(),
    };
    for (name, values) in &snap.point_scalars {
        assert_eq!(values.len(), n_points, "point field {name}");
        point_data.push(
            "Float64",
            &format!("Name=\"{name}\""),
            f64_bytes(values.iter().copied()),
        )?;
    }
    for (name, values) in &snap.point_ints {
        assert_eq!(values.len(), n_points, "point field {name}");
        point_data.push(
            "Int64",
            &format!("Name=\"{name}\""),
            i64_bytes(values.iter().copied()),
        )?;
    }
    for (name, values) in &snap.point_vectors {
        assert_eq!(values.len(), n_points, "point field {name}");
        point_data.push(
            "Float64",
            &format!("Name=\"{name}\" NumberOfComponents=\"3\""),
            f64_bytes(values.iter().flatten().copied()),
        )?;
    }
    // the other sections continue the same appended block, so they share its offsets
    let mut rest = Appended {
        xml: String::new(),
        data: point_data.data,
    };
    rest.push(
        "Int32",
        "Name=\"pair_state\"",
        std::iter::repeat_n(-1i32, n_points)
            .chain(snap.line_state.iter().copied())
            .flat_map(i32::to_le_bytes)
            .collect(),
    )?;
    let cell_xml = std::mem::take(&mut rest.xml);
    rest.push(
        "Float64",
        "NumberOfComponents=\"3\"",
        f64_bytes(snap.points.iter().flatten().copied()),
    )?;
    let points_xml = std::mem::take(&mut rest.xml);
    rest.push(
        "Int64",
        "Name=\"connectivity\"",
        i64_bytes(
            (0..n_points as i64).chain(
                snap.line_first
                    .iter()
                    .zip(snap.line_second.iter())
                    .flat_map(|(&a, &b)| [a as i64, b as i64]),
            ),
        ),
    )?;
    rest.push(
        "Int64",
        "Name=\"offsets\"",
        i64_bytes(
            (1..=n_points as i64).chain((1..=n_lines as i64).map(|k| n_points as i64 + 2 * k)),
        ),
    )?;
    // VTK_VERTEX = 1, VTK_LINE = 3
    rest.push(
        "UInt8",
        "Name=\"types\"",
        std::iter::repeat_n(1u8, n_points)
            .chain(std::iter::repeat_n(3u8, n_lines))
            .collect(),
    )?;
    let cells_xml = std::mem::take(&mut rest.xml);

    let mut out = String::with_capacity(4096);
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\">\n<UnstructuredGrid>\n",
    );
    let _ = writeln!(
        out,
        "<Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"{}\">",
        n_points + n_lines
    );
    let _ = write!(
        out,
        "<PointData>\n{}</PointData>\n<CellData>\n{cell_xml}</CellData>\n<Points>\n{points_xml}</Points>\n<Cells>\n{cells_xml}</Cells>\n",
        point_data.xml
    );
    out.push_str("</Piece>\n</UnstructuredGrid>\n<AppendedData encoding=\"raw\">_");
    let mut bytes = out.into_bytes();
    bytes.extend_from_slice(&rest.data);
    bytes.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
    write_atomic(path, &bytes)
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use std::io::Read as _;

    /// Reads a file of [`write_vtu`] back the way VTK's XML reader does: the header's
    /// `<DataArray>` elements give type, name and offset; at each offset of the appended block,
    /// the UInt64 header (blocks, block size, last block size, compressed sizes) and the zlib
    /// blocks. Returns each array's raw bytes by name (`Points` for the unnamed points).
    fn read_back(bytes: &[u8]) -> (String, BTreeMap<String, (String, Vec<u8>)>) {
        let marker = b"<AppendedData encoding=\"raw\">_";
        let start = bytes
            .windows(marker.len())
            .position(|w| w == marker)
            .expect("appended data")
            + marker.len();
        let xml = String::from_utf8(bytes[..start].to_vec()).unwrap();
        let word = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
        let mut arrays = BTreeMap::new();
        for element in xml.split("<DataArray ").skip(1) {
            let attr = |key: &str| {
                element
                    .split(&format!("{key}=\""))
                    .nth(1)
                    .map(|r| r.split('"').next().unwrap().to_string())
            };
            let name = attr("Name").unwrap_or_else(|| "Points".into());
            let offset: usize = attr("offset").unwrap().parse().unwrap();
            let at = start + offset;
            let blocks = word(at);
            let mut raw = Vec::new();
            let mut data = at + 24 + 8 * blocks;
            for b in 0..blocks {
                let size = word(at + 24 + 8 * b);
                flate2::read::ZlibDecoder::new(&bytes[data..data + size])
                    .read_to_end(&mut raw)
                    .unwrap();
                data += size;
            }
            if blocks > 0 {
                assert_eq!(
                    raw.len(),
                    word(at + 8) * (blocks - 1) + word(at + 16),
                    "{name}"
                );
            }
            arrays.insert(name, (attr("type").unwrap(), raw));
        }
        (xml, arrays)
    }

    fn f64s(raw: &[u8]) -> Vec<f64> {
        raw.chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn i64s(raw: &[u8]) -> Vec<i64> {
        raw.chunks(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    #[test]
    fn vtu_arrays_read_back_from_the_compressed_appended_block() {
        let dir = std::env::temp_dir().join(format!("mca-vtk-{}", std::process::id()));
        let points = [[0.0, 0.0, 0.0], [1e-6, 0.0, 0.0], [0.0, 1e-6, 0.0]];
        let mises = [1.0e9, 2.5e9, -3.0];
        let disp = [[0.0; 3], [1e-9, 0.0, 0.0], [0.0, -2e-9, 1e-10]];
        let (line_first, line_second) = ([0, 1], [1, 2]);
        let state = [1, 0];
        let ids = [0i64, 1, 2];
        let snap = VtkSnapshot {
            points: &points,
            point_scalars: vec![("mises_stress_pa", &mises)],
            point_ints: vec![("automaton_id", &ids)],
            point_vectors: vec![("displacement_m", &disp)],
            line_first: &line_first,
            line_second: &line_second,
            line_state: &state,
        };
        let path = dir.join("frame_000000.vtu");
        write_vtu(&path, &snap).unwrap();
        write_pvd(&dir.join("run.pvd"), &[(0.0, "frame_000000.vtu".into())]).unwrap();

        let (xml, arrays) = read_back(&std::fs::read(&path).unwrap());
        assert!(xml.contains("compressor=\"vtkZLibDataCompressor\""));
        assert!(xml.contains("header_type=\"UInt64\""));
        assert!(xml.contains("NumberOfPoints=\"3\" NumberOfCells=\"5\""));
        assert_eq!(
            f64s(&arrays["Points"].1),
            points.iter().flatten().copied().collect::<Vec<_>>()
        );
        assert_eq!(f64s(&arrays["mises_stress_pa"].1), mises.to_vec());
        assert_eq!(
            f64s(&arrays["displacement_m"].1),
            disp.iter().flatten().copied().collect::<Vec<_>>()
        );
        assert_eq!(arrays["automaton_id"].0, "Int64");
        assert_eq!(i64s(&arrays["automaton_id"].1), ids.to_vec());
        assert_eq!(i64s(&arrays["connectivity"].1), vec![0, 1, 2, 0, 1, 1, 2]);
        assert_eq!(i64s(&arrays["offsets"].1), vec![1, 2, 3, 5, 7]);
        // VTK_VERTEX = 1, VTK_LINE = 3
        assert_eq!(arrays["types"].1, vec![1, 1, 1, 3, 3]);
        let pair_state: Vec<i32> = arrays["pair_state"]
            .1
            .chunks(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(pair_state, vec![-1, -1, -1, 1, 0]);
        let pvd = std::fs::read_to_string(dir.join("run.pvd")).unwrap();
        assert!(pvd.contains("file=\"frame_000000.vtu\""));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
