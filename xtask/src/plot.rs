//! Figures as PNG and SVG with plotters, sized for print: 7 × 4.8 in (a full page width),
//! the PNG at 300 dpi and the SVG with its size in inches. Fonts, lines and markers are sized in
//! points, so the PNG and the SVG come out alike whatever their pixel sizes. The font is
//! embedded (the `dejavu` crate through plotters' ab_glyph backend), so plotting needs no system
//! fonts and no display.

use std::path::Path;
use std::sync::Once;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The printed size of every figure, in inches.
pub const WIDTH_IN: f64 = 7.0;
pub const HEIGHT_IN: f64 = 4.8;
/// The PNG's resolution: print quality at the printed size.
pub const PNG_DPI: f64 = 300.0;
/// The SVG's drawing units per inch. plotters rounds line widths and marker sizes to whole
/// units, so a unit must be small against a point; the file itself states its size in inches.
const SVG_UNITS_PER_IN: f64 = 150.0;

// Sizes in points (1/72 in).
const TITLE_PT: f64 = 11.0;
const AXIS_PT: f64 = 10.0;
const TICK_PT: f64 = 9.0;
const LEGEND_PT: f64 = 8.5;
const LINE_PT: f64 = 1.25;
const GRID_PT: f64 = 0.5;
const AXIS_LINE_PT: f64 = 0.75;
const TICK_MARK_PT: f64 = 3.0;
const ERROR_BAR_PT: f64 = 1.0;
/// Half the width of an error bar's caps.
const CAP_PT: f64 = 2.6;
/// Marker radius.
const MARKER_PT: f64 = 2.6;
/// Tick labels per axis at most (plotters picks round steps below this).
const X_TICKS: usize = 10;
const Y_TICKS: usize = 10;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    Markers(Marker),
    Line(Stroke),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stroke {
    Solid,
    Dashed,
    Dotted,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    InvertedTriangle,
}

/// The marker shapes in the order `style_of` hands them out.
pub const MARKERS: [Marker; 5] = [
    Marker::Circle,
    Marker::Square,
    Marker::Triangle,
    Marker::Diamond,
    Marker::InvertedTriangle,
];

/// One data series: markers with optional error bars, or a line.
#[derive(Clone, Debug)]
pub struct Series {
    /// The legend text; an empty label leaves the series out of the legend.
    pub label: String,
    /// (x, y, half-height of the error bar).
    pub points: Vec<(f64, f64, f64)>,
    pub style: Style,
    pub color: RGBColor,
    /// Line width in points (lines only).
    pub width_pt: f64,
    /// Draw order: lower layers first, so higher layers lie on top. The legend keeps the order
    /// of the series in the figure.
    pub layer: i32,
}

impl Series {
    pub fn markers(
        label: impl Into<String>,
        points: Vec<(f64, f64, f64)>,
        color: RGBColor,
    ) -> Series {
        Series {
            label: label.into(),
            points,
            style: Style::Markers(Marker::Circle),
            color,
            width_pt: LINE_PT,
            // data on top of the curves they are compared with
            layer: 1,
        }
    }

    pub fn curve(
        label: impl Into<String>,
        f: impl Fn(f64) -> f64,
        x0: f64,
        x1: f64,
        color: RGBColor,
    ) -> Series {
        let points = (0..=200)
            .map(|k| x0 + (x1 - x0) * k as f64 / 200.0)
            .map(|x| (x, f(x), 0.0))
            .filter(|p| p.1.is_finite())
            .collect();
        Series {
            label: label.into(),
            points,
            style: Style::Line(Stroke::Solid),
            color,
            width_pt: LINE_PT,
            layer: 0,
        }
    }

    /// A line through given points (e.g. a loading diagram).
    pub fn polyline(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Series {
        let points = points.into_iter().map(|(x, y)| (x, y, 0.0)).collect();
        Series {
            label: label.into(),
            points,
            style: Style::Line(Stroke::Solid),
            color,
            width_pt: LINE_PT,
            layer: 0,
        }
    }

    pub fn dashed(mut self) -> Series {
        self.style = Style::Line(Stroke::Dashed);
        self
    }

    pub fn dotted(mut self) -> Series {
        self.style = Style::Line(Stroke::Dotted);
        self
    }

    /// The marker shape of a marker series.
    pub fn shape(mut self, marker: Marker) -> Series {
        self.style = Style::Markers(marker);
        self
    }

    pub fn width(mut self, pt: f64) -> Series {
        self.width_pt = pt;
        self
    }

    pub fn layer(mut self, layer: i32) -> Series {
        self.layer = layer;
        self
    }
}

/// A figure: title, axis labels and its series.
#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

/// Ten colours that stay apart on white (the Tableau set, grey last: it is closest to the grid).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
];

/// The colour and marker of the k-th of several marker series: no two of the first 10 share a
/// colour, and neighbours differ in shape too, so the series stay apart in grey print.
pub fn style_of(k: usize) -> (RGBColor, Marker) {
    (PALETTE[k % PALETTE.len()], MARKERS[k % MARKERS.len()])
}

fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // the embedded DejaVu Sans is a valid font: registration cannot fail at run time
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Writes `<stem>.png` (300 dpi) and `<stem>.svg`, both 7 × 4.8 in.
pub fn save(fig: &Figure, stem: &Path) -> Result<()> {
    register_fonts();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let png_scale = Scale { per_in: PNG_DPI };
    draw(
        fig,
        BitMapBackend::new(&png, png_scale.canvas()).into_drawing_area(),
        png_scale,
    )?;
    let svg_scale = Scale {
        per_in: SVG_UNITS_PER_IN,
    };
    let (w, h) = svg_scale.canvas();
    let mut text = String::new();
    {
        let area = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
        draw(fig, area, svg_scale)?;
    }
    // the size in inches, the drawing units kept by the viewBox
    let text = text.replacen(
        &format!("width=\"{w}\" height=\"{h}\""),
        &format!("width=\"{WIDTH_IN}in\" height=\"{HEIGHT_IN}in\""),
        1,
    );
    std::fs::write(&svg, text).with_context(|| format!("writing {}", svg.display()))?;
    Ok(())
}

/// Pixels (or SVG units) per inch of one rendering, and sizes in points converted to it.
#[derive(Clone, Copy)]
struct Scale {
    per_in: f64,
}

impl Scale {
    fn canvas(self) -> (u32, u32) {
        (
            (WIDTH_IN * self.per_in).round() as u32,
            (HEIGHT_IN * self.per_in).round() as u32,
        )
    }

    fn px(self, pt: f64) -> f64 {
        pt * self.per_in / 72.0
    }

    fn i(self, pt: f64) -> i32 {
        self.px(pt).round() as i32
    }

    /// A line width: whole pixels, at least one.
    fn w(self, pt: f64) -> u32 {
        self.px(pt).round().max(1.0) as u32
    }

    /// plotters' text size is the height of the line box, about 1.2 em.
    fn font(self, pt: f64) -> TextStyle<'static> {
        ("sans-serif", 1.2 * self.px(pt)).into_font().color(&BLACK)
    }
}

/// The shortest decimal that names a tick on the axis `axis`: 2000, 0.5, −1.25; the exponent
/// form (1e-4, 2.5e6) only on an axis whose values would need more than three zeros, and then
/// for all its ticks. Tick values carry floating-point noise (0.30000000000000004), so they are
/// first rounded to a millionth of the axis span.
pub fn tick_label(v: f64, axis: &std::ops::Range<f64>) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let magnitude = axis.start.abs().max(axis.end.abs());
    let span = axis.end - axis.start;
    let span = if span.is_finite() && span > 0.0 {
        span
    } else {
        v.abs().max(1.0)
    };
    let step_exp = span.log10().floor() as i32 - 6;
    let q = 10f64.powi(step_exp);
    let r = (v / q).round() * q;
    if r == 0.0 {
        return "0".into();
    }
    let text = if !(1e-3..1e6).contains(&magnitude) {
        let exp = r.abs().log10().floor() as i32;
        let digits = (exp - step_exp).clamp(0, 15) as usize;
        let s = format!("{r:.digits$e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{exponent}", trim_zeros(mantissa))
    } else {
        let decimals = (-step_exp).max(0) as usize;
        trim_zeros(&format!("{r:.decimals$}")).to_string()
    };
    // a typographic minus sign, as printed in journals
    text.replace('-', "\u{2212}").replace("e\u{2212}", "e-")
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// A rectangle in pixels: (left, top, right, bottom).
type Rect = (f64, f64, f64, f64);

/// Whether the segment a–b passes through `r` (Liang–Barsky clipping).
fn segment_hits(r: Rect, a: (f64, f64), b: (f64, f64)) -> bool {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - r.0),
        (dx, r.2 - a.0),
        (-dy, a.1 - r.1),
        (dy, r.3 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// What the legend must not cover, in pixels: marker centres with their radius, error bars
/// and line segments.
#[derive(Default)]
struct Obstacles {
    points: Vec<((f64, f64), f64)>,
    segments: Vec<((f64, f64), (f64, f64))>,
}

impl Obstacles {
    fn hit(&self, r: Rect) -> bool {
        self.points.iter().any(|&((x, y), rad)| {
            x + rad >= r.0 && x - rad <= r.2 && y + rad >= r.1 && y - rad <= r.3
        }) || self.segments.iter().any(|&(a, b)| segment_hits(r, a, b))
    }
}

/// Where the legend box goes: the first corner (then edge middle) of the plot area where it
/// covers no data, or `None` (outside the plot, on the right) when every place covers some.
fn place_legend(
    plot: Rect,
    size: (f64, f64),
    inset: f64,
    clear: f64,
    obs: &Obstacles,
) -> Option<(f64, f64)> {
    let (w, h) = size;
    let (left, top) = (plot.0 + inset, plot.1 + inset);
    let (right, bottom) = (plot.2 - inset - w, plot.3 - inset - h);
    if right < left || bottom < top {
        return None;
    }
    let mid_x = 0.5 * (left + right);
    let mid_y = 0.5 * (top + bottom);
    [
        (right, top),
        (left, top),
        (right, bottom),
        (left, bottom),
        (mid_x, top),
        (mid_x, bottom),
        (right, mid_y),
        (left, mid_y),
    ]
    .into_iter()
    .find(|&(x, y)| !obs.hit((x - clear, y - clear, x + w + clear, y + h + clear)))
}

/// Where the legend goes.
#[derive(Clone, Copy)]
enum Placement {
    None,
    /// Inside the plot area, at this top-left corner (pixels).
    Inside((f64, f64)),
    /// To the right of the plot, one column.
    Right,
    /// Below the plot, in this many columns.
    Below(usize),
}

/// The legend's layout in pixels: entries column by column, each a sample (line or marker)
/// and its label.
#[derive(Clone, Copy)]
struct Legend {
    rows: usize,
    col_w: f64,
    row_h: f64,
    /// The space between rows, part of `row_h`.
    row_gap: f64,
    pad: f64,
    sample_w: f64,
    gap: f64,
    size: (f64, f64),
}

impl Legend {
    fn new(n: usize, cols: usize, text_w: f64, text_h: f64, s: Scale) -> Legend {
        let cols = cols.clamp(1, n.max(1));
        let rows = n.div_ceil(cols);
        let (pad, sample_w, gap, col_gap) = (s.px(5.0), s.px(24.0), s.px(5.0), s.px(12.0));
        let row_gap = s.px(3.0);
        let row_h = text_h.max(s.px(2.0 * MARKER_PT)) + row_gap;
        let col_w = sample_w + gap + text_w;
        Legend {
            rows,
            col_w: col_w + col_gap,
            row_h,
            row_gap,
            pad,
            sample_w,
            gap,
            size: (
                2.0 * pad + cols as f64 * col_w + (cols - 1) as f64 * col_gap,
                2.0 * pad + rows as f64 * row_h - row_gap,
            ),
        }
    }

    /// The left end of entry k's sample and its vertical centre, from the legend's corner.
    fn entry(&self, k: usize) -> (f64, f64) {
        let (col, row) = (k / self.rows, k % self.rows);
        (
            self.pad + col as f64 * self.col_w,
            self.pad + row as f64 * self.row_h + 0.5 * (self.row_h - self.row_gap),
        )
    }
}

fn draw<DB: DrawingBackend>(fig: &Figure, root: DrawingArea<DB, Shift>, s: Scale) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plotting {}: {e:?}", fig.title);
    root.fill(&WHITE).map_err(err)?;
    let (width, _) = root.dim_in_pixel();

    // the title, centred above everything, wrapped at spaces where it is wider than the figure
    let title_font = s.font(TITLE_PT);
    let room = width as f64 - s.px(24.0);
    let mut lines: Vec<String> = Vec::new();
    for word in fig.title.split(' ') {
        if let Some(line) = lines.last_mut() {
            let joined = format!("{line} {word}");
            let (w, _) = root.estimate_text_size(&joined, &title_font).map_err(err)?;
            if w as f64 <= room {
                *line = joined;
                continue;
            }
        }
        lines.push(word.to_string());
    }
    let (_, line_h) = root.estimate_text_size("Ag", &title_font).map_err(err)?;
    let line_step = line_h as i32 + s.i(2.0);
    for (k, line) in lines.iter().enumerate() {
        root.draw(&Text::new(
            line.clone(),
            (width as i32 / 2, s.i(5.0) + k as i32 * line_step),
            title_font.pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(err)?;
    }
    let title_h = lines.len() as i32 * line_step - s.i(2.0);
    let body = root.margin(s.i(5.0) + title_h + s.i(6.0), s.i(4.0), s.i(4.0), s.i(12.0));

    // data bounds, padded
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in &fig.series {
        for &(x, y, e) in s
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
        {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y - e);
            y1 = y1.max(y + e);
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad_x = 0.04 * (x1 - x0).max(1e-12);
    let pad_y = 0.06 * (y1 - y0).max(1e-12);
    let (x_range, y_range) = ((x0 - pad_x)..(x1 + pad_x), (y0 - pad_y)..(y1 + pad_y));

    // label areas from the labels they hold
    let tick_font = s.font(TICK_PT);
    let axis_font = s.font(AXIS_PT);
    let y_ticks = RangedCoordf64::from(y_range.clone()).key_points(Y_TICKS);
    let mut y_tick_w = 0;
    for v in &y_ticks {
        let (w, _) = root
            .estimate_text_size(&tick_label(*v, &y_range), &tick_font)
            .map_err(err)?;
        y_tick_w = y_tick_w.max(w);
    }
    let (_, tick_h) = root.estimate_text_size("0", &tick_font).map_err(err)?;
    let (_, axis_h) = root.estimate_text_size("x", &axis_font).map_err(err)?;
    let tick_mark = s.i(TICK_MARK_PT);
    // plotters sets tick labels 2 tick marks away from the axis
    let y_area = 2 * tick_mark + y_tick_w as i32 + s.i(5.0) + axis_h as i32 + s.i(1.0);
    let x_area = 2 * tick_mark + tick_h as i32 + s.i(5.0) + axis_h as i32 + s.i(1.0);

    // the legend's entries and their sizes
    let legend_font = s.font(LEGEND_PT);
    let entries: Vec<&Series> = fig.series.iter().filter(|s| !s.label.is_empty()).collect();
    let mut text_w = 0;
    for e in &entries {
        let (w, _) = root
            .estimate_text_size(&e.label, &legend_font)
            .map_err(err)?;
        text_w = text_w.max(w);
    }
    let (_, text_h) = root.estimate_text_size("Ag", &legend_font).map_err(err)?;
    let legend = |cols: usize| Legend::new(entries.len(), cols, text_w as f64, text_h as f64, s);

    let build = |area: &DrawingArea<DB, Shift>| {
        ChartBuilder::on(area)
            .x_label_area_size(x_area)
            .y_label_area_size(y_area)
            .build_cartesian_2d(x_range.clone(), y_range.clone())
    };
    // the legend inside the plot where it covers no data; else beside or below the plot,
    // whichever leaves the plot more room
    let mut placement = Placement::None;
    if !entries.is_empty() {
        let probe = build(&body).map_err(err)?;
        let plot = plot_rect(&probe);
        let one = legend(1);
        placement = match place_legend(
            plot,
            one.size,
            s.px(4.0),
            s.px(2.0),
            &obstacles(fig, &probe, s),
        ) {
            Some(at) => Placement::Inside(at),
            None => {
                let (pw, ph) = (plot.2 - plot.0, plot.3 - plot.1);
                let cols = (1..=entries.len())
                    .rev()
                    .find(|&c| legend(c).size.0 <= pw)
                    .unwrap_or(1);
                let below = legend(cols);
                let right_area = (pw - one.size.0 - s.px(8.0)) * ph;
                let below_area = pw * (ph - below.size.1 - s.px(6.0));
                if below_area >= right_area {
                    Placement::Below(cols)
                } else {
                    Placement::Right
                }
            }
        };
    }
    let (bw, bh) = body.dim_in_pixel();
    let area = match placement {
        Placement::Right => {
            let keep = bw as i32 - legend(1).size.0.ceil() as i32 - s.i(8.0);
            body.split_horizontally(keep).0
        }
        Placement::Below(cols) => {
            let keep = bh as i32 - legend(cols).size.1.ceil() as i32 - s.i(6.0);
            body.split_vertically(keep).0
        }
        _ => body.clone(),
    };
    let mut chart = build(&area).map_err(err)?;
    let plot = plot_rect(&chart);
    let legend_at = match placement {
        Placement::None => None,
        Placement::Inside(at) => Some((legend(1), at)),
        Placement::Right => Some((legend(1), (plot.2 + s.px(8.0), plot.1))),
        Placement::Below(cols) => {
            let l = legend(cols);
            let x = 0.5 * (plot.0 + plot.2 - l.size.0);
            let (_, ah) = area.dim_in_pixel();
            let y = area.get_base_pixel().1 as f64 + ah as f64 + s.px(6.0);
            Some((l, (x, y)))
        }
    };
    chart
        .configure_mesh()
        .x_desc(&fig.x_label)
        .y_desc(&fig.y_label)
        .x_labels(X_TICKS)
        .y_labels(Y_TICKS)
        .x_label_formatter(&|v| tick_label(*v, &x_range))
        .y_label_formatter(&|v| tick_label(*v, &y_range))
        .label_style(tick_font.clone())
        .axis_desc_style(axis_font.clone())
        .axis_style(BLACK.stroke_width(s.w(AXIS_LINE_PT)))
        .set_all_tick_mark_size(tick_mark)
        // a light major grid and no minor grid: the grid guides the eye, the data stand out
        .bold_line_style(BLACK.mix(0.13).stroke_width(s.w(GRID_PT)))
        .light_line_style(TRANSPARENT)
        .max_light_lines(0)
        .draw()
        .map_err(err)?;
    // the frame's top and right sides (the mesh draws the left and bottom axes)
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    root.draw(&PathElement::new(
        vec![
            (xr.start, yr.start),
            (xr.end - 1, yr.start),
            (xr.end - 1, yr.end - 1),
        ],
        BLACK.stroke_width(s.w(AXIS_LINE_PT)),
    ))
    .map_err(err)?;

    let mut order: Vec<&Series> = fig.series.iter().collect();
    order.sort_by_key(|s| s.layer);
    for series in order {
        let color = series.color;
        let pts: Vec<(i32, i32)> = series
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|p| chart.backend_coord(&(p.0, p.1)))
            .collect();
        match series.style {
            Style::Line(stroke) => {
                draw_line(&root, pts, stroke, color, series.width_pt, s).map_err(err)?
            }
            Style::Markers(marker) => {
                // error bars with caps under the markers
                let bar = color.stroke_width(s.w(ERROR_BAR_PT));
                let cap = s.i(CAP_PT);
                for &(x, y, e) in series.points.iter().filter(|p| p.2 > 0.0) {
                    let (bx, lo) = chart.backend_coord(&(x, y - e));
                    let (_, hi) = chart.backend_coord(&(x, y + e));
                    root.draw(&PathElement::new(vec![(bx, lo), (bx, hi)], bar))
                        .map_err(err)?;
                    for end in [lo, hi] {
                        root.draw(&PathElement::new(
                            vec![(bx - cap, end), (bx + cap, end)],
                            bar,
                        ))
                        .map_err(err)?;
                    }
                }
                for p in pts {
                    draw_marker(&root, p, marker, color, s).map_err(err)?;
                }
            }
        }
    }

    if let Some((layout, (lx, ly))) = legend_at {
        let corners = [
            (lx.round() as i32, ly.round() as i32),
            (
                (lx + layout.size.0).round() as i32,
                (ly + layout.size.1).round() as i32,
            ),
        ];
        root.draw(&Rectangle::new(corners, WHITE.mix(0.92).filled()))
            .map_err(err)?;
        root.draw(&Rectangle::new(
            corners,
            BLACK.mix(0.5).stroke_width(s.w(GRID_PT)),
        ))
        .map_err(err)?;
        for (k, e) in entries.iter().enumerate() {
            let (x_a, cy) = layout.entry(k);
            let (x_a, cy) = (lx + x_a, ly + cy);
            let x_b = x_a + layout.sample_w;
            let at = |x: f64| (x.round() as i32, cy.round() as i32);
            match e.style {
                Style::Line(stroke) => draw_line(
                    &root,
                    vec![at(x_a), at(x_b)],
                    stroke,
                    e.color,
                    e.width_pt,
                    s,
                )
                .map_err(err)?,
                Style::Markers(marker) => {
                    draw_marker(&root, at(0.5 * (x_a + x_b)), marker, e.color, s).map_err(err)?
                }
            }
            root.draw(&Text::new(
                e.label.clone(),
                at(x_b + layout.gap),
                legend_font.pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The plot area of a chart, in pixels.
fn plot_rect<DB: DrawingBackend>(chart: &Chart<'_, DB>) -> Rect {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    (
        xr.start as f64,
        yr.start as f64,
        xr.end as f64,
        yr.end as f64,
    )
}

/// The figure's data in the chart's pixels.
fn obstacles<DB: DrawingBackend>(fig: &Figure, chart: &Chart<'_, DB>, s: Scale) -> Obstacles {
    let px = |x: f64, y: f64| {
        let (a, b) = chart.backend_coord(&(x, y));
        (a as f64, b as f64)
    };
    let mut obs = Obstacles::default();
    for series in &fig.series {
        match series.style {
            Style::Markers(_) => {
                for &(x, y, e) in &series.points {
                    obs.points.push((px(x, y), s.px(MARKER_PT)));
                    if e > 0.0 {
                        obs.segments.push((px(x, y - e), px(x, y + e)));
                    }
                }
            }
            Style::Line(_) => {
                for w in series.points.windows(2) {
                    obs.segments.push((px(w[0].0, w[0].1), px(w[1].0, w[1].1)));
                }
            }
        }
    }
    obs
}

fn draw_line<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pts: Vec<(i32, i32)>,
    stroke: Stroke,
    color: RGBColor,
    width_pt: f64,
    s: Scale,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let style = color.stroke_width(s.w(width_pt));
    match stroke {
        Stroke::Solid => root.draw(&PathElement::new(pts, style)),
        // dashes grow with the width, more slowly, so a short legend sample shows the pattern
        Stroke::Dashed => root.draw(&DashedPathElement::new(
            pts,
            s.i(2.0 + 2.5 * width_pt),
            s.i(1.0 + 1.2 * width_pt),
            style,
        )),
        Stroke::Dotted => root.draw(&DashedPathElement::new(
            pts,
            s.i(1.2 * width_pt),
            s.i(1.8 * width_pt),
            style,
        )),
    }
}

fn draw_marker<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    marker: Marker,
    color: RGBColor,
    s: Scale,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let r = s.px(MARKER_PT);
    let style = color.filled();
    let at = |dx: f64, dy: f64| (x + (dx * r).round() as i32, y + (dy * r).round() as i32);
    match marker {
        Marker::Circle => root.draw(&Circle::new((x, y), r.round() as i32, style)),
        // the square, triangles and diamond of the circle's area, so no shape looks heavier
        Marker::Square => root.draw(&Rectangle::new([at(-0.89, -0.89), at(0.89, 0.89)], style)),
        Marker::Triangle => root.draw(&Polygon::new(
            vec![at(0.0, -1.35), at(1.17, 0.68), at(-1.17, 0.68)],
            style,
        )),
        Marker::InvertedTriangle => root.draw(&Polygon::new(
            vec![at(0.0, 1.35), at(1.17, -0.68), at(-1.17, -0.68)],
            style,
        )),
        Marker::Diamond => root.draw(&Polygon::new(
            vec![at(0.0, -1.25), at(1.25, 0.0), at(0.0, 1.25), at(-1.25, 0.0)],
            style,
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_print_their_shortest_exact_form() {
        assert_eq!(tick_label(2000.0, &(-100.0..2100.0)), "2000");
        assert_eq!(tick_label(0.30000000000000004, &(-0.03..0.67)), "0.3");
        assert_eq!(tick_label(0.5, &(-0.2..4.5)), "0.5");
        assert_eq!(tick_label(-1.25, &(-2.0..2.0)), "\u{2212}1.25");
        assert_eq!(tick_label(2.7e-17, &(-3.8..0.2)), "0");
        assert_eq!(tick_label(-3.5, &(-3.8..0.2)), "\u{2212}3.5");
        assert_eq!(tick_label(12.0, &(5.0..15.0)), "12");
        // small values in decimals while the axis reaches 1e-3 ...
        assert_eq!(tick_label(5e-4, &(0.0..0.004)), "0.0005");
        assert_eq!(tick_label(0.001, &(0.0..0.004)), "0.001");
        // ... and as powers of ten on an axis that does not
        assert_eq!(tick_label(1e-4, &(0.0..6e-4)), "1e-4");
        assert_eq!(tick_label(-2.5e-4, &(-6e-4..0.0)), "\u{2212}2.5e-4");
        assert_eq!(tick_label(2.5e6, &(0.0..5e6)), "2.5e6");
    }

    #[test]
    fn the_legend_avoids_data_and_leaves_the_plot_when_full() {
        let plot = (0.0, 0.0, 100.0, 100.0);
        let mut obs = Obstacles::default();
        // a point in the upper right corner: the legend moves to the upper left
        obs.points.push(((90.0, 10.0), 2.0));
        assert_eq!(
            place_legend(plot, (30.0, 20.0), 2.0, 1.0, &obs),
            Some((2.0, 2.0))
        );
        // a line along the top and one along the bottom: the middle of an edge is free
        obs.segments.push(((0.0, 5.0), (100.0, 5.0)));
        obs.segments.push(((0.0, 95.0), (100.0, 95.0)));
        assert_eq!(
            place_legend(plot, (30.0, 20.0), 2.0, 1.0, &obs),
            Some((68.0, 40.0))
        );
        // and a line through the middle: no place is free, the legend goes outside
        obs.segments.push(((0.0, 50.0), (100.0, 50.0)));
        assert_eq!(place_legend(plot, (30.0, 20.0), 2.0, 1.0, &obs), None);
    }

    #[test]
    fn figures_are_written_at_print_size() {
        let dir = std::env::temp_dir().join(format!("mca-xtask-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fig = Figure {
            title: "test".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![
                Series::markers("points", vec![(0.0, 1.0, 0.1), (1.0, 2.0, 0.2)], PALETTE[0]),
                Series::curve("line", |x| x * x, 0.0, 1.0, PALETTE[1]).dashed(),
            ],
        };
        save(&fig, &dir.join("t")).unwrap();
        let png = std::fs::read(dir.join("t.png")).unwrap();
        let be = |k: usize| u32::from_be_bytes(png[k..k + 4].try_into().unwrap());
        assert_eq!((be(16), be(20)), (2100, 1440), "7 × 4.8 in at 300 dpi");
        let svg = std::fs::read_to_string(dir.join("t.svg")).unwrap();
        assert!(
            svg.contains("width=\"7in\" height=\"4.8in\""),
            "{}",
            &svg[..200]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
