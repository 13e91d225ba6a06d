//! Figures as PNG and SVG with plotters. The font is embedded (the `dejavu` crate through
//! plotters' ab_glyph backend), so plotting needs no system fonts and no display.

use std::path::Path;
use std::sync::Once;

use anyhow::{Result, anyhow};
use plotters::prelude::*;

/// One data series: markers with optional error bars, or a line.
pub struct Series {
    pub label: String,
    /// (x, y, half-height of the error bar).
    pub points: Vec<(f64, f64, f64)>,
    pub line: bool,
    pub dashed: bool,
    pub color: RGBColor,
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
            line: false,
            dashed: false,
            color,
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
            line: true,
            dashed: false,
            color,
        }
    }

    /// A line through given points (e.g. a loading diagram).
    pub fn polyline(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Series {
        let points = points.into_iter().map(|(x, y)| (x, y, 0.0)).collect();
        Series {
            label: label.into(),
            points,
            line: true,
            dashed: false,
            color,
        }
    }

    pub fn dashed(mut self) -> Series {
        self.dashed = true;
        self
    }
}

/// A figure: title, axis labels and its series.
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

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

/// Writes `<stem>.png` and `<stem>.svg`.
pub fn save(fig: &Figure, stem: &Path) -> Result<()> {
    register_fonts();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw(
        fig,
        BitMapBackend::new(&png, (900, 640)).into_drawing_area(),
    )?;
    draw(fig, SVGBackend::new(&svg, (900, 640)).into_drawing_area())?;
    Ok(())
}

fn draw<DB: DrawingBackend>(
    fig: &Figure,
    root: DrawingArea<DB, plotters::coord::Shift>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plotting {}: {e:?}", fig.title);
    root.fill(&WHITE).map_err(err)?;
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in &fig.series {
        for &(x, y, e) in &s.points {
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
    let mut chart = ChartBuilder::on(&root)
        .caption(&fig.title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(70)
        .build_cartesian_2d((x0 - pad_x)..(x1 + pad_x), (y0 - pad_y)..(y1 + pad_y))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(&fig.x_label)
        .y_desc(&fig.y_label)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    for s in &fig.series {
        let color = s.color;
        if s.line {
            let pts: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0, p.1)).collect();
            let anno = if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 8, 5, color.stroke_width(2)))
                    .map_err(err)?
            } else {
                chart
                    .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                    .map_err(err)?
            };
            anno.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        } else {
            chart
                .draw_series(s.points.iter().filter(|p| p.2 > 0.0).map(|&(x, y, e)| {
                    PathElement::new(vec![(x, y - e), (x, y + e)], color.stroke_width(1))
                }))
                .map_err(err)?;
            chart
                .draw_series(
                    s.points
                        .iter()
                        .map(|&(x, y, _)| Circle::new((x, y), 4, color.filled())),
                )
                .map_err(err)?
                .label(s.label.clone())
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
