//! Pictures of a deformed planar body squeezed by fingers: the triangles (deformed, light
//! grey), the contact nodes coloured by mode (stick green, slip red), the finger outlines
//! (segments or circles) and the finger-force arrows, drawn to scale with equal axes. PNG or
//! SVG by the file extension.

use crate::ReportError;
use plotters::prelude::*;
use std::path::Path;

/// A finger's outline in its current position.
#[derive(Debug, Clone, PartialEq)]
pub enum FingerOutline {
    /// A flat finger: the segment between two points (m).
    Segment([(f64, f64); 2]),
    /// A round finger: centre and radius (m).
    Circle((f64, f64), f64),
}

/// A contact node of the picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactMark {
    /// Deformed position (m).
    pub position: (f64, f64),
    /// Sticking (green) or slipping (red).
    pub stick: bool,
}

/// The picture.
#[derive(Debug, Clone, PartialEq)]
pub struct SqueezePicture {
    /// Title above the drawing.
    pub title: String,
    /// Deformed triangles (m).
    pub triangles: Vec<[(f64, f64); 3]>,
    /// Fingers.
    pub fingers: Vec<FingerOutline>,
    /// Contact nodes.
    pub contacts: Vec<ContactMark>,
    /// Force arrows `(point, force)`: finger forces at the centres of their segments (N).
    pub arrows: Vec<((f64, f64), (f64, f64))>,
    /// Pixel size (default 800 × 800).
    pub size: (u32, u32),
}

impl SqueezePicture {
    /// An empty picture.
    pub fn new(title: &str) -> Self {
        SqueezePicture {
            title: title.into(),
            triangles: vec![],
            fingers: vec![],
            contacts: vec![],
            arrows: vec![],
            size: (800, 800),
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        let mut grow = |p: (f64, f64)| {
            if p.0.is_finite() && p.1.is_finite() {
                x0 = x0.min(p.0);
                x1 = x1.max(p.0);
                y0 = y0.min(p.1);
                y1 = y1.max(p.1);
            }
        };
        for t in &self.triangles {
            t.iter().for_each(|p| grow(*p));
        }
        for f in &self.fingers {
            match f {
                FingerOutline::Segment(s) => s.iter().for_each(|p| grow(*p)),
                FingerOutline::Circle(c, r) => {
                    grow((c.0 - r, c.1 - r));
                    grow((c.0 + r, c.1 + r));
                }
            }
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
        }
        // Arrows are scaled to the body's extent, then the view grows to hold their tails.
        let ext0 = (x1 - x0).max(y1 - y0).max(1e-12);
        let fmax = self
            .arrows
            .iter()
            .map(|a| a.1 .0.hypot(a.1 .1))
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max);
        let scale = if fmax > 0.0 { 0.25 * ext0 / fmax } else { 0.0 };
        for (p, f) in &self.arrows {
            let tail = (p.0 - scale * f.0, p.1 - scale * f.1);
            if tail.0.is_finite() && tail.1.is_finite() {
                x0 = x0.min(tail.0);
                x1 = x1.max(tail.0);
                y0 = y0.min(tail.1);
                y1 = y1.max(tail.1);
            }
        }
        let ext = (x1 - x0).max(y1 - y0).max(1e-12);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let half = 0.58 * ext;
        let (title_h, margin, xl, yl) = (40u32, 15u32, 40u32, 60u32);
        let (top, body) = root.split_vertically(title_h);
        top.draw(&Text::new(
            self.title.clone(),
            (margin as i32, 10),
            ("sans-serif", 20).into_font(),
        ))
        .map_err(|e| e.to_string())?;
        let (w, h) = body.dim_in_pixel();
        let pw = w.saturating_sub(2 * margin + yl).max(1) as f64;
        let ph = h.saturating_sub(2 * margin + xl).max(1) as f64;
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
        let fill = RGBColor(215, 222, 232);
        let edge = RGBColor(150, 160, 175);
        chart
            .draw_series(
                self.triangles
                    .iter()
                    .map(|t| Polygon::new(t.to_vec(), fill.filled())),
            )
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(self.triangles.iter().map(|t| {
                let mut v = t.to_vec();
                v.push(t[0]);
                PathElement::new(v, edge.stroke_width(1))
            }))
            .map_err(|e| e.to_string())?;
        let finger = RGBColor(60, 60, 60);
        for f in &self.fingers {
            match f {
                FingerOutline::Segment(s) => {
                    chart
                        .draw_series([PathElement::new(s.to_vec(), finger.stroke_width(4))])
                        .map_err(|e| e.to_string())?;
                }
                FingerOutline::Circle(c, r) => {
                    let pts: Vec<(f64, f64)> = (0..=120)
                        .map(|i| {
                            let t = 2.0 * std::f64::consts::PI * i as f64 / 120.0;
                            (c.0 + r * t.cos(), c.1 + r * t.sin())
                        })
                        .collect();
                    chart
                        .draw_series([PathElement::new(pts, finger.stroke_width(3))])
                        .map_err(|e| e.to_string())?;
                }
            }
        }
        let (stick, slip) = (RGBColor(0, 150, 60), RGBColor(210, 30, 30));
        chart
            .draw_series(self.contacts.iter().map(|c| {
                Circle::new(
                    c.position,
                    4,
                    if c.stick {
                        stick.filled()
                    } else {
                        slip.filled()
                    },
                )
            }))
            .map_err(|e| e.to_string())?;
        for (p, f) in &self.arrows {
            let v = (scale * f.0, scale * f.1);
            // Drawn ending at the point: the finger pushes the body.
            let from = (p.0 - v.0, p.1 - v.1);
            let segs = crate::diagram::arrow_segments(from, v, 0.03 * ext);
            if segs.is_empty() {
                continue;
            }
            chart
                .draw_series(
                    segs.into_iter()
                        .map(|sg| PathElement::new(sg, BLUE.stroke_width(3))),
                )
                .map_err(|e| e.to_string())?;
            chart
                .draw_series([Text::new(
                    format!("{:.3} N", f.0.hypot(f.1)),
                    (from.0 - 0.02 * ext, from.1 + 0.04 * ext),
                    ("sans-serif", 15).into_font(),
                )])
                .map_err(|e| e.to_string())?;
        }
        let legend = [("stick", stick), ("slip", slip)];
        for (i, (name, col)) in legend.iter().enumerate() {
            let at = (cx - 0.95 * hx, cy + (0.92 - 0.07 * i as f64) * hy);
            chart
                .draw_series([Circle::new(at, 5, col.filled())])
                .map_err(|e| e.to_string())?;
            chart
                .draw_series([Text::new(
                    name.to_string(),
                    (at.0 + 0.04 * hx, at.1 + 0.02 * hy),
                    ("sans-serif", 15).into_font(),
                )])
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())
    }

    /// Writes the picture to `path`; `.svg` gives SVG, anything else PNG. Atomic.
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        crate::plot::write_chart(self, path)
    }
}

impl crate::plot::Chart for SqueezePicture {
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
    fn writes_png_and_svg_with_content() {
        let mut p = SqueezePicture::new("test");
        p.triangles = vec![[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]];
        p.fingers = vec![
            FingerOutline::Segment([(-0.1, -0.5), (-0.1, 1.5)]),
            FingerOutline::Circle((2.0, 0.5), 0.5),
        ];
        p.contacts = vec![ContactMark {
            position: (0.0, 0.5),
            stick: true,
        }];
        p.arrows = vec![((0.0, 0.5), (1.0, 0.0))];
        let dir = std::env::temp_dir().join(format!("sg_planar_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for ext in ["png", "svg"] {
            let f = dir.join(format!("p.{ext}"));
            p.write(&f).unwrap();
            assert!(std::fs::metadata(&f).unwrap().len() > 1000);
        }
        let svg = std::fs::read_to_string(dir.join("p.svg")).unwrap();
        assert!(
            svg.contains("0.000 N") || svg.contains("1.000 N"),
            "arrow label missing"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
