//! STL reading (binary and ASCII) and binary writing.
//!
//! Reading returns a triangle soup in the file's own units and frame; unit scaling,
//! frame transforms, vertex merging and repairs happen in [`super::mesh`] and
//! [`super::Implant::new`]. Every malformed input gives an [`Error::Geometry`] with one line
//! that says what is wrong and where (facet number or line number); nothing panics.
//!
//! Binary layout: 80-byte header, little-endian `u32` facet count, then per facet 12
//! `f32` (normal, three vertices) and a `u16` attribute (50 bytes). A file is read as
//! binary when its size is exactly `84 + 50·count`, even if the header starts with
//! `solid` (many exporters do that); otherwise a text file starting with `solid` is read
//! as ASCII; otherwise it is a truncated (or padded) binary file.

use std::io::Write;
use std::path::Path;

use nalgebra::Point3;

use crate::error::{Error, Result};

/// One triangle of a soup, vertices in file order (counter-clockwise seen from outside
/// for an outward-wound mesh).
pub type Facet = [Point3<f64>; 3];

/// A parsed STL file.
#[derive(Debug, Clone)]
pub struct StlSoup {
    /// The triangles, in file units.
    pub facets: Vec<Facet>,
    /// Non-fatal oddities found while reading (trailing bytes, a facet count mismatch).
    pub warnings: Vec<String>,
    /// `true` if the file was binary.
    pub binary: bool,
}

fn geo_err(path: &str, message: impl Into<String>) -> Error {
    Error::Geometry {
        path: path.to_string(),
        message: message.into(),
    }
}

/// Read an STL file (binary or ASCII).
pub fn read(path: &Path) -> Result<StlSoup> {
    let bytes = crate::limits::STL.read(path)?;
    parse(&bytes, &path.display().to_string())
}

/// Parse STL bytes; `name` is used in error messages.
pub fn parse(bytes: &[u8], name: &str) -> Result<StlSoup> {
    if bytes.is_empty() {
        return Err(geo_err(name, "the file is empty"));
    }
    let starts_solid = {
        let trimmed: &[u8] = {
            let start = bytes
                .iter()
                .position(|b| !b.is_ascii_whitespace())
                .unwrap_or(bytes.len());
            &bytes[start..]
        };
        trimmed.len() >= 5 && trimmed[..5].eq_ignore_ascii_case(b"solid")
    };
    if bytes.len() >= 84 {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        let expected = 84 + 50 * count;
        if bytes.len() as u64 == expected {
            return parse_binary(bytes, count as usize, name, Vec::new());
        }
        if starts_solid && looks_like_text(bytes) {
            return parse_ascii(bytes, name);
        }
        if (bytes.len() as u64) < expected {
            return Err(geo_err(
                name,
                format!(
                    "truncated binary STL: the header declares {count} facets ({expected} bytes) but the file has {} bytes",
                    bytes.len()
                ),
            ));
        }
        let extra = bytes.len() as u64 - expected;
        let w = vec![format!(
            "{name}: {extra} bytes after the {count} facets the header declares were ignored"
        )];
        return parse_binary(bytes, count as usize, name, w);
    }
    if starts_solid {
        return parse_ascii(bytes, name);
    }
    Err(geo_err(
        name,
        format!(
            "not an STL file: {} bytes, shorter than a binary STL header (84 bytes) and not ASCII `solid …` text",
            bytes.len()
        ),
    ))
}

fn looks_like_text(bytes: &[u8]) -> bool {
    let probe = &bytes[..bytes.len().min(4096)];
    probe
        .iter()
        .all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace())
}

fn parse_binary(bytes: &[u8], count: usize, name: &str, warnings: Vec<String>) -> Result<StlSoup> {
    if count == 0 {
        return Err(geo_err(name, "the binary STL declares 0 facets"));
    }
    let mut facets = Vec::with_capacity(count);
    let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    for i in 0..count {
        let base = 84 + 50 * i + 12;
        let mut tri = [Point3::origin(); 3];
        for (k, v) in tri.iter_mut().enumerate() {
            let o = base + 12 * k;
            let (x, y, z) = (f(o), f(o + 4), f(o + 8));
            if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                return Err(geo_err(
                    name,
                    format!(
                        "facet {} (of {count}), vertex {}: non-finite coordinate ({x}, {y}, {z})",
                        i + 1,
                        k + 1
                    ),
                ));
            }
            *v = Point3::new(x as f64, y as f64, z as f64);
        }
        facets.push(tri);
    }
    Ok(StlSoup {
        facets,
        warnings,
        binary: true,
    })
}

fn parse_ascii(bytes: &[u8], name: &str) -> Result<StlSoup> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| geo_err(name, format!("ASCII STL is not valid text: {e}")))?;
    let mut facets = Vec::new();
    let mut current: Vec<Point3<f64>> = Vec::with_capacity(3);
    let mut in_facet = false;
    let mut facet_line = 0;
    let mut saw_end = false;
    for (ln, line) in text.lines().enumerate() {
        let lineno = ln + 1;
        let mut tok = line.split_whitespace();
        let Some(kw) = tok.next() else { continue };
        match kw.to_ascii_lowercase().as_str() {
            "solid" => {
                saw_end = false;
            }
            "facet" => {
                if in_facet {
                    return Err(geo_err(
                        name,
                        format!("line {lineno}: `facet` inside the facet started on line {facet_line} (missing `endfacet`)"),
                    ));
                }
                in_facet = true;
                facet_line = lineno;
                current.clear();
            }
            "outer" | "endloop" => {}
            "vertex" => {
                if !in_facet {
                    return Err(geo_err(
                        name,
                        format!("line {lineno}: `vertex` outside a facet"),
                    ));
                }
                let mut c = [0.0f64; 3];
                for (k, ck) in c.iter_mut().enumerate() {
                    let Some(t) = tok.next() else {
                        return Err(geo_err(
                            name,
                            format!("line {lineno}: vertex has {k} coordinates, expected 3"),
                        ));
                    };
                    let v: f64 = t.parse().map_err(|_| {
                        geo_err(name, format!("line {lineno}: `{t}` is not a number"))
                    })?;
                    if !v.is_finite() {
                        return Err(geo_err(
                            name,
                            format!("line {lineno}: non-finite vertex coordinate `{t}`"),
                        ));
                    }
                    *ck = v;
                }
                current.push(Point3::new(c[0], c[1], c[2]));
            }
            "endfacet" => {
                if !in_facet {
                    return Err(geo_err(
                        name,
                        format!("line {lineno}: `endfacet` without `facet`"),
                    ));
                }
                if current.len() != 3 {
                    return Err(geo_err(
                        name,
                        format!(
                            "line {lineno}: the facet started on line {facet_line} has {} vertices, expected 3",
                            current.len()
                        ),
                    ));
                }
                facets.push([current[0], current[1], current[2]]);
                in_facet = false;
            }
            "endsolid" => {
                if in_facet {
                    return Err(geo_err(
                        name,
                        format!("line {lineno}: `endsolid` inside the facet started on line {facet_line}"),
                    ));
                }
                saw_end = true;
            }
            other => {
                return Err(geo_err(
                    name,
                    format!("line {lineno}: unexpected `{other}` in an ASCII STL"),
                ));
            }
        }
    }
    if in_facet {
        return Err(geo_err(
            name,
            format!("truncated ASCII STL: the facet started on line {facet_line} never ends"),
        ));
    }
    if facets.is_empty() {
        return Err(geo_err(name, "the ASCII STL has no facets"));
    }
    let mut warnings = Vec::new();
    if !saw_end {
        warnings.push(format!(
            "{name}: ASCII STL has no closing `endsolid` (read {} facets)",
            facets.len()
        ));
    }
    Ok(StlSoup {
        facets,
        warnings,
        binary: false,
    })
}

/// Write triangles as a binary STL. Facet normals are computed from the winding
/// (right-hand rule); coordinates are written as `f32` in the given units.
pub fn write_binary(
    path: &Path,
    header: &str,
    facets: impl ExactSizeIterator<Item = Facet>,
) -> Result<()> {
    let n = facets.len();
    let mut buf = Vec::with_capacity(84 + 50 * n);
    let mut h = [b' '; 80];
    for (d, s) in h.iter_mut().zip(header.bytes().filter(|b| b.is_ascii())) {
        *d = s;
    }
    // A header starting with "solid" confuses some readers; ours never does.
    if h.starts_with(b"solid") {
        h[0] = b'S';
    }
    buf.extend_from_slice(&h);
    buf.extend_from_slice(&(n as u32).to_le_bytes());
    for tri in facets {
        let nrm = (tri[1] - tri[0]).cross(&(tri[2] - tri[0]));
        let nn = nrm.norm();
        let nrm = if nn > 0.0 { nrm / nn } else { nrm };
        for c in nrm.iter() {
            buf.extend_from_slice(&(*c as f32).to_le_bytes());
        }
        for v in &tri {
            for c in v.coords.iter() {
                buf.extend_from_slice(&(*c as f32).to_le_bytes());
            }
        }
        buf.extend_from_slice(&0u16.to_le_bytes());
    }
    let mut f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    f.write_all(&buf).map_err(|e| Error::io(path, e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> Facet {
        [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ]
    }

    fn binary_bytes(facets: &[Facet], header: &[u8]) -> Vec<u8> {
        let mut b = vec![b' '; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend_from_slice(&(facets.len() as u32).to_le_bytes());
        for t in facets {
            b.extend_from_slice(&[0u8; 12]);
            for v in t {
                for c in v.coords.iter() {
                    b.extend_from_slice(&(*c as f32).to_le_bytes());
                }
            }
            b.extend_from_slice(&[0, 0]);
        }
        b
    }

    #[test]
    fn binary_starting_with_solid_is_read_as_binary() {
        let b = binary_bytes(&[tri(), tri()], b"solid but binary");
        let s = parse(&b, "t").unwrap();
        assert!(s.binary);
        assert_eq!(s.facets.len(), 2);
        assert_eq!(s.facets[0][1], Point3::new(1.0, 0.0, 0.0));
    }

    #[test]
    fn ascii_is_read_with_names_and_case() {
        let t = "solid part one\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   VERTEX 0 1e0 0\n  endloop\n endfacet\nendsolid part one\n";
        let s = parse(t.as_bytes(), "t").unwrap();
        assert!(!s.binary);
        assert_eq!(s.facets.len(), 1);
        assert_eq!(s.facets[0][2], Point3::new(0.0, 1.0, 0.0));
        assert!(s.warnings.is_empty());
    }

    #[test]
    fn broken_inputs_give_clear_errors() {
        let msg = |r: Result<StlSoup>| match r {
            Err(Error::Geometry { message, .. }) => message,
            other => panic!("expected a geometry error, got {other:?}"),
        };
        assert!(msg(parse(b"", "t")).contains("empty"));
        let mut b = binary_bytes(&[tri(), tri()], b"x");
        b.truncate(b.len() - 7);
        assert!(msg(parse(&b, "t")).contains("truncated"));
        let mut b = binary_bytes(&[tri()], b"x");
        b[84 + 12 + 4..84 + 12 + 8].copy_from_slice(&f32::NAN.to_le_bytes());
        assert!(msg(parse(&b, "t")).contains("non-finite"));
        let t = "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 nan\nvertex 0 1 0\nendloop\nendfacet\nendsolid\n";
        assert!(msg(parse(t.as_bytes(), "t")).contains("line 5"));
        let t = "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n";
        assert!(msg(parse(t.as_bytes(), "t")).contains("never ends"));
        let t = "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n";
        assert!(msg(parse(t.as_bytes(), "t")).contains("2 vertices"));
        assert!(msg(parse(&binary_bytes(&[], b"x"), "t")).contains("0 facets"));
        assert!(msg(parse(b"hello", "t")).contains("not an STL"));
    }

    #[test]
    fn write_then_read_round_trips() {
        let dir = std::env::temp_dir().join(format!("knee_sim_stl_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.stl");
        let facets = vec![tri(), [tri()[0], tri()[2], Point3::new(0.0, 0.0, 1.0)]];
        write_binary(&p, "solid test", facets.clone().into_iter()).unwrap();
        let s = read(&p).unwrap();
        assert!(s.binary);
        assert_eq!(s.facets, facets);
        std::fs::remove_dir_all(&dir).ok();
    }
}
