//! The bad-input catalogue (issue #14): every command, each case exiting 2 with a message that
//! names what is wrong (the flag, key, file and line, element or node), and leaving no output
//! file behind (`--json` is given to every case).
mod support;
use support::{assert_exit2_nothing_written, bin};

/// Input files the cases refer to (written into the case's directory).
const FILES: &[(&str, &str)] = &[
    (
        "open.stl",
        "solid c\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid c\n",
    ),
    ("badidx.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"),
    (
        "short.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n",
    ),
    (
        "nan.msh",
        "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 nan\n$EndNodes\n$Elements\n1\n1 4 0 1 2 3 4\n$EndElements\n",
    ),
    (
        "idx.msh",
        "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n$Elements\n1\n1 4 0 1 2 3 7\n$EndElements\n",
    ),
    (
        "flat.msh",
        "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 1 1 0\n$EndNodes\n$Elements\n1\n1 4 0 1 2 3 4\n$EndElements\n",
    ),
    ("junk.vtu", "not a mesh\n"),
    ("type.toml", "radius = \"big\"\n"),
    ("unknown.toml", "colour = 1\n"),
    ("both.toml", "[body]\nobject = \"tomato\"\nmesh = \"x.msh\"\n"),
    ("engine.toml", "[engine]\nbogus = 1\n"),
    ("mu.toml", "mu = -1\n"),
    ("sq_unknown.toml", "example = \"disc\"\nbogus = 2\n"),
    (
        "sq_poly.toml",
        "shape = { shape = \"polygon\", vertices = [[0,0],[1,0]] }\n",
    ),
    (
        "g2_3comp.toml",
        "[[contact]]\nposition = [0.0, 0.0, 5.0]\nnormal = [1.0, 0.0]\nmu = 0.5\n",
    ),
    (
        "g2_zero_normal.toml",
        "[[contact]]\nposition = [0.0, 0.0]\nnormal = [0.0, 0.0]\nmu = 0.5\n[[contact]]\nposition = [1.0, 0.0]\nnormal = [-1.0, 0.0]\nmu = 0.5\n",
    ),
    (
        "g3_mu.toml",
        "[[contact]]\nposition = [0.0, 0.0, 0.0]\nnormal = [1.0, 0.0, 0.0]\nmu = -0.5\n",
    ),
    ("poly.txt", "x^2 +\n"),
];

/// `(arguments, what stderr must contain)`.
const CASES: &[(&[&str], &str)] = &[
    // mesh
    (&["mesh", "--object", "banana"], "unknown object 'banana'"),
    (
        &["mesh", "--object", "tomato", "--edge", "-1"],
        "--edge -1: the edge length must be finite and > 0",
    ),
    (&["mesh", "--object", "tomato", "--edge", "0"], "--edge 0:"),
    (
        &["mesh", "--object", "tomato", "--edge", "nan"],
        "--edge NaN:",
    ),
    (
        &["mesh", "--object", "tomato", "--nodes", "0"],
        "node count 0 must be at least 4",
    ),
    (
        &[
            "mesh",
            "--shape",
            "frustum",
            "--bottom-radius",
            "-1",
            "--top-radius",
            "0.02",
            "--height",
            "0.03",
        ],
        "bottom radius = -1 m",
    ),
    (
        &["mesh", "--mesh", "open.stl"],
        "open.stl: boundary not a closed manifold",
    ),
    (
        &["mesh", "--mesh", "badidx.obj"],
        "badidx.obj:4: face refers to vertex 9",
    ),
    (
        &["mesh", "--mesh", "short.ply"],
        "short.ply:11: file ends while reading vertex 2",
    ),
    (
        &["mesh", "--mesh", "nan.msh"],
        "nan.msh:9: node 4: coordinate is not finite",
    ),
    (
        &["mesh", "--mesh", "idx.msh"],
        "idx.msh:13: element 1: node tag 7 is not defined",
    ),
    (&["mesh", "--mesh", "flat.msh"], "element 0: degenerate"),
    (
        &["mesh", "--mesh", "junk.vtu"],
        "junk.vtu:1: not a VTK XML file",
    ),
    (
        &["mesh", "--mesh", "missing.msh"],
        "missing.msh: No such file",
    ),
    (
        &["mesh", "--mesh", "open.stl", "--units", "furlong"],
        "unknown unit \"furlong\"",
    ),
    (
        &["mesh", "--mesh", "open.stl", "--scale", "-2"],
        "scale = -2: the scale factor must be finite and > 0",
    ),
    (
        &["mesh", "--object", "tomato", "--units", "mm"],
        "--units/--scale apply to a --mesh file",
    ),
    (
        &["mesh", "--object", "tomato", "-o", "out.xyz"],
        "out.xyz: unsupported output format",
    ),
    // static
    (
        &["static", "--object", "tomato", "--young", "-1"],
        "Young's modulus E = -1 Pa",
    ),
    (
        &["static", "--object", "tomato", "--young", "0"],
        "Young's modulus E = 0 Pa",
    ),
    (
        &["static", "--object", "tomato", "--poisson", "0.5"],
        "Poisson's ratio ν = 0.5",
    ),
    (
        &["static", "--object", "tomato", "--poisson", "-1.5"],
        "Poisson's ratio ν = -1.5",
    ),
    (
        &["static", "--object", "tomato", "--density", "0"],
        "density ρ = 0 kg/m³",
    ),
    (
        &["static", "--object", "tomato", "--density", "-5"],
        "density ρ = -5 kg/m³",
    ),
    (
        &["static", "--object", "tomato", "--density", "1e300"],
        "the result is not finite",
    ),
    (
        &["static", "--object", "tomato", "--fix", "z<-1"],
        "--fix \"z<-1\" selects no node of tomato",
    ),
    (
        &["static", "--object", "tomato", "--fix", "q<1"],
        "expected a coordinate x, y or z at position 1",
    ),
    (
        &["static", "--object", "tomato", "--fix", "z<<1"],
        "expected a finite number (m) at position 3",
    ),
    (
        &["static", "--object", "tomato", "--fix-nodes", "999999"],
        "--fix-nodes: node 999999 out of range",
    ),
    (
        &["static", "--object", "tomato", "--load", "0:0,0"],
        "2 force components, need 3",
    ),
    (
        &["static", "--object", "tomato", "--load", "999999:0,0,1"],
        "--load: node 999999 out of range",
    ),
    (
        &["static", "--object", "tomato", "--load", "0:0,0,nan"],
        "component \"nan\" is not a finite number",
    ),
    (
        &["static", "--object", "tomato", "--g", "-9.8"],
        "--g -9.8: the gravitational acceleration",
    ),
    (
        &["static", "--object", "tomato", "--solver", "magic"],
        "unknown linear solver \"magic\"",
    ),
    (
        &["static", "--object", "tomato", "-o", "out.msh"],
        "-o out.msh: the output must be a .vtu file",
    ),
    (
        &["static", "--object", "tomato", "--edge", "0.5"],
        "region f < 0 is empty or much thinner than the edge length 0.5 m",
    ),
    (
        &["static", "--mesh", "idx.msh"],
        "idx.msh:13: element 1: node tag 7",
    ),
    (
        &["static", "--object", "tomato", "--mesh", "idx.msh"],
        "cannot be used with",
    ),
    // rest-shape
    (
        &["rest-shape", "--object", "tomato", "--max-iter", "0"],
        "max_iterations must be ≥ 1",
    ),
    (
        &["rest-shape", "--object", "tomato", "--fix-nodes", "999999"],
        "--fix-nodes: node 999999 out of range",
    ),
    (
        &["rest-shape", "--object", "tomato", "--solver", "magic"],
        "invalid value 'magic' for '--solver",
    ),
    (
        &["rest-shape", "--object", "tomato", "-o", "out.xyz"],
        "-o out.xyz: the output must be a .vtu or .msh file",
    ),
    (
        &[
            "rest-shape",
            "--experiment",
            "gelatin-flip",
            "--object",
            "tomato",
        ],
        "do not give --mesh or --object",
    ),
    // pickup
    (&["pickup", "--object", "banana"], "unknown object 'banana'"),
    (
        &["pickup", "--radius", "-0.01"],
        "radius = -0.01: must be finite and > 0 (m)",
    ),
    (&["pickup", "--radius", "0"], "radius = 0:"),
    (&["pickup", "--refine", "9"], "refine = 9: at most 3 levels"),
    (
        &["pickup", "--mu", "-0.1"],
        "mu = -0.1: a friction coefficient must be finite and ≥ 0",
    ),
    (&["pickup", "--mu-finger", "nan"], "mu_finger = NaN"),
    (
        &["pickup", "--step", "0"],
        "step = 0: must be finite and > 0 (m)",
    ),
    (
        &["pickup", "--tilt", "95"],
        "tilt = 95: must be between −80 and 80 degrees",
    ),
    (&["pickup", "--lift-height", "-1"], "lift_height = -1"),
    (&["pickup", "--margin-cap", "0"], "margin_cap = 0"),
    (
        &["pickup", "--margin-slip", "-0.001"],
        "margin_slip = -0.001",
    ),
    (&["pickup", "--max-strain", "0"], "max_strain = 0"),
    (
        &["pickup", "--orientation", "1,0"],
        "--orientation: expected 3 comma-separated numbers, got 2",
    ),
    (
        &["pickup", "--orientation", "0,0,0"],
        "must be a finite non-zero direction",
    ),
    (
        &["pickup", "--rest-facet", "100000"],
        "rest_facet = 100000: the body has",
    ),
    (&["pickup", "--height", "-0.01"], "height = -0.01"),
    (
        &["pickup", "--height", "5"],
        "the grip axis must cross the object",
    ),
    (&["pickup", "--edge", "1e-9"], "is too small for the domain"),
    (
        &["pickup", "--scenario", "type.toml"],
        "invalid type: string \"big\", expected f64",
    ),
    (
        &["pickup", "--scenario", "unknown.toml"],
        "unknown field `colour`",
    ),
    (
        &["pickup", "--scenario", "both.toml"],
        "give either a mesh file or a built-in object, not both",
    ),
    (
        &["pickup", "--scenario", "engine.toml"],
        "unknown field `bogus`",
    ),
    (
        &["pickup", "--scenario", "mu.toml"],
        "mu = -1: a friction coefficient",
    ),
    (
        &["pickup", "--scenario", "missing.toml"],
        "reading missing.toml",
    ),
    (
        &["pickup", "--mesh", "missing.stl"],
        "missing.stl: No such file",
    ),
    (
        &["pickup", "--mesh", "open.stl"],
        "open.stl: boundary not a closed manifold",
    ),
    (
        &[
            "pickup",
            "--object",
            "tomato",
            "--density",
            "900",
            "--weight",
            "1",
        ],
        "cannot be used with",
    ),
    // squeeze2d
    (
        &["squeeze2d", "--object", "banana"],
        "unknown example 'banana'",
    ),
    (
        &["squeeze2d", "--mu", "-1"],
        "mu = -1 must be finite and ≥ 0",
    ),
    (
        &["squeeze2d", "--young", "0"],
        "young = 0 must be finite and > 0",
    ),
    (&["squeeze2d", "--thickness", "0"], "thickness = 0"),
    (&["squeeze2d", "--finger-size", "-1"], "finger_size = -1"),
    (&["squeeze2d", "--edge", "-1"], "edge = -1"),
    (
        &["squeeze2d", "--finger", "square"],
        "--finger square: expected flat or round",
    ),
    (
        &["squeeze2d", "--mode", "sideways"],
        "--mode sideways: expected given, pure or stable",
    ),
    (
        &["squeeze2d", "--contacts", "1,2,3"],
        "--contacts: expected 4 comma-separated numbers, got 3",
    ),
    (
        &["squeeze2d", "--direction", "0,0,0,0"],
        "direction must not be zero",
    ),
    (
        &["squeeze2d", "--scenario", "sq_unknown.toml"],
        "unknown field `bogus`",
    ),
    (
        &["squeeze2d", "--scenario", "sq_poly.toml"],
        "a polygon needs at least 3 vertices, got 2",
    ),
    // grasp2d / grasp3d
    (
        &["grasp2d", "g2_3comp.toml"],
        "invalid length 3, expected 2 components",
    ),
    (
        &["grasp2d", "g2_zero_normal.toml"],
        "contact 0: normal is zero",
    ),
    (&["grasp2d", "missing.toml"], "reading missing.toml"),
    (
        &["grasp2d", "--example", "nope"],
        "invalid value 'nope' for '--example",
    ),
    (
        &["grasp3d", "g3_mu.toml"],
        "contact 0: friction coefficient must be finite and ≥ 0, got -0.5",
    ),
    // homotopy
    (&["homotopy", "x^^2"], "parse error at line 1, column 3"),
    (
        &["homotopy", "--file", "poly.txt"],
        "in poly.txt: parse error at line 1, column 6",
    ),
    (
        &["homotopy", "x + y"],
        "1 equation in 2 unknowns: the system must be square",
    ),
    (
        &["homotopy", "x^2 - 1", "--tol", "2"],
        "--tol 2 must lie in (0, 1)",
    ),
    (
        &["homotopy", "--file", "missing.txt"],
        "reading missing.txt",
    ),
    // contact
    (
        &["contact", "indent", "--radius=-1"],
        "--radius -1 must be > 0 (m)",
    ),
    (
        &["contact", "indent", "--young=0"],
        "block material: invalid material",
    ),
    // study: values are checked, and other studies' flags refused, before any case runs
    (
        &["study", "convergence", "--objects", "tomato,banana"],
        "unknown object 'banana'",
    ),
    (
        &["study", "convergence", "--edges", "-1"],
        "--edges: every edge length must be finite and > 0",
    ),
    (
        &["study", "young-vs-work", "--young", "-5"],
        "--young: every modulus must be finite and > 0",
    ),
    (
        &["study", "table-2.1", "--objects", "tomato"],
        "--objects applies to `study convergence` only",
    ),
    (
        &["study", "table-2.1", "--young", "1e4"],
        "--young applies to `study young-vs-work` only",
    ),
];

#[test]
fn every_bad_input_exits_2_naming_it_and_writes_nothing() {
    assert!(CASES.len() >= 60, "the catalogue has {} cases", CASES.len());
    let keep: Vec<&str> = FILES.iter().map(|(n, _)| *n).collect();
    for (args, needle) in CASES {
        let dir = tempfile::tempdir().unwrap();
        for (name, text) in FILES {
            std::fs::write(dir.path().join(name), text).unwrap();
        }
        let out = bin()
            .args(*args)
            .args(["--json", "out.json"])
            .current_dir(dir.path())
            .output()
            .unwrap();
        // name the case in any failure
        std::panic::catch_unwind(|| assert_exit2_nothing_written(&out, needle, dir.path(), &keep))
            .unwrap_or_else(|_| panic!("case {args:?}"));
    }
}
