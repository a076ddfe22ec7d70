//! Line plots and horizontal bar charts written as PNG or SVG (chosen by the file extension)
//! with the bundled DejaVu Sans font, so no system font library is needed.

use crate::ReportError;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the bundled font as "sans-serif" for plotters (once per process).
pub(crate) fn register_font() {
    REGISTER.call_once(|| {
        // Registration fails only for an unparsable font; the bundled one is valid.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One named series of `(x, y)` points.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// Draw markers at the points as well as the line.
    pub markers: bool,
}

impl Series {
    /// A line series.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            markers: false,
        }
    }

    /// A line series with point markers.
    pub fn with_markers(mut self) -> Self {
        self.markers = true;
        self
    }
}

/// A 2D line chart.
#[derive(Debug, Clone)]
pub struct LinePlot {
    /// Title above the chart.
    pub title: String,
    /// x-axis label (with unit).
    pub x_label: String,
    /// y-axis label (with unit).
    pub y_label: String,
    /// The data.
    pub series: Vec<Series>,
    /// Pixel size (default 800 × 600).
    pub size: (u32, u32),
}

impl LinePlot {
    /// A new empty chart.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        LinePlot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            size: (800, 600),
        }
    }

    /// Adds a series.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let pts = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x0 > x1 {
            return ((0.0, 1.0), (0.0, 1.0));
        }
        let pad = |a: f64, b: f64| {
            let d = if b > a {
                0.05 * (b - a)
            } else {
                a.abs().max(1.0) * 0.05
            };
            (a - d, b + d)
        };
        (pad(x0, x1), pad(y0, y1))
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, s) in self.series.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            if s.markers {
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                    .map_err(|e| e.to_string())?;
            }
        }
        if self.series.len() > 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())
    }

    /// Writes the chart to `path`; `.svg` gives SVG, anything else PNG. Atomic.
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        write_chart(self, path)
    }
}

impl Chart for LinePlot {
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

/// A colour class of a [`BarPlot`]: what bars of this colour mean (the legend entry).
#[derive(Debug, Clone, PartialEq)]
pub struct BarClass {
    /// Legend label.
    pub label: String,
    /// Fill colour, RGB.
    pub rgb: (u8, u8, u8),
}

/// One bar of a [`BarPlot`].
#[derive(Debug, Clone, PartialEq)]
pub struct Bar {
    /// Label beside the bar (on the category axis).
    pub label: String,
    /// Length of the bar from zero; `None` (or a non-finite value) draws no bar, only the note:
    /// a result that is not a number, such as a solver breakdown, is never shown as a length.
    pub value: Option<f64>,
    /// Index into [`BarPlot::classes`]: the bar's colour.
    pub class: usize,
    /// Text written at the end of the bar (or at zero when there is no bar), e.g. the value.
    pub note: Option<String>,
}

/// A horizontal bar chart: one bar per category from top to bottom, coloured by class, with an
/// optional vertical reference line (e.g. a cap) and a legend of the classes used.
#[derive(Debug, Clone, PartialEq)]
pub struct BarPlot {
    /// Title above the chart.
    pub title: String,
    /// Label of the value axis (with unit).
    pub value_label: String,
    /// The bars, drawn from top to bottom.
    pub bars: Vec<Bar>,
    /// Colour classes; a bar whose class is out of range is drawn grey.
    pub classes: Vec<BarClass>,
    /// A vertical line at this value with its legend label.
    pub reference: Option<(f64, String)>,
    /// Pixel size (default 1000 × 500, the right-hand 240 pixels for the legend).
    pub size: (u32, u32),
}

impl BarPlot {
    /// A new chart without bars.
    pub fn new(title: &str, value_label: &str, classes: Vec<BarClass>) -> Self {
        BarPlot {
            title: title.into(),
            value_label: value_label.into(),
            bars: Vec::new(),
            classes,
            reference: None,
            size: (1000, 500),
        }
    }

    /// Adds a bar.
    pub fn bar(mut self, b: Bar) -> Self {
        self.bars.push(b);
        self
    }

    /// Draws a vertical reference line at `value`, labelled `label` in the legend.
    pub fn reference(mut self, value: f64, label: &str) -> Self {
        self.reference = Some((value, label.into()));
        self
    }

    /// Writes the chart to `path`; `.svg` gives SVG, anything else PNG. Atomic.
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        write_chart(self, path)
    }

    fn value(b: &Bar) -> Option<f64> {
        b.value.filter(|v| v.is_finite())
    }

    fn color(&self, class: usize) -> RGBColor {
        self.classes
            .get(class)
            .map_or(RGBColor(150, 150, 150), |c| {
                RGBColor(c.rgb.0, c.rgb.1, c.rgb.2)
            })
    }
}

/// Width of a [`BarPlot`]'s legend column, pixels.
const LEGEND_PX: i32 = 240;

impl Chart for BarPlot {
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
        let n = self.bars.len().max(1);
        let reference = self.reference.as_ref().filter(|r| r.0.is_finite());
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for v in self
            .bars
            .iter()
            .filter_map(Self::value)
            .chain(reference.map(|r| r.0))
        {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if hi <= lo {
            hi = lo + 1.0;
        }
        // room on the right for the notes at the bars' ends
        let span = hi - lo;
        let (x0, x1) = (
            lo - if lo < 0.0 { 0.05 * span } else { 0.0 },
            hi + 0.3 * span,
        );
        let label_px = 12
            + 8 * self
                .bars
                .iter()
                .map(|b| b.label.chars().count())
                .max()
                .unwrap_or(0) as u32;
        let (plot_area, _legend) =
            root.split_horizontally(self.size.0.saturating_sub(LEGEND_PX as u32));
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(&self.title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(label_px.max(30))
            .build_cartesian_2d(x0..x1, -0.5..(n as f64 - 0.5))
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .light_line_style(WHITE)
            .y_labels(0)
            .x_desc(&self.value_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        // bar i from the top: row n − 1 − i
        let row = |i: usize| (n - 1 - i) as f64;
        let label_font = ("sans-serif", 15)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Right, VPos::Center));
        let note_font = ("sans-serif", 13)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        for (i, b) in self.bars.iter().enumerate() {
            let y = row(i);
            let (px, py) = chart.backend_coord(&(x0, y));
            root.draw(&Text::new(
                b.label.clone(),
                (px - 8, py),
                label_font.clone(),
            ))
            .map_err(e)?;
            let end = match Self::value(b) {
                Some(v) => {
                    let color = self.color(b.class);
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(0.0, y - 0.35), (v, y + 0.35)],
                            color.filled(),
                        )))
                        .map_err(e)?;
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(0.0, y - 0.35), (v, y + 0.35)],
                            BLACK.stroke_width(1),
                        )))
                        .map_err(e)?;
                    v.max(0.0)
                }
                None => 0.0,
            };
            if let Some(note) = &b.note {
                let (nx, ny) = chart.backend_coord(&(end, y));
                let (zx, _) = chart.backend_coord(&(0.0f64.max(x0), y));
                let right = chart.backend_coord(&(x1, y)).0;
                let (tw, _) = root.estimate_text_size(note, &note_font).map_err(e)?;
                // a note that would run past the plot goes inside its (long enough) bar
                let (at, font) = if nx + 5 + tw as i32 > right && nx - zx > tw as i32 + 10 {
                    (
                        (nx - 5, ny),
                        note_font.pos(Pos::new(HPos::Right, VPos::Center)),
                    )
                } else {
                    ((nx + 5, ny), note_font.clone())
                };
                root.draw(&Text::new(note.clone(), at, font)).map_err(e)?;
            }
        }
        // legend in the right-hand column: the classes used, then the reference line
        let font = ("sans-serif", 13).into_font().color(&BLACK);
        let (lx, mut ly) = (self.size.0 as i32 - LEGEND_PX + 10, 60);
        for (k, c) in self.classes.iter().enumerate() {
            if !self.bars.iter().any(|b| b.class == k) {
                continue;
            }
            root.draw(&Rectangle::new(
                [(lx, ly), (lx + 16, ly + 12)],
                self.color(k).filled(),
            ))
            .map_err(e)?;
            root.draw(&Text::new(c.label.clone(), (lx + 22, ly), font.clone()))
                .map_err(e)?;
            ly += 22;
        }
        if let Some((v, label)) = reference {
            chart
                .draw_series(LineSeries::new(
                    vec![(*v, -0.5), (*v, n as f64 - 0.5)],
                    BLACK.stroke_width(2),
                ))
                .map_err(e)?;
            root.draw(&PathElement::new(
                vec![(lx, ly + 6), (lx + 16, ly + 6)],
                BLACK.stroke_width(2),
            ))
            .map_err(e)?;
            root.draw(&Text::new(label.clone(), (lx + 22, ly), font))
                .map_err(e)?;
        }
        root.present().map_err(e)
    }
}

/// A picture plotters can draw on any backend (line plots, force diagrams).
pub(crate) trait Chart {
    /// Pixel size.
    fn pixels(&self) -> (u32, u32);
    /// Draws onto `root`.
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String>
    where
        DB::ErrorType: 'static;
}

/// Writes `chart` to `path` atomically: `.svg` gives SVG, anything else PNG.
pub(crate) fn write_chart<C: Chart>(chart: &C, path: &Path) -> Result<(), ReportError> {
    register_font();
    let err = |reason: String| ReportError::Plot {
        path: path.to_path_buf(),
        reason,
    };
    let is_svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    if is_svg {
        let mut buf = String::new();
        chart
            .draw_on(SVGBackend::with_string(&mut buf, chart.pixels()).into_drawing_area())
            .map_err(err)?;
        return crate::write_atomic(path, buf.as_bytes());
    }
    // plotters' PNG encoder (pure-Rust `image`) writes to a path: draw to a temporary
    // name in the same directory, then rename, so the final file is never partial.
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| err(e.to_string()))?;
    }
    let mut tmp = path.as_os_str().to_os_string();
    tmp.push(format!(".{}.tmp.png", std::process::id()));
    let tmp = std::path::PathBuf::from(tmp);
    let drawn = chart.draw_on(BitMapBackend::new(&tmp, chart.pixels()).into_drawing_area());
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let plot = LinePlot::new("t", "x [m]", "y [N]")
            .series(Series::line(
                "a",
                vec![(0.0, 0.0), (1.0, 2.0), (2.0, f64::NAN)],
            ))
            .series(Series::line("b", vec![(0.0, 1.0), (1.0, 1.5)]).with_markers());
        let png = dir.path().join("p.png");
        let svg = dir.path().join("p.svg");
        plot.write(&png).unwrap();
        plot.write(&svg).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    }

    fn bars() -> BarPlot {
        let classes = vec![
            BarClass {
                label: "held".into(),
                rgb: (40, 160, 70),
            },
            BarClass {
                label: "broke down".into(),
                rgb: (150, 150, 150),
            },
        ];
        BarPlot::new("margins", "extra load (weights)", classes)
            .bar(Bar {
                label: "+x".into(),
                value: Some(2.5),
                class: 0,
                note: Some("2.5".into()),
            })
            .bar(Bar {
                label: "−z".into(),
                value: None,
                class: 1,
                note: Some("breakdown".into()),
            })
            .bar(Bar {
                label: "+twist".into(),
                value: Some(f64::NAN),
                class: 7,
                note: None,
            })
            .reference(5.0, "cap")
    }

    #[test]
    fn bar_plot_writes_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let plot = bars();
        let png = dir.path().join("b.png");
        let svg = dir.path().join("b.svg");
        plot.write(&png).unwrap();
        plot.write(&svg).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let text = std::fs::read_to_string(&svg).unwrap();
        for word in ["+x", "breakdown", "+twist", "cap", "held", "broke down"] {
            assert!(text.contains(word), "{word} missing from the SVG");
        }
        // the one finite bar is drawn filled in its class colour; the breakdown and the NaN
        // get no bar (the green of the legend swatch is the only other fill)
        assert_eq!(text.matches("fill=\"#28A046\"").count(), 2, "{text}");
    }

    #[test]
    fn empty_bar_plot_still_draws() {
        let dir = tempfile::tempdir().unwrap();
        let plot = BarPlot::new("none", "v", Vec::new());
        plot.write(&dir.path().join("e.svg")).unwrap();
    }
}
