//! A rendered picture of a deformed surface: triangles coloured by a scalar (e.g. von Mises
//! stress) with flat shading, point markers (e.g. contact nodes by mode) and spheres (e.g.
//! fingertips), seen orthographically from a direction — so a user sees a grasp without
//! opening ParaView. PNG or SVG by the file extension, bundled font, no system libraries.
//!
//! Hidden surfaces by the painter's algorithm (far to near, back faces culled), which is exact
//! for the closed convex-ish surfaces of fruit and close enough for a picture elsewhere. The
//! spheres are drawn translucent and the markers last, on top of them: a fingertip sits in
//! front of its contact patch from almost every viewpoint, and the patch (its stress, its
//! contact modes) is what the picture is for. A marker behind the surface itself is drawn as
//! a ring, a visible one as a dot with a dark outline.
use crate::plot::{write_chart, Chart};
use crate::ReportError;
use plotters::prelude::*;
use std::path::Path;

/// A point marker; `kind` picks its colour (0 green, 1 red, 2 blue, 3 orange).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// Position (m).
    pub position: [f64; 3],
    /// Colour index.
    pub kind: usize,
}

/// The picture.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceView {
    /// Title above the picture.
    pub title: String,
    /// Surface triangles (outward by the right-hand rule), m.
    pub faces: Vec<[[f64; 3]; 3]>,
    /// One value per triangle (the colour scale spans their range).
    pub values: Vec<f64>,
    /// Markers.
    pub markers: Vec<Marker>,
    /// Legend label of each marker kind.
    pub marker_labels: Vec<String>,
    /// Spheres: centre (m) and radius (m), drawn translucent grey (tessellated, hidden like the
    /// faces; the markers show through them).
    pub spheres: Vec<([f64; 3], f64)>,
    /// Direction from the object toward the viewer (need not be unit).
    pub view_dir: [f64; 3],
    /// Pixel size.
    pub size: (u32, u32),
}

const MARKER_COLORS: [RGBColor; 4] = [
    RGBColor(20, 170, 60),
    RGBColor(220, 30, 30),
    RGBColor(30, 80, 220),
    RGBColor(240, 140, 0),
];

/// Viridis-like colour map on t ∈ [0, 1].
pub fn colormap(t: f64) -> (u8, u8, u8) {
    const C: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (C.len() - 1) as f64;
    let i = (x.floor() as usize).min(C.len() - 2);
    let f = x - i as f64;
    let l = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    (
        l(C[i].0, C[i + 1].0),
        l(C[i].1, C[i + 1].1),
        l(C[i].2, C[i + 1].2),
    )
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    if l > 0.0 {
        [a[0] / l, a[1] / l, a[2] / l]
    } else {
        [0.0, 0.0, 1.0]
    }
}

enum Item {
    Face(usize),
    Ball(usize),
}

/// Opacity of the spheres.
const BALL_ALPHA: f64 = 0.55;

/// Whether a point `q` = (x, y, depth) in view coordinates (depth toward the viewer) lies
/// behind one of the triangles `tris` (each given by its projected corners) by more than `tol`.
fn hidden_behind(q: (f64, f64, f64), tris: &[[(f64, f64, f64); 3]], tol: f64) -> bool {
    tris.iter().any(|t| {
        let [a, b, c] = *t;
        let det = (b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1);
        if det.abs() < 1e-300 {
            return false;
        }
        // barycentric coordinates of q
        let l1 = ((q.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (q.1 - a.1)) / det;
        let l2 = ((b.0 - a.0) * (q.1 - a.1) - (q.0 - a.0) * (b.1 - a.1)) / det;
        let l0 = 1.0 - l1 - l2;
        let eps = -1e-9;
        l0 >= eps && l1 >= eps && l2 >= eps && l0 * a.2 + l1 * b.2 + l2 * c.2 > q.2 + tol
    })
}

/// A sphere as outward triangles (latitude–longitude, 12 × 24).
fn tessellate(c: [f64; 3], r: f64) -> Vec<[[f64; 3]; 3]> {
    let (nl, nm) = (12, 24);
    let p = |i: usize, j: usize| {
        let th = std::f64::consts::PI * i as f64 / nl as f64;
        let ph = 2.0 * std::f64::consts::PI * j as f64 / nm as f64;
        [
            c[0] + r * th.sin() * ph.cos(),
            c[1] + r * th.sin() * ph.sin(),
            c[2] + r * th.cos(),
        ]
    };
    let mut out = Vec::new();
    for i in 0..nl {
        for j in 0..nm {
            let (a, b, cc, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
            if i > 0 {
                out.push([a, b, d]);
            }
            if i + 1 < nl {
                out.push([b, cc, d]);
            }
        }
    }
    out
}

impl SurfaceView {
    /// Writes the picture to `path`; `.svg` gives SVG, anything else PNG. Atomic.
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        if self.values.len() != self.faces.len() {
            return Err(ReportError::Plot {
                path: path.to_path_buf(),
                reason: format!(
                    "{} values for {} faces",
                    self.values.len(),
                    self.faces.len()
                ),
            });
        }
        write_chart(self, path)
    }

    fn basis(&self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let w = unit(self.view_dir);
        let up0 = if w[2].abs() > 0.99 {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        let right = unit(cross(up0, w));
        let up = cross(w, right);
        (right, up, w)
    }
}

impl Chart for SurfaceView {
    fn pixels(&self) -> (u32, u32) {
        self.size
    }

    fn draw_on<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (w_px, h_px) = (self.size.0 as f64, self.size.1 as f64);
        root.draw(&Text::new(
            self.title.clone(),
            (15, 10),
            ("sans-serif", 20).into_font().color(&BLACK),
        ))
        .map_err(e)?;
        let (right, up, w) = self.basis();
        let proj = |p: [f64; 3]| (dot(p, right), dot(p, up), dot(p, w));
        // Screen extent of everything drawn.
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        let mut grow = |x: f64, y: f64, r: f64| {
            x0 = x0.min(x - r);
            x1 = x1.max(x + r);
            y0 = y0.min(y - r);
            y1 = y1.max(y + r);
        };
        for f in &self.faces {
            for p in f {
                let (x, y, _) = proj(*p);
                grow(x, y, 0.0);
            }
        }
        for (c, r) in &self.spheres {
            let (x, y, _) = proj(*c);
            grow(x, y, *r);
        }
        if x0 > x1 {
            return Ok(());
        }
        // Drawing box: left part of the picture, colour bar on the right.
        let (bx0, by0, bx1, by1) = (30.0, 45.0, w_px - 140.0, h_px - 20.0);
        let scale = ((bx1 - bx0) / (x1 - x0).max(1e-300)).min((by1 - by0) / (y1 - y0).max(1e-300));
        let cx = 0.5 * (bx0 + bx1) - scale * 0.5 * (x0 + x1);
        let cy = 0.5 * (by0 + by1) + scale * 0.5 * (y0 + y1);
        let px = |x: f64, y: f64| {
            (
                (cx + scale * x).round() as i32,
                (cy - scale * y).round() as i32,
            )
        };
        let (vmin, vmax) = self
            .values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        let span = if vmax > vmin { vmax - vmin } else { 1.0 };
        let light = unit([w[0] + 0.3 * up[0], w[1] + 0.3 * up[1], w[2] + 0.3 * up[2]]);
        // Painter's order.
        let mut items: Vec<(f64, Item)> = Vec::new();
        // the front faces in view coordinates: what can hide a marker
        let mut front: Vec<[(f64, f64, f64); 3]> = Vec::new();
        for (i, f) in self.faces.iter().enumerate() {
            let n = cross(sub(f[1], f[0]), sub(f[2], f[0]));
            if dot(n, w) <= 0.0 {
                continue;
            }
            let d = (proj(f[0]).2 + proj(f[1]).2 + proj(f[2]).2) / 3.0;
            items.push((d, Item::Face(i)));
            front.push([proj(f[0]), proj(f[1]), proj(f[2])]);
        }
        let balls: Vec<[[f64; 3]; 3]> = self
            .spheres
            .iter()
            .flat_map(|(c, r)| tessellate(*c, *r))
            .collect();
        for (i, f) in balls.iter().enumerate() {
            let n = cross(sub(f[1], f[0]), sub(f[2], f[0]));
            if dot(n, w) <= 0.0 {
                continue;
            }
            let d = (proj(f[0]).2 + proj(f[1]).2 + proj(f[2]).2) / 3.0;
            items.push((d, Item::Ball(i)));
        }
        items.sort_by(|a, b| a.0.total_cmp(&b.0));
        let dot_r = ((w_px.min(h_px)) / 130.0).max(2.0) as i32;
        // a triangle in pixels
        let screen = |f: &[[f64; 3]; 3]| -> Vec<(i32, i32)> {
            f.iter()
                .map(|p| {
                    let (x, y, _) = proj(*p);
                    px(x, y)
                })
                .collect()
        };
        for (_, it) in &items {
            match *it {
                Item::Face(i) => {
                    let f = self.faces[i];
                    let n = unit(cross(sub(f[1], f[0]), sub(f[2], f[0])));
                    let shade = 0.35 + 0.65 * dot(n, light).abs();
                    let (r, g, b) = colormap((self.values[i] - vmin) / span);
                    let s = |c: u8| (c as f64 * shade).round().clamp(0.0, 255.0) as u8;
                    let pts = screen(&f);
                    root.draw(&Polygon::new(pts, RGBColor(s(r), s(g), s(b)).filled()))
                        .map_err(e)?;
                }
                Item::Ball(i) => {
                    let f = balls[i];
                    let n = unit(cross(sub(f[1], f[0]), sub(f[2], f[0])));
                    let g = (110.0 + 120.0 * dot(n, light).abs()).round() as u8;
                    let pts = screen(&f);
                    root.draw(&Polygon::new(
                        pts,
                        RGBColor(g, g, g.saturating_add(10))
                            .mix(BALL_ALPHA)
                            .filled(),
                    ))
                    .map_err(e)?;
                }
            }
        }
        // a ring three pixels wide (plotters' wide strokes of small circles are ragged)
        let ring =
            |root: &DrawingArea<DB, plotters::coord::Shift>, at: (i32, i32), col: RGBColor| {
                for k in 0..2 {
                    root.draw(&Circle::new(at, dot_r - k, col.stroke_width(1)))
                        .map_err(e)?;
                }
                Ok::<(), String>(())
            };
        // Markers last, over the translucent spheres; behind the surface: rings.
        let tol = 1e-3 * (x1 - x0).max(y1 - y0);
        let mut rings = false;
        for m in &self.markers {
            let q = proj(m.position);
            let col = MARKER_COLORS[m.kind % MARKER_COLORS.len()];
            let at = px(q.0, q.1);
            if hidden_behind(q, &front, tol) {
                rings = true;
                ring(&root, at, col)?;
            } else {
                root.draw(&Circle::new(at, dot_r + 1, BLACK.filled()))
                    .map_err(e)?;
                root.draw(&Circle::new(at, dot_r, col.filled()))
                    .map_err(e)?;
            }
        }
        // Colour bar.
        let (cb_x, cb_y0, cb_y1) = (w_px as i32 - 110, 60, h_px as i32 - 160);
        let steps = 64;
        for k in 0..steps {
            let t = k as f64 / (steps - 1) as f64;
            let (r, g, b) = colormap(t);
            let ya = cb_y1 - ((cb_y1 - cb_y0) as f64 * (k as f64 + 1.0) / steps as f64) as i32;
            let yb = cb_y1 - ((cb_y1 - cb_y0) as f64 * k as f64 / steps as f64) as i32;
            root.draw(&Rectangle::new(
                [(cb_x, ya), (cb_x + 20, yb)],
                RGBColor(r, g, b).filled(),
            ))
            .map_err(e)?;
        }
        let font = ("sans-serif", 14).into_font().color(&BLACK);
        for (v, y) in [(vmax, cb_y0), (vmin, cb_y1 - 14)] {
            root.draw(&Text::new(format!("{v:.3e}"), (cb_x + 25, y), font.clone()))
                .map_err(e)?;
        }
        for (k, label) in self.marker_labels.iter().enumerate() {
            let y = h_px as i32 - 140 + 22 * k as i32;
            root.draw(&Circle::new((cb_x + 8, y + 7), dot_r + 1, BLACK.filled()))
                .map_err(e)?;
            root.draw(&Circle::new(
                (cb_x + 8, y + 7),
                dot_r,
                MARKER_COLORS[k % MARKER_COLORS.len()].filled(),
            ))
            .map_err(e)?;
            root.draw(&Text::new(label.clone(), (cb_x + 22, y), font.clone()))
                .map_err(e)?;
        }
        if rings {
            let y = h_px as i32 - 140 + 22 * self.marker_labels.len() as i32;
            ring(&root, (cb_x + 8, y + 7), BLACK)?;
            root.draw(&Text::new("behind", (cb_x + 22, y), font.clone()))
                .map_err(e)?;
        }
        root.present().map_err(e)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_tetrahedron_to_png_and_svg() {
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let faces = vec![
            [p[1], p[2], p[3]],
            [p[0], p[3], p[2]],
            [p[0], p[1], p[3]],
            [p[0], p[2], p[1]],
        ];
        let view = SurfaceView {
            title: "tet".into(),
            faces,
            values: vec![0.0, 1.0, 2.0, 3.0],
            markers: vec![Marker {
                position: p[3],
                kind: 1,
            }],
            marker_labels: vec!["stick".into(), "slip".into()],
            spheres: vec![([1.5, 0.0, 0.0], 0.3)],
            view_dir: [1.0, 1.0, 1.0],
            size: (400, 300),
        };
        let dir = tempfile::tempdir().unwrap();
        view.write(&dir.path().join("t.png")).unwrap();
        view.write(&dir.path().join("t.svg")).unwrap();
        let svg = std::fs::read_to_string(dir.path().join("t.svg")).unwrap();
        // seen from (1, 1, 1) only the slanted face of the tet faces the viewer (three are
        // culled); the sphere adds its front half
        let polys = svg.matches("<polygon").count();
        let ball_front = tessellate([1.5, 0.0, 0.0], 0.3)
            .iter()
            .filter(|f| dot(cross(sub(f[1], f[0]), sub(f[2], f[0])), [1.0, 1.0, 1.0]) > 0.0)
            .count();
        assert_eq!(polys, 1 + ball_front, "{svg}");
        assert_eq!(colormap(0.0), (68, 1, 84));
        assert_eq!(colormap(1.0), (253, 231, 37));
    }

    /// Renders `view` into an RGB buffer and returns the pixel at the middle of the drawing
    /// box (where the centre of the scene's extent lands) and whether the marker colour
    /// `col` occurs within `r` pixels of it.
    fn centre_pixel(view: &SurfaceView, col: RGBColor, r: i64) -> ([u8; 3], bool) {
        crate::plot::register_font();
        let (w, h) = view.size;
        let mut buf = vec![0u8; 3 * (w * h) as usize];
        view.draw_on(BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area())
            .unwrap();
        let (cx, cy) = (
            (0.5 * (30.0 + w as f64 - 140.0)).round() as i64,
            (0.5 * (45.0 + h as f64 - 20.0)).round() as i64,
        );
        let at = |x: i64, y: i64| {
            let k = 3 * (y * w as i64 + x) as usize;
            [buf[k], buf[k + 1], buf[k + 2]]
        };
        let want = [col.0, col.1, col.2];
        let near = (-r..=r).any(|dy| (-r..=r).any(|dx| at(cx + dx, cy + dy) == want));
        (at(cx, cy), near)
    }

    /// Regression (grasp.png): the contact markers under a fingertip were painted over by
    /// the sphere and could not be seen. A marker behind a sphere is drawn on top of it; a
    /// marker behind the surface itself is a ring (its centre keeps the surface's colour).
    #[test]
    fn marker_behind_a_sphere_shows_and_behind_a_face_is_a_ring() {
        let red = MARKER_COLORS[1];
        let mut view = SurfaceView {
            title: String::new(),
            faces: Vec::new(),
            values: Vec::new(),
            markers: vec![Marker {
                position: [0.0, 0.0, -2.0],
                kind: 1,
            }],
            marker_labels: Vec::new(),
            spheres: vec![([0.0, 0.0, 0.0], 1.0)],
            view_dir: [0.0, 0.0, 1.0],
            size: (650, 650),
        };
        let (px, _) = centre_pixel(&view, red, 0);
        assert_eq!(px, [red.0, red.1, red.2], "marker hidden by the sphere");
        // a face in front of both, centred on the same point
        view.faces = vec![[[-3.0, -3.0, 1.5], [3.0, -3.0, 1.5], [0.0, 3.0, 1.5]]];
        view.values = vec![0.0];
        let (px, near) = centre_pixel(&view, red, 5);
        assert_ne!(
            px,
            [red.0, red.1, red.2],
            "marker behind the face drawn filled"
        );
        assert!(near, "no ring for the marker behind the face");
    }
}
