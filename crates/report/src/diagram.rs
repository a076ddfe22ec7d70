//! Planar force diagrams like the thesis's Fig. 2.1: the object outline, the contact points,
//! the edges of each friction cone, the contact-force arrows and the external ("third")
//! forces, drawn to scale with equal axes. PNG or SVG by the file extension, with the bundled
//! DejaVu Sans font (no system font library).

use crate::ReportError;
use plotters::prelude::*;
use std::path::Path;
/// The object's outline.
#[derive(Debug, Clone, PartialEq)]
pub enum Outline {
    /// A circle (the §2.2.1 disc).
    Circle {
        /// Centre (m).
        center: (f64, f64),
        /// Radius (m).
        radius: f64,
    },
    /// A closed polygon through these vertices (m).
    Polygon(Vec<(f64, f64)>),
}

/// One contact of the diagram.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagramContact {
    /// Contact point (m).
    pub position: (f64, f64),
    /// Unit inward normal.
    pub normal: (f64, f64),
    /// Friction coefficient (cone half-angle arctan μ).
    pub mu: f64,
    /// Contact force on the object (N), if solved.
    pub force: Option<(f64, f64)>,
    /// Whether the force lies on the cone boundary (drawn with a marker).
    pub active: bool,
    /// Label, e.g. "f1".
    pub label: String,
}

/// An external force of the diagram.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagramLoad {
    /// Point of application (m).
    pub point: (f64, f64),
    /// Force (N).
    pub force: (f64, f64),
    /// Label, e.g. "f3".
    pub label: String,
}

/// A force diagram; forces are drawn from their points of application, scaled so that the
/// largest is 45 % of the drawing's extent.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceDiagram {
    /// Title above the drawing.
    pub title: String,
    /// Object outline, if any.
    pub outline: Option<Outline>,
    /// Contacts.
    pub contacts: Vec<DiagramContact>,
    /// External forces.
    pub loads: Vec<DiagramLoad>,
    /// Pixel size (default 700 × 700).
    pub size: (u32, u32),
}

/// The polylines of an arrow from `from` along `vec`: the shaft and a head of length
/// `min(head, 0.4 |vec|)` at ±20° (none for a zero or non-finite vector).
pub(crate) fn arrow_segments(from: (f64, f64), vec: (f64, f64), head: f64) -> Vec<Vec<(f64, f64)>> {
    let tip = (from.0 + vec.0, from.1 + vec.1);
    let len = vec.0.hypot(vec.1);
    if len.is_nan() || len <= 0.0 {
        return vec![];
    }
    let (ux, uy) = (vec.0 / len, vec.1 / len);
    let h = head.min(0.4 * len);
    let (c, s) = (0.35f64.cos(), 0.35f64.sin());
    let back = |sgn: f64| {
        let (rx, ry) = (ux * c - sgn * uy * s, sgn * ux * s + uy * c);
        (tip.0 - h * rx, tip.1 - h * ry)
    };
    vec![vec![from, tip], vec![back(1.0), tip, back(-1.0)]]
}

impl ForceDiagram {
    /// An empty diagram.
    pub fn new(title: &str) -> Self {
        ForceDiagram {
            title: title.into(),
            outline: None,
            contacts: vec![],
            loads: vec![],
            size: (700, 700),
        }
    }

    fn outline_points(&self) -> Vec<(f64, f64)> {
        match &self.outline {
            Some(Outline::Circle { center, radius }) => (0..=200)
                .map(|i| {
                    let t = 2.0 * std::f64::consts::PI * i as f64 / 200.0;
                    (center.0 + radius * t.cos(), center.1 + radius * t.sin())
                })
                .collect(),
            Some(Outline::Polygon(v)) => {
                let mut v = v.clone();
                if let Some(&f) = v.first() {
                    v.push(f);
                }
                v
            }
            None => vec![],
        }
    }

    fn extent(&self) -> ((f64, f64), (f64, f64), f64) {
        let mut pts = self.outline_points();
        pts.extend(self.contacts.iter().map(|c| c.position));
        pts.extend(self.loads.iter().map(|l| l.point));
        let pts: Vec<_> = pts
            .into_iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        if pts.is_empty() {
            return ((-1.0, 1.0), (-1.0, 1.0), 2.0);
        }
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let ext = (x1 - x0).max(y1 - y0).max(1e-9);
        ((x0, x1), (y0, y1), ext)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let ((x0, x1), (y0, y1), ext) = self.extent();
        let fmax = self
            .contacts
            .iter()
            .filter_map(|c| c.force)
            .chain(self.loads.iter().map(|l| l.force))
            .map(|f| f.0.hypot(f.1))
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max);
        let scale = if fmax > 0.0 { 0.45 * ext / fmax } else { 0.0 };
        let cone_len = 0.3 * ext;
        // Equal axes: the title strip, margins and label areas are fixed in pixels, so the
        // plotting area's size is known and the data window gets the same aspect ratio.
        let (title_h, margin, xl, yl) = (40u32, 15u32, 40u32, 55u32);
        let (top, body) = root.split_vertically(title_h);
        top.draw(&Text::new(
            self.title.clone(),
            (margin as i32, 10),
            ("sans-serif", 22).into_font(),
        ))
        .map_err(|e| e.to_string())?;
        let (w, h) = body.dim_in_pixel();
        let pw = w.saturating_sub(2 * margin + yl).max(1) as f64;
        let ph = h.saturating_sub(2 * margin + xl).max(1) as f64;
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        // Room for the arrows: the content's extent on each side of the centre.
        let half = ext;
        let (hx, hy) = if pw >= ph {
            (half * pw / ph, half)
        } else {
            (half, half * ph / pw)
        };
        let mut chart = ChartBuilder::on(&body)
            .margin(margin)
            .x_label_area_size(xl)
            .y_label_area_size(yl)
            .build_cartesian_2d(cx - hx..cx + hx, cy - hy..cy + hy)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .label_style(("sans-serif", 13))
            .light_line_style(WHITE)
            .draw()
            .map_err(|e| e.to_string())?;
        let outline = self.outline_points();
        if !outline.is_empty() {
            chart
                .draw_series(LineSeries::new(outline, BLACK.mix(0.6).stroke_width(2)))
                .map_err(|e| e.to_string())?;
        }
        let cone_colors = [BLUE, RED, GREEN, MAGENTA, CYAN];
        let arrow = |from: (f64, f64), vec: (f64, f64)| arrow_segments(from, vec, 0.04 * ext);
        let text = ("sans-serif", 16).into_font();
        for (i, c) in self.contacts.iter().enumerate() {
            let color = cone_colors[i % cone_colors.len()];
            let (nx, ny) = c.normal;
            let (tx, ty) = (-ny, nx);
            let a = c.mu.atan();
            for sgn in [1.0, -1.0] {
                let d = (
                    nx * a.cos() + sgn * tx * a.sin(),
                    ny * a.cos() + sgn * ty * a.sin(),
                );
                let end = (c.position.0 + cone_len * d.0, c.position.1 + cone_len * d.1);
                chart
                    .draw_series(LineSeries::new(
                        vec![c.position, end],
                        color.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?;
            }
            let marker = if c.active {
                Circle::new(c.position, 6, color.filled())
            } else {
                Circle::new(c.position, 5, color.stroke_width(2))
            };
            chart.draw_series([marker]).map_err(|e| e.to_string())?;
            let mut label_at = (
                c.position.0 - 0.08 * ext * nx,
                c.position.1 - 0.08 * ext * ny,
            );
            if let Some(f) = c.force {
                let v = (scale * f.0, scale * f.1);
                for seg in arrow(c.position, v) {
                    chart
                        .draw_series(LineSeries::new(seg, BLACK.stroke_width(3)))
                        .map_err(|e| e.to_string())?;
                }
                label_at = (
                    c.position.0 + v.0 * 1.05 + 0.02 * ext,
                    c.position.1 + v.1 * 1.05 + 0.02 * ext,
                );
            }
            let label = if c.active {
                format!("{} (on cone edge)", c.label)
            } else {
                c.label.clone()
            };
            chart
                .draw_series([Text::new(label, label_at, text.clone())])
                .map_err(|e| e.to_string())?;
        }
        for l in &self.loads {
            let v = (scale * l.force.0, scale * l.force.1);
            // Drawn ending at the point of application, as a push from outside.
            let from = (l.point.0 - v.0, l.point.1 - v.1);
            for seg in arrow(from, v) {
                chart
                    .draw_series(LineSeries::new(seg, BLACK.stroke_width(3)))
                    .map_err(|e| e.to_string())?;
            }
            chart
                .draw_series([Text::new(
                    l.label.clone(),
                    (from.0, from.1 + 0.05 * ext),
                    text.clone(),
                )])
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())
    }

    /// Writes the diagram to `path`; `.svg` gives SVG, anything else PNG. Atomic.
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        crate::plot::write_chart(self, path)
    }
}

impl crate::plot::Chart for ForceDiagram {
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
        self.draw(root)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_disc_diagram_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let mut d = ForceDiagram::new("disc");
        d.outline = Some(Outline::Circle {
            center: (0.0, 0.0),
            radius: 2.0,
        });
        d.contacts.push(DiagramContact {
            position: (0.0, 2.0),
            normal: (0.0, -1.0),
            mu: 0.8,
            force: Some((0.7, -0.87)),
            active: true,
            label: "f2".into(),
        });
        d.loads.push(DiagramLoad {
            point: (2.0, 0.0),
            force: (-2.0, 0.0),
            label: "f3".into(),
        });
        let svg = dir.path().join("d.svg");
        let png = dir.path().join("d.png");
        d.write(&svg).unwrap();
        d.write(&png).unwrap();
        let s = std::fs::read_to_string(&svg).unwrap();
        assert!(s.contains("<svg") && s.contains("on cone edge"));
        assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    }
}
