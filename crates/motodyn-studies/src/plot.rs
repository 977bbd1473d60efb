//! Figures as PNG and SVG (plotters, with an embedded DejaVu Sans font so no system font
//! library is needed): speed vs time, front/rear slip vs time (the paper's Figures 2 and 3),
//! and the slip–speed–time curve in 3D (Figures 4 and 5).

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Default figure size, pixels.
pub const SIZE: (u32, u32) = (1200, 800);

fn register_font() {
    REGISTER.call_once(|| {
        // the embedded font is valid TrueType; failure would be a build defect
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Error while drawing or writing a figure.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// File being written.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// One curve of a 2-D chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Draw as markers (published values) instead of a line.
    pub markers: bool,
    /// A dashed line (told apart in grayscale too).
    pub dashed: bool,
}

impl Series {
    /// A line.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            markers: false,
            dashed: false,
        }
    }

    /// A dashed line.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            dashed: true,
            ..Self::line(label, points, color)
        }
    }

    /// Markers (e.g. published values).
    pub fn markers(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            markers: true,
            ..Self::line(label, points, color)
        }
    }
}

/// One curve of a 3-D chart.
#[derive(Debug, Clone)]
pub struct Series3 {
    /// Legend label.
    pub label: String,
    /// (x, y, z) points.
    pub points: Vec<(f64, f64, f64)>,
    /// Colour.
    pub color: RGBColor,
}

/// Colours of the curves, colour-blind safe (Okabe–Ito).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// Padded range of one coordinate over all points of all curves.
fn axis_range<S, P: Copy>(
    series: &[S],
    points: impl Fn(&S) -> &[P],
    coord: impl Fn(P) -> f64,
) -> (f64, f64) {
    range(
        series
            .iter()
            .flat_map(|s| points(s).iter().map(|&p| coord(p))),
    )
}

fn range(points: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in points.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// A 2-D line chart drawn on `area`.
pub struct LineChart<'a> {
    /// Title.
    pub title: &'a str,
    /// X-axis label with unit.
    pub x_label: &'a str,
    /// Y-axis label with unit.
    pub y_label: &'a str,
    /// Curves.
    pub series: &'a [Series],
    /// Y range (auto if `None`).
    pub y_range: Option<(f64, f64)>,
    /// X range (auto if `None`).
    pub x_range: Option<(f64, f64)>,
    /// Legend corner (upper right, or lower right when there are markers, if `None`).
    pub legend: Option<SeriesLabelPosition>,
}

fn draw_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Anything that can be drawn on any plotters backend.
pub trait Figure {
    /// Draw on `area`; `path` names the file in errors.
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        path: &Path,
    ) -> Result<(), PlotError>;
}

/// Charts stacked vertically, sharing the figure equally.
pub struct Stack<'a, F: Figure>(pub &'a [F]);

impl<F: Figure> Figure for Stack<'_, F> {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        path: &Path,
    ) -> Result<(), PlotError> {
        let parts = area.split_evenly((self.0.len().max(1), 1));
        for (chart, part) in self.0.iter().zip(parts.iter()) {
            chart.draw(part, path)?;
        }
        Ok(())
    }
}

/// Charts side by side, sharing the figure equally.
pub struct Row<'a, F: Figure>(pub &'a [F]);

impl<F: Figure> Figure for Row<'_, F> {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        path: &Path,
    ) -> Result<(), PlotError> {
        let parts = area.split_evenly((1, self.0.len().max(1)));
        for (chart, part) in self.0.iter().zip(parts.iter()) {
            chart.draw(part, path)?;
        }
        Ok(())
    }
}

impl Figure for LineChart<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        path: &Path,
    ) -> Result<(), PlotError> {
        let e = draw_err(path);
        let (x0, x1) = self
            .x_range
            .unwrap_or_else(|| axis_range(self.series, |s| &s.points, |p| p.0));
        let (y0, y1) = self
            .y_range
            .unwrap_or_else(|| axis_range(self.series, |s| &s.points, |p| p.1));
        let leaves = self.series.iter().any(|s| {
            s.points
                .iter()
                .any(|p| p.1.is_finite() && (p.1 < y0 || p.1 > y1))
        });
        let title = if leaves {
            format!("{} — curves leave the axis", self.title)
        } else {
            self.title.to_string()
        };
        // a long title is set smaller so that it fits the figure's width
        let n = title.chars().count() as f64;
        let size = if n <= 60.0 {
            30.0
        } else {
            (30.0 * 60.0 / n).max(16.0)
        };
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", size))
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .axis_desc_style(("sans-serif", 24))
            .label_style(("sans-serif", 20))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(&e)?;
        for s in self.series {
            let color = s.color;
            // values beyond the axis are clipped (never drawn at its edge, which would show a
            // false plateau); a non-finite value breaks the line
            if s.markers {
                let pts = s
                    .points
                    .iter()
                    .filter(|p| p.1.is_finite() && p.1 >= y0 && p.1 <= y1)
                    .copied();
                chart
                    .draw_series(pts.map(|p| Cross::new(p, 8, color.stroke_width(3))))
                    .map_err(&e)?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| Cross::new((x + 15, y), 7, color.stroke_width(3)));
            } else {
                let pieces = clip_polyline(&s.points, y0, y1);
                for (i, piece) in pieces.iter().enumerate() {
                    let style = color.stroke_width(3);
                    let drawn = if s.dashed {
                        chart
                            .draw_series(DashedLineSeries::new(piece.iter().copied(), 10, 7, style))
                            .map_err(&e)?
                    } else {
                        chart
                            .draw_series(LineSeries::new(piece.iter().copied(), style))
                            .map_err(&e)?
                    };
                    // an unlabelled curve (the second edge of a band) stays out of the legend
                    if i == 0 && !s.label.is_empty() {
                        let gap = if s.dashed { 8 } else { 0 };
                        drawn.label(s.label.as_str()).legend(move |(x, y)| {
                            EmptyElement::at((x, y))
                                + PathElement::new(vec![(0, 0), (11, 0)], style)
                                + PathElement::new(vec![(11 + gap, 0), (30, 0)], style)
                        });
                    }
                }
            }
        }
        if self.series.len() > 1 || self.series.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 22))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(
                    self.legend
                        .clone()
                        .unwrap_or(if self.series.iter().any(|s| s.markers) {
                            SeriesLabelPosition::LowerRight
                        } else {
                            SeriesLabelPosition::UpperRight
                        }),
                )
                .draw()
                .map_err(&e)?;
        }
        Ok(())
    }
}

/// The pieces of a polyline inside `lo ≤ y ≤ hi`: a piece ends where the line leaves the band
/// (at the crossing point, interpolated) or at a non-finite value, and a new one starts where it
/// comes back.
pub fn clip_polyline(points: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let inside = |y: f64| y.is_finite() && y >= lo && y <= hi;
    let at = |a: (f64, f64), b: (f64, f64), level: f64| {
        let s = (level - a.1) / (b.1 - a.1);
        (a.0 + s * (b.0 - a.0), level)
    };
    let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (i, &p) in points.iter().enumerate() {
        let prev = i.checked_sub(1).map(|j| points[j]);
        match (prev, inside(p.1)) {
            (Some(a), true) if !inside(a.1) && a.1.is_finite() => {
                // coming back into the band
                cur.push(at(a, p, if a.1 > hi { hi } else { lo }));
                cur.push(p);
            }
            (_, true) => cur.push(p),
            (Some(a), false) => {
                if inside(a.1) && p.1.is_finite() {
                    cur.push(at(a, p, if p.1 > hi { hi } else { lo }));
                } else if a.1.is_finite() && p.1.is_finite() && (a.1 - hi) * (p.1 - hi) < 0.0 {
                    // jumps across the whole band (below to above or back): its inside part
                    let (l1, l2) = if a.1 < lo { (lo, hi) } else { (hi, lo) };
                    pieces.push(vec![at(a, p, l1), at(a, p, l2)]);
                }
                if !cur.is_empty() {
                    pieces.push(std::mem::take(&mut cur));
                }
            }
            (None, false) => {}
        }
    }
    if !cur.is_empty() {
        pieces.push(cur);
    }
    pieces
}

/// `y` of `points` `(x, y, z)` at `x`, linear between the neighbouring points.
fn interpolate_y(points: &[(f64, f64, f64)], x: f64) -> f64 {
    let i = points.partition_point(|p| p.0 < x);
    match (i.checked_sub(1).map(|j| points[j]), points.get(i)) {
        (Some(a), Some(b)) if b.0 > a.0 => a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0),
        (_, Some(b)) => b.1,
        (Some(a), None) => a.1,
        (None, None) => 0.0,
    }
}

/// A 3-D curve chart (x = time, y = speed, z = slip in the run figures).
pub struct Curve3Chart<'a> {
    /// Title.
    pub title: &'a str,
    /// Axis labels with units: (horizontal x, vertical, depth).
    pub labels: (&'a str, &'a str, &'a str),
    /// Curves.
    pub series: &'a [Series3],
    /// Z range (auto if `None`).
    pub z_range: Option<(f64, f64)>,
}

impl Figure for Curve3Chart<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        path: &Path,
    ) -> Result<(), PlotError> {
        let e = draw_err(path);
        let xs = axis_range(self.series, |s| &s.points, |p| p.0);
        let ys = axis_range(self.series, |s| &s.points, |p| p.1);
        let zs = self
            .z_range
            .unwrap_or_else(|| axis_range(self.series, |s| &s.points, |p| p.2));
        let mut chart = ChartBuilder::on(area)
            .caption(self.title, ("sans-serif", 30))
            .margin(20)
            .build_cartesian_3d(xs.0..xs.1, zs.0..zs.1, ys.0..ys.1)
            .map_err(&e)?;
        chart.with_projection(|mut p| {
            p.pitch = 0.35;
            p.yaw = 0.6;
            p.scale = 0.85;
            p.into_matrix()
        });
        // the speed axis (depth) leaves out its label at the front corner, where the time
        // axis's last label stands
        let front = ys.1;
        let depth_label = move |v: &f64| {
            if *v > front - 0.1 * (front - ys.0).abs() {
                String::new()
            } else {
                format!("{v:.1}")
            }
        };
        chart
            .configure_axes()
            .label_style(("sans-serif", 18))
            // no light grid lines: plotters' panes are black at 10 % opacity over the white
            // figure (229 grey), so lines of 230 grey were one level lighter than the pane,
            // invisible, and a third of the figure's anti-aliased line drawing
            // (docs/performance.md)
            .max_light_lines(0)
            .z_formatter(&depth_label)
            .draw()
            .map_err(&e)?;
        for s in self.series {
            let color = s.color;
            // clipped at the z range like the 2-D charts: (x, z) pieces, y interpolated along
            let xz: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0, p.2)).collect();
            let pieces = clip_polyline(&xz, zs.0, zs.1);
            for (i, piece) in pieces.iter().enumerate() {
                let pts = piece
                    .iter()
                    .map(|&(x, z)| (x, z, interpolate_y(&s.points, x)));
                let drawn = chart
                    .draw_series(LineSeries::new(pts, color.stroke_width(3)))
                    .map_err(&e)?;
                if i == 0 {
                    drawn.label(s.label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 30, y)], color.stroke_width(3))
                    });
                }
            }
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 22))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(&e)?;
        // axis titles: plotters has none for 3-D charts, so each is written as text at a point
        // beyond the middle of its axis, outside the tick labels
        let (dx, dy, dz) = (xs.1 - xs.0, ys.1 - ys.0, zs.1 - zs.0);
        let font = ("sans-serif", 22).into_font();
        for (text, at) in [
            // chart coordinates are (time, slip, speed); the time and slip ticks sit on the
            // edges at the highest speed, the speed ticks on the edge at the latest time
            (self.labels.0, (xs.0 + 0.45 * dx, zs.0, ys.1 + 0.3 * dy)),
            (self.labels.2, (xs.1 + 0.28 * dx, zs.0, ys.0 + 0.5 * dy)),
            (self.labels.1, (xs.0, zs.1 + 0.06 * dz, ys.1)),
        ] {
            chart
                .draw_series(std::iter::once(Text::new(
                    text.to_string(),
                    at,
                    font.clone(),
                )))
                .map_err(&e)?;
        }
        Ok(())
    }
}

/// The fonts the PNG rasteriser knows: the embedded DejaVu Sans as `sans-serif` (loaded once).
fn font_db() -> std::sync::Arc<resvg::usvg::fontdb::Database> {
    static DB: std::sync::OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> =
        std::sync::OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        // the embedded bytes themselves, not a copy (700 kB of fresh pages, docs/performance.md)
        db.load_font_source(resvg::usvg::fontdb::Source::Binary(std::sync::Arc::new(
            FONT,
        )));
        db.set_sans_serif_family("DejaVu Sans");
        std::sync::Arc::new(db)
    })
    .clone()
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> PlotError + '_ {
    move |e| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Render `fig` to `stem.svg` and `stem.png` (both at `size`); returns the two paths. The
/// figure is drawn once, as SVG; the PNG is that SVG rasterised with anti-aliasing (resvg),
/// so the two are the same picture. Files are written here (not by the drawing backends), so
/// an error says what the system said.
pub fn render<F: Figure>(
    stem: &Path,
    size: (u32, u32),
    fig: &F,
) -> Result<Vec<PathBuf>, PlotError> {
    draw(stem, size, fig)?.finish()
}

/// The first part of [`render`]: `stem.svg` written and the figure rasterised, its PNG not yet
/// encoded ([`Drawn::finish`]). [`render_all`] schedules the two parts apart.
pub fn draw<F: Figure>(stem: &Path, size: (u32, u32), fig: &F) -> Result<Drawn, PlotError> {
    register_font();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(&svg))?;
        fig.draw(&root, &svg)?;
        root.present().map_err(draw_err(&svg))?;
    }
    std::fs::write(&svg, &text).map_err(io_err(&svg))?;
    let opt = resvg::usvg::Options {
        font_family: "DejaVu Sans".into(),
        fontdb: font_db(),
        ..Default::default()
    };
    let tree = resvg::usvg::Tree::from_str(&crisp_lines(&paint_opacity(&text)), &opt)
        .map_err(draw_err(&png))?;
    let cannot = || PlotError {
        path: png.display().to_string(),
        message: format!(
            "a figure of {}×{} pixels cannot be allocated",
            size.0, size.1
        ),
    };
    let len = (size.0 as usize)
        .checked_mul(size.1 as usize)
        .and_then(|n| n.checked_mul(4))
        .ok_or_else(cannot)?;
    let mut canvas = Canvas::new(len);
    let mut pixmap = resvg::tiny_skia::PixmapMut::from_bytes(canvas.bytes(), size.0, size.1)
        .ok_or_else(cannot)?;
    resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap);
    Ok(Drawn {
        png,
        svg,
        width: size.0,
        canvas,
    })
}

/// A figure whose SVG is written and whose pixels are drawn, before its PNG is encoded.
pub struct Drawn {
    png: PathBuf,
    svg: PathBuf,
    /// Pixels per row of `canvas`.
    width: u32,
    canvas: Canvas,
}

impl Drawn {
    /// Encode and write the PNG; returns the figure's two files, PNG first.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, PlotError> {
        let bytes = encode_png(self.width, self.canvas.bytes()).map_err(draw_err(&self.png))?;
        std::fs::write(&self.png, bytes).map_err(io_err(&self.png))?;
        Ok(vec![self.png, self.svg])
    }
}

/// The pixels of one figure while it is rasterised (premultiplied RGBA, zeroed: transparent).
/// On Linux an anonymous mapping advised for transparent huge pages: the three figures of a
/// run are 13 MB of fresh memory, and touching it page by page was 3 µs a 4-KiB page on the
/// development VM, about 9 ms of a run's CPU time, against 0.2 ms a 2-MiB page
/// (docs/performance.md). Where huge pages are off the advice changes nothing; where a
/// mapping cannot be made, a vector.
enum Canvas {
    #[cfg(target_os = "linux")]
    Mapped(memmap2::MmapMut, usize),
    Heap(Vec<u8>),
}

impl Canvas {
    fn new(len: usize) -> Self {
        #[cfg(target_os = "linux")]
        {
            // whole huge pages, so that the kernel places and backs all of it with them
            const HUGE: usize = 2 << 20;
            if let Some(mapped) = len.checked_next_multiple_of(HUGE) {
                if let Ok(map) = memmap2::MmapMut::map_anon(mapped) {
                    // advice only: without it (THP off) the pages are ordinary ones
                    let _ = map.advise(memmap2::Advice::HugePage);
                    return Canvas::Mapped(map, len);
                }
            }
        }
        Canvas::Heap(vec![0; len])
    }

    fn bytes(&mut self) -> &mut [u8] {
        match self {
            #[cfg(target_os = "linux")]
            Canvas::Mapped(map, len) => &mut map[..*len],
            Canvas::Heap(v) => v,
        }
    }
}

/// plotters writes each element's transparency as `opacity`, which SVG defines as a group
/// opacity: resvg renders every such element on a canvas-sized layer of its own and blends it
/// back (145 layers of 1200×800 for the three run figures, half of their rendering time). For
/// the raster copy only, `opacity="a"` becomes `fill-opacity="a" stroke-opacity="a"` (and
/// `opacity="1"` is dropped): the same picture except where one element overlaps itself
/// (a semi-transparent polyline crossing itself is a shade darker there).
fn paint_opacity(svg: &str) -> String {
    const KEY: &str = " opacity=\"";
    let mut out = String::with_capacity(svg.len() + svg.len() / 8);
    let mut rest = svg;
    while let Some(i) = rest.find(KEY) {
        out.push_str(&rest[..i]);
        let after = &rest[i + KEY.len()..];
        let Some(end) = after.find('"') else {
            out.push_str(&rest[i..]);
            return out;
        };
        let value = &after[..end];
        if value != "1" {
            out.push_str(" fill-opacity=\"");
            out.push_str(value);
            out.push_str("\" stroke-opacity=\"");
            out.push_str(value);
            out.push('"');
        }
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    out
}

/// For the raster copy: every horizontal or vertical `<line>` (the grid), every `<polyline>`
/// whose segments are all horizontal or vertical (the axes and the ticks) and every `<rect>`
/// (the legend's box) with `shape-rendering="crispEdges"`: plotters draws them on whole
/// pixels, so a 1-px line covers one row or column of pixels instead of two half-shaded ones,
/// and is drawn without anti-aliasing, which is cheaper. Slanted lines and curves keep it.
fn crisp_lines(svg: &str) -> String {
    const CRISP: &str = "shape-rendering=\"crispEdges\" ";
    let mut out = String::with_capacity(svg.len() + svg.len() / 16);
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        let start = i + 1;
        out.push_str(&rest[..start]);
        rest = &rest[start..];
        let name_end = rest.find([' ', '>', '/']).unwrap_or(rest.len());
        let (name, tail) = rest.split_at(name_end);
        let element = &tail[..tail.find('>').unwrap_or(tail.len())];
        let attr = |name: &str| {
            let key = format!(" {name}=\"");
            element
                .find(&key)
                .map(|j| &element[j + key.len()..])
                .and_then(|v| v.split('"').next())
        };
        let crisp = match name {
            "line" => {
                matches!((attr("x1"), attr("x2")), (Some(a), Some(b)) if a == b)
                    || matches!((attr("y1"), attr("y2")), (Some(a), Some(b)) if a == b)
            }
            "polyline" => attr("points").is_some_and(axis_aligned),
            "rect" => true,
            _ => false,
        };
        if crisp && tail.starts_with(' ') {
            out.push_str(name);
            out.push(' ');
            out.push_str(CRISP);
            rest = &tail[1..];
        }
    }
    out.push_str(rest);
    out
}

/// Whether an SVG `points` list of two or more points has only horizontal and vertical
/// segments (each point shares its x or its y with the one before, written the same way).
fn axis_aligned(points: &str) -> bool {
    let mut pairs = points.split_whitespace().map(|p| p.split_once(','));
    let Some(Some(mut last)) = pairs.next() else {
        return false;
    };
    let mut segments = 0;
    for pair in pairs {
        let Some(p) = pair else { return false };
        if p.0 != last.0 && p.1 != last.1 {
            return false;
        }
        last = p;
        segments += 1;
    }
    segments > 0
}

/// A premultiplied RGBA pixel over white: c + (255 − α) in each of the three low bytes at
/// once, without a carry between them since c ≤ α.
fn over_white(px: [u8; 4]) -> [u8; 3] {
    let v = u32::from_le_bytes(px);
    let cover = 255 - (v >> 24);
    let [r, g, b, _] = (v + cover * 0x01_01_01).to_le_bytes();
    [r, g, b]
}

/// A row of premultiplied RGBA pixels (`4n` bytes) over white into `rgb` (`3n` bytes), each
/// pixel as [`over_white`]. On x86-64 with SSSE3 (every x86-64 processor since 2006–2011)
/// four pixels at a time with two byte shuffles: the pixel-by-pixel loop was 39 M of the 326 M
/// instructions of a run with its figures (docs/performance.md).
fn over_white_row(rgba: &[u8], rgb: &mut [u8]) {
    let (pixels, _) = rgba.as_chunks::<4>();
    let (colours, _) = rgb.as_chunks_mut::<3>();
    #[cfg(target_arch = "x86_64")]
    let done = if std::arch::is_x86_feature_detected!("ssse3") {
        // SAFETY: the processor has SSSE3, checked just above
        unsafe { over_white_ssse3(pixels, colours) }
    } else {
        0
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = 0;
    for (o, px) in colours[done..].iter_mut().zip(&pixels[done..]) {
        *o = over_white(*px);
    }
}

/// [`over_white_row`] four pixels at a time while four are left; returns how many pixels it
/// composited. Per byte c + (255 − α), the sum of [`over_white`] without carries (c ≤ α in a
/// premultiplied pixel, so no byte overflows and the two agree bit for bit).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "ssse3")]
fn over_white_ssse3(pixels: &[[u8; 4]], colours: &mut [[u8; 3]]) -> usize {
    use std::arch::x86_64::{
        __m128i, _mm_add_epi8, _mm_loadu_si128, _mm_set1_epi8, _mm_setr_epi8, _mm_shuffle_epi8,
        _mm_storeu_si128, _mm_xor_si128,
    };
    let n = pixels.len().min(colours.len());
    // each pixel's α in its four bytes; the three colour bytes of each pixel packed (−1: zero)
    let alphas = _mm_setr_epi8(3, 3, 3, 3, 7, 7, 7, 7, 11, 11, 11, 11, 15, 15, 15, 15);
    let pack = _mm_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1);
    let ones = _mm_set1_epi8(-1);
    let (quads, _) = pixels[..n].as_chunks::<4>();
    let (outs, _) = colours[..n].as_chunks_mut::<4>();
    for (q, o) in quads.iter().zip(outs.iter_mut()) {
        let mut packed = [0u8; 16];
        // SAFETY: 16-byte unaligned load and store of arrays of 16 bytes
        unsafe {
            let v = _mm_loadu_si128(q.as_ptr().cast::<__m128i>());
            let cover = _mm_xor_si128(_mm_shuffle_epi8(v, alphas), ones);
            let sum = _mm_shuffle_epi8(_mm_add_epi8(v, cover), pack);
            _mm_storeu_si128(packed.as_mut_ptr().cast::<__m128i>(), sum);
        }
        o.as_flattened_mut().copy_from_slice(&packed[..12]);
    }
    4 * quads.len().min(outs.len())
}

/// The figure as an 8-bit RGB PNG, composited over white (the figures are drawn on white, so
/// every pixel is opaque and this changes nothing), lightly compressed: tiny-skia's own
/// `encode_png` (RGBA, balanced compression) was 37 % of a whole `motodyn run` with its
/// figures (docs/performance.md). The rows are converted one at a time into a row buffer and
/// streamed to the encoder (a whole RGB copy was 3.9 MB of fresh memory per figure). `rgba`:
/// the pixmap's premultiplied rows, `width` pixels each.
fn encode_png(width: u32, rgba: &[u8]) -> Result<Vec<u8>, png::EncodingError> {
    let row_bytes = 4 * (width as usize).max(1);
    // the canvas is width × height pixels of a u32 height (draw)
    let height = (rgba.len() / row_bytes) as u32;
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        // DEFLATE level 1 with the Up filter: 3.3 ms and 100 kB for the slip figure, against
        // 3.9 ms and 103 kB with Paeth (before), 5.0 ms and 100 kB adaptive, 33 ms and 66 kB
        // for the default (balanced, adaptive) and 273 kB for `Compression::Fast` (measured,
        // docs/performance.md): the figures' rows are mostly the row above
        encoder.set_deflate_compression(png::DeflateCompression::Level(1));
        encoder.set_filter(png::Filter::Up);
        let mut writer = encoder.write_header()?;
        let mut stream = writer.stream_writer_with_size(1 << 16)?;
        let mut row = vec![0u8; 3 * width as usize];
        for line in rgba.chunks_exact(row_bytes) {
            over_white_row(line, &mut row);
            std::io::Write::write_all(&mut stream, &row)?;
        }
        stream.finish()?;
    }
    Ok(out)
}

/// The run figures of one or more runs (label, rows): `speed`, `slip` and
/// `slip_speed_time_3d`, each as PNG and SVG in `dir`. Returns the files written.
pub fn run_figures(
    dir: &Path,
    runs: &[(String, &[motodyn::simulate::Sample])],
) -> Result<Vec<PathBuf>, PlotError> {
    use motodyn::units::m_s_to_km_h;
    let mut files = Vec::new();
    let speed: Vec<Series> = runs
        .iter()
        .enumerate()
        .map(|(i, (label, rows))| Series {
            label: label.clone(),
            points: rows
                .iter()
                .map(|s| (s.t, m_s_to_km_h(s.obs.vx_m_s)))
                .collect(),
            color: PALETTE[i % PALETTE.len()],
            markers: false,
            // every other run dashed, so that runs read apart in grayscale too
            dashed: i % 2 == 1,
        })
        .collect();
    let speed_figure = || {
        draw(
            &dir.join("speed"),
            SIZE,
            &LineChart {
                title: "Vehicle speed",
                x_label: "time (s)",
                y_label: "speed (km/h)",
                series: &speed,
                y_range: None,
                x_range: None,
                legend: None,
            },
        )
    };
    let mut slips = Vec::new();
    for (i, (label, rows)) in runs.iter().enumerate() {
        let sep = if label.is_empty() { "" } else { " " };
        slips.push(Series::line(
            format!("{label}{sep}front"),
            rows.iter().map(|s| (s.t, s.obs.slip_front)).collect(),
            PALETTE[(2 * i) % PALETTE.len()],
        ));
        slips.push(Series::dashed(
            format!("{label}{sep}rear"),
            rows.iter().map(|s| (s.t, s.obs.slip_rear)).collect(),
            PALETTE[(2 * i + 1) % PALETTE.len()],
        ));
    }
    // the start can spike to ~60 (docs/model.md §18): the top panel shows the whole run with the axis
    // fitted to the slip after the first second, the bottom panel the first second in full
    let t_end = runs
        .iter()
        .filter_map(|r| r.1.last().map(|s| s.t))
        .fold(0.0, f64::max);
    let settle_from = (0.05 * t_end).min(1.0);
    let later = range(
        slips
            .iter()
            .flat_map(|s| s.points.iter().filter(|p| p.0 >= settle_from).map(|p| p.1)),
    );
    let later = (later.0.min(0.0), later.1.max(0.0));
    let early_end = settle_from.max(1e-3);
    let early: Vec<Series> = slips
        .iter()
        .map(|s| Series {
            label: s.label.clone(),
            points: s
                .points
                .iter()
                .copied()
                .filter(|p| p.0 <= early_end)
                .collect(),
            color: s.color,
            markers: s.markers,
            dashed: s.dashed,
        })
        .collect();
    let top_title = format!("Wheel slip ratio (axis fitted to t >= {settle_from:.2} s)");
    let bottom_title = format!("Wheel slip ratio, first {early_end:.2} s (full range)");
    let slip_figure = || {
        draw(
            &dir.join("slip"),
            (SIZE.0, SIZE.1 + 300),
            &Stack(&[
                LineChart {
                    title: &top_title,
                    x_label: "time (s)",
                    y_label: "slip ratio (-)",
                    series: &slips,
                    y_range: Some(later),
                    x_range: None,
                    legend: None,
                },
                LineChart {
                    title: &bottom_title,
                    x_label: "time (s)",
                    y_label: "slip ratio (-)",
                    series: &early,
                    y_range: None,
                    x_range: Some((0.0, early_end)),
                    legend: None,
                },
            ]),
        )
    };
    let mut curves = Vec::new();
    for (i, (label, rows)) in runs.iter().enumerate() {
        let sep = if label.is_empty() { "" } else { " " };
        for (j, (wheel, pick)) in [("front", 0usize), ("rear", 1)].into_iter().enumerate() {
            curves.push(Series3 {
                label: format!("{label}{sep}{wheel}"),
                points: rows
                    .iter()
                    .filter(|s| s.t >= settle_from)
                    .map(|s| {
                        let k = if pick == 0 {
                            s.obs.slip_front
                        } else {
                            s.obs.slip_rear
                        };
                        (s.t, m_s_to_km_h(s.obs.vx_m_s), k)
                    })
                    .collect(),
                color: PALETTE[(2 * i + j) % PALETTE.len()],
            });
        }
    }
    let title3 = format!("Slip ratio vs speed through time (t >= {settle_from:.2} s)");
    let surface_figure = || {
        draw(
            &dir.join("slip_speed_time_3d"),
            SIZE,
            &Curve3Chart {
                title: &title3,
                labels: ("time (s)", "slip ratio (-)", "speed (km/h)"),
                series: &curves,
                z_range: None,
            },
        )
    };
    // the costliest first (render_all): 12.6, 10.9 and 8.7 ms of one core on the development VM
    render_all(&[&slip_figure, &surface_figure, &speed_figure], &mut files)?;
    Ok(files)
}

/// A figure to render: its closure draws it ([`draw`]), [`render_all`] encodes its PNG.
pub type Job<'a> = &'a (dyn Fn() -> Result<Drawn, PlotError> + Sync);

/// Render independent figures at once and append their files to `files` in the order given;
/// the first error in that order is returned. Rasterising and compressing the figures is most
/// of a run's cost with figures, and they share nothing (docs/performance.md).
///
/// As many workers as cores (this thread one of them), each taking the next figure to draw in
/// the order given, and a drawn figure's PNG to encode only when no figure is left to draw:
/// callers list the costliest figure first. One thread per figure left the scheduling to the
/// operating system, which kept two of a run's three figures on one of two cores and the third
/// alone on the other, whichever it was.
pub fn render_all(jobs: &[Job], files: &mut Vec<PathBuf>) -> Result<(), PlotError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let workers = cores.min(jobs.len());
    let work = Work {
        jobs,
        state: std::sync::Mutex::new(Queue {
            next: 0,
            drawn: Vec::new(),
            done: (0..jobs.len()).map(|_| None).collect(),
        }),
    };
    std::thread::scope(|s| {
        let helpers: Vec<_> = (1..workers).map(|_| s.spawn(|| work.run())).collect();
        work.run();
        for h in helpers {
            h.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
        }
    });
    let state = work.state.into_inner().unwrap_or_else(|p| p.into_inner());
    for r in state.done {
        // every job ends in `done` once the workers have stopped
        files.extend(r.expect("a figure left undone")?);
    }
    Ok(())
}

/// The figures of one [`render_all`] and how far they are.
struct Work<'a, 'j> {
    jobs: &'a [Job<'j>],
    state: std::sync::Mutex<Queue>,
}

struct Queue {
    /// The next job to draw.
    next: usize,
    /// Drawn figures waiting for their PNG, by job.
    drawn: Vec<(usize, Drawn)>,
    /// Each job's files or error.
    done: Vec<Option<Result<Vec<PathBuf>, PlotError>>>,
}

enum Task {
    Draw(usize),
    Encode(usize, Drawn),
}

impl Work<'_, '_> {
    /// One worker: draw figures while any is left, then encode drawn ones, until none is left.
    fn run(&self) {
        while let Some(task) = self.take() {
            match task {
                Task::Draw(i) => match (self.jobs[i])() {
                    Ok(drawn) => self.lock().drawn.push((i, drawn)),
                    Err(e) => self.lock().done[i] = Some(Err(e)),
                },
                Task::Encode(i, drawn) => {
                    let r = drawn.finish();
                    self.lock().done[i] = Some(r);
                }
            }
        }
    }

    fn take(&self) -> Option<Task> {
        let mut q = self.lock();
        if q.next < self.jobs.len() {
            q.next += 1;
            Some(Task::Draw(q.next - 1))
        } else {
            q.drawn.pop().map(|(i, d)| Task::Encode(i, d))
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Queue> {
        // a worker that panicked held no figure half-updated: the queue is whole
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::clip_polyline;

    #[test]
    fn a_figure_that_cannot_be_written_says_why_in_words() {
        let p = motodyn::presets::preset("paper-icem", "dry").unwrap();
        let v = motodyn::vehicle::Vehicle::new(&p).unwrap();
        let opts = motodyn::simulate::RunOptions {
            duration_s: 0.1,
            ..Default::default()
        };
        let r = motodyn::simulate::simulate(&v, &opts).unwrap();
        let dir = std::path::Path::new("/nonexistent-motodyn-dir/sub");
        let e = super::run_figures(dir, &[(String::new(), &r.samples)]).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with("cannot draw /nonexistent-motodyn-dir/sub/"),
            "{msg}"
        );
        // the operating system's words, not a Debug dump of the error types
        assert!(
            !msg.contains("BackendError") && !msg.contains("Os {"),
            "{msg}"
        );
        assert!(msg.contains("No such file or directory"), "{msg}");
    }

    #[test]
    fn figures_rendered_together_are_the_figures_rendered_one_by_one_in_the_order_given() {
        use super::{draw, render, render_all, Job, LineChart, Series, PALETTE};
        let dir = std::env::temp_dir().join(format!("motodyn-all-{}", std::process::id()));
        let (one, all) = (dir.join("one"), dir.join("all"));
        std::fs::create_dir_all(&one).unwrap();
        std::fs::create_dir_all(&all).unwrap();
        // five different figures (more than this machine's workers, on any machine with
        // fewer than five cores), each a sine of its own period
        let series: Vec<Vec<Series>> = (0..5)
            .map(|k| {
                let pts = (0..300)
                    .map(|i| (i as f64, (i as f64 / (5.0 + 7.0 * k as f64)).sin()))
                    .collect();
                vec![Series::line("s", pts, PALETTE[k % PALETTE.len()])]
            })
            .collect();
        let chart = |k: usize| LineChart {
            title: "t",
            x_label: "x",
            y_label: "y",
            series: &series[k],
            y_range: None,
            x_range: None,
            legend: None,
        };
        let name = |k: usize| format!("f{k}");
        let jobs: Vec<Box<dyn Fn() -> Result<super::Drawn, super::PlotError> + Sync>> = (0..5)
            .map(|k| {
                let (all, chart) = (&all, &chart);
                Box::new(move || draw(&all.join(name(k)), (400, 300), &chart(k)))
                    as Box<dyn Fn() -> _ + Sync>
            })
            .collect();
        let refs: Vec<Job> = jobs.iter().map(|j| j.as_ref() as Job).collect();
        let mut files = vec![dir.join("already-there")];
        render_all(&refs, &mut files).unwrap();
        // the files of each job in the jobs' order, PNG then SVG, after those already listed
        let mut expected = vec![dir.join("already-there")];
        for k in 0..5 {
            let alone = render(&one.join(name(k)), (400, 300), &chart(k)).unwrap();
            for (a, b) in alone.iter().zip(&files[1 + 2 * k..]) {
                assert_eq!(a.file_name(), b.file_name());
                // byte for byte what the figure rendered alone writes
                assert!(
                    std::fs::read(a).unwrap() == std::fs::read(b).unwrap(),
                    "{b:?}"
                );
            }
            expected.push(all.join(format!("f{k}.png")));
            expected.push(all.join(format!("f{k}.svg")));
        }
        assert_eq!(files, expected);
        // the figures differ, so the comparison above compares something
        assert!(
            std::fs::read(all.join("f0.png")).unwrap()
                != std::fs::read(all.join("f1.png")).unwrap()
        );

        // two figures that cannot be written: the error of the first in the order given, the
        // files of the jobs before it appended (as they are on disk), none after it
        let bad = dir.join("missing");
        let jobs: Vec<Box<dyn Fn() -> Result<super::Drawn, super::PlotError> + Sync>> = (0..4)
            .map(|k| {
                let (all, bad, chart) = (&all, &bad, &chart);
                let stem = if k == 1 || k == 3 {
                    bad.join(format!("x{k}"))
                } else {
                    all.join(name(k))
                };
                Box::new(move || draw(&stem, (400, 300), &chart(k))) as Box<dyn Fn() -> _ + Sync>
            })
            .collect();
        let refs: Vec<Job> = jobs.iter().map(|j| j.as_ref() as Job).collect();
        let mut files = Vec::new();
        let e = render_all(&refs, &mut files).unwrap_err();
        assert!(e.to_string().contains("missing/x1.svg"), "{e}");
        assert_eq!(files, [all.join("f0.png"), all.join("f0.svg")]);
        // no jobs: nothing to do
        files.clear();
        render_all(&[], &mut files).unwrap();
        assert!(files.is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_line_beyond_the_axis_is_cut_at_the_crossing_never_drawn_at_the_edge() {
        // rises through the top at x = 1.5, comes back at x = 3.5
        let pts = [(0.0, 0.0), (1.0, 2.0), (2.0, 6.0), (3.0, 6.0), (4.0, 2.0)];
        let pieces = clip_polyline(&pts, -1.0, 4.0);
        assert_eq!(
            pieces,
            vec![
                vec![(0.0, 0.0), (1.0, 2.0), (1.5, 4.0)],
                vec![(3.5, 4.0), (4.0, 2.0)]
            ]
        );
        // a jump across the whole band keeps its inside part; a non-finite value breaks it
        let pts = [
            (0.0, -2.0),
            (1.0, 6.0),
            (2.0, f64::INFINITY),
            (3.0, 1.0),
            (4.0, 2.0),
        ];
        let pieces = clip_polyline(&pts, 0.0, 4.0);
        assert_eq!(
            pieces,
            vec![vec![(0.25, 0.0), (0.75, 4.0)], vec![(3.0, 1.0), (4.0, 2.0)]]
        );
        // every point inside: one piece, unchanged
        let pts = [(0.0, 1.0), (1.0, 2.0)];
        assert_eq!(clip_polyline(&pts, 0.0, 4.0), vec![pts.to_vec()]);
    }
}

#[cfg(test)]
mod style_tests {
    use super::{render, Curve3Chart, LineChart, Series, Series3, PALETTE};

    #[test]
    fn every_line_of_a_3d_figure_shows_on_its_panes() {
        let dir = std::env::temp_dir().join(format!("motodyn-panes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let points = (0..50)
            .map(|i| (i as f64, 2.0 * i as f64, (i as f64 / 7.0).sin()))
            .collect();
        let series = [Series3 {
            label: "a".into(),
            points,
            color: PALETTE[0],
        }];
        let chart = Curve3Chart {
            title: "t",
            labels: ("x", "y", "z"),
            series: &series,
            z_range: None,
        };
        render(&dir.join("c"), (800, 600), &chart).unwrap();
        let svg = std::fs::read_to_string(dir.join("c.svg")).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let attr = |element: &str, name: &str| -> Option<String> {
            let key = format!(" {name}=\"");
            let i = element.find(&key)? + key.len();
            Some(element[i..].split('"').next()?.to_string())
        };
        // a grey `#RRGGBB` at opacity `a` over a grey `under`, as a grey level
        let over = |colour: &str, opacity: &str, under: f64| -> Option<f64> {
            let c = u8::from_str_radix(colour.get(1..3)?, 16).ok()? as f64;
            let grey = colour[1..3] == colour[3..5] && colour[3..5] == colour[5..7];
            let a: f64 = opacity.parse().ok()?;
            grey.then_some(under + a * (c - under))
        };
        let mut panes = Vec::new();
        for element in svg.lines().filter(|l| l.starts_with("<polygon")) {
            let fill = attr(element, "fill").unwrap();
            let opacity = attr(element, "opacity").unwrap();
            panes.push(over(&fill, &opacity, 255.0).expect("a grey pane"));
        }
        assert_eq!(panes.len(), 3, "{svg}");
        let mut lines = 0;
        for element in svg.lines().filter(|l| l.starts_with("<polyline")) {
            let (Some(stroke), Some(opacity)) = (attr(element, "stroke"), attr(element, "opacity"))
            else {
                continue;
            };
            for &pane in &panes {
                if let Some(drawn) = over(&stroke, &opacity, pane) {
                    lines += 1;
                    // 8 grey levels at least: a line one level off its pane cannot be seen
                    assert!(
                        (drawn - pane).abs() >= 8.0,
                        "{element}: {drawn} on a pane of {pane}"
                    );
                }
            }
        }
        assert!(lines > 30, "{lines} grey lines");
    }

    #[test]
    fn a_dashed_series_is_drawn_in_dashes_and_reads_apart_from_a_solid_one() {
        let dir = std::env::temp_dir().join(format!("motodyn-dash-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pts: Vec<(f64, f64)> = (0..200)
            .map(|i| (i as f64, (i as f64 / 20.0).sin()))
            .collect();
        let count = |series: Vec<Series>, name: &str| {
            render(
                &dir.join(name),
                (800, 600),
                &LineChart {
                    title: "t",
                    x_label: "x",
                    y_label: "y",
                    series: &series,
                    y_range: None,
                    x_range: None,
                    legend: None,
                },
            )
            .unwrap();
            let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
            svg.matches("<polyline").count()
        };
        let solid = count(vec![Series::line("a", pts.clone(), PALETTE[0])], "solid");
        let dashed = count(vec![Series::dashed("a", pts, PALETTE[0])], "dashed");
        // the same chart (grid, axes); the solid curve is one polyline, the dashed one many
        assert!(dashed >= solid + 20, "solid {solid}, dashed {dashed}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_raster_copy_draws_straight_lines_crisp_and_slanted_ones_smooth() {
        let crisp = "shape-rendering=\"crispEdges\" ";
        // (element, drawn crisp?): a vertical and a horizontal grid line, a slanted line; an
        // axis, a tick, an axis-aligned staircase; a slanted polyline, a curve that turns, a
        // single point; the legend's box; a text and a polygon
        let cases = [
            ("<line opacity=\"0.1\" stroke=\"#000000\" x1=\"254\" y1=\"719\" x2=\"254\" y2=\"52\"/>", true),
            ("<line x1=\"10\" y1=\"5\" x2=\"90\" y2=\"5\"/>", true),
            ("<line x1=\"10\" y1=\"5\" x2=\"90\" y2=\"50\"/>", false),
            ("<polyline fill=\"none\" stroke-width=\"1\" points=\"109,50 109,469 \"/>", true),
            ("<polyline points=\"104,452 109,452 \"/>", true),
            ("<polyline points=\"0,0 5,0 5,7 9,7\"/>", true),
            ("<polyline points=\"0,0 1,1\"/>", false),
            ("<polyline points=\"0,0 5,0 9,7\"/>", false),
            ("<polyline points=\"3,4 \"/>", false),
            ("<rect x=\"1081\" y=\"55\" width=\"94\" height=\"65\" fill=\"none\" stroke=\"#000000\"/>", true),
            ("<text x=\"1\" y=\"2\">line</text>", false),
            ("<polygon points=\"0,0 5,0 5,7\"/>", false),
        ];
        for (element, expected) in cases {
            let svg = format!("<svg>\n{element}\n</svg>\n");
            let want = if expected {
                let name_end = element.find(' ').unwrap() + 1;
                format!(
                    "<svg>\n{}{crisp}{}\n</svg>\n",
                    &element[..name_end],
                    &element[name_end..]
                )
            } else {
                svg.clone()
            };
            assert_eq!(super::crisp_lines(&svg), want, "{element}");
        }
    }

    /// `encode_png` of `pixmap`, decoded again: the frame's header and its bytes.
    fn encoded_and_decoded(pixmap: &resvg::tiny_skia::Pixmap) -> (png::OutputInfo, Vec<u8>) {
        let png = super::encode_png(pixmap.width(), pixmap.data()).unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(png))
            .read_info()
            .unwrap();
        let mut rgb = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut rgb).unwrap();
        (info, rgb)
    }

    #[test]
    fn a_png_of_many_rows_is_the_pixmap_over_white_row_by_row() {
        // 300×100 premultiplied pixels (90 kB of RGB: more than one of the stream's 64 KiB
        // chunks), each row and column different, some transparent or half covered: the
        // decoded picture is every row in its place, composited channel by channel
        let (w, h) = (300u32, 100u32);
        let mut pixmap = resvg::tiny_skia::Pixmap::new(w, h).unwrap();
        for (i, px) in pixmap.data_mut().chunks_exact_mut(4).enumerate() {
            let (x, y) = (i as u32 % w, i as u32 / w);
            let a = [255u8, 128, 0, 200][(x + y) as usize % 4];
            let c = |k: u32| ((x * 31 + y * 7 + k * 50) % 256) as u8 % (a.max(1));
            px.copy_from_slice(&[c(0), c(1), c(2), a]);
        }
        let expected: Vec<u8> = pixmap
            .data()
            .chunks_exact(4)
            .flat_map(|p| {
                let cover = 255 - p[3];
                [p[0] + cover, p[1] + cover, p[2] + cover]
            })
            .collect();
        let (info, rgb) = encoded_and_decoded(&pixmap);
        assert_eq!((info.width, info.height), (w, h));
        assert_eq!(rgb, expected);
    }

    #[test]
    fn a_canvas_is_as_long_as_asked_zeroed_and_writable() {
        // a figure's size (mapped on Linux, in whole huge pages), a length that is not a
        // whole number of pages, and the vector used where no mapping can be made
        for (mut canvas, len) in [
            (super::Canvas::new(1200 * 1100 * 4), 1200 * 1100 * 4),
            (super::Canvas::new(4 * 1001), 4 * 1001),
            (super::Canvas::Heap(vec![0; 4 * 1001]), 4 * 1001),
        ] {
            assert_eq!(canvas.bytes().len(), len);
            assert!(canvas.bytes().iter().all(|&b| b == 0));
            canvas.bytes()[len - 1] = 7;
            assert_eq!(canvas.bytes()[len - 1], 7);
        }
        #[cfg(target_os = "linux")]
        assert!(matches!(
            super::Canvas::new(64),
            super::Canvas::Mapped(_, 64)
        ));
    }

    #[test]
    fn a_row_over_white_is_each_pixel_over_white_at_every_length() {
        // premultiplied pixels (each colour byte at most α) from a fixed pseudo-random
        // sequence, with the extremes: transparent, opaque white, opaque black, c = α
        let mut state = 0x2545_f491_u32;
        let mut next = move || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 24) as u8
        };
        let mut pixels = vec![[0, 0, 0, 0], [255; 4], [0, 0, 0, 255], [77, 77, 77, 77]];
        while pixels.len() < 4099 {
            let a = next();
            let c = |v: u8| {
                if a == 0 {
                    0
                } else {
                    (u16::from(v) % (u16::from(a) + 1)) as u8
                }
            };
            pixels.push([c(next()), c(next()), c(next()), a]);
        }
        // every length up to 41 pixels (the four-at-a-time part and every tail), and all
        for len in (0..=41).chain([pixels.len()]) {
            let rgba: Vec<u8> = pixels[..len].iter().flatten().copied().collect();
            let mut rgb = vec![0xAB; 3 * len];
            super::over_white_row(&rgba, &mut rgb);
            for (k, px) in pixels[..len].iter().enumerate() {
                // c + (255 − α), channel by channel in 16 bits
                let want: Vec<u8> = (0..3)
                    .map(|j| (u16::from(px[j]) + 255 - u16::from(px[3])) as u8)
                    .collect();
                assert_eq!(
                    rgb[3 * k..3 * k + 3],
                    want[..],
                    "pixel {k} of {len}: {px:?}"
                );
            }
        }
    }

    #[test]
    fn the_png_is_the_pixmap_over_white() {
        // premultiplied RGBA pixels: transparent, half-covered, opaque
        let mut pixmap = resvg::tiny_skia::Pixmap::new(3, 1).unwrap();
        pixmap
            .data_mut()
            .copy_from_slice(&[0, 0, 0, 0, 100, 50, 0, 128, 10, 20, 30, 255]);
        let (info, rgb) = encoded_and_decoded(&pixmap);
        assert_eq!(info.color_type, png::ColorType::Rgb);
        // c + (255 − α): white, 100 + 127, 50 + 127, 0 + 127, and the opaque pixel itself
        assert_eq!(rgb, [255, 255, 255, 227, 177, 127, 10, 20, 30]);
    }

    #[test]
    fn every_bar_of_a_long_ledger_is_named() {
        // the 15 entries of an ICE cycle's ledger; plotters' default drew 10 labels at most,
        // so every other bar went unnamed
        let dir = std::env::temp_dir().join(format!("motodyn-bars-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bars: Vec<(String, f64)> = (0..15)
            .map(|i| (format!("entry{i:02}"), 1.0 + i as f64))
            .collect();
        render(
            &dir.join("bars"),
            (1200, 800),
            &super::BarChart {
                title: "t",
                x_label: "x",
                bars: &bars,
            },
        )
        .unwrap();
        let svg = std::fs::read_to_string(dir.join("bars.svg")).unwrap();
        // plotters writes a text element's content on a line of its own
        for (name, _) in &bars {
            assert_eq!(svg.matches(&format!(">\n{name}\n<")).count(), 1, "{name}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// A horizontal bar chart: one bar per label, its value written beside it.
pub struct BarChart<'a> {
    /// Title.
    pub title: &'a str,
    /// Value-axis label with unit.
    pub x_label: &'a str,
    /// (label, value) per bar, top to bottom.
    pub bars: &'a [(String, f64)],
}

impl Figure for BarChart<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        path: &Path,
    ) -> Result<(), PlotError> {
        let e = draw_err(path);
        let n = self.bars.len().max(1);
        let hi = self.bars.iter().map(|b| b.1).fold(0.0f64, f64::max);
        let lo = self.bars.iter().map(|b| b.1).fold(0.0f64, f64::min);
        let span = (hi - lo).max(1e-9);
        let (x0, x1) = (lo - 0.02 * span, hi + 0.22 * span);
        let mut chart = ChartBuilder::on(area)
            .caption(self.title, ("sans-serif", 28))
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(230)
            .build_cartesian_2d(x0..x1, (0..n - 1).into_segmented())
            .map_err(&e)?;
        let labels: Vec<String> = self.bars.iter().map(|b| b.0.clone()).collect();
        chart
            .configure_mesh()
            .disable_y_mesh()
            // one label per bar: plotters' default of 10 labels at most drops every other
            // name of a longer ledger
            .y_labels(2 * n + 1)
            .x_desc(self.x_label)
            .axis_desc_style(("sans-serif", 22))
            .label_style(("sans-serif", 18))
            .y_label_formatter(&|v: &SegmentValue<usize>| match v {
                SegmentValue::CenterOf(i) => labels.get(n - 1 - *i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .draw()
            .map_err(&e)?;
        for (k, (_, v)) in self.bars.iter().enumerate() {
            let row = n - 1 - k;
            // what is not a loss (the source, the regenerated share, the fuel) in another colour
            let name = &self.bars[k].0;
            let color = if ["source", "regenerated", "fuel", "wheel hub", "traction"]
                .contains(&name.as_str())
            {
                PALETTE[2]
            } else {
                PALETTE[0]
            };
            let mut bar = Rectangle::new(
                [
                    (0.0, SegmentValue::Exact(row)),
                    (*v, SegmentValue::Exact(row + 1)),
                ],
                color.mix(0.85).filled(),
            );
            bar.set_margin(7, 7, 0, 0);
            chart.draw_series(std::iter::once(bar)).map_err(&e)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{v:.1}"),
                    (v.max(0.0) + 0.01 * span, SegmentValue::CenterOf(row)),
                    ("sans-serif", 18),
                )))
                .map_err(&e)?;
        }
        Ok(())
    }
}

/// The figures of a drive cycle (`motodyn cycle`) in `dir`: `cycle_speed` (speed against the
/// trace and its band), `cycle_energy` (every ledger entry accumulated over the distance),
/// `cycle_ledger` (the ledger per km as bars) and, for an electric bike, `cycle_soc`. Returns the files written.
pub fn cycle_figures(
    dir: &Path,
    rows: &[motodyn::simulate::Sample],
    trace: &motodyn::rider::SpeedTrace,
    band_speed_m_s: f64,
    band_time_s: f64,
    report: &motodyn::cycle::CycleReport,
) -> Result<Vec<PathBuf>, PlotError> {
    use motodyn::units::m_s_to_km_h;
    let mut files = Vec::new();
    let band: Vec<(f64, (f64, f64))> = rows
        .iter()
        .map(|s| (s.t, trace.band(s.t, band_speed_m_s, band_time_s)))
        .collect();
    let speed = vec![
        Series::dashed(
            format!("{} trace", trace.name),
            rows.iter()
                .map(|s| (s.t, m_s_to_km_h(trace.speed_at(s.t))))
                .collect(),
            PALETTE[1],
        ),
        Series::line(
            format!(
                "band ±{} km/h, ±{} s",
                report.band_speed_km_per_h, report.band_time_s
            ),
            band.iter().map(|(t, b)| (*t, m_s_to_km_h(b.0))).collect(),
            RGBColor(170, 170, 170),
        ),
        Series::line(
            "",
            band.iter().map(|(t, b)| (*t, m_s_to_km_h(b.1))).collect(),
            RGBColor(170, 170, 170),
        ),
        Series::line(
            "vehicle",
            rows.iter()
                .map(|s| (s.t, m_s_to_km_h(s.obs.vx_m_s)))
                .collect(),
            PALETTE[0],
        ),
    ];
    let title = format!(
        "{}: speed against the trace ({} of {} rows outside the band)",
        trace.name, report.rows_outside, report.rows
    );
    let speed_figure = || {
        draw(
            &dir.join("cycle_speed"),
            (1600, 700),
            &LineChart {
                title: &title,
                x_label: "time (s)",
                y_label: "speed (km/h)",
                series: &speed,
                y_range: None,
                x_range: None,
                legend: Some(SeriesLabelPosition::UpperLeft),
            },
        )
    };
    // every ledger entry accumulated over the distance, kJ
    let first = &rows[0];
    let mut energy = Vec::new();
    let entries: Vec<motodyn::vehicle::Entry> = motodyn::vehicle::Entry::ALL
        .into_iter()
        .filter(|e| {
            rows.last()
                .is_some_and(|l| (l.energy(*e) - first.energy(*e)).abs() > 1.0)
        })
        .collect();
    for (i, e) in entries.iter().enumerate() {
        let pts = rows
            .iter()
            .map(|s| {
                (
                    (s.obs.x_m - first.obs.x_m) / 1000.0,
                    (s.energy(*e) - first.energy(*e)) / 1e3,
                )
            })
            .collect();
        let label = e.name().replace('_', " ");
        energy.push(if i < PALETTE.len() {
            Series::line(label, pts, PALETTE[i])
        } else {
            Series::dashed(label, pts, PALETTE[i % PALETTE.len()])
        });
    }
    let title = format!(
        "{}: energy along the cycle ({:.1} Wh/km net)",
        trace.name, report.energy.net_wh_per_km
    );
    let energy_figure = || {
        draw(
            &dir.join("cycle_energy"),
            SIZE,
            &LineChart {
                title: &title,
                x_label: "distance (km)",
                y_label: "energy (kJ)",
                series: &energy,
                y_range: None,
                x_range: None,
                legend: Some(SeriesLabelPosition::UpperLeft),
            },
        )
    };
    // the ledger per km as bars (the net source first, then each loss; regenerated and fuel
    // are shown as what they are)
    let bars: Vec<(String, f64)> = report
        .energy
        .ledger_wh_per_km
        .iter()
        .filter(|(_, v)| v.abs() > 1e-3)
        .map(|(n, v)| (n.replace('_', " "), *v))
        .collect();
    let title = format!("{}: energy ledger per km", trace.name);
    let ledger_figure = || {
        draw(
            &dir.join("cycle_ledger"),
            SIZE,
            &BarChart {
                title: &title,
                x_label: "energy per distance (Wh/km)",
                bars: &bars,
            },
        )
    };
    let soc = vec![Series::line(
        "state of charge",
        rows.iter().map(|s| (s.t, s.obs.soc)).collect(),
        PALETTE[2],
    )];
    let soc_figure = || {
        draw(
            &dir.join("cycle_soc"),
            SIZE,
            &LineChart {
                title: &format!("{}: battery state of charge", trace.name),
                x_label: "time (s)",
                y_label: "state of charge (1)",
                series: &soc,
                y_range: None,
                x_range: None,
                legend: None,
            },
        )
    };
    let mut jobs: Vec<Job> = vec![&speed_figure, &energy_figure, &ledger_figure];
    if report.energy.soc_start.is_some() {
        jobs.push(&soc_figure);
    }
    render_all(&jobs, &mut files)?;
    Ok(files)
}

/// The figures of a ride along a route, against the distance of the centre of gravity:
/// `route_speed` (the speed ridden, and each limit given as `(label, points km/h over m)`),
/// `route_friction` (each tire's total and lateral friction use) and `route_lean` (the lean
/// angle).
pub fn route_figures(
    dir: &Path,
    rows: &[motodyn::simulate::Sample],
    limits: &[(String, Vec<(f64, f64)>)],
) -> Result<Vec<PathBuf>, PlotError> {
    use motodyn::units::m_s_to_km_h;
    let mut files = Vec::new();
    let x = |s: &motodyn::simulate::Sample| s.obs.x_m;
    let mut speed = vec![Series::line(
        "speed ridden",
        rows.iter()
            .map(|s| (x(s), m_s_to_km_h(s.obs.vx_m_s)))
            .collect(),
        PALETTE[0],
    )];
    for (i, (label, points)) in limits.iter().enumerate() {
        speed.push(Series::dashed(
            label.clone(),
            points.clone(),
            PALETTE[(i + 1) % PALETTE.len()],
        ));
    }
    let xr = range(rows.iter().map(x));
    let top = speed
        .iter()
        .flat_map(|s| s.points.iter().filter(|p| p.0 >= xr.0 && p.0 <= xr.1))
        .map(|p| p.1)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let speed_figure = || {
        draw(
            &dir.join("route_speed"),
            SIZE,
            &LineChart {
                title: "Speed along the route",
                x_label: "distance (m)",
                y_label: "speed (km/h)",
                series: &speed,
                y_range: Some((0.0, 1.1 * top.max(1.0))),
                x_range: Some(xr),
                legend: None,
            },
        )
    };
    let friction = vec![
        Series::line(
            "front, total",
            rows.iter()
                .map(|s| (x(s), s.obs.friction_use_front))
                .collect(),
            PALETTE[0],
        ),
        Series::line(
            "rear, total",
            rows.iter()
                .map(|s| (x(s), s.obs.friction_use_rear))
                .collect(),
            PALETTE[1],
        ),
        Series::dashed(
            "front, lateral",
            rows.iter()
                .map(|s| (x(s), s.obs.lateral_use_front))
                .collect(),
            PALETTE[2],
        ),
        Series::dashed(
            "rear, lateral",
            rows.iter()
                .map(|s| (x(s), s.obs.lateral_use_rear))
                .collect(),
            PALETTE[3],
        ),
    ];
    let friction_figure = || {
        draw(
            &dir.join("route_friction"),
            SIZE,
            &LineChart {
                title: "Friction use of each tire (1 = its grip)",
                x_label: "distance (m)",
                y_label: "share of the peak friction",
                series: &friction,
                y_range: Some((0.0, 1.05)),
                x_range: Some(xr),
                legend: None,
            },
        )
    };
    let lean = vec![Series::line(
        "lean angle",
        rows.iter()
            .map(|s| (x(s), s.obs.lean_rad.to_degrees()))
            .collect(),
        PALETTE[0],
    )];
    let lean_figure = || {
        draw(
            &dir.join("route_lean"),
            SIZE,
            &LineChart {
                title: "Lean angle of the steady turn",
                x_label: "distance (m)",
                y_label: "lean (°)",
                series: &lean,
                y_range: None,
                x_range: Some(xr),
                legend: None,
            },
        )
    };
    // the costliest first (render_all): the friction figure's two panels, then the speed
    render_all(&[&friction_figure, &speed_figure, &lean_figure], &mut files)?;
    Ok(files)
}
