//! Mesh I/O, validation and boundary extraction (SPEC §2): round trips through every writer and
//! reader, hand-written sample files for every reader format, bad inputs with their specific
//! errors, and the boundary of a cube checked against geometry (area 6a², Σ n dA = 0,
//! ∫ x·n dA = 3V).

use softgrasp_mesh::boundary::{boundary, face_area_normal};
use softgrasp_mesh::io::{self, medit, msh, tetgen, vtk, vtu, RawMesh};
use softgrasp_mesh::validate::validate_tet_mesh;
use softgrasp_mesh::{MeshError, TetMesh, TriMesh};
use std::path::{Path, PathBuf};

/// An `n³` grid of cubes of side `a / n`, each split into the 6 Kuhn tets around its main
/// diagonal (conforming across cubes), nodes jittered by `jitter` (a fraction of the cell size)
/// with a fixed pseudo-random sequence, boundary nodes kept on the cube's faces.
fn cube(n: usize, a: f64, jitter: f64) -> TetMesh {
    let h = a / n as f64;
    let id = |i: usize, j: usize, k: usize| i + (n + 1) * (j + (n + 1) * k);
    let mut nodes = Vec::new();
    let mut s: u64 = 0x9E3779B97F4A7C15;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 0..=n {
        for j in 0..=n {
            for i in 0..=n {
                let mut p = [i as f64 * h, j as f64 * h, k as f64 * h];
                for (c, &ix) in [i, j, k].iter().enumerate() {
                    let r = rnd();
                    if ix > 0 && ix < n {
                        p[c] += jitter * h * r;
                    }
                }
                nodes.push(p);
            }
        }
    }
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut tets = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                for p in perms {
                    let mut c = [i, j, k];
                    let mut t = [id(c[0], c[1], c[2]); 4];
                    for (s, &ax) in p.iter().enumerate() {
                        c[ax] += 1;
                        t[s + 1] = id(c[0], c[1], c[2]);
                    }
                    tets.push(t);
                }
            }
        }
    }
    TetMesh { nodes, tets }
}

fn valid_cube(n: usize, a: f64, jitter: f64) -> TetMesh {
    let mut m = cube(n, a, jitter);
    validate_tet_mesh(&mut m).unwrap();
    m
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn same_mesh(a: &TetMesh, b: &TetMesh, tol: f64) {
    assert_eq!(a.nodes.len(), b.nodes.len(), "node count");
    assert_eq!(a.tets, b.tets, "connectivity");
    for (i, (p, q)) in a.nodes.iter().zip(&b.nodes).enumerate() {
        for c in 0..3 {
            assert!((p[c] - q[c]).abs() <= tol, "node {i}: {p:?} vs {q:?}");
        }
    }
}

fn err_string<T: std::fmt::Debug>(r: Result<T, MeshError>) -> String {
    match r {
        Ok(v) => panic!("expected an error, got {v:?}"),
        Err(e) => e.to_string(),
    }
}

fn p(name: &str) -> PathBuf {
    PathBuf::from(name)
}

// ------------------------------------------------------------------ boundary

#[test]
fn cube_boundary_is_closed_with_outward_normals() {
    let a = 2.0;
    let m = valid_cube(4, a, 0.3);
    let vol = m.volume();
    assert!((vol - a * a * a).abs() < 1e-12, "volume {vol}");
    let b = boundary(&m);
    // 6 faces × n² squares × 2 triangles.
    assert_eq!(b.faces.len(), 6 * 16 * 2);
    // Boundary nodes: (n+1)³ − (n−1)³.
    assert_eq!(b.nodes.len(), 125 - 27);
    assert!(b.nodes.windows(2).all(|w| w[0] < w[1]));
    let area = b.area(&m);
    assert!((area - 6.0 * a * a).abs() < 1e-12, "area {area}");
    // Σ n dA = 0 and ∫ x·n dA = 3V (divergence theorem with div x = 3).
    let mut sum = [0.0; 3];
    let mut flux = 0.0;
    for &f in &b.faces {
        let n2 = face_area_normal(&m.nodes, f); // 2 A n
        let c: Vec<f64> = (0..3)
            .map(|k| (m.nodes[f[0]][k] + m.nodes[f[1]][k] + m.nodes[f[2]][k]) / 3.0)
            .collect();
        for k in 0..3 {
            sum[k] += 0.5 * n2[k];
            flux += 0.5 * n2[k] * c[k];
        }
    }
    for s in sum {
        assert!(s.abs() < 1e-12, "Σ n dA = {sum:?}");
    }
    assert!(
        (flux - 3.0 * vol).abs() < 1e-12,
        "flux {flux} vs 3V {}",
        3.0 * vol
    );
    // Vertex normals: unit, and outward: on a face's interior node it is the face normal; at a
    // corner it points along the diagonal's octant.
    let centre = [a / 2.0; 3];
    for (k, &v) in b.nodes.iter().enumerate() {
        let n = b.normals[k];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-12);
        let x = m.nodes[v];
        let d: f64 = (0..3).map(|c| (x[c] - centre[c]) * n[c]).sum();
        assert!(d > 0.0, "normal at node {v} points inward");
    }
    // An interior point of the face x = a (not on an edge) has normal +x.
    let v = b
        .nodes
        .iter()
        .position(|&v| {
            let x = m.nodes[v];
            x[0] == a && x[1] > 0.1 && x[1] < a - 0.1 && x[2] > 0.1 && x[2] < a - 0.1
        })
        .unwrap();
    let n = b.normals[v];
    assert!((n[0] - 1.0).abs() < 1e-12 && n[1].abs() < 1e-12 && n[2].abs() < 1e-12);
    // Surface conversion keeps the triangles.
    let s = b.to_surface(&m);
    assert_eq!(s.tris.len(), b.faces.len());
    assert_eq!(s.nodes.len(), b.nodes.len());
}

#[test]
fn boundary_of_inverted_mesh_is_still_outward() {
    // Without validation, a tet with negative orientation still gets outward faces.
    let m = TetMesh {
        nodes: vec![[0.0; 3], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        tets: vec![[0, 1, 2, 3]],
    };
    assert!(m.volume() < 0.0);
    let b = boundary(&m);
    let c = [0.25; 3];
    for &f in &b.faces {
        let n = face_area_normal(&m.nodes, f);
        let x = m.nodes[f[0]];
        let d: f64 = (0..3).map(|k| (x[k] - c[k]) * n[k]).sum();
        assert!(d > 0.0);
    }
}

// ------------------------------------------------------------------ round trips

#[test]
fn vtu_round_trip_is_exact() {
    let d = tmp();
    let m = valid_cube(3, 0.1, 0.25);
    let f = d.path().join("a.vtu");
    let disp: Vec<[f64; 3]> = m.nodes.iter().map(|x| [x[0], -x[1], 0.5]).collect();
    let vm: Vec<f64> = (0..m.tets.len()).map(|e| e as f64 * 0.1).collect();
    vtu::write_vtu(
        &f,
        &m,
        &[vtu::Field {
            name: "displacement",
            data: vtu::FieldData::Vector(&disp),
        }],
        &[vtu::Field {
            name: "von <Mises>",
            data: vtu::FieldData::Scalar(&vm),
        }],
    )
    .unwrap();
    let back = io::read_mesh(&f).unwrap();
    same_mesh(&m, &back, 0.0);
    let text = std::fs::read_to_string(&f).unwrap();
    assert!(text.contains("Name=\"von &lt;Mises&gt;\""));
}

#[test]
fn vtu_writer_rejects_wrong_field_length() {
    let d = tmp();
    let m = valid_cube(1, 1.0, 0.0);
    let short = vec![1.0; 3];
    let e = err_string(vtu::write_vtu(
        &d.path().join("x.vtu"),
        &m,
        &[vtu::Field {
            name: "t",
            data: vtu::FieldData::Scalar(&short),
        }],
        &[],
    ));
    assert_eq!(e, "field 't': 3 values, expected 8");
    assert!(!d.path().join("x.vtu").exists());
}

/// Regression (issue #14): a NaN field entry was reported as "invalid meshing parameter",
/// heading an output error with a stage that did not run.
#[test]
fn vtu_writer_names_a_non_finite_field_as_an_output_error() {
    let d = tmp();
    let m = valid_cube(1, 1.0, 0.0);
    let mut t = vec![1.0; 8];
    t[5] = f64::NAN;
    let e = err_string(vtu::write_vtu(
        &d.path().join("x.vtu"),
        &m,
        &[vtu::Field {
            name: "t",
            data: vtu::FieldData::Scalar(&t),
        }],
        &[],
    ));
    assert_eq!(
        e,
        "cannot write the output: field 't': entry 5 is not finite"
    );
    assert!(!d.path().join("x.vtu").exists());
}

#[test]
fn vtu_tri_and_pvd_round_trip() {
    let d = tmp();
    let tri = TriMesh {
        nodes: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        tris: vec![[0, 1, 2], [0, 2, 3]],
    };
    let f = d.path().join("t.vtu");
    vtu::write_vtu_tri(&f, &tri, &[], &[]).unwrap();
    let back = io::read_tri_mesh(&f).unwrap();
    assert_eq!(back, tri);
    let entries = vec![
        (0.0, p("s_0.vtu")),
        (0.5, p("s_1.vtu")),
        (1.25, p("s_2.vtu")),
    ];
    let pvd = d.path().join("s.pvd");
    vtu::write_pvd(&pvd, &entries).unwrap();
    let got = vtu::parse_pvd(&std::fs::read(&pvd).unwrap(), &pvd).unwrap();
    assert_eq!(got, entries);
}

#[test]
fn msh_round_trip_every_flavor() {
    let d = tmp();
    let m = valid_cube(3, 1.0, 0.3);
    for (flavor, name) in [
        (msh::MshFlavor::V41Ascii, "a41.msh"),
        (msh::MshFlavor::V41Binary, "b41.msh"),
        (msh::MshFlavor::V22Ascii, "a22.msh"),
    ] {
        let f = d.path().join(name);
        msh::write_msh_as(&f, &m, flavor).unwrap();
        let (back, rep) = io::read_mesh_with_report(&f).unwrap();
        same_mesh(&m, &back, 0.0);
        assert_eq!(rep.validation.inverted_fixed, 0);
        assert_eq!(rep.validation.unreferenced_dropped, 0);
    }
    let f = d.path().join("default.msh");
    msh::write_msh(&f, &m).unwrap();
    let (_, rep) = io::read_mesh_with_report(&f).unwrap();
    assert_eq!(rep.format, "gmsh 4.1 ascii");
}

// ------------------------------------------------------------------ sample files

/// The mesh every sample file describes: a triangular bipyramid, tets (0,0,0) (1,0,0) (0,1,0)
/// with apex (0,0,1) and apex (0,0,−1); volume 1/6 + 1/6.
const BIPYRAMID: [[f64; 3]; 5] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, -1.0],
];

/// Check a read mesh is the bipyramid: nodes in file order (after dropping unused ones),
/// positive tets with the expected vertex sets, volume 1/3, closed boundary of 6 faces.
fn assert_bipyramid(m: &TetMesh) {
    assert_eq!(m.nodes, BIPYRAMID.to_vec());
    assert_eq!(m.tets.len(), 2);
    let mut sets: Vec<Vec<usize>> = m
        .tets
        .iter()
        .map(|t| {
            let mut s = t.to_vec();
            s.sort();
            s
        })
        .collect();
    sets.sort();
    assert_eq!(sets, vec![vec![0, 1, 2, 3], vec![0, 1, 2, 4]]);
    for e in 0..2 {
        assert!((m.tet_volume(e) - 1.0 / 6.0).abs() < 1e-15);
    }
    assert_eq!(boundary(m).faces.len(), 6);
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let f = dir.join(name);
    std::fs::write(&f, bytes).unwrap();
    f
}

const MSH22: &str = "$MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
1
3 1 \"body\"
$EndPhysicalNames
$Nodes
6
10 0 0 0
20 1 0 0
30 0 1 0
99 5 5 5
40 0 0 1
50 0 0 -1
$EndNodes
$Elements
5
1 15 2 0 1 10
2 1 2 0 1 10 20
3 4 2 1 1 10 20 30 40
4 4 2 1 1 10 20 30 50
5 2 2 0 2 10 20 30
$EndElements
";

#[test]
fn sample_msh22_ascii() {
    let d = tmp();
    let f = write(d.path(), "s.msh", MSH22.as_bytes());
    let (m, rep) = io::read_mesh_with_report(&f).unwrap();
    // Node 99 is unreferenced: dropped, the others keep their order.
    assert_bipyramid(&m);
    assert_eq!(rep.format, "gmsh 2.2 ascii");
    assert_eq!(rep.validation.unreferenced_dropped, 1);
    assert_eq!(rep.validation.node_map[3], None);
    assert_eq!(rep.validation.node_map[4], Some(3));
    // Element 4 (apex below, listed counter-clockwise from above) is inverted: fixed.
    assert_eq!(rep.validation.inverted_fixed, 1);
    // Point, line and triangle skipped.
    assert_eq!(rep.ignored_elements, 3);
}

const MSH41: &str = "$MeshFormat
4.1 0 8
$EndMeshFormat
$Entities
1 0 0 1
1 0 0 0 0
7 -1 -1 -1 1 1 1 0 0
$EndEntities
$Nodes
2 5 3 9
0 1 0 1
3
0 0 0
3 7 0 4
5
4
9
8
1 0 0
0 1 0
0 0 1
0 0 -1
$EndNodes
$Elements
2 3 1 3
2 7 2 1
1 3 5 4
3 7 4 2
2 3 5 4 9
3 3 5 4 8
$EndElements
";

#[test]
fn sample_msh41_ascii() {
    let d = tmp();
    let f = write(d.path(), "s.msh", MSH41.as_bytes());
    let (m, rep) = io::read_mesh_with_report(&f).unwrap();
    assert_bipyramid(&m);
    assert_eq!(rep.format, "gmsh 4.1 ascii");
    assert_eq!(rep.ignored_elements, 1);
    assert_eq!(rep.validation.inverted_fixed, 1);
}

/// Gmsh 4.1 binary assembled byte by byte from the format description: `size_t` = 8, ints 4.
fn msh41_binary(big: bool) -> Vec<u8> {
    let mut b = Vec::new();
    let i32b = |b: &mut Vec<u8>, v: i32| {
        b.extend_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        })
    };
    let u64b = |b: &mut Vec<u8>, v: u64| {
        b.extend_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        })
    };
    let f64b = |b: &mut Vec<u8>, v: f64| {
        b.extend_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        })
    };
    b.extend_from_slice(b"$MeshFormat\n4.1 1 8\n");
    i32b(&mut b, 1);
    b.extend_from_slice(b"\n$EndMeshFormat\n$Nodes\n");
    // 1 block, 5 nodes, tags 11..15
    for v in [1u64, 5, 11, 15] {
        u64b(&mut b, v);
    }
    i32b(&mut b, 3);
    i32b(&mut b, 1);
    i32b(&mut b, 0);
    u64b(&mut b, 5);
    for t in [11u64, 12, 13, 14, 15] {
        u64b(&mut b, t);
    }
    for p in BIPYRAMID {
        for c in p {
            f64b(&mut b, c);
        }
    }
    b.extend_from_slice(b"\n$EndNodes\n$Elements\n");
    // 2 blocks: one line (type 1), two tets (type 4)
    for v in [2u64, 3, 1, 3] {
        u64b(&mut b, v);
    }
    i32b(&mut b, 1);
    i32b(&mut b, 1);
    i32b(&mut b, 1);
    u64b(&mut b, 1);
    for v in [1u64, 11, 12] {
        u64b(&mut b, v);
    }
    i32b(&mut b, 3);
    i32b(&mut b, 1);
    i32b(&mut b, 4);
    u64b(&mut b, 2);
    for v in [2u64, 11, 12, 13, 14, 3, 11, 13, 12, 15] {
        u64b(&mut b, v);
    }
    b.extend_from_slice(b"\n$EndElements\n");
    b
}

#[test]
fn sample_msh41_binary_both_byte_orders() {
    let d = tmp();
    for big in [false, true] {
        let f = write(d.path(), "b.msh", &msh41_binary(big));
        let (m, rep) = io::read_mesh_with_report(&f).unwrap();
        assert_bipyramid(&m);
        assert_eq!(rep.format, "gmsh 4.1 binary");
        assert_eq!(rep.ignored_elements, 1);
        assert_eq!(rep.validation.inverted_fixed, 0);
    }
}

#[test]
fn sample_msh22_binary() {
    let mut b = Vec::new();
    b.extend_from_slice(b"$MeshFormat\n2.2 1 8\n");
    b.extend_from_slice(&1i32.to_le_bytes());
    b.extend_from_slice(b"\n$EndMeshFormat\n$Nodes\n5\n");
    for (i, p) in BIPYRAMID.iter().enumerate() {
        b.extend_from_slice(&(i as i32 + 1).to_le_bytes());
        for c in p {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    b.extend_from_slice(b"\n$EndNodes\n$Elements\n2\n");
    // One block header: type 4, 2 elements, 2 tags.
    for v in [4i32, 2, 2, 1, 0, 0, 1, 2, 3, 4, 2, 0, 0, 1, 2, 3, 5] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(b"\n$EndElements\n");
    let d = tmp();
    let f = write(d.path(), "b22.msh", &b);
    let (m, rep) = io::read_mesh_with_report(&f).unwrap();
    assert_bipyramid(&m);
    assert_eq!(rep.format, "gmsh 2.2 binary");
    assert_eq!(rep.validation.inverted_fixed, 1);
}

const VTK3: &str = "# vtk DataFile Version 3.0
bipyramid
ASCII
DATASET UNSTRUCTURED_GRID
POINTS 5 double
0 0 0  1 0 0  0 1 0
0 0 1  0 0 -1
CELLS 4 17
4 0 1 2 3
4 0 2 1 4
3 0 1 2
2 0 1
CELL_TYPES 4
10
10
5
3
POINT_DATA 5
SCALARS t float 1
LOOKUP_TABLE default
0 1 2 3 4
";

#[test]
fn sample_vtk_legacy_ascii_v3_and_v51() {
    let d = tmp();
    let f = write(d.path(), "a.vtk", VTK3.as_bytes());
    let (m, rep) = io::read_mesh_with_report(&f).unwrap();
    assert_bipyramid(&m);
    assert_eq!(rep.ignored_elements, 2);
    let v51 = "# vtk DataFile Version 5.1
bipyramid
ASCII
DATASET UNSTRUCTURED_GRID
FIELD FieldData 1
TIME 1 1 double
0.5
POINTS 5 float
0 0 0 1 0 0 0 1 0 0 0 1 0 0 -1
CELLS 3 8
OFFSETS vtktypeint64
0 4 8
CONNECTIVITY vtktypeint64
0 1 2 3 0 2 1 4
CELL_TYPES 2
10
10
";
    let f = write(d.path(), "b.vtk", v51.as_bytes());
    assert_bipyramid(&io::read_mesh(&f).unwrap());
}

#[test]
fn sample_vtk_legacy_binary() {
    let mut b =
        b"# vtk DataFile Version 3.0\nbin\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 double\n"
            .to_vec();
    for p in BIPYRAMID {
        for c in p {
            b.extend_from_slice(&c.to_be_bytes());
        }
    }
    b.extend_from_slice(b"\nCELLS 2 10\n");
    for v in [4i32, 0, 1, 2, 3, 4, 0, 1, 2, 4] {
        b.extend_from_slice(&v.to_be_bytes());
    }
    b.extend_from_slice(b"\nCELL_TYPES 2\n");
    for v in [10i32, 10] {
        b.extend_from_slice(&v.to_be_bytes());
    }
    b.push(b'\n');
    let d = tmp();
    let f = write(d.path(), "bin.vtk", &b);
    let (m, rep) = io::read_mesh_with_report(&f).unwrap();
    assert_bipyramid(&m);
    assert_eq!(rep.validation.inverted_fixed, 1);
}

/// Standard base64 (with padding), written here independently of the reader's decoder.
fn b64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for ch in data.chunks(3) {
        let v = (ch[0] as u32) << 16
            | (*ch.get(1).unwrap_or(&0) as u32) << 8
            | *ch.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= ch.len() {
                s.push(A[((v >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

fn vtu_arrays() -> (Vec<u8>, Vec<u8>, Vec<u8>, Vec<u8>) {
    let pts: Vec<u8> = BIPYRAMID
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let conn: Vec<u8> = [0i64, 1, 2, 3, 0, 2, 1, 4, 0, 1]
        .iter()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let offs: Vec<u8> = [4i32, 8, 10].iter().flat_map(|c| c.to_le_bytes()).collect();
    let types = vec![10u8, 10, 3];
    (pts, conn, offs, types)
}

fn vtu_doc(header: &str, arrays: [String; 4], appended: &[u8]) -> Vec<u8> {
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<!-- sample -->\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"{header}\">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"5\" NumberOfCells=\"3\">\n<PointData></PointData>\n<Points>\n{}\n</Points>\n<Cells>\n{}\n{}\n{}\n</Cells>\n</Piece>\n</UnstructuredGrid>\n",
        arrays[0], arrays[1], arrays[2], arrays[3]
    )
    .into_bytes();
    s.extend_from_slice(appended);
    s.extend_from_slice(b"</VTKFile>\n");
    s
}

#[test]
fn sample_vtu_ascii_binary_appended() {
    let d = tmp();
    let (pts, conn, offs, types) = vtu_arrays();
    let tags = [
        "type=\"Float64\" NumberOfComponents=\"3\"",
        "type=\"Int64\" Name=\"connectivity\"",
        "type=\"Int32\" Name=\"offsets\"",
        "type=\"UInt8\" Name=\"types\"",
    ];
    let data = [&pts, &conn, &offs, &types];
    // ascii
    let ascii = [
        "0 0 0 1 0 0 0 1 0 0 0 1 0 0 -1",
        "0 1 2 3 0 2 1 4 0 1",
        "4 8 10",
        "10 10 3",
    ];
    let arr: [String; 4] = std::array::from_fn(|k| {
        format!(
            "<DataArray {} format=\"ascii\">\n{}\n</DataArray>",
            tags[k], ascii[k]
        )
    });
    let f = write(d.path(), "a.vtu", &vtu_doc("UInt32", arr, b""));
    let (m, rep) = io::read_mesh_with_report(&f).unwrap();
    assert_bipyramid(&m);
    assert_eq!(rep.ignored_elements, 1);
    // inline binary, UInt32 header: header and data encoded separately (VTK's way) …
    let arr: [String; 4] = std::array::from_fn(|k| {
        let h = (data[k].len() as u32).to_le_bytes();
        format!(
            "<DataArray {} format=\"binary\">\n{}{}\n</DataArray>",
            tags[k],
            b64(&h),
            b64(data[k])
        )
    });
    let f = write(d.path(), "b.vtu", &vtu_doc("UInt32", arr, b""));
    assert_bipyramid(&io::read_mesh(&f).unwrap());
    // … and together, UInt64 header.
    let arr: [String; 4] = std::array::from_fn(|k| {
        let mut h = (data[k].len() as u64).to_le_bytes().to_vec();
        h.extend_from_slice(data[k]);
        format!(
            "<DataArray {} format=\"binary\">{}</DataArray>",
            tags[k],
            b64(&h)
        )
    });
    let f = write(d.path(), "c.vtu", &vtu_doc("UInt64", arr, b""));
    assert_bipyramid(&io::read_mesh(&f).unwrap());
    // appended raw, UInt64 header
    let mut blob = Vec::new();
    let mut offsets = [0usize; 4];
    for k in 0..4 {
        offsets[k] = blob.len();
        blob.extend_from_slice(&(data[k].len() as u64).to_le_bytes());
        blob.extend_from_slice(data[k]);
    }
    let arr: [String; 4] = std::array::from_fn(|k| {
        format!(
            "<DataArray {} format=\"appended\" offset=\"{}\"/>",
            tags[k], offsets[k]
        )
    });
    let mut app = b"<AppendedData encoding=\"raw\">\n_".to_vec();
    app.extend_from_slice(&blob);
    app.extend_from_slice(b"\n</AppendedData>\n");
    let f = write(d.path(), "d.vtu", &vtu_doc("UInt64", arr, &app));
    assert_bipyramid(&io::read_mesh(&f).unwrap());
    // appended base64, UInt32 header; offsets count encoded characters
    let mut text = String::new();
    let mut offsets = [0usize; 4];
    for k in 0..4 {
        offsets[k] = text.len();
        let mut h = (data[k].len() as u32).to_le_bytes().to_vec();
        h.extend_from_slice(data[k]);
        text.push_str(&b64(&h));
    }
    let arr: [String; 4] = std::array::from_fn(|k| {
        format!(
            "<DataArray {} format=\"appended\" offset=\"{}\"></DataArray>",
            tags[k], offsets[k]
        )
    });
    let app = format!("<AppendedData encoding=\"base64\">_{text}</AppendedData>\n");
    let f = write(d.path(), "e.vtu", &vtu_doc("UInt32", arr, app.as_bytes()));
    assert_bipyramid(&io::read_mesh(&f).unwrap());
}

#[test]
fn sample_tetgen_one_and_zero_based() {
    let d = tmp();
    let node = "# bipyramid\n5 3 1 1\n1 0 0 0 7.5 1\n2 1 0 0 7.5 1\n3 0 1 0 7.5 1\n4 0 0 1 7.5 1\n5 0 0 -1 7.5 0\n";
    let ele = "2 4 1\n# tets\n1 1 2 3 4 0\n2 1 3 2 5 0\n";
    write(d.path(), "b.node", node.as_bytes());
    let f = write(d.path(), "b.ele", ele.as_bytes());
    assert_bipyramid(&io::read_mesh(&f).unwrap());
    // Reading by the .node path works too; 0-based ids and 10-node tets (corners kept).
    let node0 = "5 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n4 0 0 -1\n";
    let ele0 = "2 10 0\n0 0 1 2 3 0 0 0 0 0 0\n1 0 2 1 4 0 0 0 0 0 0\n";
    let f = write(d.path(), "z.node", node0.as_bytes());
    write(d.path(), "z.ele", ele0.as_bytes());
    assert_bipyramid(&io::read_mesh(&f).unwrap());
    // 2D (Triangle) files give a TriMesh.
    let n2 = "4 2 0 0\n1 0 0\n2 1 0\n3 1 1\n4 0 1\n";
    let e2 = "2 3 0\n1 1 2 3\n2 1 4 3\n";
    let f = write(d.path(), "q.node", n2.as_bytes());
    write(d.path(), "q.ele", e2.as_bytes());
    let t = io::read_tri_mesh(&f).unwrap();
    assert_eq!(t.tris.len(), 2);
    assert!((t.area() - 1.0).abs() < 1e-15);
    assert!((0..2).all(|e| t.tri_area(e) > 0.0));
}

const MEDIT: &str = "MeshVersionFormatted 2
# a comment
Dimension
3
Vertices
5
0 0 0 1
1 0 0 1
0 1 0 1
0 0 1 1
0 0 -1 2
Edges
1
1 2 0
Triangles
1
1 2 3 5
Tetrahedra
2
1 2 3 4 1
1 3 2 5 1
Corners
1
1
End
";

#[test]
fn sample_medit() {
    let d = tmp();
    let f = write(d.path(), "m.mesh", MEDIT.as_bytes());
    let (m, rep) = io::read_mesh_with_report(&f).unwrap();
    assert_bipyramid(&m);
    // one edge + one triangle
    assert_eq!(rep.ignored_elements, 2);
}

#[test]
fn raw_parsers_agree_on_bytes() {
    // The byte-level entry points used by the fuzz targets give the same RawMesh as the path.
    let a: RawMesh = msh::parse_msh(MSH41.as_bytes(), &p("x.msh")).unwrap();
    assert_eq!(a.nodes.len(), 5);
    assert_eq!(a.tets.len(), 2);
    assert_eq!(a.tris.len(), 1);
    let b = vtk::parse_vtk(VTK3.as_bytes(), &p("x.vtk")).unwrap();
    assert_eq!((b.tets.len(), b.tris.len(), b.ignored_elements), (2, 1, 1));
    let c = medit::parse_medit(MEDIT.as_bytes(), &p("x.mesh")).unwrap();
    assert_eq!((c.tets.len(), c.tris.len(), c.ignored_elements), (2, 1, 1));
    let t = tetgen::parse_tetgen(
        b"4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n",
        &p("x.node"),
        b"1 4 0\n1 1 2 3 4\n",
        &p("x.ele"),
    )
    .unwrap();
    assert_eq!(t.tets, vec![[0, 1, 2, 3]]);
}

// ------------------------------------------------------------------ bad inputs

fn read_err(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let f = write(dir, name, bytes);
    err_string(io::read_mesh(&f))
}

#[test]
fn bad_msh_inputs() {
    let d = tmp();
    let dp = d.path();
    let path = |n: &str| dp.join(n).display().to_string();
    // Truncated inside $Nodes.
    let cut = &MSH22[..MSH22.find("40 0 0 1").unwrap()];
    assert_eq!(
        read_err(dp, "t.msh", cut.as_bytes()),
        format!(
            "{}:14: unexpected end of file, expected node tag",
            path("t.msh")
        )
    );
    // Element refers to a node tag that does not exist.
    let bad = MSH22.replace("3 4 2 1 1 10 20 30 40", "3 4 2 1 1 10 20 30 77");
    assert_eq!(
        read_err(dp, "u.msh", bad.as_bytes()),
        format!(
            "{}:21: element 3: node tag 77 is not defined",
            path("u.msh")
        )
    );
    // Wrong node count in the header.
    let bad = MSH22.replace("$Nodes\n6\n", "$Nodes\n5\n");
    assert_eq!(
        read_err(dp, "c.msh", bad.as_bytes()),
        format!(
            "{}:15: expected $EndNodes, found '50' (wrong counts in the section?)",
            path("c.msh")
        )
    );
    // Not a Gmsh file.
    assert_eq!(
        read_err(dp, "h.msh", b"solid cube\nfacet normal 0 0 1\n"),
        format!(
            "{}:1: expected a section header like $Nodes, found 'solid'",
            path("h.msh")
        )
    );
    assert_eq!(
        read_err(dp, "h2.msh", b"$Nodes\n0\n$EndNodes\n"),
        format!(
            "{}:1: not a Gmsh file: it must begin with $MeshFormat",
            path("h2.msh")
        )
    );
    // Unsupported version.
    assert_eq!(
        read_err(dp, "v.msh", b"$MeshFormat\n3.0 0 8\n$EndMeshFormat\n"),
        format!(
            "{}:2: unsupported MSH version '3.0' (2.2 and 4.1 are supported)",
            path("v.msh")
        )
    );
    // Truncated binary: the node block announces more bytes than are left.
    let b = msh41_binary(false);
    let cut = &b[..b.len() / 2];
    let e = read_err(dp, "tb.msh", cut);
    assert!(
        e.contains("binary nodes: 5 records of 32 bytes do not fit"),
        "{e}"
    );
    // 4.1: a block holds more nodes than the header announces.
    let bad = MSH41.replace("2 5 3 9\n", "2 4 3 9\n");
    assert_eq!(
        read_err(dp, "k.msh", bad.as_bytes()),
        format!(
            "{}:14: node block of 4 nodes: with 1 already read, more than the 4 announced in the header",
            path("k.msh")
        )
    );
    // NaN coordinate.
    let bad = MSH22.replace("30 0 1 0", "30 0 nan 0");
    assert_eq!(
        read_err(dp, "n.msh", bad.as_bytes()),
        format!(
            "{}:12: node 30: coordinate is not finite (NaN)",
            path("n.msh")
        )
    );
    // A file with nodes but no tets is an empty mesh.
    let e = read_err(
        dp,
        "e.msh",
        b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n1\n1 0 0 0\n$EndNodes\n$Elements\n1\n1 15 0 1\n$EndElements\n",
    );
    assert_eq!(
        e,
        format!(
            "empty mesh: {}: no tetrahedra (1 nodes, 0 triangles, 1 other elements)",
            path("e.msh")
        )
    );
}

#[test]
fn bad_paths_and_extensions() {
    let d = tmp();
    let f = write(d.path(), "x.stp", b"ISO-10303-21;");
    assert_eq!(
        err_string(io::read_mesh(&f)),
        format!(
            "{}: unsupported mesh format (expected one of: .msh, .vtk, .vtu, .node/.ele, .mesh)",
            f.display()
        )
    );
    // .node without its .ele
    let f = write(
        d.path(),
        "lonely.node",
        b"4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n",
    );
    let e = err_string(io::read_mesh(&f));
    assert!(
        e.starts_with(&format!("{}: ", d.path().join("lonely.ele").display())),
        "{e}"
    );
    // A missing file names itself.
    let e = err_string(io::read_mesh(&d.path().join("nope.msh")));
    assert!(e.contains("nope.msh"), "{e}");
}

#[test]
fn bad_vtk_vtu_inputs() {
    let d = tmp();
    let dp = d.path();
    let path = |n: &str| dp.join(n).display().to_string();
    // NaN coordinate in VTK legacy.
    let bad = VTK3.replace("0 0 1  0 0 -1", "0 0 1  nan 0 -1");
    assert_eq!(
        read_err(dp, "n.vtk", bad.as_bytes()),
        format!(
            "{}:5: point 4: coordinate is not finite (NaN)",
            path("n.vtk")
        )
    );
    // Index out of range in VTK legacy.
    let bad = VTK3.replace("4 0 2 1 4", "4 0 2 1 9");
    assert_eq!(
        read_err(dp, "r.vtk", bad.as_bytes()),
        format!(
            "{}:8: cell 1: node index 9 out of range (5 points)",
            path("r.vtk")
        )
    );
    // Other dataset kinds are refused.
    let bad = VTK3.replace("UNSTRUCTURED_GRID", "POLYDATA");
    assert_eq!(
        read_err(dp, "p.vtk", bad.as_bytes()),
        format!(
            "{}:4: DATASET POLYDATA: only UNSTRUCTURED_GRID is supported",
            path("p.vtk")
        )
    );
    // Bad header.
    assert_eq!(
        read_err(dp, "h.vtk", b"hello\n"),
        format!(
            "{}:1: not a legacy VTK file: line 1 must be '# vtk DataFile Version x.y'",
            path("h.vtk")
        )
    );
    // Truncated cell list.
    let cut = &VTK3[..VTK3.find("3 0 1 2").unwrap()];
    assert_eq!(
        read_err(dp, "t.vtk", cut.as_bytes()),
        format!(
            "{}:11: unexpected end of file, expected cell list",
            path("t.vtk")
        )
    );
    // VTU: compressed, index out of range, invalid base64, missing array.
    let m = valid_cube(1, 1.0, 0.0);
    let f = dp.join("ok.vtu");
    vtu::write_vtu(&f, &m, &[], &[]).unwrap();
    let ok = std::fs::read_to_string(&f).unwrap();
    let bad = ok.replace(
        "header_type=\"UInt64\"",
        "header_type=\"UInt64\" compressor=\"vtkLZ4DataCompressor\"",
    );
    assert_eq!(
        read_err(dp, "z.vtu", bad.as_bytes()),
        format!(
            "{}:2: compressor vtkLZ4DataCompressor is not supported (only vtkZLibDataCompressor); write it uncompressed or with zlib",
            path("z.vtu")
        )
    );
    let bad = ok.replacen("\n0 1 3 7\n", "\n0 1 3 8\n", 1);
    assert_ne!(bad, ok);
    let e = read_err(dp, "r.vtu", bad.as_bytes());
    assert!(
        e.ends_with("piece 0: cell 0: node index 8 out of range (piece has 8 points)"),
        "{e}"
    );
    let (pts, ..) = vtu_arrays();
    let arr = [
        format!(
            "<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"binary\">!!{}</DataArray>",
            b64(&pts)
        ),
        String::new(),
        String::new(),
        String::new(),
    ];
    let e = read_err(dp, "b.vtu", &vtu_doc("UInt32", arr, b""));
    assert!(e.ends_with("points: invalid base64"), "{e}");
    let bad = ok.replace("Name=\"types\"", "Name=\"kinds\"");
    let e = read_err(dp, "m.vtu", bad.as_bytes());
    assert!(
        e.ends_with("piece 0: <Cells> lacks the 'types' array"),
        "{e}"
    );
    // Binary header announcing more bytes than present.
    let arr = [
        format!(
            "<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"binary\">{}</DataArray>",
            b64(&[&1000u32.to_le_bytes()[..], &pts[..16]].concat())
        ),
        String::new(),
        String::new(),
        String::new(),
    ];
    let e = read_err(dp, "h.vtu", &vtu_doc("UInt32", arr, b""));
    assert!(
        e.ends_with("points: header announces 1000 bytes but only 16 are present"),
        "{e}"
    );
}

#[test]
fn bad_tetgen_medit_inputs() {
    let d = tmp();
    let dp = d.path();
    let path = |n: &str| dp.join(n).display().to_string();
    // TetGen: more points than the header says.
    write(
        dp,
        "w.node",
        b"3 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n",
    );
    let f = write(dp, "w.ele", b"1 4 0\n1 1 2 3 4\n");
    assert_eq!(
        err_string(io::read_mesh(&f)),
        format!(
            "{}:5: unexpected '4' after the 3 points announced in the header (wrong count?)",
            path("w.node")
        )
    );
    // TetGen: element refers to a missing point.
    write(
        dp,
        "m.node",
        b"4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n",
    );
    let f = write(dp, "m.ele", b"1 4 0\n1 1 2 3 5\n");
    assert_eq!(
        err_string(io::read_mesh(&f)),
        format!(
            "{}:2: element 1: node id 5 is not in the .node file",
            path("m.ele")
        )
    );
    // MEDIT: vertex index out of range, unknown keyword, bad header.
    let bad = MEDIT.replace("1 3 2 5 1\n", "1 3 2 6 1\n");
    assert_eq!(
        read_err(dp, "r.mesh", bad.as_bytes()),
        format!(
            "{}:21: tetrahedron 2: vertex index 6 out of range 1..=5",
            path("r.mesh")
        )
    );
    let bad = MEDIT.replace("Corners", "Blobs");
    assert_eq!(
        read_err(dp, "k.mesh", bad.as_bytes()),
        format!("{}:22: unknown keyword 'Blobs'", path("k.mesh"))
    );
    assert_eq!(
        read_err(dp, "h.mesh", b"Vertices\n0\n"),
        format!(
            "{}:1: not a MEDIT file: expected MeshVersionFormatted, found 'Vertices'",
            path("h.mesh")
        )
    );
}

fn tet_mesh(nodes: &[[f64; 3]], tets: &[[usize; 4]]) -> TetMesh {
    TetMesh {
        nodes: nodes.to_vec(),
        tets: tets.to_vec(),
    }
}

#[test]
fn validation_errors_name_the_element_or_node() {
    let unit = [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    // Empty.
    assert_eq!(
        err_string(validate_tet_mesh(&mut TetMesh::default())),
        "empty mesh: mesh has no nodes"
    );
    assert_eq!(
        err_string(validate_tet_mesh(&mut tet_mesh(&unit, &[]))),
        "empty mesh: mesh has no tetrahedra"
    );
    // Index out of range.
    assert_eq!(
        err_string(validate_tet_mesh(&mut tet_mesh(
            &unit,
            &[[0, 1, 2, 3], [0, 1, 2, 4]]
        ))),
        "element 1: node index 4 out of range (mesh has 4 nodes)"
    );
    // NaN coordinate on a referenced node.
    let mut nan = unit;
    nan[2][1] = f64::NAN;
    assert_eq!(
        err_string(validate_tet_mesh(&mut tet_mesh(&nan, &[[0, 1, 2, 3]]))),
        "node 2: coordinate is not finite (NaN)"
    );
    // Degenerate: coplanar nodes, and a repeated node.
    let flat = [
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 1e-14],
    ];
    let e = err_string(validate_tet_mesh(&mut tet_mesh(&flat, &[[0, 1, 2, 3]])));
    assert!(e.starts_with("element 0: degenerate (volume "), "{e}");
    assert_eq!(
        err_string(validate_tet_mesh(&mut tet_mesh(
            &unit,
            &[[0, 1, 2, 3], [0, 1, 1, 3]]
        ))),
        "element 1: degenerate (volume 0e0, relative 0e0)"
    );
    // Inverted and inconsistent: a second tet folded back onto the first across their shared
    // face (0,1,2): both on the same side, overlapping.
    let fold = [
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.2, 0.2, 0.5],
    ];
    assert_eq!(
        err_string(validate_tet_mesh(&mut tet_mesh(
            &fold,
            &[[0, 1, 2, 3], [0, 2, 1, 4]]
        ))),
        "element 1: inverted (elements 0 and 1 lie on the same side of their shared face \
         (0, 1, 2) and overlap; orientation cannot be made consistent)"
    );
    // Face shared by three tets.
    let three = [
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [0.1, 0.1, 2.0],
    ];
    assert_eq!(
        err_string(validate_tet_mesh(&mut tet_mesh(
            &three,
            &[[0, 1, 2, 3], [0, 2, 1, 4], [0, 1, 2, 5]]
        ))),
        "boundary not a closed manifold: face (0, 1, 2) is shared by 3 elements (0, 1, 2)"
    );
    // Two tets sharing only an edge (0,1): the edge has 4 boundary faces.
    let edge = [
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, -1.0],
    ];
    assert_eq!(
        err_string(validate_tet_mesh(&mut tet_mesh(&edge, &[[0, 1, 2, 3], [0, 1, 4, 5]]))),
        "boundary not a closed manifold: boundary edge (0, 1) is shared by 4 boundary faces, expected 2"
    );
    // Two tets sharing only a vertex: edge-manifold, but not vertex-manifold.
    let vert = [
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [-1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, -1.0],
    ];
    assert_eq!(
        err_string(validate_tet_mesh(&mut tet_mesh(
            &vert,
            &[[0, 1, 2, 3], [0, 4, 5, 6]]
        ))),
        "boundary not a closed manifold: boundary node 0 is not manifold: its 6 boundary faces \
         form more than one fan (the solid touches itself at this node)"
    );
}

#[test]
fn validation_fixes_every_inverted_tet_and_drops_unused_nodes() {
    // All tets of a jittered cube inverted (two nodes swapped), plus an unused node in front.
    let good = valid_cube(3, 1.0, 0.2);
    let mut m = good.clone();
    m.nodes.insert(0, [9.0, 9.0, 9.0]);
    for t in m.tets.iter_mut() {
        *t = [t[1] + 1, t[0] + 1, t[2] + 1, t[3] + 1];
    }
    let rep = validate_tet_mesh(&mut m).unwrap();
    assert_eq!(rep.inverted_fixed, good.tets.len());
    assert_eq!(rep.unreferenced_dropped, 1);
    assert_eq!(rep.node_map[0], None);
    assert_eq!(rep.node_map[1], Some(0));
    assert_eq!(m.nodes, good.nodes);
    assert!((0..m.tets.len()).all(|e| m.tet_volume(e) > 0.0));
    assert!((m.volume() - 1.0).abs() < 1e-12);
    // Only some inverted: each fixed, counted.
    let mut m = good.clone();
    for t in m.tets.iter_mut().step_by(3) {
        t.swap(2, 3);
    }
    let rep = validate_tet_mesh(&mut m).unwrap();
    assert_eq!(rep.inverted_fixed, good.tets.len().div_ceil(3));
    assert!(rep.min_relative_volume > 1e-3);
}

#[test]
fn vtu_appended_offsets_may_not_alias() {
    // Two pieces whose points both point at the same appended bytes: a small file must not be
    // able to expand into an arbitrarily large mesh, so aliasing is refused.
    let (pts, conn, offs, types) = vtu_arrays();
    let data = [&pts, &conn, &offs, &types];
    let mut blob = Vec::new();
    let mut off = [0usize; 4];
    for k in 0..4 {
        off[k] = blob.len();
        blob.extend_from_slice(&(data[k].len() as u32).to_le_bytes());
        blob.extend_from_slice(data[k]);
    }
    let piece = format!(
        "<Piece NumberOfPoints=\"5\" NumberOfCells=\"3\"><Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" offset=\"{}\"/></Points><Cells><DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\"{}\"/><DataArray type=\"Int32\" Name=\"offsets\" format=\"appended\" offset=\"{}\"/><DataArray type=\"UInt8\" Name=\"types\" format=\"appended\" offset=\"{}\"/></Cells></Piece>\n",
        off[0], off[1], off[2], off[3]
    );
    let mut doc = format!(
        "<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid>\n{piece}{piece}</UnstructuredGrid>\n<AppendedData encoding=\"raw\">_"
    )
    .into_bytes();
    doc.extend_from_slice(&blob);
    doc.extend_from_slice(b"</AppendedData></VTKFile>");
    let e = err_string(vtu::parse_vtu(&doc, &p("alias.vtu")));
    assert_eq!(
        e,
        "alias.vtu:3: points: appended arrays overlap (offsets reuse the same data)"
    );
    // One piece alone reads fine.
    let mut one = format!(
        "<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid>\n{piece}</UnstructuredGrid>\n<AppendedData encoding=\"raw\">_"
    )
    .into_bytes();
    one.extend_from_slice(&blob);
    one.extend_from_slice(b"</AppendedData></VTKFile>");
    let raw = vtu::parse_vtu(&one, &p("one.vtu")).unwrap();
    assert_eq!((raw.nodes.len(), raw.tets.len()), (5, 2));
}

#[test]
fn msh41_parametric_nodes_unknown_types_and_comments() {
    // Parametric node block on a curve (x y z u), an element type this reader does not know
    // (skipped in ASCII), a $Comments section before $MeshFormat, CRLF line ends.
    let text = "$Comments\nmade by hand\n$EndComments\n$MeshFormat\n4.1 0 8\n$EndMeshFormat\n\
$Nodes\n2 5 1 5\n1 1 1 1\n1\n0 0 0 0.5\n3 1 0 4\n2\n3\n4\n5\n1 0 0\n0 1 0\n0 0 1\n0 0 -1\n$EndNodes\n\
$Elements\n2 3 1 3\n3 1 4 2\n1 1 2 3 4\n2 1 3 2 5\n2 2 99 1\n3 1 2 3 4 5 6 7\n$EndElements\n"
        .replace('\n', "\r\n");
    let d = tmp();
    let (m, rep) = io::read_mesh_with_report(&write(d.path(), "p.msh", text.as_bytes())).unwrap();
    assert_bipyramid(&m);
    assert_eq!(rep.ignored_elements, 1);
}

#[test]
fn read_tri_mesh_requires_a_planar_mesh() {
    let d = tmp();
    let f = write(d.path(), "t.msh", MSH22.as_bytes());
    // MSH22 has one triangle, in z = 0: planar, read as 2D.
    let t = io::read_tri_mesh(&f).unwrap();
    assert_eq!(t.tris.len(), 1);
    assert!((t.area() - 0.5).abs() < 1e-15);
    let bad = MSH22.replace("5 2 2 0 2 10 20 30", "5 2 2 0 2 10 20 40");
    let f = write(d.path(), "u.msh", bad.as_bytes());
    let e = err_string(io::read_tri_mesh(&f));
    assert!(
        e.ends_with("node 4: z = 1 differs from z = 0; a 2D mesh must be planar"),
        "{e}"
    );
    // A tet mesh file without triangles is empty as a 2D mesh.
    let f = write(d.path(), "v.vtk", VTK3.as_bytes());
    assert_eq!(io::read_tri_mesh(&f).unwrap().tris.len(), 1);
    let e = err_string(io::read_tri_mesh(&write(
        d.path(),
        "w.mesh",
        MEDIT.replace("Triangles\n1\n1 2 3 5\n", "").as_bytes(),
    )));
    assert!(
        e.contains("no triangles (5 nodes, 2 tets, 1 other elements)"),
        "{e}"
    );
}

/// VTK's zlib layout for one array: header [#blocks, block size, last size, compressed sizes…]
/// and the zlib streams of `block`-byte pieces of `data`.
fn zlib_blocks(data: &[u8], block: usize) -> (Vec<u8>, Vec<u8>) {
    use std::io::Write;
    let pieces: Vec<&[u8]> = data.chunks(block).collect();
    let mut comp = Vec::new();
    let mut sizes = Vec::new();
    for p in &pieces {
        let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        e.write_all(p).unwrap();
        let c = e.finish().unwrap();
        sizes.push(c.len() as u32);
        comp.extend_from_slice(&c);
    }
    let last = pieces.last().map_or(0, |p| p.len()) as u32;
    let mut h = Vec::new();
    for v in [pieces.len() as u32, block as u32, last]
        .into_iter()
        .chain(sizes)
    {
        h.extend_from_slice(&v.to_le_bytes());
    }
    (h, comp)
}

#[test]
fn sample_vtu_zlib_compressed() {
    let d = tmp();
    let (pts, conn, offs, types) = vtu_arrays();
    let data = [&pts, &conn, &offs, &types];
    let tags = [
        "type=\"Float64\" NumberOfComponents=\"3\"",
        "type=\"Int64\" Name=\"connectivity\"",
        "type=\"Int32\" Name=\"offsets\"",
        "type=\"UInt8\" Name=\"types\"",
    ];
    let zdoc = |arr: [String; 4], app: &[u8]| {
        let s = String::from_utf8(vtu_doc("UInt32", arr, b"")).unwrap();
        let s = s.replacen(
            "header_type=",
            "compressor=\"vtkZLibDataCompressor\" header_type=",
            1,
        );
        let mut b = s.strip_suffix("</VTKFile>\n").unwrap().as_bytes().to_vec();
        b.extend_from_slice(app);
        b.extend_from_slice(b"</VTKFile>\n");
        b
    };
    // Inline binary: header and blocks base64-encoded separately; 32-byte blocks, so the
    // 120-byte points array spans 4 blocks with a short last one.
    let arr: [String; 4] = std::array::from_fn(|k| {
        let (h, c) = zlib_blocks(data[k], 32);
        format!(
            "<DataArray {} format=\"binary\">{}{}</DataArray>",
            tags[k],
            b64(&h),
            b64(&c)
        )
    });
    let f = write(d.path(), "z.vtu", &zdoc(arr, b""));
    assert_bipyramid(&io::read_mesh(&f).unwrap());
    // Appended raw.
    let mut blob = Vec::new();
    let mut off = [0usize; 4];
    for k in 0..4 {
        off[k] = blob.len();
        let (h, c) = zlib_blocks(data[k], 40);
        blob.extend_from_slice(&h);
        blob.extend_from_slice(&c);
    }
    let arr: [String; 4] = std::array::from_fn(|k| {
        format!(
            "<DataArray {} format=\"appended\" offset=\"{}\"/>",
            tags[k], off[k]
        )
    });
    let mut app = b"<AppendedData encoding=\"raw\">_".to_vec();
    app.extend_from_slice(&blob);
    app.extend_from_slice(b"</AppendedData>");
    let f = write(d.path(), "zr.vtu", &zdoc(arr, &app));
    assert_bipyramid(&io::read_mesh(&f).unwrap());
    // Appended base64.
    let mut text = String::new();
    for k in 0..4 {
        off[k] = text.len();
        let (h, c) = zlib_blocks(data[k], 1 << 15);
        text.push_str(&b64(&h));
        text.push_str(&b64(&c));
    }
    let arr: [String; 4] = std::array::from_fn(|k| {
        format!(
            "<DataArray {} format=\"appended\" offset=\"{}\"/>",
            tags[k], off[k]
        )
    });
    let app = format!("<AppendedData encoding=\"base64\">_{text}</AppendedData>");
    let f = write(d.path(), "zb.vtu", &zdoc(arr, app.as_bytes()));
    assert_bipyramid(&io::read_mesh(&f).unwrap());

    // A "zip bomb" header (1 block announced as 4 GB from 12 bytes) and a corrupt stream.
    let mut bomb = Vec::new();
    for v in [1u32, u32::MAX, u32::MAX, 12] {
        bomb.extend_from_slice(&v.to_le_bytes());
    }
    bomb.extend_from_slice(&[0x78, 0x9c, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]);
    let one = |blk: &[u8]| {
        let arr = [
            format!(
                "<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"binary\">{}</DataArray>",
                b64(blk)
            ),
            String::new(),
            String::new(),
            String::new(),
        ];
        zdoc(arr, b"")
    };
    let e = read_err(d.path(), "bomb.vtu", &one(&bomb));
    assert!(
        e.ends_with("points: 4294967295 uncompressed bytes announced for 12 compressed bytes: impossible for zlib"),
        "{e}"
    );
    bomb[4..12].copy_from_slice(&[100, 0, 0, 0, 100, 0, 0, 0]);
    let e = read_err(d.path(), "corrupt.vtu", &one(&bomb));
    assert!(e.contains("points: compressed block 0: "), "{e}");
}

/// A small in-CI fuzz (cargo fuzz itself is not run by CI): thousands of seeded random mutants
/// of every sample file — bytes flipped, inserted, deleted, digits changed, truncated — go
/// through every reader and, when parsed, validation and boundary extraction. Any panic fails
/// the test; every outcome must be `Ok` or a `MeshError` with a non-empty message.
#[test]
fn mutated_samples_never_panic() {
    let mut seeds: Vec<(&str, Vec<u8>)> = vec![
        ("msh", MSH22.as_bytes().to_vec()),
        ("msh", MSH41.as_bytes().to_vec()),
        ("msh", msh41_binary(false)),
        ("vtk", VTK3.as_bytes().to_vec()),
        ("mesh", MEDIT.as_bytes().to_vec()),
        (
            "tetgen",
            b"5 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n4 0 0 -1\n\x002 4 0\n0 0 1 2 3\n1 0 2 1 4\n"
                .to_vec(),
        ),
    ];
    let m = valid_cube(1, 1.0, 0.0);
    let d = tmp();
    let f = d.path().join("c.vtu");
    vtu::write_vtu(&f, &m, &[], &[]).unwrap();
    seeds.push(("vtu", std::fs::read(&f).unwrap()));
    let mut s: u64 = 0x2545F4914F6CDD1D;
    let mut rnd = move |n: usize| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % n.max(1) as u64) as usize
    };
    let interesting: &[&[u8]] = &[
        b"0",
        b"-1",
        b"99999999999",
        b"nan",
        b"\n",
        b" ",
        b"$",
        b"<",
        b"\"",
        b"=",
        b"4",
        b"1e308",
        b"\0",
    ];
    let mut parsed = 0;
    for (kind, seed) in &seeds {
        for _ in 0..1500 {
            let mut b = seed.clone();
            for _ in 0..1 + rnd(4) {
                let at = rnd(b.len() + 1);
                match rnd(5) {
                    0 if at < b.len() => b[at] ^= 1 << rnd(8),
                    1 => {
                        let ins = interesting[rnd(interesting.len())];
                        b.splice(at..at, ins.iter().copied());
                    }
                    2 if at < b.len() => {
                        let n = rnd(8).min(b.len() - at);
                        b.drain(at..at + n);
                    }
                    3 => b.truncate(at),
                    _ if at < b.len() && b[at].is_ascii_digit() => b[at] = b'0' + rnd(10) as u8,
                    _ => {}
                }
            }
            let path = p(&format!("mutant.{kind}"));
            let raw = match *kind {
                "msh" => msh::parse_msh(&b, &path),
                "vtk" => vtk::parse_vtk(&b, &path),
                "vtu" => vtu::parse_vtu(&b, &path),
                "mesh" => medit::parse_medit(&b, &path),
                _ => {
                    let cut = b.iter().position(|&c| c == 0).unwrap_or(b.len() / 2);
                    let ele = &b[(cut + 1).min(b.len())..];
                    tetgen::parse_tetgen(&b[..cut], &path, ele, &path)
                }
            };
            match raw {
                Ok(raw) => {
                    parsed += 1;
                    match io::raw_to_tet_mesh(raw, &path) {
                        Ok((mesh, _)) => {
                            let bd = boundary(&mesh);
                            assert_eq!(bd.nodes.len(), bd.normals.len());
                        }
                        Err(e) => assert!(!e.to_string().is_empty()),
                    }
                }
                Err(e) => assert!(e.to_string().starts_with("mutant."), "{e}"),
            }
        }
    }
    // The mutations are mild enough that some mutants still parse.
    assert!(parsed > 100, "only {parsed} mutants parsed");
}

#[test]
fn writers_are_atomic_and_name_the_path_on_failure() {
    let d = tmp();
    let m = valid_cube(1, 1.0, 0.0);
    // Overwrite an existing file: the result is complete, no temporary file is left behind.
    let f = d.path().join("m.msh");
    std::fs::write(&f, b"old").unwrap();
    msh::write_msh(&f, &m).unwrap();
    vtu::write_vtu(&d.path().join("m.vtu"), &m, &[], &[]).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, vec!["m.msh", "m.vtu"]);
    same_mesh(&m, &io::read_mesh(&f).unwrap(), 0.0);
    // A missing folder is an I/O error naming the target.
    let bad = d.path().join("no/such/dir/x.vtu");
    let e = err_string(vtu::write_vtu(&bad, &m, &[], &[]));
    assert!(e.starts_with(&bad.display().to_string()), "{e}");
}
