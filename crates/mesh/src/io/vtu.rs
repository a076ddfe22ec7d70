//! VTK XML unstructured grids (`.vtu`) and ParaView collections (`.pvd`).
//!
//! Writer: ASCII `.vtu` (numbers printed with Rust's shortest round-trip formatting, so a
//! read-back is bit-exact), one file per state, with point and cell fields; `.pvd` lists the
//! states with their times. Files are written atomically.
//!
//! Reader ([`parse_vtu`]): one or more `<Piece>`s of an `UnstructuredGrid`; `DataArray`s in
//! `format="ascii"`, `format="binary"` (inline base64, header + data encoded together or
//! separately) or `format="appended"` (`<AppendedData encoding="raw">` or `"base64"`);
//! `header_type` UInt32/UInt64; either byte order; uncompressed or zlib-compressed
//! (`compressor="vtkZLibDataCompressor"`, the VTK/ParaView default; LZ4 and LZMA are refused). Tets (VTK type 10; 24 = quadratic tet, corners kept) and
//! triangles (5; 22 = quadratic, corners kept) are kept, other cell types skipped.
//!
//! Hand-written XML scanning (see [`crate::io`] for why not vtkio); base64 is decoded by hand
//! because VTK may encode the header and the data as two separately padded base64 blocks
//! written back to back, which standard decoders reject as padding in the middle.

use super::cursor::{cap, parse_f64, shorten, Endian};
use super::{write_atomic, RawMesh};
use crate::{MeshError, TetMesh, TriMesh};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Values of one field: one scalar or one 3-vector per point (or per cell).
#[derive(Debug, Clone, Copy)]
pub enum FieldData<'a> {
    /// One value per entry.
    Scalar(&'a [f64]),
    /// One 3-vector per entry.
    Vector(&'a [[f64; 3]]),
}

/// A named field written to a `.vtu`.
#[derive(Debug, Clone, Copy)]
pub struct Field<'a> {
    /// Name shown in ParaView.
    pub name: &'a str,
    /// The values.
    pub data: FieldData<'a>,
}

impl FieldData<'_> {
    fn len(&self) -> usize {
        match self {
            FieldData::Scalar(v) => v.len(),
            FieldData::Vector(v) => v.len(),
        }
    }
}

fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            _ => o.push(c),
        }
    }
    o
}

fn write_fields(
    out: &mut String,
    tag: &str,
    fields: &[Field],
    expected: usize,
) -> Result<(), MeshError> {
    if fields.is_empty() {
        return Ok(());
    }
    for f in fields {
        if f.data.len() != expected {
            return Err(MeshError::FieldLength {
                name: f.name.to_string(),
                expected,
                got: f.data.len(),
            });
        }
        let bad = match f.data {
            FieldData::Scalar(v) => v.iter().position(|x| !x.is_finite()),
            FieldData::Vector(v) => v.iter().position(|x| x.iter().any(|c| !c.is_finite())),
        };
        if let Some(i) = bad {
            return Err(MeshError::InvalidOutput {
                reason: format!("field '{}': entry {i} is not finite", f.name),
            });
        }
    }
    let _ = writeln!(out, "      <{tag}>");
    for f in fields {
        let ncomp = match f.data {
            FieldData::Scalar(_) => 1,
            FieldData::Vector(_) => 3,
        };
        let _ = writeln!(
            out,
            "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{ncomp}\" format=\"ascii\">",
            xml_escape(f.name)
        );
        match f.data {
            FieldData::Scalar(v) => {
                for x in v {
                    let _ = writeln!(out, "{x}");
                }
            }
            FieldData::Vector(v) => {
                for x in v {
                    let _ = writeln!(out, "{} {} {}", x[0], x[1], x[2]);
                }
            }
        }
        let _ = writeln!(out, "        </DataArray>");
    }
    let _ = writeln!(out, "      </{tag}>");
    Ok(())
}

fn check_points<const D: usize>(nodes: &[[f64; D]]) -> Result<(), MeshError> {
    for (i, p) in nodes.iter().enumerate() {
        if let Some(&v) = p.iter().find(|v| !v.is_finite()) {
            return Err(MeshError::NonFiniteCoordinate { node: i, value: v });
        }
    }
    Ok(())
}

fn vtu_string(
    points: &[[f64; 3]],
    cells: &[&[usize]],
    cell_type: u8,
    point_fields: &[Field],
    cell_fields: &[Field],
) -> Result<String, MeshError> {
    for (e, c) in cells.iter().enumerate() {
        if let Some(&n) = c.iter().find(|&&n| n >= points.len()) {
            return Err(MeshError::IndexOutOfRange {
                element: e,
                node: n,
                count: points.len(),
            });
        }
    }
    let mut out = String::with_capacity(64 * (points.len() + cells.len()) + 512);
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    out.push_str("  <UnstructuredGrid>\n");
    let _ = writeln!(
        out,
        "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
        points.len(),
        cells.len()
    );
    write_fields(&mut out, "PointData", point_fields, points.len())?;
    write_fields(&mut out, "CellData", cell_fields, cells.len())?;
    out.push_str("      <Points>\n");
    out.push_str(
        "        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for p in points {
        let _ = writeln!(out, "{} {} {}", p[0], p[1], p[2]);
    }
    out.push_str("        </DataArray>\n      </Points>\n      <Cells>\n");
    out.push_str("        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for c in cells {
        let mut first = true;
        for n in c.iter() {
            if !first {
                out.push(' ');
            }
            first = false;
            let _ = write!(out, "{n}");
        }
        out.push('\n');
    }
    out.push_str("        </DataArray>\n");
    out.push_str("        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    let mut off = 0usize;
    for c in cells {
        off += c.len();
        let _ = writeln!(out, "{off}");
    }
    out.push_str("        </DataArray>\n");
    out.push_str("        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in cells {
        let _ = writeln!(out, "{cell_type}");
    }
    out.push_str(
        "        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n",
    );
    Ok(out)
}

/// Write a tet mesh with point fields (one entry per node) and cell fields (one per tet) as
/// an ASCII `.vtu`, atomically.
pub fn write_vtu(
    path: &Path,
    mesh: &TetMesh,
    point_fields: &[Field],
    cell_fields: &[Field],
) -> Result<(), MeshError> {
    check_points(&mesh.nodes)?;
    let cells: Vec<&[usize]> = mesh.tets.iter().map(|t| &t[..]).collect();
    let s = vtu_string(&mesh.nodes, &cells, 10, point_fields, cell_fields)?;
    write_atomic(path, s.as_bytes())
}

/// Write a planar triangle mesh (z = 0) with point and cell fields as an ASCII `.vtu`.
pub fn write_vtu_tri(
    path: &Path,
    mesh: &TriMesh,
    point_fields: &[Field],
    cell_fields: &[Field],
) -> Result<(), MeshError> {
    check_points(&mesh.nodes)?;
    let pts: Vec<[f64; 3]> = mesh.nodes.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let cells: Vec<&[usize]> = mesh.tris.iter().map(|t| &t[..]).collect();
    let s = vtu_string(&pts, &cells, 5, point_fields, cell_fields)?;
    write_atomic(path, s.as_bytes())
}

/// Write a ParaView collection listing `(time, file)` pairs; `file` should be relative to the
/// `.pvd`'s folder so the series can be moved as a whole.
pub fn write_pvd(path: &Path, entries: &[(f64, PathBuf)]) -> Result<(), MeshError> {
    let mut out = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
    for (i, (t, f)) in entries.iter().enumerate() {
        if !t.is_finite() {
            return Err(MeshError::InvalidOutput {
                reason: format!("pvd entry {i}: time {t} is not finite"),
            });
        }
        let name = f.to_string_lossy().replace('\\', "/");
        let _ = writeln!(
            out,
            "    <DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{}\"/>",
            xml_escape(&name)
        );
    }
    out.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(path, out.as_bytes())
}

/// Read a `.pvd` collection: `(time, file)` pairs as written (files relative to the `.pvd`).
pub fn parse_pvd(data: &[u8], path: &Path) -> Result<Vec<(f64, PathBuf)>, MeshError> {
    let mut x = Xml::new(data, path);
    let mut out = Vec::new();
    while let Some(tag) = x.next_tag()? {
        if tag.name == "DataSet" && !tag.closing {
            let line = x.line_of(tag.start);
            let t = tag
                .attr("timestep")
                .and_then(parse_f64)
                .ok_or_else(|| x.err_at(line, "DataSet without a numeric timestep"))?;
            let f = tag
                .attr("file")
                .ok_or_else(|| x.err_at(line, "DataSet without a file"))?;
            out.push((t, PathBuf::from(unescape(f))));
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------- reader

struct Tag<'a> {
    name: &'a str,
    attrs: Vec<(&'a str, &'a str)>,
    closing: bool,
    self_closing: bool,
    /// Byte offset of '<'.
    start: usize,
    /// Byte offset just after '>'.
    end: usize,
}

impl<'a> Tag<'a> {
    fn attr(&self, k: &str) -> Option<&'a str> {
        self.attrs.iter().find(|(n, _)| *n == k).map(|(_, v)| *v)
    }
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

struct Xml<'a> {
    data: &'a [u8],
    pos: usize,
    path: &'a Path,
    /// `(byte offset, its line)` of the last line lookup: lookups mostly move forward, so
    /// counting from there keeps them linear overall.
    line_cache: std::cell::Cell<(usize, usize)>,
}

impl<'a> Xml<'a> {
    fn new(data: &'a [u8], path: &'a Path) -> Self {
        Xml {
            data,
            pos: 0,
            path,
            line_cache: std::cell::Cell::new((0, 1)),
        }
    }

    fn line_of(&self, pos: usize) -> usize {
        let pos = pos.min(self.data.len());
        let (from, line) = match self.line_cache.get() {
            (p, l) if p <= pos => (p, l),
            _ => (0, 1),
        };
        let l = line + self.data[from..pos].iter().filter(|&&b| b == b'\n').count();
        self.line_cache.set((pos, l));
        l
    }

    fn err_at(&self, line: usize, reason: impl Into<String>) -> MeshError {
        MeshError::FileFormat {
            path: self.path.to_path_buf(),
            line,
            reason: reason.into(),
        }
    }

    fn err_pos(&self, pos: usize, reason: impl Into<String>) -> MeshError {
        self.err_at(self.line_of(pos), reason)
    }

    fn skip_past(&mut self, needle: &[u8], what: &str) -> Result<(), MeshError> {
        match super::cursor::find(&self.data[self.pos..], needle) {
            Some(i) => {
                self.pos += i + needle.len();
                Ok(())
            }
            None => Err(self.err_pos(self.pos, format!("unterminated {what}"))),
        }
    }

    fn next_tag(&mut self) -> Result<Option<Tag<'a>>, MeshError> {
        loop {
            let Some(i) = self.data[self.pos..].iter().position(|&b| b == b'<') else {
                self.pos = self.data.len();
                return Ok(None);
            };
            let start = self.pos + i;
            self.pos = start + 1;
            let rest = &self.data[self.pos..];
            if rest.starts_with(b"?") {
                self.skip_past(b"?>", "XML declaration")?;
                continue;
            }
            if rest.starts_with(b"!--") {
                self.skip_past(b"-->", "XML comment")?;
                continue;
            }
            if rest.starts_with(b"![CDATA[") {
                self.skip_past(b"]]>", "CDATA section")?;
                continue;
            }
            if rest.starts_with(b"!") {
                self.skip_past(b">", "XML declaration")?;
                continue;
            }
            return self.parse_tag(start).map(Some);
        }
    }

    fn parse_tag(&mut self, start: usize) -> Result<Tag<'a>, MeshError> {
        let d = self.data;
        let mut p = self.pos;
        let closing = p < d.len() && d[p] == b'/';
        if closing {
            p += 1;
        }
        let ns = p;
        while p < d.len() && !d[p].is_ascii_whitespace() && d[p] != b'/' && d[p] != b'>' {
            p += 1;
        }
        let name = std::str::from_utf8(&d[ns..p])
            .map_err(|_| self.err_pos(start, "invalid UTF-8 in a tag name"))?;
        if name.is_empty() {
            return Err(self.err_pos(start, "empty tag name"));
        }
        let mut attrs = Vec::new();
        loop {
            while p < d.len() && d[p].is_ascii_whitespace() {
                p += 1;
            }
            if p >= d.len() {
                return Err(self.err_pos(start, format!("unterminated tag <{}", shorten(name))));
            }
            if d[p] == b'>' {
                self.pos = p + 1;
                return Ok(Tag {
                    name,
                    attrs,
                    closing,
                    self_closing: false,
                    start,
                    end: p + 1,
                });
            }
            if d[p] == b'/' {
                if p + 1 < d.len() && d[p + 1] == b'>' {
                    self.pos = p + 2;
                    return Ok(Tag {
                        name,
                        attrs,
                        closing,
                        self_closing: true,
                        start,
                        end: p + 2,
                    });
                }
                return Err(self.err_pos(p, "stray '/' in a tag"));
            }
            let an = p;
            while p < d.len() && d[p] != b'=' && !d[p].is_ascii_whitespace() && d[p] != b'>' {
                p += 1;
            }
            let aname = std::str::from_utf8(&d[an..p])
                .map_err(|_| self.err_pos(p, "invalid UTF-8 in an attribute"))?;
            while p < d.len() && d[p].is_ascii_whitespace() {
                p += 1;
            }
            if p >= d.len() || d[p] != b'=' {
                return Err(self.err_pos(
                    p.min(d.len()),
                    format!("attribute '{}' without a value", shorten(aname)),
                ));
            }
            p += 1;
            while p < d.len() && d[p].is_ascii_whitespace() {
                p += 1;
            }
            if p >= d.len() || (d[p] != b'"' && d[p] != b'\'') {
                return Err(self.err_pos(
                    p.min(d.len()),
                    format!("attribute '{}': value not quoted", shorten(aname)),
                ));
            }
            let q = d[p];
            p += 1;
            let vs = p;
            while p < d.len() && d[p] != q {
                p += 1;
            }
            if p >= d.len() {
                return Err(self.err_pos(vs, format!("attribute '{}': unterminated value", aname)));
            }
            let v = std::str::from_utf8(&d[vs..p])
                .map_err(|_| self.err_pos(vs, "invalid UTF-8 in an attribute value"))?;
            p += 1;
            attrs.push((aname, v));
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Scalar {
    pub(crate) fn parse(s: &str) -> Option<Scalar> {
        Some(match s.to_ascii_lowercase().as_str() {
            "int8" | "char" => Scalar::I8,
            "uint8" | "unsigned_char" => Scalar::U8,
            "int16" | "short" => Scalar::I16,
            "uint16" | "unsigned_short" => Scalar::U16,
            "int32" | "int" => Scalar::I32,
            "uint32" | "unsigned_int" => Scalar::U32,
            "int64" | "long" | "vtktypeint64" | "long_long" => Scalar::I64,
            "uint64" | "unsigned_long" | "vtktypeuint64" | "unsigned_long_long" => Scalar::U64,
            "float32" | "float" => Scalar::F32,
            "float64" | "double" => Scalar::F64,
            _ => return None,
        })
    }
    pub(crate) fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }
    pub(crate) fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

/// Decode one binary value as f64 (integers above 2^53 lose precision, and are then out of any
/// plausible index range anyway).
fn decode_value(t: Scalar, e: Endian, b: &[u8]) -> f64 {
    match t {
        Scalar::I8 => b[0] as i8 as f64,
        Scalar::U8 => b[0] as f64,
        Scalar::I16 => {
            let a = [b[0], b[1]];
            (match e {
                Endian::Little => i16::from_le_bytes(a),
                Endian::Big => i16::from_be_bytes(a),
            }) as f64
        }
        Scalar::U16 => {
            let a = [b[0], b[1]];
            (match e {
                Endian::Little => u16::from_le_bytes(a),
                Endian::Big => u16::from_be_bytes(a),
            }) as f64
        }
        Scalar::I32 => e.i32(b) as f64,
        Scalar::U32 => e.u32(b) as f64,
        Scalar::I64 => e.u64(b) as i64 as f64,
        Scalar::U64 => e.u64(b) as f64,
        Scalar::F32 => e.f32(b) as f64,
        Scalar::F64 => e.f64(b),
    }
}

/// Decode binary `bytes` holding values of type `t`.
pub(crate) fn decode_binary_array(bytes: &[u8], t: Scalar, e: Endian) -> Vec<f64> {
    bytes
        .chunks_exact(t.size())
        .map(|c| decode_value(t, e, c))
        .collect()
}

/// Base64 decoding that tolerates padding in the middle (separately encoded blocks written
/// back to back) and ignores whitespace, stopping once `limit` bytes are decoded (or at the
/// end of `text`). `Err(offset)` names the first invalid byte.
pub(crate) fn base64_decode_prefix(text: &[u8], limit: usize) -> Result<Vec<u8>, usize> {
    fn val(c: u8) -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => (c - b'A') as u32,
            b'a'..=b'z' => (c - b'a') as u32 + 26,
            b'0'..=b'9' => (c - b'0') as u32 + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        })
    }
    let mut out = Vec::with_capacity((text.len() / 4 * 3 + 3).min(limit.saturating_add(3)));
    let mut acc = 0u32;
    let mut n = 0;
    for (i, &c) in text.iter().enumerate() {
        if out.len() >= limit {
            out.truncate(limit);
            return Ok(out);
        }
        if c.is_ascii_whitespace() {
            continue;
        }
        if c == b'=' {
            // End of a block: flush what the group holds.
            match n {
                2 => out.push((acc >> 4) as u8),
                3 => {
                    out.push((acc >> 10) as u8);
                    out.push((acc >> 2) as u8);
                }
                0 => {}
                _ => return Err(i),
            }
            acc = 0;
            n = 0;
            continue;
        }
        let v = val(c).ok_or(i)?;
        acc = (acc << 6) | v;
        n += 1;
        if n == 4 {
            out.push((acc >> 16) as u8);
            out.push((acc >> 8) as u8);
            out.push(acc as u8);
            acc = 0;
            n = 0;
        }
    }
    match n {
        0 => {}
        2 => out.push((acc >> 4) as u8),
        3 => {
            out.push((acc >> 10) as u8);
            out.push((acc >> 2) as u8);
        }
        _ => return Err(text.len()),
    }
    Ok(out)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum ArrayFormat {
    Ascii,
    Binary,
    Appended,
}

struct ArraySpec {
    ty: Scalar,
    ncomp: usize,
    format: ArrayFormat,
    /// Text content range (ascii/binary).
    content: (usize, usize),
    /// Appended offset.
    offset: usize,
    /// Byte offset of the DataArray tag, for error lines.
    at: usize,
}

#[derive(Default)]
struct PieceSpec {
    npoints: usize,
    ncells: usize,
    at: usize,
    points: Option<ArraySpec>,
    connectivity: Option<ArraySpec>,
    offsets: Option<ArraySpec>,
    types: Option<ArraySpec>,
}

struct Ctx<'a> {
    x: Xml<'a>,
    endian: Endian,
    header64: bool,
    appended: Option<(bool /*raw*/, usize /*start*/, usize /*end*/)>,
    /// Bytes of the appended block spanned by the arrays read so far.
    appended_used: std::cell::Cell<usize>,
    /// Binary blocks are zlib-compressed (`compressor="vtkZLibDataCompressor"`).
    zlib: bool,
}

impl Ctx<'_> {
    fn read_array(&self, a: &ArraySpec, what: &str) -> Result<Vec<f64>, MeshError> {
        let data = self.x.data;
        let line = self.x.line_of(a.at);
        let hs = if self.header64 { 8 } else { 4 };
        let err = |r: String| self.x.err_at(line, format!("{what}: {r}"));
        // Header entry k of a binary block (the caller checks the length).
        let hval = |b: &[u8], k: usize| -> u64 {
            let c = &b[k * hs..(k + 1) * hs];
            if self.header64 {
                self.endian.u64(c)
            } else {
                self.endian.u32(c) as u64
            }
        };
        let to_usize = |v: u64| usize::try_from(v).unwrap_or(usize::MAX);
        // "header + payload" bytes → payload bytes (decompressed for zlib files).
        let payload = |bytes: &[u8]| -> Result<Vec<u8>, MeshError> {
            if !self.zlib {
                if bytes.len() < hs {
                    return Err(err("binary block shorter than its header".into()));
                }
                let n = hval(bytes, 0);
                let avail = (bytes.len() - hs) as u64;
                if n > avail {
                    return Err(err(format!(
                        "header announces {n} bytes but only {avail} are present"
                    )));
                }
                return Ok(bytes[hs..hs + n as usize].to_vec());
            }
            // vtkZLibDataCompressor: [#blocks, block size, last block size, compressed
            // sizes…] then the zlib blocks.
            if bytes.len() < 3 * hs {
                return Err(err("compression header truncated".into()));
            }
            let nb = to_usize(hval(bytes, 0));
            let bs = hval(bytes, 1);
            let last = hval(bytes, 2);
            let hlen = nb
                .checked_add(3)
                .and_then(|k| k.checked_mul(hs))
                .filter(|&l| l <= bytes.len())
                .ok_or_else(|| err(format!("compression header of {nb} blocks truncated")))?;
            let sizes: Vec<usize> = (0..nb).map(|k| to_usize(hval(bytes, 3 + k))).collect();
            let sum = sizes.iter().fold(0usize, |s, &c| s.saturating_add(c));
            let avail = bytes.len() - hlen;
            if sum > avail {
                return Err(err(format!(
                    "compressed blocks announce {sum} bytes but only {avail} are present"
                )));
            }
            let full = |k: usize| if k + 1 == nb && last != 0 { last } else { bs };
            let total = (0..nb).fold(0u64, |t, k| t.saturating_add(full(k)));
            // zlib cannot compress better than about 1032:1.
            if total > 1100 * sum as u64 + 4096 {
                return Err(err(format!(
                    "{total} uncompressed bytes announced for {sum} compressed bytes: impossible for zlib"
                )));
            }
            let mut out = Vec::with_capacity(cap(total as usize));
            let mut pos = hlen;
            for (k, &cs) in sizes.iter().enumerate() {
                use std::io::Read;
                let expect = full(k);
                let block = &bytes[pos..pos + cs];
                pos += cs;
                let got = flate2::read::ZlibDecoder::new(block)
                    .take(expect)
                    .read_to_end(&mut out)
                    .map_err(|e| err(format!("compressed block {k}: {e}")))?;
                if got as u64 != expect {
                    return Err(err(format!(
                        "compressed block {k} holds {got} bytes, expected {expect}"
                    )));
                }
            }
            Ok(out)
        };
        // Base64 text → "header + payload" bytes, decoding no further than the header says.
        let b64 = |text: &[u8], base: usize| -> Result<Vec<u8>, MeshError> {
            let bad = |i: usize| self.x.err_pos(base + i, format!("{what}: invalid base64"));
            let first = base64_decode_prefix(text, hs).map_err(bad)?;
            if first.len() < hs {
                return Err(err("binary block shorter than its header".into()));
            }
            let need = if self.zlib {
                let nb = to_usize(hval(&first, 0)).min(text.len());
                let hlen = (3 + nb) * hs;
                let head = base64_decode_prefix(text, hlen).map_err(bad)?;
                if head.len() < hlen {
                    return Err(err(format!("compression header of {nb} blocks truncated")));
                }
                (0..nb).fold(hlen, |t, k| t.saturating_add(to_usize(hval(&head, 3 + k))))
            } else {
                hs.saturating_add(to_usize(hval(&first, 0)))
            };
            base64_decode_prefix(text, need).map_err(bad)
        };
        let bytes = match a.format {
            ArrayFormat::Ascii => {
                let text = &data[a.content.0..a.content.1];
                let s = std::str::from_utf8(text).map_err(|_| err("invalid UTF-8".into()))?;
                let mut v = Vec::with_capacity(cap(s.len() / 2));
                for (k, t) in s.split_ascii_whitespace().enumerate() {
                    let x = if a.ty.is_float() {
                        parse_f64(t)
                    } else {
                        t.parse::<i64>().ok().map(|i| i as f64)
                    };
                    match x {
                        Some(x) => v.push(x),
                        None => {
                            return Err(err(format!("value {k} '{}' is not a number", shorten(t))))
                        }
                    }
                }
                return Ok(v);
            }
            ArrayFormat::Binary => payload(&b64(&data[a.content.0..a.content.1], a.content.0)?)?,
            ArrayFormat::Appended => {
                let Some((raw, s, e)) = self.appended else {
                    return Err(err(
                        "format=\"appended\" but no <AppendedData> section".into()
                    ));
                };
                let start = s
                    .checked_add(a.offset)
                    .filter(|&p| p <= e)
                    .ok_or_else(|| err(format!("appended offset {} beyond the data", a.offset)))?;
                let text = &data[start..e];
                let (p, consumed) = if raw {
                    let p = payload(text)?;
                    // Bytes of the block this array spans (header + payload as stored).
                    let stored = if self.zlib {
                        let nb = to_usize(hval(text, 0));
                        (0..nb).fold((3 + nb) * hs, |t, k| {
                            t.saturating_add(to_usize(hval(text, 3 + k)))
                        })
                    } else {
                        hs + p.len()
                    };
                    (p, stored)
                } else {
                    let b = b64(text, start)?;
                    let n = b.len();
                    (payload(&b)?, n)
                };
                // Arrays of a valid file do not overlap, so together they span no more than
                // the appended block: refuse aliased offsets, which could otherwise make a
                // small file expand into an arbitrarily large mesh.
                let used = self.appended_used.get().saturating_add(consumed);
                if used > e - s + 64 {
                    return Err(err(
                        "appended arrays overlap (offsets reuse the same data)".into()
                    ));
                }
                self.appended_used.set(used);
                p
            }
        };
        if bytes.len() % a.ty.size() != 0 {
            return Err(err(format!(
                "{} bytes is not a whole number of {}-byte values",
                bytes.len(),
                a.ty.size()
            )));
        }
        Ok(decode_binary_array(&bytes, a.ty, self.endian))
    }
}

fn as_index(v: f64, what: &str, k: usize, x: &Xml, line: usize) -> Result<usize, MeshError> {
    if v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v < 9.0e15 {
        Ok(v as usize)
    } else {
        Err(x.err_at(
            line,
            format!("{what}: entry {k} = {v} is not a valid index"),
        ))
    }
}

/// Parse a `.vtu` file held in memory; `path` only names it in errors.
pub fn parse_vtu(data: &[u8], path: &Path) -> Result<RawMesh, MeshError> {
    let mut ctx = Ctx {
        x: Xml::new(data, path),
        endian: Endian::Little,
        header64: false,
        appended: None,
        appended_used: std::cell::Cell::new(0),
        zlib: false,
    };
    let mut pieces: Vec<PieceSpec> = Vec::new();
    let mut in_piece = false;
    let mut section: Option<&str> = None;
    let mut seen_root = false;
    while let Some(tag) = ctx.x.next_tag()? {
        let line = ctx.x.line_of(tag.start);
        if !seen_root {
            if tag.name != "VTKFile" || tag.closing {
                return Err(ctx.x.err_at(
                    line,
                    format!("expected <VTKFile>, found <{}>", shorten(tag.name)),
                ));
            }
            seen_root = true;
            match tag.attr("type") {
                Some("UnstructuredGrid") => {}
                Some(t) => {
                    return Err(ctx.x.err_at(
                        line,
                        format!(
                            "VTKFile type '{}' is not supported (only UnstructuredGrid)",
                            shorten(t)
                        ),
                    ))
                }
                None => return Err(ctx.x.err_at(line, "VTKFile without a type attribute")),
            }
            match tag.attr("byte_order") {
                None | Some("LittleEndian") => ctx.endian = Endian::Little,
                Some("BigEndian") => ctx.endian = Endian::Big,
                Some(b) => {
                    return Err(ctx
                        .x
                        .err_at(line, format!("unknown byte_order '{}'", shorten(b))))
                }
            }
            match tag.attr("header_type") {
                None | Some("UInt32") => ctx.header64 = false,
                Some("UInt64") => ctx.header64 = true,
                Some(h) => {
                    return Err(ctx
                        .x
                        .err_at(line, format!("unsupported header_type '{}'", shorten(h))))
                }
            }
            match tag.attr("compressor") {
                None | Some("") => {}
                Some("vtkZLibDataCompressor") => ctx.zlib = true,
                Some(c) => {
                    return Err(ctx.x.err_at(
                        line,
                        format!(
                            "compressor {} is not supported (only vtkZLibDataCompressor); write it uncompressed or with zlib",
                            shorten(c)
                        ),
                    ))
                }
            }
            continue;
        }
        match (tag.name, tag.closing) {
            ("Piece", false) => {
                let num = |k: &str| -> Result<usize, MeshError> {
                    tag.attr(k)
                        .and_then(|v| v.trim().parse::<usize>().ok())
                        .ok_or_else(|| ctx.x.err_at(line, format!("<Piece> without a valid {k}")))
                };
                pieces.push(PieceSpec {
                    npoints: num("NumberOfPoints")?,
                    ncells: num("NumberOfCells")?,
                    at: tag.start,
                    ..Default::default()
                });
                in_piece = !tag.self_closing;
            }
            ("Piece", true) => in_piece = false,
            ("Points" | "Cells" | "PointData" | "CellData", false) if in_piece => {
                section = if tag.self_closing {
                    None
                } else {
                    Some(tag.name)
                };
            }
            ("Points" | "Cells" | "PointData" | "CellData", true) => section = None,
            ("DataArray", false) => {
                let ty = tag
                    .attr("type")
                    .ok_or_else(|| ctx.x.err_at(line, "DataArray without a type"))?;
                let ty = Scalar::parse(ty).ok_or_else(|| {
                    ctx.x
                        .err_at(line, format!("DataArray type '{}' unknown", shorten(ty)))
                })?;
                let ncomp = match tag.attr("NumberOfComponents") {
                    None => 1,
                    Some(v) => v
                        .trim()
                        .parse::<usize>()
                        .ok()
                        .filter(|&n| (1..=1024).contains(&n))
                        .ok_or_else(|| {
                            ctx.x
                                .err_at(line, format!("bad NumberOfComponents '{}'", shorten(v)))
                        })?,
                };
                let format = match tag.attr("format") {
                    Some("ascii") => ArrayFormat::Ascii,
                    Some("binary") => ArrayFormat::Binary,
                    Some("appended") => ArrayFormat::Appended,
                    Some(f) => {
                        return Err(ctx
                            .x
                            .err_at(line, format!("DataArray format '{}' unknown", shorten(f))))
                    }
                    None => return Err(ctx.x.err_at(line, "DataArray without a format")),
                };
                let offset = if format == ArrayFormat::Appended {
                    tag.attr("offset")
                        .and_then(|v| v.trim().parse::<usize>().ok())
                        .ok_or_else(|| {
                            ctx.x
                                .err_at(line, "appended DataArray without a valid offset")
                        })?
                } else {
                    0
                };
                let content = if tag.self_closing {
                    (tag.end, tag.end)
                } else {
                    let rel = data[tag.end..]
                        .iter()
                        .position(|&b| b == b'<')
                        .ok_or_else(|| {
                            ctx.x
                                .err_at(line, "unexpected end of file inside a DataArray")
                        })?;
                    (tag.end, tag.end + rel)
                };
                let spec = ArraySpec {
                    ty,
                    ncomp,
                    format,
                    content,
                    offset,
                    at: tag.start,
                };
                let Some(piece) = pieces.last_mut().filter(|_| in_piece) else {
                    continue;
                };
                match section {
                    Some("Points") => {
                        if piece.points.is_some() {
                            return Err(ctx
                                .x
                                .err_at(line, "<Points> holds more than one DataArray"));
                        }
                        piece.points = Some(spec)
                    }
                    Some("Cells") => match tag.attr("Name") {
                        Some("connectivity") => piece.connectivity = Some(spec),
                        Some("offsets") => piece.offsets = Some(spec),
                        Some("types") => piece.types = Some(spec),
                        _ => {}
                    },
                    _ => {}
                }
            }
            ("AppendedData", false) => {
                let raw = match tag.attr("encoding") {
                    Some("raw") => true,
                    Some("base64") => false,
                    Some(e) => {
                        return Err(ctx.x.err_at(
                            line,
                            format!("AppendedData encoding '{}' unknown", shorten(e)),
                        ))
                    }
                    None => return Err(ctx.x.err_at(line, "AppendedData without an encoding")),
                };
                let us = data[tag.end..]
                    .iter()
                    .position(|&b| b == b'_')
                    .ok_or_else(|| ctx.x.err_at(line, "AppendedData without the '_' marker"))?;
                let start = tag.end + us + 1;
                // Raw data may contain '<': never scan it as XML. Its end is the last
                // "</AppendedData>" (or the end of the file).
                let end = if raw {
                    rfind(&data[start..], b"</AppendedData>").map_or(data.len(), |i| start + i)
                } else {
                    data[start..]
                        .iter()
                        .position(|&b| b == b'<')
                        .map_or(data.len(), |i| start + i)
                };
                ctx.appended = Some((raw, start, end));
                break;
            }
            _ => {}
        }
    }
    if !seen_root {
        return Err(ctx.x.err_at(1, "not a VTK XML file (no <VTKFile> element)"));
    }
    if pieces.is_empty() {
        return Err(ctx.x.err_at(
            ctx.x.line_of(data.len()),
            "no <Piece> in the UnstructuredGrid",
        ));
    }
    let mut raw = RawMesh::default();
    for (pi, p) in pieces.iter().enumerate() {
        let pline = ctx.x.line_of(p.at);
        let base = raw.nodes.len();
        if p.npoints > 0 {
            let a = p.points.as_ref().ok_or_else(|| {
                ctx.x
                    .err_at(pline, format!("piece {pi}: no <Points> array"))
            })?;
            if a.ncomp != 3 {
                return Err(ctx.x.err_at(
                    ctx.x.line_of(a.at),
                    format!("piece {pi}: points have {} components, expected 3", a.ncomp),
                ));
            }
            let v = ctx.read_array(a, "points")?;
            if v.len() != 3 * p.npoints {
                return Err(ctx.x.err_at(
                    ctx.x.line_of(a.at),
                    format!(
                        "piece {pi}: {} point coordinates, expected 3 × NumberOfPoints = {}",
                        v.len(),
                        3u128 * p.npoints as u128
                    ),
                ));
            }
            for (k, c) in v.chunks_exact(3).enumerate() {
                if let Some(bad) = c.iter().find(|x| !x.is_finite()) {
                    return Err(ctx.x.err_at(
                        ctx.x.line_of(a.at),
                        format!("piece {pi}: point {k}: coordinate is not finite ({bad})"),
                    ));
                }
                raw.nodes.push([c[0], c[1], c[2]]);
            }
        }
        if p.ncells == 0 {
            continue;
        }
        let get = |o: &Option<ArraySpec>, n: &str| -> Result<Vec<f64>, MeshError> {
            let a = o.as_ref().ok_or_else(|| {
                ctx.x
                    .err_at(pline, format!("piece {pi}: <Cells> lacks the '{n}' array"))
            })?;
            ctx.read_array(a, n)
        };
        let conn = get(&p.connectivity, "connectivity")?;
        let offs = get(&p.offsets, "offsets")?;
        let types = get(&p.types, "types")?;
        let cline = ctx
            .x
            .line_of(p.connectivity.as_ref().map_or(p.at, |a| a.at));
        if offs.len() != p.ncells || types.len() != p.ncells {
            return Err(ctx.x.err_at(
                cline,
                format!(
                    "piece {pi}: {} offsets and {} types for NumberOfCells = {}",
                    offs.len(),
                    types.len(),
                    p.ncells
                ),
            ));
        }
        let mut prev = 0usize;
        for c in 0..p.ncells {
            let end = as_index(offs[c], "offsets", c, &ctx.x, cline)?;
            if end < prev || end > conn.len() {
                return Err(ctx.x.err_at(
                    cline,
                    format!("piece {pi}: cell {c}: offset {end} out of order or beyond the {} connectivity entries", conn.len()),
                ));
            }
            let ids = &conn[prev..end];
            prev = end;
            let ty = types[c];
            let want = match ty as i64 {
                10 | 24 => 4,
                5 | 22 => 3,
                _ => 0,
            };
            if want == 0 {
                raw.ignored_elements += 1;
                continue;
            }
            let min_len = if ty == 24.0 {
                10
            } else if ty == 22.0 {
                6
            } else {
                want
            };
            if ids.len() != min_len {
                return Err(ctx.x.err_at(
                    cline,
                    format!(
                        "piece {pi}: cell {c} of VTK type {ty} has {} nodes, expected {min_len}",
                        ids.len()
                    ),
                ));
            }
            let mut n = [0usize; 4];
            for k in 0..want {
                let i = as_index(ids[k], "connectivity", prev - ids.len() + k, &ctx.x, cline)?;
                if i >= p.npoints {
                    return Err(ctx.x.err_at(
                        cline,
                        format!("piece {pi}: cell {c}: node index {i} out of range (piece has {} points)", p.npoints),
                    ));
                }
                n[k] = base + i;
            }
            if want == 4 {
                raw.tets.push(n);
            } else {
                raw.tris.push([n[0], n[1], n[2]]);
            }
        }
    }
    Ok(raw)
}

fn rfind(hay: &[u8], needle: &[u8]) -> Option<usize> {
    if needle.len() > hay.len() {
        return None;
    }
    (0..=hay.len() - needle.len())
        .rev()
        .find(|&i| &hay[i..i + needle.len()] == needle)
}
